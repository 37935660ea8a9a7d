"""Binomial statistics and survival probabilities inside tolerance bands."""

import numpy as np
import pytest
from helpers import band
from scipy import stats

import taichi_pend as tp
from taichi_pend._config import Numerics
from taichi_pend._engine._reference import simulate_reference


@pytest.mark.parametrize("n", [1, 7, 100, 1000])
def test_wilson_interval_matches_scipy(n):
    k = np.unique(np.linspace(0, n, 12).astype(int))
    low, high = tp.wilson_interval(k, n)
    for ki, lo, hi in zip(k, low, high, strict=True):
        ci = stats.binomtest(int(ki), n).proportion_ci(confidence_level=0.95, method="wilson")
        assert lo == pytest.approx(ci.low, abs=1e-12) and hi == pytest.approx(ci.high, abs=1e-12), (
            f"k={ki}, n={n}: ours ({lo}, {hi}) vs scipy ({ci.low}, {ci.high})")


@pytest.mark.parametrize("n", [7, 20, 100, 1000])
def test_wilson_bounds_are_exactly_0_and_1_where_no_run_or_every_run_stands(n):
    low, high = tp.wilson_interval([0, n], n)
    assert low[0] == 0.0 and high[1] == 1.0, f"n={n}: p_low at k=0 is {low[0]!r}, p_high at k=n is {high[1]!r}"


def test_wilson_interval_rejects_bad_counts():
    with pytest.raises(ValueError):
        tp.wilson_interval(5, 4)


def test_scan_p_agrees_with_independent_reference_estimate():
    # Same physics, independent draws: the kernel's p and the NumPy direct-method reference's
    # p estimate one probability; they must agree within a 4-sigma binomial band.
    n, N, wmin, wmax, length = 400, 4, 100.0, 400.0, 0.05
    kw = dict(n_steps=2000, theta0=0.3)
    ds = tp.scan(omega_min=wmin, omega_max=wmax, n_sines=N, length=length, n_runs=n, seed=0, **kw)
    rng = np.random.default_rng(12345)
    omega = rng.uniform(wmin, wmax, (n, N))
    phi = rng.uniform(-np.pi, np.pi, (n, N))
    a_c = tp.critical_amplitude(omega_min=wmin, omega_max=wmax, n_sines=N, length=length)
    fallen, _, _ = simulate_reference(omega, phi, a_c, np.full(n, 9.8 / length),
                                      Numerics(method="direct", **kw))
    p_ref = float(np.mean(fallen == 0))
    p = float(ds.p)
    assert 0.1 < p_ref < 0.9, f"uninformative known case p_ref={p_ref}"
    tol = band(p, p_ref, n, n)
    assert abs(p - p_ref) <= tol, f"scan p={p:.3f} vs reference p={p_ref:.3f}, band +-{tol:.3f}"


def test_p_switches_on_around_the_critical_amplitude():
    # The paper's Fig. 5a setting (omega in [300, 600], l = g, N = 10, tau_max = 1e5): p goes
    # from ~0 to ~1 across A_c.  With n = 100, p <= 0.05 (>= 0.95) is a 2-sigma band around 0 (1).
    ds = tp.scan(omega_min=300, omega_max=600, n_sines=10, length=9.8, n_runs=100, seed=1,
                 amplitude="critical", amplitude_ratio=[0.5, 1.5])
    low, high = ds.p.values
    assert low <= 0.05, f"p at 0.5 A_c = {low} (n=100), expected ~0"
    assert high >= 0.95, f"p at 1.5 A_c = {high} (n=100), expected ~1"


def _convergence(n_runs):
    # A Table I cell with intermediate p (l = 1 m): halving dt over the same 10 s horizon.
    kw = dict(omega_min=200, omega_max=550, n_sines=100, length=1.0, n_runs=n_runs, seed=0,
              keep_tau=True)
    coarse = tp.scan(dt=1e-4, n_steps=100_000, **kw)
    fine = tp.scan(dt=5e-5, n_steps=200_000, **kw)
    return float(coarse.p), float(fine.p), coarse, fine


def test_halving_dt_gives_the_same_p():
    n = 200
    p1, p2, coarse, fine = _convergence(n)
    assert 0.1 < p1 < 0.9, f"uninformative convergence case: p={p1}"
    tol = band(p1, p2, n, n, k=3.0)
    assert abs(p1 - p2) <= tol, f"p(dt=1e-4)={p1:.3f} vs p(dt=5e-5)={p2:.3f}, band +-{tol:.3f}"
    # common random numbers: the same members survive at both steps, nearly all of them
    same = np.mean((coarse.tau.values == 100_000) == (fine.tau.values == 200_000))
    assert same >= 0.95, f"only {same:.3f} of members have the same fate at both dt"


@pytest.mark.slow
def test_halving_dt_gives_the_same_p_large():
    n = 1000
    p1, p2, _, _ = _convergence(n)
    tol = band(p1, p2, n, n, k=3.0)
    assert abs(p1 - p2) <= tol, f"p(dt=1e-4)={p1:.3f} vs p(dt=5e-5)={p2:.3f}, band +-{tol:.3f}"
