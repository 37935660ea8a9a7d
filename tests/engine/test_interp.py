"""The interpolated excitation: weights, error bound, choice of K, and the scheme over 1e5 steps."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import taichi_pend as tp
from taichi_pend._engine import _interp
from taichi_pend._engine._reference import excitation_direct, interpolated_excitation


@pytest.mark.parametrize("k", [1, 2, 5, 16])
def test_weights_reproduce_polynomials_below_degree_p(k):
    # Lagrange weights through P nodes are exact for every polynomial of degree < P
    w = _interp.weights(k)
    x = _interp.node_offsets()
    m = np.arange(2 * k + 1) / (2 * k)
    for degree in range(_interp.POINTS):
        np.testing.assert_allclose(w @ x**degree, m**degree, rtol=0, atol=1e-9,
                                   err_msg=f"k={k}: degree {degree} not reproduced")
    # the interval's nodes are taken exactly, not interpolated
    assert np.array_equal(w[0], np.eye(_interp.POINTS)[_interp.POINTS // 2 - 1])
    assert np.array_equal(w[-1], np.eye(_interp.POINTS)[_interp.POINTS // 2])


@settings(max_examples=40, deadline=None)
@given(k=st.integers(1, 16), omega_dt=st.floats(0.002, 0.2), phase=st.floats(-math.pi, math.pi))
def test_error_bound_holds_for_a_sine(k, omega_dt, phase):
    H = k * omega_dt  # omega * H, the coarse spacing in radians
    x = _interp.node_offsets()
    m = np.arange(2 * k + 1) / (2 * k)
    err = np.max(np.abs(_interp.weights(k) @ np.sin(H * x + phase) - np.sin(H * m + phase)))
    bound = _interp.error_bound(k, omega_dt)
    # (plus rounding: sum_q |w_q| * eps, a few 1e-16)
    assert err <= bound * (1 + 1e-6) + 2e-15, f"k={k}, omega dt={omega_dt}: error {err:.3e} > bound {bound:.3e}"


@pytest.mark.parametrize("tol", [1e-12, 1e-10, 1e-8])
def test_steps_per_point_is_the_largest_k_within_tolerance(tol):
    omega_dt = np.array([0.2, 0.1, 0.06, 0.04, 0.01, 1e-4])
    ks = _interp.steps_per_point(omega_dt, tol)
    for w, k in zip(omega_dt, ks, strict=True):
        if k > 0:
            assert _interp.error_bound(int(k), w) <= tol, f"omega dt={w}: K={k} misses tol {tol}"
        if k < _interp.K_MAX:
            assert _interp.error_bound(int(k) + 1, w) > tol, f"omega dt={w}: K={k} is not the largest"
    assert _interp.steps_per_point([0.06], 1e-10)[0] == 5  # the paper's Fig. 1 at dt = 1e-4
    assert np.all(_interp.steps_per_point(omega_dt, 0.0) == 0)


def test_member_steps_depends_only_on_the_member():
    rng = np.random.default_rng(5)
    omega = rng.uniform(50.0, 1000.0, (200, 100))
    n_sines = rng.choice([1, 3, 10, 50, 100], size=200)
    numerics = tp.Numerics()
    k = _interp.member_steps(omega, n_sines, numerics)
    sub = rng.permutation(200)[:37]
    np.testing.assert_array_equal(_interp.member_steps(omega[sub], n_sines[sub], numerics), k[sub])
    # unused columns of a ragged member do not count
    wide = omega.copy()
    cols = np.arange(100)[None, :] >= n_sines[:, None]
    wide[cols] = 5000.0
    np.testing.assert_array_equal(_interp.member_steps(wide, n_sines, numerics), k)
    assert np.all(k[n_sines == 1] == 0), "one term is cheaper summed than interpolated"
    assert np.all(k[n_sines == 100] >= 1)
    assert np.all(_interp.member_steps(omega, n_sines, tp.Numerics(method="direct")) == 0)
    assert np.all(_interp.member_steps(omega, n_sines, tp.Numerics(excitation_tol=0)) == 0)


@pytest.mark.parametrize("N,seed", [(10, 3), (100, 4)])
def test_interpolated_excitation_tracks_direct_sum_over_full_horizon(N, seed):
    # The excitation of the interpolated scheme (coarse recurrence resynchronised every
    # resync_every steps, then 12-point interpolation), over the full 1e5 steps at the default
    # dt, stays within 1e-9 * sum|a_i| of the direct sum, for omega up to 1000 rad/s.
    rng = np.random.default_rng(seed)
    omega = rng.uniform(1.0, 1000.0, (1, N))
    omega[0, 0] = 1000.0
    phi = rng.uniform(-np.pi, np.pi, (1, N))
    a = rng.uniform(0.1, 2.0, (1, N))
    numerics = tp.Numerics()
    # (at N = 10 the package sums f instead, being cheaper; the scheme's accuracy is tested here)
    k = int(_interp.steps_per_point([omega.max() * numerics.dt], numerics.excitation_tol)[0])
    assert k == 3, f"omega_max dt = 0.1 should give K = 3, got {k}"
    h, R = numerics.dt / 2, numerics.resync_every
    worst = 0.0
    for k_start in range(0, numerics.n_steps, R):
        f = interpolated_excitation(omega, phi, a, k, k_start, R, numerics.dt)[0]
        t = (2 * k_start + np.arange(2 * R + 1)) * h
        exact = np.array([excitation_direct(omega, phi, a, tt)[0] for tt in t])
        worst = max(worst, np.max(np.abs(f - exact)))
    rel = worst / a.sum()
    assert rel < 1e-9, f"N={N}: excitation error {rel:.2e} of sum|a_i| over 1e5 steps"
    assert rel < 2 * numerics.excitation_tol, f"N={N}: error {rel:.2e} exceeds the interpolation bound"


def test_excitation_tol_is_validated():
    with pytest.raises(ValueError, match="excitation_tol"):
        tp.Numerics(excitation_tol=-1e-10)
    with pytest.raises(ValueError, match="excitation_tol=0.01 is too loose"):
        tp.Numerics(excitation_tol=1e-2)
    with pytest.raises(ValueError, match="excitation_tol"):
        tp.Numerics(excitation_tol=float("nan"))
