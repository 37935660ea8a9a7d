"""Bootstrap intervals of thresholds' statistics: coverage on synthetic thresholds of known
distribution, the censoring rules, determinism, and one small real search."""

import numpy as np
import pytest
import xarray as xr
from scipy import stats

import taichi_pend as tp
from taichi_pend._analysis._bracket import ABOVE, BELOW, INSIDE


def synthetic(values, status=None, a_c=160.0, bracket=(0.0, 3.0)):
    """A thresholds-like dataset (the variables and attributes the bootstrap reads) of cells
    (rows of ``values``, dimension ``cell``) x ``run``; A_star NaN where ``status`` is not 0."""
    values = np.atleast_2d(np.asarray(values, dtype=float))
    status = np.zeros(values.shape, dtype=int) if status is None else np.atleast_2d(status)
    return xr.Dataset(
        {"A_star": (("cell", "run"), np.where(status == INSIDE, values, np.nan)),
         "bracket_status": (("cell", "run"), status),
         "A_c": ("cell", np.full(values.shape[0], a_c))},
        coords={"cell": np.arange(values.shape[0])}, attrs={"bracket": np.array(bracket)})


def binomial_band(n: int, p: float, level: float = 0.999):
    """Counts of n Bernoulli(p) trials outside which the observation has probability 1 - level."""
    return int(stats.binom.ppf((1 - level) / 2, n, p)), int(stats.binom.isf((1 - level) / 2, n, p))


def test_interval_of_the_median_covers_the_true_median():
    # 400 datasets: the 99.9 % band [364, 393] tells a 95 % interval from a 90 % one (~360)
    trials, n_runs = 400, 200
    rng = np.random.default_rng(2024)
    r = tp.threshold_intervals(synthetic(rng.normal(160.0, 8.0, size=(trials, n_runs))), n_boot=500, seed=1)
    covered = int(((r.A0_low <= 160.0) & (r.A0_high >= 160.0)).sum())
    lo, hi = binomial_band(trials, 0.95)
    assert lo <= covered <= hi, f"{covered} of {trials} 95 % intervals cover the median; band [{lo}, {hi}]"
    # the bootstrap standard error against the spread of the medians of independent datasets
    # (relative error of that sd ~ 1 / sqrt(2 (trials - 1)) = 5 %)
    se, sd = float(r.A0_se.mean()), float(r.A0.std(ddof=1))
    assert abs(se / sd - 1) < 0.2, f"mean bootstrap se {se:.3f}, sd of the medians {sd:.3f}"


def test_bound_of_the_tail_quantile_and_the_degenerate_bootstrap_of_the_maximum():
    trials, n_runs = 200, 200
    rng = np.random.default_rng(7)
    r = tp.threshold_intervals(synthetic(rng.normal(160.0, 8.0, size=(trials, n_runs))), n_boot=400)
    q = 160.0 + 8.0 * stats.norm.ppf(1 - 1 / n_runs)  # the (1 - 1/n) quantile
    # exact coverage of the order statistic chosen: P(Binomial(n, 1 - 1/n) >= l)
    rank = int(r.A_numerical_bound.attrs["long_name"].split("order statistic ")[1].split()[0])
    exact = stats.binom.sf(rank - 1, n_runs, 1 - 1 / n_runs)
    assert exact >= 0.95 and stats.binom.sf(rank, n_runs, 1 - 1 / n_runs) < 0.95, (rank, exact)
    covered = int((r.A_numerical_bound <= q).sum())
    lo, hi = binomial_band(trials, exact)
    assert lo <= covered <= hi, f"the bound lies below the quantile in {covered} of {trials}; band [{lo}, {hi}]"
    # documented degeneracy: the bootstrap's upper end is the sample maximum itself
    np.testing.assert_array_equal(r.A_numerical_high.values, r.A_numerical.values)


def test_censored_members_count_as_minus_and_plus_infinity():
    rng = np.random.default_rng(3)
    values = rng.normal(160.0, 8.0, size=200)
    inside = np.sort(values)
    # 60 lowest below the bracket: the median and its interval are those of the uncensored
    # members (the resampled medians never reach the censored ones); dropping them would not be
    low_status = np.where(values < inside[60], BELOW, INSIDE)
    plain = tp.threshold_intervals(synthetic(values), n_boot=500)
    censored = tp.threshold_intervals(synthetic(values, low_status), n_boot=500)
    for name in ("A0", "A0_low", "A0_high", "A0_se"):
        np.testing.assert_array_equal(censored[name].values, plain[name].values, err_msg=name)
    # k arbitrary members above the bracket: the median (order statistic 100 of 200) is the
    # 100th smallest of the others while k <= 100, unknown beyond
    for k in (0, 60, 100, 101):
        status = np.zeros(200, dtype=int)
        status[rng.choice(200, size=k, replace=False)] = ABOVE
        r = tp.threshold_intervals(synthetic(values, status), n_boot=200)
        others = np.sort(values[status == INSIDE])
        expected = others[99] if k <= 100 else np.nan
        np.testing.assert_equal(r.A0.item(), expected, err_msg=f"k = {k} above the bracket")
        assert np.isnan(r.A_numerical.item()) == (k > 0), f"k = {k}: the maximum is unknown iff some are above"


