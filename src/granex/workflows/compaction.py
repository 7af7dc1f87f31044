"""Beyond Gamma_f: the data of a short reproduce section on compaction and the inset's D law.

:func:`compaction_section` fits the diffusion law of the inset of the paper's Fig. 1b,
``D = D0 exp(-B / Upsilon)``, on the (Upsilon, D) points it is given (those of the synthetic
experiment, in ``reproduce``), and simulates compaction on the fluid-like side (Gamma above
the model's ``gamma_f``) with the parking-lot model (:func:`granex.simulate.parking_lot`), a
mechanism independent of both compaction laws, which are then fitted and compared
(:func:`granex.fit.compare_compaction`). It returns a frozen record; the reproduce command and
the report lay it out.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from granex import fit
from granex._validation import as_float_array, check_int, check_scalar
from granex.errors import DegenerateFitWarning, PoorFitWarning, UnstableVerdictWarning
from granex.model import Crossover, ExtremeEventModel
from granex.simulate import parking_lot
from granex.simulate.parking import ratio_of_gamma
from granex.workflows.records import fit_record

__all__ = ["CompactionRun", "CompactionSection", "compaction_section", "compaction_record",
           "REJECT_P"]

#: Chi-square p-value below which the D law is rejected by the D's own errors.
REJECT_P = 1e-3


@dataclass(frozen=True, eq=False)
class CompactionRun:
    """Simulated compaction at one tap intensity and the two laws compared on it.

    Attributes
    ----------
    gamma, ratio : float
        Tap intensity Gamma and the parking-lot desorption ratio per tap it maps to.
    n_taps, replicas : int
    rho : xarray.DataArray
        Coverage along ``tap``, the mean of the replicas.
    sigma : ndarray, shape (M,)
        Standard error of that mean from the spread of the replicas (each independent);
        consecutive taps of one run are correlated, which the fit's chi-square ignores, so its
        verdict is on the optimistic side (see ``replica_best``; a disagreement between the
        replicas is an :class:`granex.errors.UnstableVerdictWarning`).
    comparison : granex.fit.Comparison
        ``kww`` and ``knight_log`` ranked by AICc, on the mean of the replicas.
    replica_best : tuple of str
        The best law on each replica alone (errors estimated from its scatter): the same
        answer on every replica is what makes the verdict worth reading.
    """

    gamma: float
    ratio: float
    n_taps: int
    replicas: int
    rho: xr.DataArray
    sigma: NDArray
    comparison: fit.Comparison
    replica_best: tuple[str, ...] = ()

    @property
    def agreement(self) -> float:
        """Fraction of the replicas whose best law is that of their mean."""
        if not self.replica_best:
            return float("nan")
        return sum(b == self.best for b in self.replica_best) / len(self.replica_best)

    @property
    def best(self) -> str:
        """The law with the smallest AICc."""
        return self.comparison.best

    @property
    def caveats(self) -> tuple[str, ...]:
        """Why the verdict is not decisive: the comparison's (a degenerate best fit) and a
        best law that not every replica alone picks."""
        out = list(self.comparison.caveats)
        if self.replica_best and self.agreement < 1.0:
            k = sum(b == self.best for b in self.replica_best)
            out.append(f"{self.best} is best on only {k} of the {len(self.replica_best)} "
                       "replicas alone (consecutive taps are correlated)")
        return tuple(out)

    @property
    def verdict(self) -> str:
        """"decisive", "weak" or "indistinguishable" against the runner-up; never "decisive"
        with a caveat (:attr:`caveats`)."""
        v = self.comparison.verdict
        return "weak" if v == "decisive" and self.caveats else v


@dataclass(frozen=True, eq=False)
class CompactionSection:
    """The data of the compaction section: the inset's D law and compaction beyond Gamma_f.

    Attributes
    ----------
    diffusion : granex.fit.FitResult
        ``D = D0 exp(-B / Upsilon)`` fitted in ln D (params ``D0``, ``B``).
    runs : tuple of CompactionRun
        One per tap intensity, in the order given.
    gamma_f : float
        The model's fluidisation limit the intensities lie above.
    gamma_a : float
        Activation scale of ``ratio = exp(-gamma_a / Gamma)``.
    crossover : granex.model.Crossover or None
        Where the model's rare-event regime ends at ``f_s`` (a model and ``f_s`` given).
    diffusion_weighted : bool
        Whether the D law was fitted with the D's own errors (then its chi-square is a test:
        ``diffusion_p_value``, ``diffusion_rejected``).
    D_units : str
        The unit of D and D0.
    """

    diffusion: fit.FitResult
    runs: tuple[CompactionRun, ...]
    gamma_f: float
    gamma_a: float
    crossover: Crossover | None = None
    diffusion_weighted: bool = False
    D_units: str = "rad^2/s"

    def rows(self) -> list[dict[str, object]]:
        """One row per run: Gamma, ratio, taps, final coverage, best law, verdict, dAICc."""
        out = []
        for r in self.runs:
            second = r.comparison.table[1]
            best = r.comparison.fits[r.best]
            out.append({"gamma": r.gamma, "ratio": r.ratio, "n_taps": r.n_taps,
                        "replicas": r.replicas, "rho_end": float(r.rho[-1]),
                        "best": r.best, "verdict": r.verdict,
                        "replicas_agreeing": sum(b == r.best for b in r.replica_best),
                        "delta_aicc": second.delta_aicc, "runner_up": second.law,
                        "rho_inf": best.params["rho_inf"],
                        "rho_inf_stderr": best.stderr["rho_inf"],
                        "tau": best.params["tau"], "tau_stderr": best.stderr["tau"],
                        "caveats": list(r.caveats),
                        # the best fit's own checks failed: its rho_inf and tau are no result
                        "degenerate": bool(r.comparison.caveats)})
        return out

    @property
    def diffusion_p_value(self) -> float:
        """Chi-square p-value of the D law (NaN when its fit was unweighted: no test)."""
        d = self.diffusion
        if not self.diffusion_weighted or d.ndata - d.nvarys < 1:
            return math.nan
        return float(stats.chi2.sf(d.chisqr, d.ndata - d.nvarys))

    @property
    def diffusion_rejected(self) -> bool:
        """Whether the D's own errors reject the law (p-value below :data:`REJECT_P`)."""
        return bool(self.diffusion_p_value < REJECT_P)

    def diffusion_line(self) -> str:
        """The D law's fit and its test in one line (the terminal, the report)."""
        d = self.diffusion
        head = (f"inset D law: D = D0 exp(-B/Upsilon), D0 = {d.params['D0']:.4g} +- "
                f"{d.stderr['D0']:.2g} {self.D_units}, B = {d.params['B']:.4g} +- "
                f"{d.stderr['B']:.2g} m^1/2 ({d.ndata} points")
        if not self.diffusion_weighted:
            return head + (f", unweighted: mean squared residual of ln D {d.redchi:.3g}, no "
                           "test of the law)")
        p = self.diffusion_p_value
        head += (f", weighted by the D's own errors: chi-square/dof = {d.redchi:.3g}, "
                 f"p = {p:.2g})")
        if self.diffusion_rejected:
            head += (": the law is rejected by the data (the errors quoted assume it holds)")
        return head

    def summary(self) -> list[str]:
        """Short text lines for a report."""
        lines = [self.diffusion_line()]
        c = self.crossover
        if c is not None:
            lines.append(
                f"crossover at f_s = {c.f_s:g} Hz: fractures stop being rare (S_n = {c.s_c:g}) "
                f"at Gamma = {c.gamma_rare:.3g}, the model's fluid limit (an assumption) is "
                f"gamma_f = {c.gamma_f:g}: "
                f"the rare-event regime ends at Gamma = {c.gamma_boundary:.3g} ({c.limit}); "
                f"tau/tau_0 at gamma_f = {c.tau_ratio_at_gamma_f:.3g}")
        for row in self.rows():
            lines.append(
                f"compaction at Gamma = {row['gamma']:g} (> gamma_f = {self.gamma_f:g}; "
                f"parking lot, ratio {row['ratio']:.3g}, {row['n_taps']} taps): best "
                f"{row['best']}, {row['verdict']} against {row['runner_up']} "
                f"(dAICc {row['delta_aicc']:.3g}; best on {row['replicas_agreeing']} of "
                f"{row['replicas']} replicas alone); rho_inf = {row['rho_inf']:.4f} "
                + ("(a degenerate fit's: no measurement)" if row["degenerate"] else
                   f"+- {row['rho_inf_stderr']:.2g}")
                + ("; not decisive: " + "; ".join(row["caveats"]) if row["caveats"] else ""))
        return lines


