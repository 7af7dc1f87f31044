"""Strong scaling of granex.dem over MPI ranks: one larger bed, shaken on K = 1, 2, ... ranks.

Each configuration runs in its own process: the serial Python driver (``python``, no MPI
launcher: the baseline), then ``mpiexec -n K`` for each K asked for. Every run settles the same
bed (2000 grains, 2075 atoms, 60 d wide, about 35 d high: a wide box, cut into K slabs in x;
settling takes about 9e5 steps, 1e2 CPU seconds) and shakes it for ``--cycles`` cycles
(A = a_s/delta = 30; f_s at Gamma = 0.5 or a quarter of the bed's own vertical frequency,
whichever is lower: about 390 Hz, Gamma = 0.13, 1e4 steps per cycle). Printed per
configuration: the processor grid, atoms per rank, the settling's wall time, the measurement's
atom-steps per wall second (rank 0's clock), the speed-up and parallel efficiency (speed-up / K)
against the serial driver, and atom-steps per CPU second summed over the ranks (MPI ranks
busy-wait, so this falls as K grows even at full speed-up).

Run ``python benchmarks/bench_dem_mpi.py`` (about 5 minutes on 2 free cores: three settlings of
2e9 atom-steps and 12 cycles of 2e7 each); ``--ranks 1 2 4`` on a larger machine, ``--grains``
and ``--width`` for another bed; ``--repeats`` takes the best of several runs (round-robin);
``--dimensions 3 --soften 100`` the 3-D bed (2000 spheres in a 10 d x 10 d box by default;
contacts 100x softer: 10x fewer settling steps, the same cost per atom-step). It ends with
the model ``t(K) = a N / K + c`` fitted to K = 1 and the largest K, extrapolated to more
ranks and atoms (refused when the fit is degenerate).
Domain decomposition pays when every rank holds a few thousand atoms: a rank's ghost layer is
about 2 grain diameters deep on each cut, and every step has collective reductions (the rigid
probe's force and torque; the angle and the floor's force when sampled), which cost the same
however few atoms a rank holds.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_SRC = str(Path(__file__).resolve().parents[1] / "src")


#: Default box width [d] per dimension: 2000 grains fill a 60 d wide 2-D box ~35 d deep, and a
#: 10 d x 10 d 3-D box ~30 d deep (60 d x 60 d would hold them in less than one layer).
DEFAULT_WIDTH = {2: 60.0, 3: 10.0}


def worker(out: str, n_grains: int, width: float, n_cycles: int, dimensions: int = 2,
           soften: float = 1.0) -> None:
    """One run (in a process of its own, possibly one MPI rank of K): rank 0 writes ``out``."""
    from granex import dem, units
    from granex.dem import ranks

    t0 = time.perf_counter()
    kw = {}
    if soften != 1.0:
        hertz = dem.Bed(n_grains=n_grains, width=width, dimensions=dimensions).normal_stiffness
        kw["normal_stiffness"] = hertz / soften
    bed = dem.Bed(n_grains=n_grains, width=width, seed=1, dimensions=dimensions, **kw)
    state = bed.state
    settle_wall = ranks.from_root(time.perf_counter() - t0)
    a_s = 30.0 * bed.contact_deflection
    f_s = min(float(units.frequency(0.5, a_s, g=bed.g)), 0.25 * bed.resonance_frequency)
    # the probe's spring by frequency (f_s/16): no torsional-stiffness measurement (a settling)
    th = dem.shake(bed, a_s=a_s, f_s=f_s, n_cycles=n_cycles, samples_per_cycle=16, seed=1,
                   n_precondition=1, n_ramp=1, n_relax=0, probe_frequency=f_s / 16.0)
    if ranks.world_rank() == 0:
        keys = ("n_atoms", "mpi_ranks", "mpi_grid", "steps_per_cycle", "gamma",
                "atom_steps_per_second", "atom_steps_per_cpu_second", "lammps_version")
        rec = {k: th.attrs[k] for k in keys}
        rec.update(settle_wall=settle_wall, settle_steps=round(state.settle_time / bed.timestep))
        Path(out).write_text(json.dumps(rec))


def _run(launcher: list[str], args: argparse.Namespace, out: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([_SRC, env.get("PYTHONPATH", "")])
    cmd = [*launcher, sys.executable, __file__, "--worker", str(out), "--grains",
           str(args.grains), "--width", str(args.width), "--cycles", str(args.cycles),
           "--dimensions", str(args.dimensions), "--soften", str(args.soften)]
    subprocess.run(cmd, env=env, check=True)
    return json.loads(out.read_text())


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--grains", type=int, default=2000)
    p.add_argument("--width", type=float, default=None,
                   help="box width [grain diameters]; default 60 in 2-D, 10 in 3-D (the "
                        "2-D default leaves 2000 spheres too shallow to immerse the probe)")
    p.add_argument("--cycles", type=int, default=10)
    p.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--dimensions", type=int, default=2, choices=(2, 3))
    p.add_argument("--soften", type=float, default=1.0,
                   help="contacts this many times softer than the Hertz secant stiffness "
                        "(fewer settling steps; the cost per atom-step is the same)")
    p.add_argument("--worker", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.width is None:
        args.width = DEFAULT_WIDTH[args.dimensions]
    if args.worker:
        worker(args.worker, args.grains, args.width, args.cycles, args.dimensions,
               args.soften)
        return
    mpiexec = shutil.which("mpiexec", path=os.pathsep.join([os.path.dirname(sys.executable),
                                                           os.environ.get("PATH", "")]))
    if mpiexec is None:
        sys.exit("bench_dem_mpi: mpiexec not found (install granex's 'dem' extra)")
    configs = [("python (serial driver)", [], 1)]
    configs += [(f"mpiexec -n {k}", [mpiexec, "-n", str(k)], k) for k in args.ranks]
    best: list[dict | None] = [None] * len(configs)
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeats):
            for i, (_, launcher, _) in enumerate(configs):
                got = _run(launcher, args, Path(tmp) / f"run{rep}_{i}.json")
                if best[i] is None or got["atom_steps_per_second"] > \
                        best[i]["atom_steps_per_second"]:
                    best[i] = got
    base = best[0]
    print(f"bed: {args.grains} grains, {base['n_atoms']} atoms, {args.width:g} d wide; "
          f"{base['steps_per_cycle']} steps per cycle (Gamma = {base['gamma']:.2f}), "
          f"{args.cycles} measured cycles; settling {base['settle_steps']} steps; "
          f"LAMMPS {base['lammps_version']}; best of {args.repeats}")
    print(f"{'run':24s} {'grid':>6s} {'atoms/rank':>10s} {'settle [s]':>10s} "
          f"{'atom-steps/s':>13s} {'speed-up':>8s} {'efficiency':>10s} {'per CPU s':>10s}")
    for (name, _, k), r in zip(configs, best, strict=True):
        speed_up = r["atom_steps_per_second"] / base["atom_steps_per_second"]
        print(f"{name:24s} {r['mpi_grid']:>6s} {r['n_atoms'] / k:10.0f} "
              f"{r['settle_wall']:10.1f} {r['atom_steps_per_second']:13.3e} {speed_up:8.2f} "
              f"{speed_up / k:10.2f} {r['atom_steps_per_cpu_second']:10.3e}")
    # the model: a step costs t(K) = a N / K + c (c: the per-step exchange and collectives
    # of a decomposed run, the same however few atoms a rank holds), fitted to mpiexec -n 1
    # and the largest K; it extrapolates the speed-up S(K) = t(1) / t(K). Wall-clock
    # numbers: meaningful only on otherwise idle cores (the load is printed)
    print(f"load average during the runs: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    n_atoms = base["n_atoms"]
    kmax = configs[-1][2]
    if kmax > 1:
        t1 = n_atoms / best[1]["atom_steps_per_second"]
        tk = n_atoms / best[-1]["atom_steps_per_second"]
        a = (t1 - tk) / (n_atoms * (1.0 - 1.0 / kmax))
        c = t1 - a * n_atoms
        if a <= 0 or c < 0:
            print(f"model t(K) = a N/K + c: degenerate fit (a = {a:.3e}, c = {c:.3e}): K = "
                  f"{kmax} was not faster per step than K = 1 beyond the model's reach "
                  "(a loaded machine?); no extrapolation")
        else:
            print(f"model t(K) = a N/K + c: a = {a:.3e} s per atom-step, c = {c:.3e} s per "
                  f"step (from K = 1 and {kmax})")
            for k in (4, 8, 16, 64):
                for n in (n_atoms, 20000):
                    s_k = (a * n + c) / (a * n / k + c)
                    print(f"  K = {k:3d}, N = {n:6d}: speed-up {s_k:6.2f}, efficiency "
                          f"{s_k / k:5.2f}")
    cores = os.cpu_count() or 1
    if max(args.ranks) > cores:
        print(f"note: more ranks than the {cores} cores: the efficiency is not meaningful")


if __name__ == "__main__":
    main()