def test_below_the_bracket_moves_the_median_down():
    values = np.arange(1.0, 201.0)
    status = np.zeros(200, dtype=int)
    status[150:170] = BELOW  # 20 members (of large values) in fact stand at the bracket's bottom
    r = tp.threshold_intervals(synthetic(values, status), n_boot=50)
    others = np.sort(values[status == INSIDE])
    assert r.A0.item() == others[99 - 20], r.A0.item()


def test_results_depend_on_the_seed_only():
    rng = np.random.default_rng(5)
    ds = synthetic(rng.normal(160.0, 8.0, size=(3, 100)))
    a = tp.threshold_intervals(ds, n_boot=300, seed=4)
    xr.testing.assert_identical(a, tp.threshold_intervals(ds, n_boot=300, seed=4))
    other = tp.threshold_intervals(ds, n_boot=300, seed=5)
    assert not np.array_equal(a.A0_se.values, other.A0_se.values), "a different seed gave the same replicates"
    # a cell alone gives its numbers in the whole grid (one index array serves every cell)
    alone = tp.threshold_intervals(ds.isel(cell=[2]), n_boot=300, seed=4)
    xr.testing.assert_identical(alone, a.isel(cell=[2]))


@pytest.mark.parametrize("bad, message", [
    (dict(n_boot=1), "n_boot"), (dict(n_boot=10.5), "n_boot"), (dict(seed=-1), "seed"),
    (dict(confidence=1.0), "confidence"),
])
def test_threshold_intervals_validate(bad, message):
    with pytest.raises(ValueError, match=message):
        tp.threshold_intervals(synthetic(np.arange(10.0)), **bad)


def test_boltzmann_intervals_contain_the_parameters_of_logistic_thresholds():
    # A_star ~ Logistic(A0, Delta) gives exactly p(A) = 1 / (1 + exp(-(A - A0) / Delta)):
    # the Boltzmann curve with p_min = 0, p_max = 1
    trials, A0, delta = 24, 160.0, 8.0
    rng = np.random.default_rng(11)
    ds = synthetic(rng.logistic(A0, delta, size=(trials, 200)))
    fit = tp.boltzmann_intervals(ds, np.linspace(100.0, 220.0, 51), n_boot=150, seed=2)
    assert int(fit.n_failed.sum()) == 0, "fits failed on a clean sigmoid"
    lo, hi = binomial_band(trials, 0.95)
    for name, true in (("p_min", 0.0), ("p_max", 1.0), ("A0", A0), ("delta", delta)):
        covered = int(((fit[f"{name}_low"] <= true) & (fit[f"{name}_high"] >= true)).sum())
        assert lo <= covered <= hi, f"{name}: {covered} of {trials} intervals contain {true}; band [{lo}, {hi}]"
        assert np.all(fit[f"{name}_low"] <= fit[name]) and np.all(fit[name] <= fit[f"{name}_high"]), name


def test_boltzmann_intervals_count_failed_fits_and_check_the_grid():
    ds = synthetic(np.full(50, 160.0))  # every member at one amplitude: p is a step
    fit = tp.boltzmann_intervals(ds, np.linspace(100.0, 220.0, 13), n_boot=20)
    assert 0 <= fit.n_failed.item() <= 20 and fit.p.shape == (1, 13)
    np.testing.assert_array_equal(fit.p.values[0], (np.linspace(100.0, 220.0, 13) >= 160.0).astype(float))
    with pytest.raises(ValueError, match="bracket"):
        tp.boltzmann_intervals(synthetic(np.arange(10.0), bracket=(0.5, 1.5)), np.linspace(10, 300, 9))
    with pytest.raises(ValueError, match="exactly one"):
        tp.boltzmann_intervals(ds)
    with pytest.raises(ValueError, match="at least 5"):
        tp.boltzmann_intervals(ds, amplitude_ratio=[0.9, 1.0, 1.1])


def test_intervals_of_a_real_search():
    th = tp.thresholds(omega_min=300, omega_max=600, n_sines=[5, 10], length=1.0, n_runs=20, seed=5,
                       n_steps=30_000)
    r = tp.threshold_intervals(th, n_boot=200)
    np.testing.assert_array_equal(r.A0.values, th.A0.values)
    np.testing.assert_array_equal(r.A_numerical.values, th.A_numerical.values)
    assert list(r.A0.dims) == ["n_sines"] and np.all(r.A0_low <= r.A0) and np.all(r.A0 <= r.A0_high)
    fit = tp.boltzmann_intervals(th, amplitude_ratio=np.linspace(0.3, 2.0, 18), n_boot=50)
    assert fit.A0.dims == ("n_sines",) and fit.p.dims == ("n_sines", "amplitude_ratio")
    # A_star's units do not leak onto counts and probabilities
    assert "units" not in fit.n_failed.attrs and fit.p_min.attrs["units"] == "" and fit.A0.attrs["units"] == "1/s^2"
    A = fit.amplitude_ratio.values * th.A_c.sel(n_sines=10).item()
    np.testing.assert_array_equal(fit.p.sel(n_sines=10).values, tp.p_of_amplitude(th.sel(n_sines=10), A).p.values)
