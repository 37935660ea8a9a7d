"""RK4 against exact and high-accuracy solutions."""

import numpy as np
from scipy.integrate import solve_ivp

import taichi_pend as tp


def test_rk4_order_against_cosh():
    # f = 0: theta'' = omega0^2 theta, theta = theta0 cosh(omega0 t).  Global error ~ dt^4.
    w0, T, theta0 = 4.0, 2.0, 0.01
    dts = np.array([0.1, 0.05, 0.025, 0.0125])
    errors = []
    for dt in dts:
        n = int(round(T / dt))
        res = tp.simulate(np.ones((1, 1)), np.zeros((1, 1)), 0.0, w0, dt=dt, n_steps=n,
                          theta0=theta0, return_state=True)
        assert not res.fell[0]
        exact = theta0 * np.cosh(np.sqrt(w0) * T)
        errors.append(abs(res.theta[0] - exact) / exact)
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert abs(slope - 4.0) < 0.3, f"RK4 error slope {slope:.3f} (errors {errors}), expected 4 +- 0.3"


def test_driven_case_against_dop853():
    rng = np.random.default_rng(7)
    N, w0 = 3, 9.8 / 2.0
    omega = rng.uniform(100, 300, (1, N))
    phi = rng.uniform(-np.pi, np.pi, (1, N))
    A = 1.5 * tp.critical_amplitude(omega_min=100, omega_max=300, n_sines=N, length=2.0)
    dt, n = 1e-4, 5000

    def rhs(t, y):
        f = A * np.sum(np.sin(omega[0] * t + phi[0]))
        return [y[1], (w0 - f) * y[0]]

    sol = solve_ivp(rhs, (0.0, n * dt), [np.pi / 180, 0.0], method="DOP853", rtol=1e-11, atol=1e-14)
    for method in ("recurrence", "direct"):
        res = tp.simulate(omega, phi, A, w0, dt=dt, n_steps=n, method=method, return_state=True)
        assert not res.fell[0]
        rel = abs(res.theta[0] - sol.y[0, -1]) / abs(sol.y[0, -1])
        assert rel < 1e-6, f"{method}: theta(T)={res.theta[0]!r} vs DOP853 {sol.y[0, -1]!r}, rel {rel:.2e}"
        rel_v = abs(res.dtheta[0] - sol.y[1, -1]) / np.max(np.abs(sol.y[1]))
        assert rel_v < 1e-5, f"{method}: dtheta(T) rel error {rel_v:.2e}"


def test_unforced_fall_time_is_analytic():
    # theta0 cosh(omega0 t) reaches pi/2 at t* = arccosh(pi / (2 theta0)) / omega0.
    w0, dt = 1.0, 1e-4
    t_star = np.arccosh((np.pi / 2) / (np.pi / 180)) / np.sqrt(w0)
    tau = tp.simulate(np.ones((1, 1)), np.zeros((1, 1)), 0.0, w0, dt=dt, n_steps=100_000)
    assert abs(tau[0] - np.ceil(t_star / dt)) <= 1, f"tau={tau[0]}, analytic {t_star / dt:.1f} steps"
