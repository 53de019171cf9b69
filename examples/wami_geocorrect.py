"""Calibrate a 6-camera WAMI rig from a reference DB and geo-correct its moving vehicles.

A small simulated WAMI scenario (aircraft at 1.5 km, 6 cameras with mount and navigation
errors, vehicles on the roads), a reference DB from its world's road vectors, the automatic
calibration, then the movers and tracks through the nominal and the corrected rig; writes
movers_nominal.gpkg, movers.gpkg and rig_corrected.json (simulated: no public WAMI data fits).

    python examples/wami_geocorrect.py [OUTPUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

from tan_gis.refdb import build_reference_db
from tan_gis.wami.demo import demo_spec
from tan_gis.wami.io import write_wami_scenario
from tan_gis.wami.run import calibrate_dir, correct_dir, write_calibration, write_correction

out_dir = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")
scenario = out_dir / "wami"
write_wami_scenario(scenario, demo_spec(quick=True, seed=1))
db = build_reference_db(out_dir / "reference.gpkg", vectors=[scenario / "world" / "vectors.gpkg"]).path

report = calibrate_dir(scenario, db=db)
print(f"calibration: {report.message}; consistent across cameras: {report.consistent}")
rig = write_calibration(report, out_dir / "rig_corrected.json")

for name, rig_path in (("movers_nominal", scenario / "rig.json"), ("movers", rig)):
    movers, tracks, summary = correct_dir(scenario, rig_path)
    print(
        f"{name}: {summary.movers} mover points in {summary.tracks} tracks (corrected rig: {summary.corrected})"
    )
    print(f"wrote {write_correction(out_dir / f'{name}.gpkg', movers, tracks)}")
