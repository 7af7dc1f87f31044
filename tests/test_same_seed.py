"""Same seed, same bytes: two runs of a command write identical files, but for the wall-clock
fields :data:`granex.io.write.TIMING_FIELDS` lists (and the README names)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from granex.cli import main
from granex.io.write import TIMING_FIELDS

README = Path(__file__).resolve().parents[1] / "README.md"


def files(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` (hidden ones, the output marker, included)."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def without(record: dict, dotted: str) -> dict:
    """``record`` without the field at the JSON path ``dotted`` (which must be there)."""
    *parents, last = dotted.split(".")
    inner = record
    for key in parents:
        inner = inner[key]
    del inner[last]
    return record


def assert_same(a: Path, b: Path, json_fields: dict[str, tuple[str, ...]] | None = None):
    fa, fb = files(a), files(b)
    assert sorted(fa) == sorted(fb)
    for name, data in fa.items():
        if name in (json_fields or {}):
            ja, jb = json.loads(data), json.loads(fb[name])
            for dotted in json_fields[name]:
                ja, jb = without(ja, dotted), without(jb, dotted)
            assert ja == jb, name
        else:
            assert data == fb[name], f"{name} differs between two runs of the same seed"
    assert any(n.endswith(".svg") for n in fa) or not json_fields


def run(*args):
    result = CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return result


@pytest.mark.slow  # two runs of four commands with their figures: ~30 s on 2 loaded cores
def test_simulate_analyze_model_and_fit_write_the_same_bytes_twice(tmp_path):
    from importlib.resources import files as data

    tau = data("granex") / "data" / "example_tau.csv"
    for name in ("a", "b"):  # at the same paths (the input's path is in the outputs)
        d = tmp_path / "run"
        d.mkdir()
        run("simulate", "-a", "0.6um", "-f", "113Hz", "-d", "1min", "--seed", "7",
            "-o", d / "s.nc")
        run("simulate", "-a", "0.6um", "-f", "113Hz", "-d", "1min", "--seed", "7",
            "-o", d / "s.csv")
        run("analyze", d / "s.nc", "--out", d / "analysis")
        run("model", "-f", "113Hz", "--points", "40", "--out", d / "model")
        run("fit", str(tau), "--out", d / "fit")
        d.rename(tmp_path / name)
    assert_same(tmp_path / "a", tmp_path / "b")
    assert (tmp_path / "a" / "analysis" / "spectrum.svg").is_file()


@pytest.mark.slow  # two quick reproductions, ~30 s each on 2 idle cores
def test_reproduce_writes_the_same_bytes_twice_but_its_wall_time(tmp_path):
    for name in ("a", "b"):
        run("reproduce", "--quick", "--out", tmp_path / "run")
        (tmp_path / "run").rename(tmp_path / name)
    fields = TIMING_FIELDS["reproduce summary.json"]
    assert_same(tmp_path / "a", tmp_path / "b", {"summary.json": fields})
    for name in ("a", "b"):  # the field is there, and is a wall time
        summary = json.loads((tmp_path / name / "summary.json").read_text())
        assert summary["meta"]["elapsed_s"] > 0


@pytest.mark.dem
@pytest.mark.skipif(importlib.util.find_spec("lammps") is None,
                    reason="granex dem needs the 'dem' extra")
def test_dem_writes_the_same_file_twice_but_its_timing_attributes(tmp_path):
    import xarray as xr

    for name in ("a", "b"):
        run("dem", "-a", "300nm", "-f", "800Hz", "--cycles", "4", "--samples-per-cycle", "8",
            "--seed", "3", "--no-progress", "-o", tmp_path / "run.nc")
        (tmp_path / "run.nc").rename(tmp_path / f"{name}.nc")
    a, b = (xr.load_dataset(tmp_path / f"{n}.nc") for n in "ab")
    timing = TIMING_FIELDS["dem netCDF attributes"]
    assert all(k in a.attrs for k in timing)
    for ds in (a, b):  # on the file and on theta; the energy budget is NaN when not recorded
        for attrs in (ds.attrs, *(v.attrs for v in ds.variables.values())):
            for k in timing:
                attrs.pop(k, None)
            attrs.update({k: "nan" for k, v in attrs.items()
                          if isinstance(v, float) and v != v})
    xr.testing.assert_identical(a, b)
    sizes = {(tmp_path / f"{n}.nc").stat().st_size for n in "ab"}
    assert len(sizes) == 1


def test_the_readme_names_every_timing_field():
    text = README.read_text()
    assert "granex.io.write.TIMING_FIELDS" in text
    for fields in TIMING_FIELDS.values():
        for field in fields:
            assert f"`{field}`" in text, field
