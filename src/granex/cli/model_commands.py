"""The commands that make series and curves: ``granex simulate``, ``model`` and ``dem``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from granex.cli.options import (
    _FORCE,
    ANGLE,
    FREQ,
    LENGTH,
    TIME,
    UPSILON,
    _csv_list,
    _input_file,
    _material_flags,
    _material_options,
    _workflow,
)

__all__ = ["dem_cmd", "model_cmd", "simulate"]


# --------------------------------------------------------------------------- simulate


@click.command()
@click.option("--amplitude", "-a", type=LENGTH, help="Shaking amplitude a_s, e.g. 1um.")
@click.option("--frequency", "-f", type=FREQ, help="Shaking frequency f_s, e.g. 113Hz.")
@click.option("--duration", "-d", type=TIME, help="Duration, e.g. 10min.")
@click.option("--sample-rate", type=FREQ,
              help="Samples per second (default: once per cycle, stroboscopic).")
@click.option("--jump", type=ANGLE, help="rms angle jump at a fracture, e.g. 1mrad.")
@click.option("--sensor-noise", type=ANGLE, help="rms white sensor noise, e.g. 0.01mrad.")
@click.option("--seed", type=int, help="Random seed (same seed, same series).")
@click.option("--method", type=click.Choice(["event", "cycle"]), default="event",
              show_default=True, help="Event-driven fast path or per-cycle reference.")
@_material_options
@click.option("--allow-fluid", is_flag=True, help="Allow Gamma >= 1 (the bed takes off).")
@click.option("--output", "-o", required=True, type=click.Path(dir_okay=False),
              help="Output file: .nc (netCDF, all metadata) or .csv.")
def simulate(output: str, **kw: Any) -> None:
    """Simulate a torsion-oscillator series theta(t) for one shaking condition.

    Unit strings are accepted (20um, 113Hz, 10min, 1mrad). The material is the default one
    unless --material FILE.toml or flags change it.

    \b
    Example:
      granex simulate -a 0.6um -f 113Hz -d 10min --seed 1 -o series.nc
      granex simulate --material my_material.toml -o series.csv
    """
    material, file = _material_flags(kw)
    method, allow_fluid = kw.pop("method"), kw.pop("allow_fluid")
    # refused before the simulator is imported (seconds); the workflow checks the same with
    # a material file, whose [shaking] table may give them
    if file is None:
        for key in ("amplitude", "frequency", "duration"):
            if kw.get(key) is None:
                raise click.UsageError(f"missing --{key} (or a [shaking] {key} in the "
                                       "material file)")
    else:
        _input_file(file)
    if Path(output).suffix.lower() not in (".nc", ".csv"):
        raise click.BadParameter(f"{output!r} must end in .nc or .csv", param_hint="--output")
    click.echo(_workflow("simulate_file").simulate_file(output, material, file=file,
                                                        shaking=kw, method=method,
                                                        allow_fluid=allow_fluid))


# --------------------------------------------------------------------------- model


@click.command(name="model")
@_material_options
@click.option("--frequency", "-f", "frequencies", multiple=True, callback=_csv_list(FREQ),
              help="Forcing frequencies (repeat or comma-separate), default 30,60,113Hz.")
@click.option("--upsilon-range", nargs=2, type=UPSILON,
              help="Upsilon range LOW HIGH [m^1/2], e.g. 0.3e-3 2.5e-3 or 0.3e-3m^1/2 "
                   "2.5e-3m^1/2 (default: from half Upsilon0 to 1.2 x the Gamma = 1 limit).")
@click.option("--points", default=200, show_default=True, type=click.IntRange(3, 100000),
              help="Grid points.")
@click.option("--out", "out", default="granex-model", show_default=True,
              type=click.Path(file_okay=False), help="Output directory.")
@_FORCE
def model_cmd(frequencies: tuple[float, ...] | None, upsilon_range: tuple[float, float] | None,
              points: int, out: str, force: bool, **kw: Any) -> None:
    """The model's tau_x(Upsilon) for a material: regimes, exact vs asymptotic methods.

    Writes model_curves.csv (one row per Upsilon and frequency), model.json (material, the
    paper-form (A, B, Upsilon0) and the regime boundaries) and figures.

    \b
    Example:
      granex model
      granex model --parent stretched_exponential --beta 0.95 -f 113Hz --out model-se/
    """
    material, file = _material_flags(kw)
    m = _workflow("materials").build_model(material, file=file)
    wf = _workflow("model_curves")
    rec = wf.write_model(m, out, frequencies, upsilon_range, points, force=force)
    click.echo(wf.model_text(rec, out))


# --------------------------------------------------------------------------- dem


@click.command(name="dem")
@click.option("--amplitude", "-a", "a_s", type=LENGTH, required=True,
              help="Shaking amplitude a_s, e.g. 300nm.")
@click.option("--frequency", "-f", "f_s", type=FREQ, required=True,
              help="Shaking frequency, e.g. 800Hz.")
@click.option("--cycles", "n_cycles", type=click.IntRange(1), default=100, show_default=True,
              help="Measured shaking cycles.")
@click.option("--grains", "n_grains", type=click.IntRange(20), default=150, show_default=True,
              help="Number of grains.")
@click.option("--width", type=float, default=12.0, show_default=True,
              help="Box width in grain diameters.")
@click.option("--diameter", "grain_diameter", type=LENGTH, help="Grain diameter (1mm).")
@click.option("--frame", type=click.Choice(["lab", "container"]), default="lab",
              show_default=True, help="Probe pivot fixed in the lab or moving with the cell.")
@click.option("--samples-per-cycle", type=click.IntRange(4), default=32, show_default=True)
@click.option("--bed-seed", type=int, default=1, show_default=True, help="Seed of the bed.")
@click.option("--seed", type=int, help="Seed of the run.")
@click.option("--allow-fluid", is_flag=True, help="Allow Gamma >= 1.")
@click.option("--output", "-o", required=True, type=click.Path(dir_okay=False),
              help="Output file (.nc): theta(t), the floor force, every parameter.")
def dem_cmd(output: str, seed: int | None, **kw: Any) -> None:
    """Shake a grain-level bed (LAMMPS, the 'dem' extra) and record the probe's angle.

    Under MPI (mpiexec -n K granex dem ...) the bed is split over K ranks; rank 0 writes.

    
    Example:
      granex dem -a 300nm -f 800Hz --cycles 200 --seed 1 -o dem.nc
    """
    params = {k: v for k, v in kw.items() if v is not None}
    line = _workflow("dem").dem_file(output, params, seed=seed)
    if line is not None:  # None on MPI ranks other than 0
        click.echo(line)
