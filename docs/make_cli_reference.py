"""Write docs/cli.md from the CLI's own help texts (tests/test_docs.py checks it is current).

    python docs/make_cli_reference.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from tan_gis.cli.main import cli

HERE = Path(__file__).resolve().parent


def _walk(cmd: click.Command, path: list[str]) -> list[tuple[list[str], click.Command]]:
    out = [(path, cmd)]
    if isinstance(cmd, click.Group):
        for name in sorted(cmd.commands):
            out += _walk(cmd.commands[name], [*path, name])
    return out


def render() -> str:
    parts = [
        "# CLI reference",
        "",
        "Generated from the commands' own `--help` by `docs/make_cli_reference.py`; do not edit by hand.",
        "",
    ]
    for path, cmd in _walk(cli, ["tan"]):
        ctx = click.Context(cmd, info_name=" ".join(path), terminal_width=100, max_content_width=100)
        parts += [f"## `{' '.join(path)}`", "", "```text", cmd.get_help(ctx).rstrip(), "```", ""]
    return "\n".join(parts)


if __name__ == "__main__":
    target = HERE / "cli.md"
    target.write_text(render())
    print(f"wrote {target}", file=sys.stderr)
