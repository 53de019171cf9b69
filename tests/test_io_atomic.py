from __future__ import annotations

from pathlib import Path

import geopandas as gpd
import pytest
from shapely.geometry import Point

from tan_gis._errors import CRSError, ValidationError
from tan_gis.vector_io import write_layers


def layer(n: int, crs: str | None = "EPSG:32633") -> gpd.GeoDataFrame:
    return gpd.GeoDataFrame({"i": list(range(n))}, geometry=[Point(i, i) for i in range(n)], crs=crs)


def test_interrupted_write_keeps_previous_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "out.gpkg"
    write_layers(target, {"a": layer(3)})
    before = target.read_bytes()

    real = gpd.GeoDataFrame.to_file
    calls = []

    def crash_on_second(self: gpd.GeoDataFrame, *args: object, **kwargs: object) -> None:
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt  # Ctrl-C half-way through the layers
        real(self, *args, **kwargs)

    monkeypatch.setattr(gpd.GeoDataFrame, "to_file", crash_on_second)
    with pytest.raises(KeyboardInterrupt):
        write_layers(target, {"a": layer(5), "b": layer(2)})
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.gpkg"]


def test_bad_layers(tmp_path: Path) -> None:
    with pytest.raises(CRSError, match="'a' has no CRS"):
        write_layers(tmp_path / "x.gpkg", {"a": layer(2, crs=None)})
    with pytest.raises(ValidationError, match="no layers"):
        write_layers(tmp_path / "x.gpkg", {})
    assert not (tmp_path / "x.gpkg").exists()


def test_a_failed_write_names_the_target_not_the_temporary_file(tmp_path: Path) -> None:
    from tan_gis._atomic import atomic_path

    blocked = tmp_path / "file"
    blocked.write_text("x")
    # the target's folder is a file: the temporary file cannot be made beside the target
    with (
        pytest.raises(OSError, match=r"cannot write .*file/out\.tif: ") as e,
        atomic_path(blocked / "out.tif"),
    ):
        pass
    assert ".tmp" not in str(e.value)
    # a writer's own error that names the temporary file is told with the target's name
    target = tmp_path / "out.txt"
    with pytest.raises(OSError, match="cannot write") as e, atomic_path(target) as tmp:
        raise OSError(f"disk full while writing {tmp}")
    assert str(e.value) == f"cannot write {target}: disk full while writing {target}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]
    # any writer's error type (pyogrio's DataSourceError is a RuntimeError) becomes that OSError
    with pytest.raises(OSError, match="cannot write") as e, atomic_path(target) as tmp:
        raise RuntimeError(f"failed to create {tmp}")
    assert str(e.value) == f"cannot write {target}: failed to create {target}"