def compaction_section(upsilon: ArrayLike, D: ArrayLike, sigma_ln_D: ArrayLike | None = None,
                       *, gammas: Sequence[float] = (3.0, 6.0),
                       n_taps: Sequence[int] = (100_000, 10_000), gamma_a: float = 20.0,
                       gamma_f: float | None = None, length: float = 500.0, replicas: int = 4,
                       model: ExtremeEventModel | None = None, f_s: float | None = None,
                       seed: int | np.random.SeedSequence | None = 0) -> CompactionSection:
    """The inset's D law fitted on (upsilon, D), and simulated compaction beyond Gamma_f.

    Parameters
    ----------
    upsilon : array_like, shape (N,)
        Upsilon = sqrt(a_s) [m^1/2] of the measured points (> 0).
    D : array_like, shape (N,)
        Their diffusion coefficients [rad^2/s] (> 0).
    sigma_ln_D : float or array_like, optional
        Error of ln D (relative error of D): the law is then tested by its chi-square, and a
        p-value below :data:`REJECT_P` is a :class:`granex.errors.PoorFitWarning`. Without
        it the errors are estimated from the scatter and nothing is tested.
    gammas : sequence of float
        Tap intensities, each above ``gamma_f`` (the fluid-like side).
    n_taps : sequence of int
        Taps simulated at each intensity (the length of the "experiment").
    gamma_a : float
        Activation scale of :func:`granex.simulate.parking.ratio_of_gamma`.
    gamma_f : float, optional
        The model's fluidisation limit (default: that of ``model``, else 1).
    length : float
        Ring length of the parking-lot model, in rod lengths.
    replicas : int
        Independent runs per intensity (>= 2), averaged; their spread gives the error bars.
    model : granex.model.ExtremeEventModel, optional
        With ``f_s``: the record carries ``model.crossover(f_s)``.
    f_s : float, optional
        Shaking frequency [Hz] of the crossover.
    seed : int or SeedSequence, optional

    Returns
    -------
    CompactionSection
    """
    gs = [check_scalar("gammas", g, positive=True) for g in gammas]
    ns = [check_int("n_taps", n, 10) for n in n_taps]
    if len(gs) != len(ns) or not gs:
        raise ValueError(f"gammas and n_taps must have the same non-zero length, got "
                         f"{len(gs)} and {len(ns)}")
    if gamma_f is None:
        gamma_f = model.gamma_f if model is not None else 1.0
    gf = check_scalar("gamma_f", gamma_f, positive=True)
    if (model is None) != (f_s is None):
        raise ValueError("give model and f_s together (for the crossover), or neither")
    crossover = model.crossover(f_s) if model is not None else None
    low = [g for g in gs if g <= gf]
    if low:
        raise ValueError(f"gammas must lie above gamma_f = {gf:g} (the fluid-like side), got "
                         f"{low!r}")
    nrep = check_int("replicas", replicas, 2)
    diff = fit.fit_diffusion(as_float_array("upsilon", upsilon), D, "diffusion",
                             sigma=sigma_ln_D)
    dof = diff.ndata - diff.nvarys
    if sigma_ln_D is not None and dof >= 1:
        p = float(stats.chi2.sf(diff.chisqr, dof))
        if p < REJECT_P:
            warnings.warn(
                f"the inset's law D = D0 exp(-B/Upsilon) is rejected by the D's own errors "
                f"(chi-square/dof = {diff.redchi:.3g} for {dof} degrees of freedom, "
                f"p = {p:.2g}): D0 and B describe a law the data do not follow; their errors "
                "assume it holds", PoorFitWarning, stacklevel=2)
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    seeds = root.spawn(len(gs) * nrep)
    runs = []
    for i, (g, n) in enumerate(zip(gs, ns, strict=True)):
        ratio = float(ratio_of_gamma(g, gamma_a))
        series = [parking_lot(n, ratio, length=length, seed=seeds[i * nrep + k])
                  for k in range(nrep)]
        stack = np.stack([s.values for s in series])
        mean = stack.mean(axis=0)
        # replicas can coincide (a coverage moves in steps of 1/length): floor the error at
        # half a step of the mean, never zero
        sigma = np.maximum(stack.std(axis=0, ddof=1) / np.sqrt(nrep), 0.5 / length / nrep)
        rho = series[0].copy(data=mean)
        rho.attrs.update(replicas=nrep, gamma=g)
        taps = rho.tap.values
        comp = fit.compare_compaction(taps, mean, sigma=sigma)
        with warnings.catch_warnings():  # each replica alone only votes for a best law
            warnings.simplefilter("ignore", DegenerateFitWarning)
            alone = tuple(fit.compare_compaction(taps, s.values).best for s in series)
        run = CompactionRun(gamma=g, ratio=ratio, n_taps=n, replicas=nrep, rho=rho,
                            sigma=sigma, comparison=comp, replica_best=alone)
        if run.agreement < 1.0:
            warnings.warn(
                f"compaction at Gamma = {g:g}: {comp.best} is best on the mean of the "
                f"replicas (dAICc {comp.table[1].delta_aicc:.3g}), but only on "
                f"{sum(b == comp.best for b in alone)} of the {nrep} replicas alone: "
                "consecutive taps are correlated, so the verdict is at most 'weak'; simulate "
                "more taps or replicas",
                UnstableVerdictWarning, stacklevel=2)
        runs.append(run)
    return CompactionSection(diffusion=diff, runs=tuple(runs), gamma_f=gf,
                             gamma_a=float(gamma_a), crossover=crossover,
                             diffusion_weighted=sigma_ln_D is not None)


def compaction_record(section: CompactionSection, warnings_seen: Sequence[str] = ()
                      ) -> dict[str, object]:
    """The section as a JSON-ready record for ``summary.json`` and the report."""
    c = section.crossover
    return {
        "diffusion_fit": fit_record(section.diffusion),
        "diffusion_test": {"weighted": section.diffusion_weighted,
                           "redchi": float(section.diffusion.redchi),
                           "dof": int(section.diffusion.ndata - section.diffusion.nvarys),
                           "p_value": section.diffusion_p_value,
                           "rejected": section.diffusion_rejected,
                           "D_units": section.D_units, "line": section.diffusion_line()},
        "runs": section.rows(),
        "gamma_f": section.gamma_f,
        "gamma_a": section.gamma_a,
        "crossover": None if c is None else {
            "f_s": c.f_s, "s_c": c.s_c, "gamma_rare": c.gamma_rare, "gamma_f": c.gamma_f,
            "gamma_boundary": c.gamma_boundary, "limit": c.limit,
            "tau_ratio_at_gamma_f": c.tau_ratio_at_gamma_f},
        "lines": section.summary(),
        "warnings": list(warnings_seen),
    }
