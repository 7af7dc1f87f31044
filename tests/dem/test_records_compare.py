"""granex.dem.records and granex.dem.compare on seeded synthetic series (no LAMMPS needed)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import xarray as xr

from granex.dem import compare, records
from granex.errors import DEMWarning


def _series(n_cycles: int, spc: int, jumps: dict[int, float], noise: float, seed: int
            ) -> xr.DataArray:
    rng = np.random.default_rng(seed)
    theta = np.zeros(n_cycles * spc)
    steps = noise * rng.standard_normal(n_cycles)
    level = np.cumsum(steps)
    for c, size in jumps.items():
        level[c:] += size
    for c in range(n_cycles):
        theta[c * spc:(c + 1) * spc] = level[c - 1] if c else 0.0
    # a reversible oscillation inside each cycle (the elastic response): no net change
    theta += 1e-4 * np.sin(2 * np.pi * np.arange(theta.size) / spc)
    f_s = 100.0
    return xr.DataArray(theta, dims="time", attrs={"samples_per_cycle": spc, "f_s": f_s})


def test_cycle_records_against_a_loop():
    th = _series(50, 8, {20: 5e-3, 35: -4e-3}, 1e-5, 1)
    rec = records.cycle_records(th, threshold=5.0)
    v = th.values
    assert rec.sizes["cycle"] == 49               # the last needs the next cycle's start
    resid = []
    for c in range(49):
        seg = v[c * 8:(c + 1) * 8]
        resid.append(seg - (seg[0] + (v[(c + 1) * 8] - seg[0]) * np.arange(8) / 8))
    shape = [sum(r[k] for r in resid) / 49 for k in range(8)]
    for c in (0, 19, 20, 34, 48):
        np.testing.assert_allclose(rec["change"][c], v[(c + 1) * 8] - v[c * 8], rtol=0,
                                   atol=1e-15)
        fl = resid[c] - np.array(shape)
        np.testing.assert_allclose(rec["spread"][c], np.std(fl, ddof=1), rtol=1e-10)
        np.testing.assert_allclose(rec["max_fluctuation"][c], np.max(np.abs(fl)), rtol=1e-10)
    # the reversible 1e-4 rad sine is the mean shape, not a fluctuation (the mean of the
    # line removal of the two jump cycles, ~1e-3/49 k/8, adds a few per cent)
    np.testing.assert_allclose(rec.attrs["response_amplitude"], 1e-4 / np.sqrt(2), rtol=0.1)
    assert float(rec["spread"].max()) < 2e-3
    # the level set in cycle 20 shows as the change of cycle 20 (from its start to cycle 21's)
    assert rec.attrs["n_jumps"] == 2
    np.testing.assert_array_equal(np.flatnonzero(rec["jump"]), [20, 35])
    np.testing.assert_allclose(rec.attrs["jump_times"], np.array([20, 35]) / 100.0)
    # an absolute threshold between the two jumps keeps only the larger
    big = records.cycle_records(th, jump_angle=4.5e-3)
    np.testing.assert_array_equal(np.flatnonzero(big["jump"]), [20])
    assert big.attrs["jump_threshold"] == 4.5e-3 and "rad" in big.attrs["jump_rule"]


def test_cycle_records_from_vibration_attrs_and_errors():
    th = xr.DataArray(np.zeros(41), dims="time", attrs={"sample_rate": 400.0, "f_s": 100.0})
    assert records.cycle_records(th).sizes["cycle"] == 10
    with pytest.raises(ValueError, match="samples_per_cycle is needed"):
        records.cycle_records(np.zeros(40))
    with pytest.raises(ValueError, match="at least 3 whole cycles"):
        records.cycle_records(np.zeros(12), samples_per_cycle=4)
    with pytest.raises(ValueError, match="threshold must be > 0"):
        records.cycle_records(np.zeros(40), samples_per_cycle=4, threshold=0)
    bad = xr.DataArray(np.zeros(40), dims="time", attrs={"sample_rate": 250.0, "f_s": 100.0})
    with pytest.raises(ValueError, match="not a whole number"):
        records.cycle_records(bad)


def test_sigma_law_recovers_a_threshold():
    rng = np.random.default_rng(3)
    a0, c = 2e-8, 4e-2
    a = np.linspace(3e-8, 3e-7, 8)
    sigma = np.sqrt(c * (a - a0))
    err = 0.01 * sigma
    noisy = sigma + err * rng.standard_normal(a.size)
    res = compare.sigma_law(a, noisy, err)
    assert abs(res.a0 - a0) < 4 * res.a0_stderr
    assert res.a0_stderr < 0.5 * a0
    assert abs(res.slope - c) < 4 * res.slope_stderr
    exact = compare.sigma_law(a, sigma)
    np.testing.assert_allclose(exact.a0, a0, rtol=1e-8)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DEMWarning)  # a good fit says nothing
        compare.sigma_law(a, noisy, err)
    # spreads growing like a_s (not its square root), errors of 1 %: the linear law fails
    curved = 1e-6 * a / a[0]
    with pytest.warns(DEMWarning, match=r"does not describe these spreads \(chi2/dof"):
        compare.sigma_law(a, curved, 0.01 * curved)
    with pytest.raises(ValueError, match="at least 3 points"):
        compare.sigma_law(a[:2], sigma[:2])
    with pytest.raises(ValueError, match="does not grow"):
        compare.sigma_law(a, sigma[::-1])


def test_tail_shape_tells_gaussian_from_laplace():
    rng = np.random.default_rng(4)
    g = compare.tail_shape(rng.standard_normal(4000))
    lap = compare.tail_shape(rng.laplace(size=4000))
    assert g.verdict == "gaussian" and abs(g.excess_kurtosis) < 0.3
    assert lap.verdict == "exponential" and abs(lap.excess_kurtosis - 3.0) < 1.0
    with pytest.raises(ValueError, match="at least 20"):
        compare.tail_shape(np.ones(5))
    with pytest.raises(ValueError, match="constant"):
        compare.tail_shape(np.ones(50))


def test_jump_precursor_separates_loud_cycles():
    rng = np.random.default_rng(5)
    n = 400
    m = rng.exponential(1.0, n)
    jump = np.zeros(n, dtype=bool)
    jump[np.flatnonzero(m > 3.0)] = True           # jumps where the fluctuation is large
    rec = xr.Dataset({"jump": ("cycle", jump), "max_fluctuation": ("cycle", m)})
    res = compare.jump_precursor(rec)
    # brute-force AUC: fraction of (jump, quiet) pairs ordered
    pos, neg = m[jump], m[~jump]
    brute = np.mean(pos[:, None] > neg[None, :])
    np.testing.assert_allclose(res.auc_same, brute, rtol=1e-12)
    assert res.auc_same == 1.0 and res.p_same < 1e-6
    assert 0.3 < res.auc_previous < 0.7            # independent cycles: no precursor
    with pytest.raises(ValueError, match="no jump"):
        compare.jump_precursor(rec.assign(jump=("cycle", np.zeros(n, dtype=bool))))


def test_jump_rate_collapse_tells_amplitude_from_gamma():
    # Poisson jump counts from tau = A exp(B/(X - u0)), X = sqrt(a_s) or sqrt(Gamma)-like
    rng = np.random.default_rng(6)
    a = np.tile(np.geomspace(4e-8, 4e-7, 5), 2)
    f = np.repeat([400.0, 800.0], 5)
    ratios = {}
    for name, x in {"amplitude": np.sqrt(a),
                    "gamma": np.sqrt(a) * (f / np.sqrt(400.0 * 800.0))}.items():
        tau = 2e-3 * np.exp(4e-4 / (x - 1e-4))
        duration = 400.0 * tau.max()
        k = rng.poisson(duration / tau)
        res = compare.jump_rate_collapse(a, f, k, duration, law="vft")
        ratios[name] = (res.mu_over_lambda, res.mu_over_lambda_stderr)
    m, e = ratios["amplitude"]
    assert abs(m) < 4 * e + 0.05
    m, e = ratios["gamma"]
    assert abs(m - 2.0) < 4 * e + 0.05
    k = np.ones(10)
    with pytest.raises(ValueError, match="two or more frequencies"):
        compare.jump_rate_collapse(a[:5], f[:5], k[:5], 1.0)
    with pytest.raises(ValueError, match="counts"):
        compare.jump_rate_collapse(a, f, k + 0.5, 1.0)


def _step_records(rng, n, kind):
    """Per-cycle records generated here: lognormal largest fluctuations; jumps by a hidden
    step (p 0.03 below 2.0, 0.8 above) or a wide logistic rise in ln x."""
    x = np.exp(rng.normal(0.5, 0.5, n))
    if kind == "step":
        p = np.where(x > 2.0, 0.8, 0.03)
    else:
        p = 1 / (1 + np.exp(-(np.log(x) - 0.7) / 0.5))
    j = rng.random(n) < p
    return xr.Dataset({"max_fluctuation": ("cycle", x), "jump": ("cycle", j)})


def test_jump_step_recovers_a_threshold_and_tells_a_smooth_rise():
    from granex.dem.compare import jump_step

    rng = np.random.default_rng(21)
    r = jump_step(_step_records(rng, 3000, "step"))
    assert r.step_preferred and abs(r.threshold - 2.0) < 0.1
    assert r.p_below == pytest.approx(0.03, abs=0.015) and r.p_above == pytest.approx(0.8,
                                                                                       abs=0.05)
    assert r.binned["p"].values[-1] > 0.6 > 0.1 > r.binned["p"].values[0]
    smooth = jump_step(_step_records(rng, 3000, "logistic"))
    assert not smooth.step_preferred
    with pytest.raises(ValueError, match="flat"):
        jump_step(xr.Dataset({"max_fluctuation": ("cycle", np.ones(40)),
                              "jump": ("cycle", np.zeros(40, bool))}))


def _busy_record(rng, p_jump, n_cyc=2000, spc=16, sigma=1e-5, jump=2e-4, one_sign=False):
    """Written here: every sample carries Gaussian fluctuations (sd sigma) about a drifting
    stroboscopic angle and a fixed reversible cycle shape; a fraction p_jump of the cycles
    rearranges, moving the angle by +-jump (20 sigma; +jump only with one_sign)."""
    planted = rng.random(n_cyc) < p_jump
    sign = 1.0 if one_sign else rng.choice([-1.0, 1.0], n_cyc)
    steps = np.where(planted, jump * sign, 0.0)
    strobe = np.concatenate([[0.0], np.cumsum(steps)])
    frac = np.arange(spc) / spc
    base = strobe[:-1, None] + steps[:, None] * frac[None, :]
    shape = 3 * sigma * np.sin(2 * np.pi * frac)
    theta = (base + shape[None, :]).ravel()
    theta = np.append(theta, strobe[-1]) + sigma * rng.standard_normal(theta.size + 1)
    return theta, planted


@pytest.mark.parametrize("p_jump", [0.05, 0.6])
def test_spread_scale_finds_the_planted_jumps_however_many(p_jump):
    rng = np.random.default_rng(11)
    theta, planted = _busy_record(rng, p_jump)
    rec = records.cycle_records(theta, samples_per_cycle=16, jump_scale="spread")
    found = rec["jump"].values
    assert rec.attrs["jump_scale"] == "spread"
    # the threshold is 5 median spreads, and the spread is the fluctuations' sd
    assert rec.attrs["jump_threshold"] == pytest.approx(5 * 1e-5, rel=0.1)
    assert np.mean(found[planted]) > 0.99                  # hits
    assert np.sum(found & ~planted) <= 5                   # 4e-4 x 2000 expected: ~1
    if p_jump > 0.5:
        # the MAD of the changes is the jumps' own scale when they are most cycles: the
        # default rule then misses them, which is why scans use the spread
        mad = records.cycle_records(theta, samples_per_cycle=16)
        assert np.mean(mad["jump"].values[planted]) < 0.1


def test_spread_scale_counts_about_the_median_change():
    """Jumps are counted about the median change (a steady drift taken off): jumps of one
    sign move that centre towards them, the quiet cycles' false alarms rise above the 4e-4 of
    a centred record, and once they are most cycles the rule flags the quiet cycles instead."""
    rng = np.random.default_rng(11)

    def flags(p_jump):
        theta, planted = _busy_record(rng, p_jump, one_sign=True)
        rec = records.cycle_records(theta, samples_per_cycle=16, jump_scale="spread")
        return rec["jump"].values, planted

    found, planted = flags(0.3)
    assert np.mean(found[planted]) > 0.99
    found, planted = flags(0.45)
    assert np.mean(found[planted]) > 0.99 and np.sum(found & ~planted) > 5
    found, planted = flags(0.6)
    assert np.mean(found[planted]) < 0.05 and np.mean(found[~planted]) > 0.95


def test_bad_jump_scale():
    with pytest.raises(ValueError, match="jump_scale must be one of"):
        records.cycle_records(np.zeros(100), samples_per_cycle=8, jump_scale="mad")
