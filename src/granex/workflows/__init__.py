"""The application layer: what each ``granex`` command and ``granex reproduce`` runs.

Between the core (``units``, ``evt``, ``model``, ``simulate``, ``analysis``, ``laws``, ``fit``)
and the command line: a workflow reads files (:mod:`granex.io`), calls the core, draws figures
(:mod:`granex.plots`) and writes a results folder. The core never imports it; the CLI and
the sweep kinds do. One concept per module:

- :mod:`~granex.workflows.materials`: the one material reader/builder (TOML file, flags,
  sweep parameters -> ExtremeEventModel).
- :mod:`~granex.workflows.records`: the one set of result records (JSON-ready dicts).
- :mod:`~granex.workflows.analyze`, :mod:`~granex.workflows.fit_table`,
  :mod:`~granex.workflows.simulate_file`, :mod:`~granex.workflows.model_curves`: ``granex
  analyze``, ``fit``, ``simulate`` and ``model``.
- :mod:`~granex.workflows.compaction`: the data of a short section beyond Gamma_f (the
  inset's D law, compaction from the parking-lot model with the two laws compared).
- :mod:`~granex.workflows.susceptibility`: ``granex teff`` and ``granex chi`` (an
  oscillator's chi table: FDT effective temperature, loss-peak fit).
- :mod:`~granex.workflows.calibration`: C measured on the simulated material by a loss-peak
  scan of the simulated torsion oscillator (``granex reproduce``).
- :mod:`~granex.workflows.reproduce` (orchestration, summary) with its parts
  :mod:`~granex.workflows.plan`, :mod:`~granex.workflows.paper`,
  :mod:`~granex.workflows.facts` (the attempt mechanisms against the paper's curve at every
  frequency), :mod:`~granex.workflows.synthetic`,
  :mod:`~granex.workflows.fracture`, :mod:`~granex.workflows.figures`, and
  :mod:`~granex.workflows.report` (``report.html``: the pages of
  :mod:`~granex.workflows.reproduce_page` and :mod:`~granex.workflows.analyze_fit_pages`, on
  the template of :mod:`~granex.workflows.page`).
- :mod:`~granex.workflows.dem`: ``granex dem`` and the sweep kind ``"dem"`` (LAMMPS).
- :mod:`~granex.workflows.sweep_page`: a sweep store's ``report/report.html``.

Submodules are imported on first use (``granex.workflows.reproduce`` works after
``import granex.workflows``), so the command line starts without loading them all.
"""

from __future__ import annotations

from granex import lazy_submodules

_SUBMODULES = ("materials", "records", "analyze", "fit_table", "simulate_file",
               "model_curves", "paper", "facts", "synthetic", "fracture", "figures",
               "reproduce", "plan", "report", "reproduce_page", "analyze_fit_pages", "page",
               "compaction", "susceptibility", "dem", "calibration", "sweep_page")

__all__ = list(_SUBMODULES)
__getattr__ = lazy_submodules(__name__, _SUBMODULES)


def __dir__() -> list[str]:
    return sorted(__all__)
