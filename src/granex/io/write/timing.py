"""The fields of granex's outputs that are wall-clock measurements.

They are the only ones that differ between two runs with the same seed and the same inputs
on the same machine: every other byte of every file is the same (figures included: SVG ids
are hashed with a fixed salt, :func:`granex.plots.figure_bytes`). They are measurements of
the run, not results; compare outputs without them (``tests/test_same_seed.py`` does).
"""

from __future__ import annotations

__all__ = ["TIMING_FIELDS"]

#: output -> its wall-clock fields (a JSON path, a netCDF attribute, a summary key).
TIMING_FIELDS: dict[str, tuple[str, ...]] = {
    # granex reproduce: the run's wall time
    "reproduce summary.json": ("meta.elapsed_s",),
    # granex dem: the measured run's wall time and speed (granex.dem.shake_run's attributes)
    "dem netCDF attributes": ("wall_time", "steps_per_second", "atom_steps_per_second",
                              "atom_steps_per_cpu_second"),
    # granex.workflows.dem.dem_summary: the sweep kind "dem"'s result of that name
    "dem summary": ("atom_steps_per_second",),
}
