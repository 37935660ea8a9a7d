"""The kernels against independent float64 integrations, member by member: the direct method
and a plain NumPy RK4 that sums the sines of f at every stage.

Which members interpolate f is forced (``force_interpolation``), so the tests say the same
whatever the tuned cost constants of ``_engine._interp`` decide.
"""

import numpy as np
import pytest
from helpers import band, force_interpolation

import taichi_pend as tp
from taichi_pend._engine import integrate, prepare_members
from taichi_pend._engine._interp import member_steps


def rk4_exact_f(omega, phi, amp, omega0_sq, *, dt, n_steps, theta0, block=40):
    """Plain float64 RK4 of theta'' = (omega0^2 - f(t)) theta with the exact
    f(t) = sum_i a_i sin(omega_i t + phi_i), summed directly at every stage time.

    Arrays: omega, phi (M, N) (every column used), amp and omega0_sq (M,).  Returns tau (the
    1-based step after which cos(theta) < 0 first, else n_steps), fell and the final (or at
    the fall) theta, each (M,).
    """
    M = omega.shape[0]
    h = dt / 2
    theta = np.full(M, float(theta0))
    dtheta = np.zeros(M)
    tau = np.full(M, n_steps)
    fell = np.zeros(M, dtype=bool)
    for start in range(0, n_steps, block):
        idx = np.flatnonzero(~fell)
        if idx.size == 0:
            break
        nb = min(block, n_steps - start)
        t = (2 * start + np.arange(2 * nb + 1)) * h  # the stage times of nb steps
        f = np.einsum("mnt,m->mt", np.sin(omega[idx, :, None] * t + phi[idx, :, None]), amp[idx])
        w0, th, p = omega0_sq[idx], theta[idx], dtheta[idx]
        alive = np.ones(idx.size, dtype=bool)
        for j in range(nb):
            f0, f1, f2 = f[:, 2 * j], f[:, 2 * j + 1], f[:, 2 * j + 2]
            k1t, k1p = p, (w0 - f0) * th
            k2t, k2p = p + h * k1p, (w0 - f1) * (th + h * k1t)
            k3t, k3p = p + h * k2p, (w0 - f1) * (th + h * k2t)
            k4t, k4p = p + dt * k3p, (w0 - f2) * (th + dt * k3t)
            th = np.where(alive, th + dt / 6 * (k1t + 2 * k2t + 2 * k3t + k4t), th)
            p = np.where(alive, p + dt / 6 * (k1p + 2 * k2p + 2 * k3p + k4p), p)
            now = alive & (np.cos(th) < 0)
            tau[idx[now]] = start + j + 1
            alive &= ~now
        theta[idx], dtheta[idx] = th, p
        fell[idx] = ~alive
    return tau, fell, theta


def paper_ensemble(seed, M, N):
    """Fig. 1's band omega in [300, 600] rad/s, l = g (omega0^2 = 1), amplitudes 0.7-1.3 A_c."""
    rng = np.random.default_rng(seed)
    omega = rng.uniform(300.0, 600.0, (M, N))
    phi = rng.uniform(-np.pi, np.pi, (M, N))
    a_c = tp.critical_amplitude(omega_min=300, omega_max=600, n_sines=N, length=9.8)
    return omega, phi, rng.uniform(0.7, 1.3, M) * a_c, np.ones(M)


def kernels_against_exact_rk4(monkeypatch, seed, M, N, min_same):
    """The lanes kernel (f interpolated, and summed) and the member layout over the default
    1e5 steps of dt = 1e-4 from theta0 = 1 degree, against :func:`rk4_exact_f`."""
    omega, phi, amp, w0 = paper_ensemble(seed, M, N)
    numerics = tp.Numerics()
    assert numerics.n_steps == 100_000 and numerics.dt == 1e-4 and numerics.theta0 == pytest.approx(np.pi / 180)
    tau, fell, theta = rk4_exact_f(omega, phi, amp, w0, dt=numerics.dt, n_steps=numerics.n_steps,
                                   theta0=numerics.theta0)
    assert 0.05 < fell.mean() < 0.95, f"uninformative: fell {fell.mean()}"
    members = prepare_members(omega, phi, amp, w0)
    for name, use, layout in [("interpolated", True, "lanes"), ("summed", False, "lanes"),
                              ("member layout", False, "member"), ("member interpolated", True, "member")]:
        force_interpolation(monkeypatch, use)
        k = member_steps(omega, members.n_sines, numerics)
        assert np.all((k > 0) == use), f"{name}: K {np.unique(k)}"
        res = integrate(members, numerics, layout=layout)
        same = np.mean(res.tau == tau)
        assert same >= min_same, f"{name}: only {same:.4f} of survival times equal plain RK4's (M={M}, N={N})"
        ok = res.tau == tau
        np.testing.assert_allclose(res.theta[ok], theta[ok], rtol=1e-7, atol=1e-12,
                                   err_msg=f"{name}: final theta differs from plain RK4's")


