"""What ``granex reproduce`` simulates and fits, read by its orchestration and its parts."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

__all__ = ["Plan", "plan"]


@dataclass(frozen=True)
class Plan:
    """What :func:`granex.workflows.reproduce.compute` simulates and fits.

    Attributes
    ----------
    frequencies : tuple of float
        Forcing frequencies [Hz]: the EPL states only 113 Hz; 50 and 200 Hz are an assumption,
        the range of the group's susceptibility study (D'Anna & Gremaud, PRE 64, 011306, 2001),
        the same as :data:`granex.workflows.facts.CRITERION_FREQUENCIES`.
    law_frequency : float
        The frequency whose series the laws are fitted to (the paper's 113 Hz).
    n_amplitudes : mapping f_s -> int
        Amplitudes per frequency.
    tau_range : (float, float)
        Relaxation times spanned at ``law_frequency`` [s]; the same Upsilon values are used at
        every frequency (so tau_x scales as 1/f_s there).
    target_fractures : int
        Expected fractures per series.
    samples_per_tau : float
        Samples per relaxation time (at most one per cycle).
    min_samples : int
        Shortest series.
    paper_points : int
        Points of the paper's curve the laws are fitted to.
    compaction_taps : (int, int)
        Taps of the parking-lot compaction runs at Gamma = 3 and 6 (beyond Gamma_f).
    """

    frequencies: tuple[float, ...] = (50.0, 113.0, 200.0)
    law_frequency: float = 113.0
    n_amplitudes: Mapping[float, int] = field(
        default_factory=lambda: {50.0: 7, 113.0: 14, 200.0: 7})
    tau_range: tuple[float, float] = (0.05, 1000.0)
    target_fractures: int = 4000
    samples_per_tau: float = 100.0
    min_samples: int = 2**18
    paper_points: int = 40
    compaction_taps: tuple[int, int] = (100_000, 10_000)


def plan(quick: bool = False) -> Plan:
    """The default plan (about 20 s of CPU time), or the quick one (about half of it)."""
    if not quick:
        return Plan()
    return Plan(n_amplitudes={50.0: 3, 113.0: 7, 200.0: 3}, tau_range=(0.05, 20.0),
                target_fractures=1000, samples_per_tau=50.0, min_samples=2**16,
                paper_points=25, compaction_taps=(20_000, 5_000))
