"""Entry point of the ``tan`` command: the group, global options, and error handling."""

from __future__ import annotations

import json
import sys
from typing import Any

import click

from tan_gis import __version__
from tan_gis._errors import TanGisError
from tan_gis.cli._progress import MODES


class _TanGroup(click.Group):
    """Turns library errors into one clear line on stderr and a non-zero exit."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except TanGisError as e:
            mode = (ctx.obj or {}).get("progress", "bar")
            if mode == "json":
                sys.stderr.write(json.dumps({"error": str(e)}) + "\n")
            click.echo(f"tan: error: {e}", err=True)
            ctx.exit(1)


@click.group(cls=_TanGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="tan")
@click.option(
    "--progress",
    type=click.Choice(MODES),
    default="bar",
    show_default=True,
    help="How long commands report progress: a bar, JSON lines on stderr (for tools), or not at all.",
)
@click.pass_context
def cli(ctx: click.Context, progress: str) -> None:
    """tan_gis: terrain-aided visual navigation and mapping."""
    ctx.ensure_object(dict)
    ctx.obj["progress"] = progress


def _register() -> None:
    from tan_gis.cli import camera, demo

    cli.add_command(demo.demo)
    cli.add_command(camera.camera)


_register()


def main() -> None:
    """Console-script entry point."""
    cli(obj={})


if __name__ == "__main__":  # pragma: no cover
    main()
