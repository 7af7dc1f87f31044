"""The commands of the paper: ``granex reproduce`` (end to end) and ``granex report``."""

from __future__ import annotations

import warnings
from pathlib import Path

import click

from granex.cli.group import echo_warnings
from granex.cli.options import _FORCE
from granex.workflows import report as report_workflow
from granex.workflows import reproduce as reproduce_workflow

__all__ = ["report", "reproduce"]


# --------------------------------------------------------------------------- reproduce


@click.command()
@click.option("--out", "out", default="granex-results", show_default=True,
              type=click.Path(file_okay=False), help="Results directory.")
@click.option("--quick", is_flag=True, help="Fewer, shorter series (about half the CPU time).")
@click.option("--seed", default=20030101, show_default=True, type=click.IntRange(min=0),
              help="Root seed of the synthetic experiment.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@_FORCE
def reproduce(out: str, quick: bool, seed: int, no_progress: bool, force: bool) -> None:
    """Reproduce the paper end to end: figures, data, summary.json and report.html in OUT.

    \b
    Example:
      granex reproduce --out granex-results
      granex reproduce --quick --out /tmp/quick --seed 1
    """
    with warnings.catch_warnings(record=True) as caught:  # printed with the JSON's list
        warnings.simplefilter("default")
        result = reproduce_workflow.reproduce(out, quick=quick, seed=seed,
                                              progress=not no_progress,
                                              force=force)
    click.echo(reproduce_workflow.summary_text(result.summary))
    echo_warnings(result.summary["warnings"], caught)
    click.echo(f"wrote {len(result.files)} files to {out}/ (open {out}/report.html)")
    if result.replaced:
        click.echo(f"replaced {len(result.replaced)} file(s) of the previous granex output in "
                   f"{out}/: " + ", ".join(result.replaced))


# --------------------------------------------------------------------------- report


@click.command()
@click.argument("directory", type=click.Path(file_okay=False))
def report(directory: str) -> None:
    """Rebuild the report.html of a results folder or of a sweep store.

    DIRECTORY/report.html from a results folder (summary.json and figures), or
    STORE/report/report.html of a sweep store.

    \b
    Example:
      granex report granex-results
    """
    if (Path(directory) / "sweep.json").is_file():
        from granex.workflows.sweep_page import write_sweep_report  # lazy: zarr, matplotlib

        click.echo(f"wrote {write_sweep_report(directory)}")
        return
    click.echo(f"wrote {report_workflow.write_report(directory)}")
