"""The commands that make series and curves: ``granex simulate``, ``model`` and ``dem``."""

from __future__ import annotations

import dataclasses
from typing import Any

import click

from granex import evt, model
from granex.cli.group import echo_warnings
from granex.cli.options import _FORCE, ANGLE, FREQ, LENGTH, TIME, UPSILON, _csv_list
from granex.dem.ranks import world_rank
from granex.workflows import dem as dem_workflow
from granex.workflows import model_curves as model_workflow
from granex.workflows import simulate_file as simulate_workflow
from granex.workflows.materials import MATERIAL_KEYS, PARENT_PARAMETERS, build_model

__all__ = ["dem_cmd", "model_cmd", "simulate"]


# --------------------------------------------------------------------------- material


def _material_options(f):
    """The material flags: the keys of :data:`~granex.workflows.materials.MATERIAL_KEYS` that
    ``granex model`` and ``simulate`` take, the choices those of the model's registries."""
    shapes = {shape: [name for name, parent in evt.PARENTS.items()  # shape -> its parents
                      if shape in {f.name for f in dataclasses.fields(parent)}]
              for shape in PARENT_PARAMETERS[1:]}
    opts = [
        click.option("--material", "material_file", type=click.Path(dir_okay=False),
                     help="TOML material file ([material] table); flags override it."),
        click.option("--a0", type=LENGTH, help="Elastic threshold a0, e.g. 18.8nm."),
        click.option("--theta-el", type=ANGLE, help="Elementary rotation, e.g. 0.05mrad."),
        click.option("--theta-f", type=ANGLE, help="Fracture threshold, e.g. 1mrad."),
        click.option("--n-fluctuations", "n", type=float,
                     help="Fluctuations per cycle n (default: the material's)."),
        click.option("--parent", type=click.Choice(list(evt.PARENTS)),
                     help="Parent distribution of the fluctuations."),
        *(click.option(f"--{shape}", type=float,
                       help=f"Shape {shape} of the {' or '.join(names)} parent.")
          for shape, names in shapes.items()),
        click.option("--coupling", type=click.Choice(list(model.COUPLINGS)),
                     help="n fixed (the paper's formula), n = N(a_s) walk steps, or "
                          "n = rate/f_s (fluctuations at a fixed rate in time)."),
        click.option("--rate", type=FREQ,
                     help="Fluctuations per second for --coupling rate, e.g. 2kHz."),
    ]
    for opt in reversed(opts):
        f = opt(f)
    return f


def _material_flags(kw: dict[str, Any]) -> tuple[dict[str, Any], str | None]:
    """Pop the material flags from ``kw``: (the flags given, the material file or None)."""
    flags = {k: kw.pop(k) for k in MATERIAL_KEYS if k in kw}
    return {k: v for k, v in flags.items() if v is not None}, kw.pop("material_file", None)


# --------------------------------------------------------------------------- simulate


@click.command()
@click.option("--amplitude", "-a", "a_s", type=LENGTH,
              help="Shaking amplitude a_s, e.g. 1um ([shaking] a_s in a material file).")
@click.option("--frequency", "-f", "f_s", type=FREQ,
              help="Shaking frequency f_s, e.g. 113Hz ([shaking] f_s in a material file).")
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
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@click.option("--output", "-o", required=True, type=click.Path(dir_okay=False),
              help="Output file: .nc (netCDF, all metadata) or .csv.")
