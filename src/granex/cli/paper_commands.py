"""The commands of the paper: ``granex reproduce`` (end to end) and ``granex report``."""

from __future__ import annotations

import sys

import click

from granex.cli.options import _FORCE, _workflow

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
    wf = _workflow("reproduce")
    result = wf.reproduce(out, quick=quick, seed=seed,
                          progress=not no_progress and sys.stderr.isatty(), force=force)
    click.echo(wf.summary_text(result.summary))
    click.echo(f"wrote {len(result.files)} files to {out}/ (open {out}/report.html)")
    if result.replaced:
        click.echo(f"replaced {len(result.replaced)} file(s) of the previous granex output in "
                   f"{out}/: " + ", ".join(result.replaced))


# --------------------------------------------------------------------------- report


@click.command()
@click.argument("directory", type=click.Path(file_okay=False))
def report(directory: str) -> None:
    """Rebuild DIRECTORY/report.html from a results folder (summary.json and figures).

    \b
    Example:
      granex report granex-results
    """
    click.echo(f"wrote {_workflow('report').write_report(directory)}")
