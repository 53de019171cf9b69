"""Write docs/cli.md from the CLI's own help texts (tests/test_docs.py checks it is current).

Each page is the output of ``tan … --help`` in a fresh process (80 columns), so it is exactly what
a user sees, whatever ran before in the calling process.

    python docs/make_cli_reference.py
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import click

from tan_gis.cli.main import cli

HERE = Path(__file__).resolve().parent
TAN = Path(sys.executable).with_name("tan")


def _paths(cmd: click.Command, path: list[str]) -> list[list[str]]:
    out = [path]
    if isinstance(cmd, click.Group):
        for name in sorted(cmd.commands):
            out += _paths(cmd.commands[name], [*path, name])
    return out


def _help(args: list[str]) -> str:
    env = {**os.environ, "COLUMNS": "80", "TERM": "dumb"}
    proc = subprocess.run([str(TAN), *args, "--help"], capture_output=True, text=True, env=env, check=True)
    return proc.stdout.rstrip()


def render() -> str:
    parts = [
        "# CLI reference",
        "",
        "Generated from the commands' own `--help` by `docs/make_cli_reference.py`; do not edit by hand.",
        "",
    ]
    for path in _paths(cli, ["tan"]):
        parts += [f"## `{' '.join(path)}`", "", "```text", _help(path[1:]), "```", ""]
    return "\n".join(parts)


if __name__ == "__main__":
    target = HERE / "cli.md"
    target.write_text(render())
    print(f"wrote {target}", file=sys.stderr)