def simulate(output: str, **kw: Any) -> None:
    """Simulate a torsion-oscillator series theta(t) for one shaking condition.

    Unit strings are accepted (20um, 113Hz, 10min, 1mrad); lengths and angles need theirs (a
    bare -a 0.6 is refused: 0.6 m or 0.6um?). Gamma >= 1 is refused unless --allow-fluid. The
    material is the default one unless --material FILE.toml or flags change it.

    \b
    Example:
      granex simulate -a 0.6um -f 113Hz -d 10min --seed 1 -o series.nc
      granex simulate --material my_material.toml -o series.csv
    """
    material, file = _material_flags(kw)
    method, allow_fluid, bar = kw.pop("method"), kw.pop("allow_fluid"), not kw.pop("no_progress")
    click.echo(simulate_workflow.simulate_file(output, material, file=file, shaking=kw,
                                               method=method, allow_fluid=allow_fluid,
                                               progress=bar))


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
    paper-form (A, B, Upsilon0) and the regime boundaries), figures and report.html.

    \b
    Example:
      granex model
      granex model --parent stretched_exponential --beta 0.95 -f 113Hz --out model-se/
    """
    material, file = _material_flags(kw)
    m = build_model(material, file=file)
    rec = model_workflow.write_model(m, out, frequencies, upsilon_range, points, force=force)
    click.echo(model_workflow.model_text(rec, out))
    echo_warnings(rec["warnings"])


# --------------------------------------------------------------------------- dem


@click.command(name="dem")
@click.option("--amplitude", "-a", "a_s", type=LENGTH, required=True,
              help="Shaking amplitude a_s, e.g. 300nm.")
@click.option("--frequency", "-f", "f_s", type=FREQ, required=True,
              help="Shaking frequency, e.g. 800Hz.")
@click.option("--cycles", "n_cycles", type=click.IntRange(4), default=100, show_default=True,
              help="Measured shaking cycles (at least 4: the record's summary needs 3 whole "
                   "cycles' changes).")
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
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@click.option("--max-cpu-hours", type=click.FloatRange(0, min_open=True), default=1.0,
              show_default=True,
              help="Refuse a run whose estimated cost (atom-steps at the measured rate) is "
                   "above this.")
@click.option("--output", "-o", required=True, type=click.Path(dir_okay=False),
              help="Output file (.nc): theta(t), the floor force, every parameter.")
def dem_cmd(output: str, seed: int | None, no_progress: bool, max_cpu_hours: float,
            **kw: Any) -> None:
    """Shake a grain-level bed (LAMMPS, the 'dem' extra) and record the probe's angle.

    Under MPI (mpiexec -n K granex dem ...) the bed is split over K ranks; rank 0 writes.
    The run's cost is estimated first (docs/dem.md, "Cost"): a run above --max-cpu-hours
    is refused, one of more than a minute says its estimate on stderr.

    
    Example:
      granex dem -a 300nm -f 800Hz --cycles 200 --seed 1 -o dem.nc
    """
    params = {k: v for k, v in kw.items() if v is not None}
    estimate = _dem_estimate(params, max_cpu_hours)
    if estimate is not None and world_rank() == 0:
        click.echo(f"granex: dem: {estimate}", err=True)
    line = dem_workflow.dem_file(output, params, seed=seed, progress=not no_progress)
    if line is not None:  # None on MPI ranks other than 0
        click.echo(line)


#: A run estimated above this many CPU seconds says its estimate before it starts.
_LONG_RUN_SECONDS = 60.0


def _dem_estimate(params: dict[str, Any], max_cpu_hours: float) -> str | None:
    """The run's estimated cost in words when it is long (None when short); a run above
    ``max_cpu_hours`` is refused naming what to lower. No LAMMPS: the bed is only planned."""
    from granex.dem.cost import MEASURED_RATE, run_cost

    def cost_of(n_grains: int, n_cycles: int):
        bed = dem_workflow.bed_from({**params, "n_grains": n_grains})
        return run_cost(bed, params["f_s"], n_cycles, params["samples_per_cycle"])

    cost = cost_of(params["n_grains"], params["n_cycles"])
    hours = cost.cpu_seconds / 3600.0
    what = (f"about {cost.atom_steps:.2g} atom-steps ({cost.atoms} atoms x (at most "
            f"{cost.settle_steps:.3g} settling steps + {cost.shake_steps // cost.steps_per_cycle}"
            f" cycles x {cost.steps_per_cycle} steps)), {_hours(hours)} of CPU at the measured "
            f"{MEASURED_RATE[cost.dimensions]:.3g} atom-steps per CPU second (docs/dem.md)")
    if hours <= max_cpu_hours:
        return what if cost.cpu_seconds > _LONG_RUN_SECONDS else None
    budget = max_cpu_hours * 3600.0
    remedies = []
    extra = cost.shake_steps // cost.steps_per_cycle - params["n_cycles"]
    room = budget * MEASURED_RATE[cost.dimensions] / cost.atoms - cost.settle_steps
    cycles = int(room // cost.steps_per_cycle) - extra
    if cycles >= 1:
        remedies.append(f"--cycles {cycles}")
    grains = _most_grains(lambda n: cost_of(n, params["n_cycles"]).cpu_seconds <= budget,
                          params["n_grains"])
    if grains is not None:
        remedies.insert(0, f"--grains {grains}")
    fewer = f"give at most {' or '.join(remedies)}, or " if remedies else ""
    raise click.UsageError(
        f"--grains {params['n_grains']} and --cycles {params['n_cycles']} would take {what}, "
        f"above --max-cpu-hours {max_cpu_hours:g}: {fewer}raise --max-cpu-hours (on a "
        "cluster, run it through the sweep kind 'dem')")


def _hours(hours: float) -> str:
    return f"{hours:.2g} hours" if hours >= 1 else f"{hours * 60:.2g} minutes"


def _most_grains(fits, n_grains: int) -> int | None:
    """The most grains below ``n_grains`` for which ``fits`` (the cost grows with them):
    halving until one fits, then bisecting; None when a bed too small for its box or probe
    (a ValueError) comes first."""
    hi, lo = n_grains, n_grains // 2
    try:
        while lo >= 20 and not fits(lo):
            hi, lo = lo, lo // 2
    except ValueError:  # too few grains for this box or probe
        return None
    if lo < 20:
        return None
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo
