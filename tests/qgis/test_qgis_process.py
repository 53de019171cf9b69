"""Smoke tests through QGIS's command-line runner ``qgis_process`` with a throwaway profile.

Debian 12's ``/usr/bin/qgis_process`` wrapper is broken (upstream issue 57683): call ``qgis_process.bin``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest
from conftest import PLUGIN_DIR, ROOT, TAN

QGIS_PROCESS = shutil.which("qgis_process.bin") or "/usr/bin/qgis_process.bin"
pytestmark = pytest.mark.skipif(
    not os.access(QGIS_PROCESS, os.X_OK), reason=f"{QGIS_PROCESS} not found (apt-get install qgis)"
)


@pytest.fixture(scope="module")
def env(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    if not os.access(TAN, os.X_OK):
        pytest.skip(f"tan executable {TAN} not found")
    profile = tmp_path_factory.mktemp("qgis profile")
    e = dict(os.environ, QT_QPA_PLATFORM="offscreen", QGIS_CUSTOM_CONFIG_PATH=str(profile),
             QGIS_PLUGINPATH=str(PLUGIN_DIR), TAN_EXECUTABLE=TAN)  # fmt: skip
    proc = subprocess.run([QGIS_PROCESS, "plugins", "enable", "tan_gis_processing"], env=e,
                          capture_output=True, text=True, timeout=120, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return e


def test_list_shows_the_provider(env: dict[str, str]) -> None:
    proc = subprocess.run(
        [QGIS_PROCESS, "list"], env=env, capture_output=True, text=True, timeout=120, check=False
    )
    assert proc.returncode == 0, proc.stderr
    for alg in ("tan:dbbuild", "tan:extractfeatures", "tan:navigate", "tan:wamicorrect", "tan:camerainfo"):
        assert alg in proc.stdout


def test_json_run(env: dict[str, str], tmp_path: Path) -> None:
    cam = tmp_path / "cam ü 'q'.json"
    shutil.copy(ROOT / "examples" / "cameras" / "dji_fc350.json", cam)
    out = tmp_path / "out dir" / "cam.cahvor"
    proc = subprocess.run(
        [QGIS_PROCESS, "--json", "run", "tan:cameraconvert", "--", f"INPUT={cam}", "TO=1", f"OUTPUT={out}"],
        env=env, capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    result = json.loads(proc.stdout)
    assert Path(result["results"]["OUTPUT"]) == out and out.is_file() and result["results"]["MAX_PX"] < 0.01


def test_failure_exits_non_zero_with_the_cli_message(env: dict[str, str], tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"model": "fisheye"}')
    proc = subprocess.run([QGIS_PROCESS, "run", "tan:camerainfo", "--", f"INPUT={bad}"], env=env,
                          capture_output=True, text=True, timeout=300, check=False)  # fmt: skip
    assert proc.returncode != 0 and "fisheye" in proc.stdout + proc.stderr
