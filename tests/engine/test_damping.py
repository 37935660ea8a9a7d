"""Friction: theta'' + gamma theta' = (omega0^2 - f(t)) g(theta), through every kernel (both
layouts, both models, the recurrence and the direct method), against exact solutions: with f = 0
the damped inverted pendulum grows as exp(lambda t), lambda = (-gamma + sqrt(gamma^2 + 4
omega0^2)) / 2; with N = 1 (the damped Mathieu equation) the trajectory is scipy's, and the
kernels' map over one period has the equation's Floquet multipliers, on both sides of the
stability boundary |mu| = 1.  gamma = 0 is the undamped kernel, bit
for bit, whatever else a call holds."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import taichi_pend as tp
from taichi_pend._engine import integrate, prepare_members
from taichi_pend._engine._reference import simulate_reference

#: (layout, method): the kernels with friction
KERNELS = [("lanes", "recurrence"), ("member", "recurrence"), ("member", "direct")]


def _run(omega, phi, amp, w0, damping, numerics, layout):
    members = prepare_members(omega, phi, amp, w0, None, damping=damping)
    return integrate(members, numerics, layout=layout)


@pytest.mark.parametrize("layout, method", KERNELS)
@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_without_drive_the_growth_is_exact(layout, method, model):
    # theta(t) = theta0 (lambda_+ e^{lambda_- t} - lambda_- e^{lambda_+ t}) / (lambda_+ - lambda_-)
    # for theta'(0) = 0; theta0 = 1e-7 keeps sin(theta) = theta within 1e-13 relative
    w0, gamma = np.array([19.6, 19.6, 1.0, 4.0]), np.array([0.0, 0.7, 3.0, 25.0])
    numerics = tp.Numerics(n_steps=15000, theta0=1e-7, model=model, method=method)
    res = _run(np.full((4, 1), 300.0), np.zeros((4, 1)), 0.0, w0, gamma, numerics, layout)
    disc = np.sqrt(gamma**2 + 4 * w0)
    lp, lm = (-gamma + disc) / 2, (-gamma - disc) / 2
    t = 15000 * numerics.dt
    theta = 1e-7 * (lp * np.exp(lm * t) - lm * np.exp(lp * t)) / (lp - lm)
    dtheta = 1e-7 * lp * lm * (np.exp(lm * t) - np.exp(lp * t)) / (lp - lm)
    assert not res.fell.any()
    np.testing.assert_allclose(res.theta, theta, rtol=1e-9, err_msg="theta(t) is not the exact growth")
    np.testing.assert_allclose(res.dtheta, dtheta, rtol=1e-9)
    assert res.theta[1] < 0.7 * res.theta[0], "friction must slow the growth"


def test_without_drive_the_fall_comes_when_the_exact_solution_reaches_pi_over_2():
    w0, gamma = 19.6, np.array([0.0, 1.0, 8.0])
    numerics = tp.Numerics(n_steps=40000, theta0=np.radians(1.0))
    res = _run(np.full((3, 1), 300.0), np.zeros((3, 1)), 0.0, w0, gamma, numerics, "lanes")
    disc = np.sqrt(gamma**2 + 4 * w0)
    lp, lm = (-gamma + disc) / 2, (-gamma - disc) / 2
    t = np.arange(1, 40001) * numerics.dt
    theta = numerics.theta0 * (lp[:, None] * np.exp(lm[:, None] * t) - lm[:, None] * np.exp(lp[:, None] * t)) / (
        lp - lm)[:, None]
    expected = np.argmax(theta > np.pi / 2, axis=1) + 1
    np.testing.assert_array_equal(res.tau, expected)
    assert np.all(np.diff(res.tau) > 0), "more friction, a later fall"


def _mathieu(t_end, w0, gamma, a, omega, phi, theta0, model):
    g = (lambda th: th) if model == "linear" else np.sin

    def rhs(t, y):
        return [y[1], (w0 - a * np.sin(omega * t + phi)) * g(y[0]) - gamma * y[1]]

    sol = solve_ivp(rhs, (0.0, t_end), [theta0, 0.0], method="DOP853", rtol=1e-12, atol=1e-16)
    return sol.y[:, -1]


@pytest.mark.parametrize("layout, method", KERNELS)
@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_one_sine_follows_the_damped_mathieu_equation(layout, method, model):
    omega, phi = np.array([[310.0], [420.0], [555.0]]), np.array([[0.3], [-2.0], [1.1]])
    w0, gamma = np.array([1.0, 19.6, 5.0]), np.array([0.5, 4.0, 12.0])
    a = np.array([1.0, 0.8, 1.3]) * np.sqrt(2 * w0 * omega[:, 0] ** 2)  # about the Kapitza threshold
    numerics = tp.Numerics(n_steps=5000, theta0=0.05, model=model, method=method)
    res = _run(omega, phi, a, w0, gamma, numerics, layout)
    for m in range(3):
        exact = _mathieu(0.5, w0[m], gamma[m], a[m], omega[m, 0], phi[m, 0], 0.05, model)
        np.testing.assert_allclose([res.theta[m], res.dtheta[m]], exact, rtol=2e-6, atol=1e-9,
                                   err_msg=f"member {m}: not the damped Mathieu trajectory")
    fallen, theta, _ = simulate_reference(omega, phi, a, w0, numerics, damping=gamma)
    np.testing.assert_allclose(res.theta, theta, rtol=1e-9)


#: one sine whose period is 200 steps of dt = 1e-4 s, so that a period is a whole number of steps
PERIOD_STEPS = 200
OMEGA = 2 * np.pi / (PERIOD_STEPS * 1e-4)


def _multipliers(w0, gamma, a):
    """The Floquet multipliers of theta'' + gamma theta' = (w0 - a sin(OMEGA t)) theta: the
    eigenvalues of the map over one period (scipy, rtol 1e-12)."""
    period = 2 * np.pi / OMEGA
    cols = [solve_ivp(lambda t, y: [y[1], (w0 - a * np.sin(OMEGA * t)) * y[0] - gamma * y[1]], (0, period), y0,
                      method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1] for y0 in ([1.0, 0.0], [0.0, 1.0])]
    return np.linalg.eigvals(np.array(cols).T)


def _boundary(w0, gamma):
    """The amplitude above which the upright state is stable: the largest |multiplier| reaches 1
    (without friction the stable multipliers lie on the unit circle: 1 + 1e-9 counts as 1)."""
    lo, hi = 0.5 * np.sqrt(2 * w0) * OMEGA, 1.5 * np.sqrt(2 * w0) * OMEGA
    unstable = lambda a: np.abs(_multipliers(w0, gamma, a)).max() > 1 + 1e-9  # noqa: E731
    assert unstable(lo) and not unstable(hi)
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if unstable(mid) else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("layout", ["lanes", "member"])
@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_the_kernels_floquet_multipliers_and_stability_boundary(layout, model):
    # the kernel's map over one period, from two initial states (a tiny theta0: no fall, the
    # nonlinear model linear to 1e-13), has the multipliers of the damped Mathieu equation, on
    # both sides of its stability boundary, which friction moves
    w0 = 9.8 / 2.0
    for gamma in (0.0, 3.0, 30.0):
        a_b = _boundary(w0, gamma)
        amps = a_b * np.array([0.9, 0.97, 1.03, 1.5])
        cols = []
        for theta0, dtheta0 in ((1e-7, 0.0), (0.0, 1e-7)):
            numerics = tp.Numerics(n_steps=PERIOD_STEPS, theta0=theta0, dtheta0=dtheta0, model=model)
            res = _run(np.full((4, 1), OMEGA), np.zeros((4, 1)), amps, w0, gamma, numerics, layout)
            cols.append(np.stack([res.theta, res.dtheta], axis=1) / 1e-7)  # (4, 2)
        for k, a in enumerate(amps):
            kernel = np.sort_complex(np.linalg.eigvals(np.stack([cols[0][k], cols[1][k]], axis=1)))
            exact = np.sort_complex(_multipliers(w0, gamma, a))
            np.testing.assert_allclose(kernel, exact, rtol=1e-5, atol=1e-7,
                                       err_msg=f"gamma={gamma}, A/A_b={a / a_b:.2f}: multipliers")
            stable = np.abs(kernel).max() <= 1 + 1e-7
            assert stable == (a > a_b), f"gamma={gamma}, A/A_b={a / a_b:.2f}: kernel stable={stable}"


def test_friction_raises_the_one_sine_boundary_by_half_gamma_over_omega_squared():
    # the averaged potential does not see gamma; the boundary moves at second order in gamma/omega
    w0 = 9.8 / 2.0
    kapitza = np.sqrt(2 * w0) * OMEGA
    undamped = _boundary(w0, 0.0) / kapitza - 1
    assert abs(undamped) < 1e-4
    for gamma in (3.0, 30.0):
        shift = _boundary(w0, gamma) / kapitza - 1 - undamped
        expected = 0.5 * (gamma / OMEGA) ** 2
        assert abs(shift - expected) < 0.05 * expected, f"gamma={gamma}: shift {shift:.3g}, not {expected:.3g}"


def test_an_undamped_member_is_the_undamped_kernels_whatever_runs_beside_it():
    rng = np.random.default_rng(2)
    omega, phi = rng.uniform(300, 600, (40, 10)), rng.uniform(-np.pi, np.pi, (40, 10))
    a = rng.uniform(0.6, 1.4, 40) * tp.critical_amplitude(omega_min=300, omega_max=600, n_sines=10, length=0.5)
    numerics = tp.Numerics(n_steps=6000, theta0=0.3)
    w0 = 9.8 / 0.05
    a = a * np.sqrt(10.0)  # A_c at l = 0.05 m
    for layout in ("lanes", "member"):
        alone = _run(omega, phi, a, w0, 0.0, numerics, layout)
        mixed = _run(omega, phi, a, w0, np.where(np.arange(40) % 2, 2.0, 0.0), numerics, layout)
        even = np.arange(40) % 2 == 0
        np.testing.assert_array_equal(mixed.tau[even], alone.tau[even])
        np.testing.assert_array_equal(mixed.theta[even], alone.theta[even])
        assert 0.2 < alone.fell.mean() < 0.9, "uninformative"


def test_a_scan_over_damping():
    cfg = dict(omega_min=300.0, omega_max=600.0, n_sines=10, length=0.5, amplitude_ratio=[0.9, 1.3], n_runs=40,
               seed=1, n_steps=6000, theta0=0.3, keep_tau=True)
    ds = tp.scan(**cfg, damping=[0.0, 2.0, 20.0])
    plain = tp.scan(**cfg)
    assert ds.p.dims == ("damping", "amplitude_ratio") and ds.damping.attrs.get("units") == "1/s"
    np.testing.assert_array_equal(ds.tau.sel(damping=0.0).values, plain.tau.values)
    from taichi_pend._scan._survival import scan_fingerprint

    assert scan_fingerprint(**cfg, damping=0.0) == scan_fingerprint(**cfg)
    assert scan_fingerprint(**cfg, damping=0.5) != scan_fingerprint(**cfg)
    assert float(ds.damping.values[-1]) == 20.0 and "damping" in ds.coords
    with pytest.raises(ValueError, match="damping must be >= 0"):
        tp.scan(**cfg, damping=-1.0)
    with pytest.raises(ValueError, match="damping=.*too coarse|too coarse for damping"):
        tp.scan(**cfg, damping=1e5)


def test_rows_of_one_excitation_with_and_without_friction():
    # pendulums sharing an excitation, damped and not: the member layout's rows never mix the
    # two kernels, and both layouts fall at the reference's steps
    rng = np.random.default_rng(5)
    omega = np.repeat(rng.uniform(300, 600, (6, 10)), 6, axis=0)
    phi = np.repeat(rng.uniform(-np.pi, np.pi, (6, 10)), 6, axis=0)
    a_c = tp.critical_amplitude(omega_min=300, omega_max=600, n_sines=10, length=0.05)
    a = np.tile(np.linspace(0.6, 1.4, 6), 6) * a_c
    gamma = np.tile([0.0, 2.0, 0.0, 5.0, 0.0, 0.5], 6)
    numerics = tp.Numerics(n_steps=4000, theta0=0.3)
    fallen, theta, _ = simulate_reference(omega, phi, a, 196.0, numerics, damping=gamma)
    expected = np.where(fallen > 0, fallen, 4000)
    assert 0.2 < np.mean(fallen > 0) < 0.9, "uninformative"
    for layout in ("lanes", "member"):
        res = _run(omega, phi, a, 196.0, gamma, numerics, layout)
        np.testing.assert_array_equal(res.tau, expected, err_msg=layout)
        np.testing.assert_allclose(res.theta, theta, rtol=1e-9, atol=1e-12, err_msg=layout)
