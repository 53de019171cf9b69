"""``tan`` starts fast: the QGIS provider runs it for every algorithm and for its version check.

Command modules import the library inside the command functions; these tests check that the
entry point imports none of the heavy dependencies (not a timing assertion: which modules load).
"""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("sklearn", "scipy", "geopandas", "shapely", "rasterio", "pyogrio", "cv2", "rich", "numpy", "pyproj")


def _modules_after(code: str) -> set[str]:
    proc = subprocess.run(
        [sys.executable, "-c", f"{code}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"],
        capture_output=True,
        text=True,
        check=True,
    )
    return set(json.loads(proc.stdout.splitlines()[-1]))


def test_entry_point_imports_no_heavy_dependency() -> None:
    loaded = _modules_after("import tan_gis.cli.main")
    heavy = sorted(m for m in loaded if m.split(".")[0] in HEAVY)
    assert not heavy, f"tan_gis.cli.main imports heavy modules at start-up: {heavy[:10]}"


def test_help_of_every_group_imports_no_heavy_dependency() -> None:
    code = (
        "from click.testing import CliRunner\n"
        "from tan_gis.cli.main import cli\n"
        "for args in (['--help'], ['--version'], ['camera', '--help'], ['simulate', 'world', '--help'],"
        " ['db', 'build', '--help'], ['extract', '--help'], ['navigate', '--help']):\n"
        "    r = CliRunner().invoke(cli, args, obj={})\n"
        "    assert r.exit_code == 0, (args, r.output)\n"
    )
    loaded = _modules_after(code)
    assert not sorted(m for m in loaded if m.split(".")[0] in HEAVY)


def test_simulate_default_origin_matches_the_library() -> None:
    from tan_gis.cli.simulate import DEFAULT_ORIGIN as CLI_ORIGIN
    from tan_gis.sim.world import DEFAULT_ORIGIN

    assert CLI_ORIGIN == DEFAULT_ORIGIN
