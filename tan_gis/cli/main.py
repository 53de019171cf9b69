"""Entry point of the ``tan`` command: the group, global options, and error handling."""

from __future__ import annotations

import itertools
import json
import sys
from typing import Any

import click

from tan_gis import __version__
from tan_gis._errors import TanGisError
from tan_gis.cli._progress import MODES


def _one_line(message: str, json_mode: bool) -> None:
    """Report an error as one line: JSON on stderr for tools, plain text for people."""
    message = " ".join(str(message).split())
    if json_mode:
        sys.stderr.write(json.dumps({"error": message}) + "\n")
    else:
        click.echo(f"tan: error: {message}", err=True)


def _os_message(e: OSError) -> str:
    if e.filename:
        return f"{e.strerror or e}: {e.filename}"
    return str(e)


class _TanGroup(click.Group):
    """The ``tan`` group: every failure ends as one clear line on stderr and a non-zero exit.

    Library errors (:class:`TanGisError`) and file-system errors exit 1, usage errors 2,
    Ctrl-C 130; nothing ends in a traceback.
    """

    def main(
        self,
        args: Any = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        argv = list(sys.argv[1:] if args is None else args)
        json_mode = any(a == "--progress=json" for a in argv) or any(
            a == "--progress" and b == "json" for a, b in itertools.pairwise(argv)
        )
        try:
            rv = super().main(argv, prog_name or "tan", complete_var, standalone_mode=False, **extra)
            code = rv if isinstance(rv, int) else 0
        except click.UsageError as e:
            where = e.ctx.command_path if e.ctx else "tan"
            _one_line(f"{e.format_message()} (see '{where} --help')", json_mode)
            code = 2
        except click.ClickException as e:
            _one_line(e.format_message(), json_mode)
            code = e.exit_code
        except click.Abort:
            _one_line("interrupted", json_mode)
            code = 130
        except TanGisError as e:
            _one_line(str(e), json_mode)
            code = 1
        except OSError as e:
            _one_line(_os_message(e), json_mode)
            code = 1
        if standalone_mode:
            sys.exit(code)
        return code


@click.group(cls=_TanGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="tan")
@click.option(
    "--progress",
    type=click.Choice(MODES),
    default="bar",
    show_default=True,
    help="How commands report progress: a bar, JSON lines on stderr (for tools), or not at all.",
)
@click.pass_context
def cli(ctx: click.Context, progress: str) -> None:
    """tan_gis: terrain-aided visual navigation and mapping."""
    ctx.ensure_object(dict)
    ctx.obj["progress"] = progress


def _register() -> None:
    from tan_gis.cli import (
        camera,
        classify,
        db,
        demo,
        extract,
        motion,
        navigate,
        register,
        roads,
        simulate,
        simulate_flight,
        simulate_wami,
        wami,
    )

    cli.add_command(demo.demo)
    cli.add_command(camera.camera)
    cli.add_command(simulate.simulate)
    simulate.simulate.add_command(simulate_flight.flight)
    simulate.simulate.add_command(simulate_wami.wami)
    cli.add_command(extract.extract)
    cli.add_command(roads.roads)
    cli.add_command(classify.classify)
    cli.add_command(db.db)
    cli.add_command(motion.motion)
    cli.add_command(navigate.navigate)
    cli.add_command(register.register)
    cli.add_command(wami.wami)


_register()


def main() -> None:
    """Console-script entry point."""
    cli(obj={})


if __name__ == "__main__":  # pragma: no cover
    main()
