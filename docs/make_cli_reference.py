"""Write docs/cli.md from the CLI's own help texts (tests/test_docs.py checks it is current).

python docs/make_cli_reference.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from tan_gis.cli.main import cli

HERE = Path(__file__).resolve().parent


def _walk(
    cmd: click.Command, name: str, parent: click.Context | None
) -> list[tuple[click.Context, click.Command]]:
    # make_context applies each command's context_settings (e.g. -h) and inherits the parent's,
    # as a real invocation does; a fixed width makes the text independent of the terminal
    ctx = cmd.make_context(
        name,
        [],
        parent=parent,
        resilient_parsing=True,
        terminal_width=100,
        max_content_width=100,
        help_option_names=["-h", "--help"],  # as cli/main.py sets for every command
    )
    out = [(ctx, cmd)]
    if isinstance(cmd, click.Group):
        for sub in sorted(cmd.commands):
            out += _walk(cmd.commands[sub], sub, ctx)
    return out


def render() -> str:
    parts = [
        "# CLI reference",
        "",
        "Generated from the commands' own `--help` by `docs/make_cli_reference.py`; do not edit by hand.",
        "",
    ]
    for ctx, cmd in _walk(cli, "tan", None):
        parts += [f"## `{ctx.command_path}`", "", "```text", cmd.get_help(ctx).rstrip(), "```", ""]
    return "\n".join(parts)


if __name__ == "__main__":
    target = HERE / "cli.md"
    target.write_text(render())
    print(f"wrote {target}", file=sys.stderr)
