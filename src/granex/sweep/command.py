"""The ``granex sweep`` command: parse, load the TOML, one call to run_sweep, report."""

from __future__ import annotations

from pathlib import Path

import click

from granex.errors import os_error_text
from granex.sweep._loop import BatchOutcome
from granex.sweep._run import run_sweep
from granex.sweep._spec import Sweep
from granex.sweep.points import POINT_KINDS

__all__ = ["MAX_FAILURE_LINES", "SweepSpecError", "sweep_command"]

#: Failed points printed (one line each) before the rest are only counted.
MAX_FAILURE_LINES = 50

EXAMPLE = """\
Example spec (granex ships it as granex/data/example_sweep.toml, found by
importlib.resources.files("granex") / "data" / "example_sweep.toml"):

\b
    kind = "model"            # what each point computes
    root_seed = 2003          # seeds of all points derive from it
    replicates = 1
    output = "fig1b-sweep"    # store directory, relative to this file
    [fixed]
    method = "exact"
    [axes]                    # the grid: a list, or {start, stop, num, log}
    a_s = { start = 2e-8, stop = 1e-6, num = 40, log = true }
    f_s = [60.0, 113.0, 200.0]
    parent = ["gaussian", "laplace"]

\b
    granex sweep fig1b.toml --workers 2
    granex sweep fig1b.toml --scheduler tcp://10.0.0.5:8786 --out /scratch/fig1b

Points run in batches (one Dask task each, sized for about 2 s of work; --batch-size
overrides) and are stored in a Zarr store, one chunk per batch. Rerunning the same command
skips the batches already stored (a changed grid computes only the new points; one that
drops stored points is refused unless --replace). Open the
results in Python with granex.sweep.open_results(DIR): a lazy xarray.Dataset with the grid
as coordinates. Each failed point prints one line; its traceback is in the store.

On an HPC batch system, add a [cluster] table to the spec (pip install 'granex[hpc]'),
with the store on a filesystem the nodes share:

\b
    [cluster]
    kind = "slurm"            # or pbs, sge, lsf, htcondor
    jobs = 4                  # batch jobs; the rest goes to dask-jobqueue
    cores = 8
    memory = "16GiB"
    walltime = "02:00:00"
"""


def _kinds_help() -> str:
    lines = [f"    {name:<9} {kind.description}" for name, kind in sorted(POINT_KINDS.items())]
    return "Kinds of point (the spec's kind):\n\n\b\n" + "\n".join(lines) + "\n"


class SweepSpecError(click.ClickException):
    """A sweep spec that cannot be used (missing, malformed, unknown axis or kind).

    Shown as one line, ``Error: <message>``, on stderr; exit status 2 (a usage error).
    """

    exit_code = 2


@click.command(name="sweep", epilog=EXAMPLE + "\n" + _kinds_help())
@click.argument("spec", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--scheduler", metavar="ADDRESS", default=None,
              help="Address of a running Dask scheduler (default: start a local cluster).")
@click.option("--workers", "n_workers", type=click.IntRange(min=1), default=2,
              show_default=True,
              help="Worker processes of the local cluster (ignored with --scheduler).")
@click.option("--memory-limit", default="auto", show_default=True,
              help='Memory limit per local worker, e.g. "2GiB".')
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Store directory (default: the spec's output).")
@click.option("--batch-size", type=click.IntRange(min=1), default=None,
              help="Points per batch task of a new store (default: about 2 s of work).")
@click.option("--retry-failed", is_flag=True, help="Recompute points stored as failed.")
@click.option("--replace", is_flag=True,
              help="Let a changed grid delete the stored points it does not share (refused "
                   "otherwise, with their number).")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
def sweep_command(spec: Path, scheduler: str | None, n_workers: int, memory_limit: str,
                  out: Path | None, batch_size: int | None, retry_failed: bool,
                  replace: bool, no_progress: bool) -> None:
    """Run the parameter sweep described by the TOML file SPEC on Dask.

    Each batch of points is written to the store as it completes; the summary counts done,
    failed and skipped points. Nothing is written before the spec, the options and the
    scheduler are checked. Exit status 1 if any point failed or was lost, 2 for bad input.
    """
    try:
        sweep = Sweep.from_toml(spec)
    except ValueError as exc:
        raise SweepSpecError(str(exc)) from exc
    if out is None and sweep.output is None:
        raise SweepSpecError(f"{spec}: no output directory: set output in the spec or "
                             "pass --out")
    printed = 0

    def announce(message: str) -> None:
        click.echo(message, err=True)

    def report(outcome: BatchOutcome) -> None:
        nonlocal printed
        if outcome.status == "lost":
            click.echo(f"lost batch {outcome.index} ({outcome.points} points, computed by the "
                       f"next run): {outcome.error.splitlines()[0] if outcome.error else ''}",
                       err=True)
            return
        r = outcome.report
        for where, error in r.failures:
            if printed < MAX_FAILURE_LINES:
                click.echo(f"failed point {where}: {error.splitlines()[0]}", err=True)
            printed += 1
        printed += r.n_failures - len(r.failures)

    try:
        summary = run_sweep(sweep, scheduler, out=out, n_workers=n_workers,
                            memory_limit=memory_limit, retry_failed=retry_failed,
                            progress=not no_progress, announce=announce, callback=report,
                            batch_size=batch_size, replace=replace)
    except ValueError as exc:
        raise SweepSpecError(str(exc)) from exc
    except OSError as exc:  # the client's own writes (the manifest, a new group)
        raise click.ClickException(os_error_text(exc)) from exc
    except RuntimeError as exc:
        raise click.ClickException(str(exc)) from exc
    if printed > MAX_FAILURE_LINES:
        click.echo(f"... and {printed - MAX_FAILURE_LINES} more failed points (their errors "
                   "and tracebacks are in the store: open_results(DIR).error)", err=True)
    click.echo(str(summary))
    _write_report(summary.store)
    if summary.failed or summary.lost:
        raise click.exceptions.Exit(1)


def _write_report(store: str) -> None:
    """STORE/report/report.html; a page that cannot be written is a warning (the results are
    stored)."""
    from granex.errors import InputFileError
    from granex.workflows.sweep_page import write_sweep_report  # lazy: matplotlib

    try:
        click.echo(f"report: {write_sweep_report(store)}")
    except (InputFileError, ValueError, OSError) as exc:
        click.echo(f"granex: warning: the sweep's report was not written: {exc}", err=True)