def test_kernels_match_plain_rk4_over_the_full_horizon(monkeypatch):
    kernels_against_exact_rk4(monkeypatch, 1, M=16, N=20, min_same=1.0)


@pytest.mark.slow
def test_kernels_match_plain_rk4_over_the_full_horizon_large(monkeypatch):
    kernels_against_exact_rk4(monkeypatch, 2, M=1000, N=100, min_same=0.999)


def _agreement(seed, N, M, n_steps, *, interpolate, w0=9.8, theta0=np.pi / 180, wmax=1000.0):
    rng = np.random.default_rng(seed)
    omega = rng.uniform(50.0, wmax, (M, N))
    phi = rng.uniform(-np.pi, np.pi, (M, N))
    a_c = np.sqrt(2 * w0 * 50.0 * wmax / N)
    amp = rng.uniform(0.3, 1.5, M) * a_c
    members = prepare_members(omega, phi, amp, np.full(M, w0))
    numerics = tp.Numerics(n_steps=n_steps, theta0=theta0)
    k = member_steps(omega, members.n_sines, numerics)
    # K = 3 at omega_max dt = 0.1 wherever interpolation is forced
    assert np.all((k > 0) == interpolate), f"N={N}: unexpected K {np.unique(k)}"
    fast = integrate(members, numerics)
    direct = integrate(members, tp.Numerics(n_steps=n_steps, theta0=theta0, method="direct"))
    return np.mean(fast.tau == direct.tau), fast, direct


@pytest.mark.parametrize("interpolate", [True, False], ids=["interpolated", "summed"])
@pytest.mark.parametrize("N", [1, 10, 30, 100])
def test_fast_path_matches_direct_sum(monkeypatch, N, interpolate):
    # omega0^2 = 200 and theta0 = 0.3 make a good share fall within 3000 steps
    force_interpolation(monkeypatch, interpolate)
    same, fast, _ = _agreement(N, N, M=96, n_steps=3000, w0=200.0, theta0=0.3, interpolate=interpolate)
    assert 0.05 < np.mean(fast.fell) < 0.95, f"N={N}: uninformative, fell {fast.fell.mean()}"
    assert same >= 0.999, f"N={N}: only {same:.4f} of survival times equal the direct method's"


@pytest.mark.slow
@pytest.mark.parametrize("interpolate", [True, False], ids=["interpolated", "summed"])
@pytest.mark.parametrize("N,M,n_steps", [(1, 2000, 100_000), (10, 2000, 100_000), (100, 1000, 20_000)])
def test_fast_path_matches_direct_sum_large(monkeypatch, N, M, n_steps, interpolate):
    force_interpolation(monkeypatch, interpolate)
    same, fast, _ = _agreement(100 + N, N, M=M, n_steps=n_steps, interpolate=interpolate)
    assert 0.05 < np.mean(fast.fell) < 0.95, f"N={N}: uninformative, fell {fast.fell.mean()}"
    assert same >= 0.999, f"N={N}, M={M}: only {same:.4f} of survival times equal the direct method's"


@pytest.mark.parametrize("interpolate", [True, False], ids=["interpolated", "summed"])
def test_float32_agrees_statistically_with_float64(monkeypatch, interpolate):
    # float32 state (phases still formed in float64, resync every 50 steps): the survival
    # probability stays within a 4-sigma band of float64's and most members share their fate,
    # with f summed at every half step or interpolated (K = 8 at omega_max dt = 0.04).
    force_interpolation(monkeypatch, interpolate)
    rng = np.random.default_rng(21)
    M, N = 400, 30
    omega = rng.uniform(100.0, 400.0, (M, N))
    phi = rng.uniform(-np.pi, np.pi, (M, N))
    a_c = np.sqrt(2 * 200.0 * 100.0 * 400.0 / N)
    members = prepare_members(omega, phi, a_c, np.full(M, 200.0))
    kw = dict(n_steps=3000, theta0=0.3)
    f64 = integrate(members, tp.Numerics(**kw))
    f32_numerics = tp.Numerics(precision="float32", **kw)
    k = member_steps(omega, members.n_sines, f32_numerics)
    assert np.all((k > 0) == interpolate), f"unexpected K {np.unique(k)}"
    f32 = integrate(members, f32_numerics)
    p64, p32 = 1 - f64.fell.mean(), 1 - f32.fell.mean()
    assert 0.1 < p64 < 0.9, f"uninformative case p={p64}"
    tol = band(p64, p32, M, M)
    assert abs(p32 - p64) <= tol, f"float32 p={p32:.3f} vs float64 p={p64:.3f}, band +-{tol:.3f}"
    same = np.mean(f32.fell == f64.fell)
    assert same >= 0.95, f"only {same:.3f} of members have the same fate in float32"
