r"""What the averaged (Kapitza) dynamics predicts for a finite horizon.

Every threshold the package measures is survival to a horizon T (``Numerics.horizon``) from
theta0.  Below a member's own threshold A_c,r the averaged equation of its slow part Theta still
grows, only slowly, and a member that needs longer than T to reach pi/2 "stands" although it is
unstable.  :func:`horizon_factor` says where that puts the measured threshold when the slow part
starts at rest.

With theta = Theta (1 + xi) and the micromotion xi(t) = sum_i (a_i / omega_i^2) sin(omega_i t +
phi_i), averaging theta'' + gamma theta' = (omega0^2 - f(t)) g(theta) over the fast drive leaves

.. math:: \ddot\Theta + \gamma\dot\Theta = \omega_0^2 \sin\Theta\,(1 - r^2\cos\Theta)
          \quad\text{(nonlinear)}, \qquad
          \ddot\Theta + \gamma\dot\Theta = \omega_0^2 (1 - r^2)\,\Theta \quad\text{(linear)},

with r = A / A_c,r and A_c,r = sqrt(2 omega0^2 / sum_i c_i^2 omega_i^-2) (a_i = A c_i): the
fast part -a_i sin(omega_i t + phi_i) g(Theta) of the force moves Theta by
xi_i = (a_i / omega_i^2) sin(omega_i t + phi_i) g(Theta), and its average over a period adds
-a_i^2 g g' / (2 omega_i^2) to the slow force.
"""

from __future__ import annotations

import math

import numpy as np

from ._validation import as_finite_array, check_choice, check_damping

__all__ = ["averaged_stands", "horizon_factor", "slow_start"]

_MODELS = ("linear", "nonlinear")  # as Numerics' (``_config`` is above this module)


def _linear_log_growth(kappa_sq: float, damping: float, horizon: float) -> float:
    r"""log(Theta(T) / theta0) of the linear averaged equation from (theta0, 0), kappa^2 > 0:
    Theta = theta0 (lambda_+ e^{lambda_- t} - lambda_- e^{lambda_+ t}) / (lambda_+ - lambda_-),
    lambda_pm = (-gamma pm sqrt(gamma^2 + 4 kappa^2)) / 2, written so that nothing overflows or
    cancels (lambda_+ = 2 kappa^2 / (gamma + sqrt(gamma^2 + 4 kappa^2)))."""
    # sqrt(gamma^2 + 4 kappa^2) scaled by the larger term, not math.hypot: with Taichi's CPU
    # runtime in the process, subnormals flush to zero and hypot(9e307, 2) is NaN
    twice_kappa = 2.0 * math.sqrt(kappa_sq)
    scale = max(damping, twice_kappa)
    disc = scale * math.sqrt((damping / scale) ** 2 + (twice_kappa / scale) ** 2)
    half = 0.5 * damping + 0.5 * disc  # (gamma + disc) / 2 without overflow
    up, down = kappa_sq / half, -half
    return up * horizon + math.log(-down + up * math.exp(-disc * horizon)) - math.log(disc)


def _nonlinear_fall_time(r_sq: float, theta0: float) -> float:
    r"""Time the undamped nonlinear averaged equation takes from (theta0, 0) to pi/2, in units of
    1 / omega0; inf where it never gets there.  With Theta = theta0 + u^2 the energy integral gives

    .. math:: T = \int_0^{\sqrt{\pi/2 - \theta_0}} \frac{2u\,du}{\sqrt{2E}}, \quad
              E = 2\sin(\theta_0 + u^2/2)\sin(u^2/2)
                  - \tfrac{r^2}{2}\sin(u^2)\sin(2\theta_0 + u^2),

    (cos theta0 - cos Theta and sin^2 Theta - sin^2 theta0 as products, so that nothing cancels
    near theta0), whose integrand is smooth at u = 0.  Close to no fall at all (r^2 cos theta0 near
    1, far from any horizon's root) the quadrature only has to say "longer than T", and its
    subdivision warning is not passed on."""
    import warnings

    from scipy.integrate import IntegrationWarning, quad

    if 1.0 - r_sq * math.cos(theta0) <= 0.0:
        return math.inf  # the averaged force points back at theta0: no fall

    def integrand(u):
        s = u * u
        energy = (2.0 * math.sin(theta0 + 0.5 * s) * math.sin(0.5 * s)
                  - 0.5 * r_sq * math.sin(s) * math.sin(2.0 * theta0 + s))
        return 2.0 * u / math.sqrt(2.0 * energy) if energy > 0.0 else math.inf

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IntegrationWarning)
        value, _ = quad(integrand, 0.0, math.sqrt(0.5 * math.pi - theta0), epsabs=0.0, epsrel=1e-12, limit=200)
    return value


def _nonlinear_damped_angle(r_sq: float, theta0: float, damping: float, horizon: float) -> float:
    """Theta(T) - pi/2 of the damped nonlinear averaged equation from (theta0, 0) (DOP853), time
    and ``damping`` in units of 1 / omega0 (omega0 = 1)."""
    from scipy.integrate import solve_ivp

    def rhs(_, y):
        return [y[1], math.sin(y[0]) * (1.0 - r_sq * math.cos(y[0])) - damping * y[1]]

    def beyond(_, y):  # far past pi/2 the sign at T is known: stop there
        return y[0] - 3.0

    beyond.terminal = True
    sol = solve_ivp(rhs, (0.0, horizon), [theta0, 0.0], method="DOP853", rtol=1e-11, atol=1e-14, events=beyond)
    return sol.y[0, -1] - 0.5 * math.pi


#: Largest omega0 T and gamma / omega0 of the nonlinear model with friction, whose threshold
#: comes from integrating the averaged equation (its cost grows with both).
MAX_NONLINEAR_DAMPED = (1e3, 10.0)


def _factor(omega0_sq: float, horizon: float, theta0: float, damping: float, model: str) -> float:
    """:func:`horizon_factor` of one set of scalars, in the time unit 1 / omega0."""
    from scipy.optimize import brentq

    omega0 = math.sqrt(omega0_sq)
    tau, friction = omega0 * horizon, damping / omega0  # the horizon and gamma in units of 1 / omega0
    bound = math.log(0.5 * math.pi / theta0)  # log(pi/2 / theta0)
    if model == "linear":
        if damping == 0.0:
            rate = math.acosh(0.5 * math.pi / theta0) / tau  # kappa / omega0 with theta0 cosh(kappa T) = pi/2
            return math.sqrt(1.0 - rate * rate) if rate < 1.0 else math.nan
        if _linear_log_growth(1.0, friction, tau) < bound:
            return math.nan  # even undriven it stands to the horizon
        if _linear_log_growth(1e-300, friction, tau) >= bound:
            return 1.0  # a horizon so long that any growth at all reaches pi/2 by it
        kappa_sq = brentq(lambda k: _linear_log_growth(k, friction, tau) - bound, 1e-300, 1.0, xtol=1e-16,
                          rtol=4 * np.finfo(float).eps, maxiter=500)
        return math.sqrt(max(0.0, 1.0 - kappa_sq))
    r_top_sq = 1.0 / math.cos(theta0)  # beyond it the averaged force points back: no fall
    top = r_top_sq * (1 - 1e-15)
    if damping == 0.0:
        def late(q):
            return _nonlinear_fall_time(q, theta0) - tau
    else:
        if tau > MAX_NONLINEAR_DAMPED[0] or friction > MAX_NONLINEAR_DAMPED[1]:
            raise ValueError(f"horizon_factor of the nonlinear model with friction needs omega0 horizon <= "
                             f"{MAX_NONLINEAR_DAMPED[0]:g} and damping / omega0 <= {MAX_NONLINEAR_DAMPED[1]:g}, got "
                             f"{tau:.3g} and {friction:.3g}; use model='linear' there (the two agree for small theta)")

        def late(q):
            return -_nonlinear_damped_angle(q, theta0, friction, tau)
    if late(0.0) > 0.0:
        return math.nan  # even undriven it stands to the horizon
    if late(top) < 0.0:
        return math.sqrt(r_top_sq)  # it falls by the horizon wherever the averaged force lets it
    return math.sqrt(brentq(late, 0.0, top, xtol=1e-14, rtol=4 * np.finfo(float).eps, maxiter=500))


def horizon_factor(*, omega0_sq, horizon=10.0, theta0=math.pi / 180, damping=0.0, model="linear"):
    r"""The threshold a finite horizon shows, A / A_c,r, for a member whose slow part starts at rest.

    A member stands to the horizon T if its slow part Theta (see the module) has not reached pi/2
    by T.  From (Theta, Theta') = (theta0, 0) that is so for every A above r* A_c,r, where r* < 1
    is the horizon factor (below 1 for the linear model; the nonlinear one falls beyond A_c,r
    too, up to 1 / sqrt(cos theta0)): the averaged dynamics' finite-horizon threshold of every
    member, its own A_c,r aside.  For the linear model without friction it is in closed form: the slow part
    is theta0 cosh(kappa t) with kappa^2 = omega0^2 (1 - r^2), which reaches pi/2 at T when

    .. math:: r^* = \sqrt{1 - \left(\frac{\operatorname{acosh}(\pi / 2\theta_0)}{\omega_0 T}\right)^2}.

    At the paper's defaults (omega0^2 = g/l = 1/s^2 for l = g, T = 10 s, theta0 = 1 degree) that is
    0.855: the paper's and the package's A0 lie near 0.87 A_c, and the horizon puts most of that
    below A_c.  With friction (linear: kappa^2 from the exact solution of
    Theta'' + gamma Theta' = kappa^2 Theta, by root finding) or for the nonlinear model (the
    energy integral by quadrature; with friction, DOP853, for omega0 T <= 1e4 and
    gamma <= 10 omega0), r* is found numerically.

    Where even the undriven pendulum (A = 0) does not reach pi/2 within T, no amplitude separates
    standing from falling at that horizon: there is no finite-horizon threshold, and the result is
    NaN there.

    Parameters
    ----------
    omega0_sq : array_like
        omega0^2, 1/s^2 (> 0): g/l for the pendulum, 1 for the cosmological problem.
    horizon : array_like
        T in seconds (> 0), as ``Numerics.horizon`` (n_steps dt; default 10 s).
    theta0 : array_like
        The initial angle, rad, in (0, pi/2) (default 1 degree).
    damping : array_like
        The friction rate gamma >= 0, 1/s (default 0).
    model : {"linear", "nonlinear"}
        The restoring term theta or sin theta, as ``Numerics.model``.

    Returns
    -------
    float or ndarray
        r* = A / A_c,r in [0, 1] for the linear model (1 only for horizons so long that any
        growth reaches pi/2), up to 1 / sqrt(cos theta0) for the nonlinear one, broadcast over
        the inputs; NaN where there is no finite-horizon threshold.
    """
    check_choice("model", model, _MODELS)
    omega0_sq = as_finite_array("omega0_sq", omega0_sq)
    horizon = as_finite_array("horizon", horizon)
    theta0 = as_finite_array("theta0", theta0)
    damping = as_finite_array("damping", damping)
    if np.any(omega0_sq <= 0):
        raise ValueError("horizon_factor needs omega0_sq > 0 (an upright pendulum that falls without a drive)")
    if np.any(horizon <= 0):
        raise ValueError("horizon_factor needs horizon > 0 (seconds, as Numerics.horizon)")
    if np.any(theta0 <= 0) or np.any(theta0 >= 0.5 * math.pi):
        raise ValueError("horizon_factor needs 0 < theta0 < pi/2 (rad; the fall is at pi/2)")
    check_damping(damping)
    cells = np.broadcast(omega0_sq, horizon, theta0, damping)
    out = np.array([_factor(float(w), float(t), float(a), float(d), model) for w, t, a, d in cells],
                   dtype=float).reshape(cells.shape)
    return float(out) if out.ndim == 0 else out


def slow_start(theta0, dtheta0, amplitude, sin_sum, cos_sum, model="linear"):
    r"""The slow part's start (Theta(0), Theta'(0)) that theta0 and theta0' imply through a member's
    micromotion.

    With a_i = A c_i, theta = Theta + g(Theta) xi and xi(t) = sum_i (a_i / omega_i^2) sin(omega_i t
    + phi_i) (see the module), at t = 0

    .. math:: \theta_0 = \Theta_0 + g(\Theta_0)\,A S, \qquad
              \theta_0' = \Theta_0' (1 + g'(\Theta_0)\,A S) + g(\Theta_0)\,A U,

    with S = sum_i c_i sin(phi_i) / omega_i^2 (s^2) and U = sum_i c_i cos(phi_i) / omega_i (s):
    the drive's velocity at the start, A U g(Theta_0), is what tells one member's slow motion from
    another's (A U is of order one for the paper's members, A S a few 1e-3).  Theta_0 comes from
    Newton steps (exact for the linear model, g = Theta).

    Parameters
    ----------
    theta0, dtheta0 : array_like
        The initial angle (rad) and angular velocity (rad/s), as ``Numerics``.
    amplitude : array_like
        A, 1/s^2.
    sin_sum, cos_sum : array_like
        S (s^2) and U (s) of each member.
    model : {"linear", "nonlinear"}

    Returns
    -------
    theta, velocity : ndarray
        Theta(0) (rad) and Theta'(0) (rad/s), broadcast over the inputs.
    """
    check_choice("model", model, _MODELS)
    xi, rate = np.asarray(amplitude, float) * sin_sum, np.asarray(amplitude, float) * cos_sum
    theta0 = np.asarray(theta0, float)
    if model == "linear":
        theta = theta0 / (1.0 + xi)
        return theta, (dtheta0 - theta * rate) / (1.0 + xi)
    theta = theta0 - np.sin(theta0) * xi
    for _ in range(4):  # Newton on Theta + sin(Theta) xi = theta0, from a start good to xi^2
        theta = theta - (theta + np.sin(theta) * xi - theta0) / (1.0 + np.cos(theta) * xi)
    return theta, (dtheta0 - np.sin(theta) * rate) / (1.0 + np.cos(theta) * xi)


def averaged_stands(r_sq, theta, velocity, *, omega0_sq, horizon, damping=0.0, model="linear"):
    r"""Whether the averaged slow part from (Theta, Theta') stays below pi/2 up to the horizon.

    The slow equation of the module, Theta'' + gamma Theta' = omega0^2 G(Theta) with G = (1 - r^2)
    Theta (linear) or sin Theta (1 - r^2 cos Theta) (nonlinear), from (``theta``, ``velocity``)
    at t = 0; the member stands if abs(Theta(t)) < pi/2 for 0 <= t <= T.

    Linear model, in closed form: with k = omega0^2 (1 - r^2) and D = gamma^2 + 4k, Theta is
    C_1 e^{lambda_1 t} + C_2 e^{lambda_2 t}, lambda = (-gamma +- sqrt D)/2, for D > 0, and
    e^{-gamma t/2} (Theta_0 cos w t + (Theta_0' + gamma Theta_0 / 2) / w sin w t), w = sqrt(-D)/2,
    for D < 0; its largest abs(Theta) on [0, T] is at t = 0, at T, or at the first zero of Theta'
    (at most one for D >= 0; for D < 0 the later extrema are smaller, e^{-gamma pi / 2w} each).
    Nonlinear model: a start inside the well of the slow potential about 0 (r > 1) with less energy
    than its rim stands for good; the others by classic RK4 in steps of at most 0.05 / (omega0
    sqrt(1 + r^2) + gamma), the test at every step.

    Parameters
    ----------
    r_sq : array_like
        (A / A_c,r)^2 of each member.
    theta, velocity : array_like
        Theta(0) (rad) and Theta'(0) (rad/s), as :func:`slow_start` gives them.
    omega0_sq, horizon, damping, model
        omega0^2 (1/s^2, > 0), T (s), gamma (1/s) and the model, as :func:`horizon_factor`.

    Returns
    -------
    ndarray of bool
        Broadcast over the inputs.
    """
    check_choice("model", model, _MODELS)
    check_damping(np.asarray(damping, float))
    r_sq, theta, velocity, omega0_sq, horizon, damping = np.broadcast_arrays(
        *(np.asarray(x, float) for x in (r_sq, theta, velocity, omega0_sq, horizon, damping)))
    if model == "linear":
        return _linear_stands(r_sq, theta, velocity, omega0_sq, horizon, damping)
    return _nonlinear_stands(r_sq, theta, velocity, omega0_sq, horizon, damping)


def _linear_stands(r_sq, th0, v0, omega0_sq, horizon, damping):
    """:func:`averaged_stands` of the linear model, in closed form (arrays of one shape)."""
    k = omega0_sq * (1.0 - r_sq)
    disc = damping * damping + 4.0 * k
    with np.errstate(all="ignore"):
        # D > 0: two real exponents (exp clipped: beyond e^700 the member is far past pi/2)
        root = np.sqrt(np.abs(disc))
        l1, l2 = 0.5 * (-damping + root), 0.5 * (-damping - root)
        c1, c2 = (v0 - l2 * th0) / root, (l1 * th0 - v0) / root

        def real(t):
            return c1 * np.exp(np.minimum(l1 * t, 700.0)) + c2 * np.exp(np.minimum(l2 * t, 700.0))

        t_real = np.log(-c2 * l2 / (c1 * l1)) / root  # the zero of Theta', where there is one
        # D < 0: a damped oscillation; D = 0 by its own formula below
        w = 0.5 * root
        d = v0 + 0.5 * damping * th0
        phase = np.arctan2(d / w, th0)

        def oscillation(t):
            return np.exp(-0.5 * damping * t) * (th0 * np.cos(w * t) + d / w * np.sin(w * t))

        turn = -np.arctan(0.5 * damping / w)
        t_osc = (phase + turn + np.pi * np.ceil(-(phase + turn) / np.pi)) / w

        def critical(t):
            return (th0 + d * t) * np.exp(-0.5 * damping * t)

        t_crit = 2.0 * v0 / (damping * d)
        kinds = [disc > 0, disc < 0]
        at_end = np.select(kinds, [real(horizon), oscillation(horizon)], critical(horizon))
        t_turn = np.select(kinds, [t_real, t_osc], t_crit)
        inside = np.isfinite(t_turn) & (t_turn > 0.0) & (t_turn < horizon)
        t_turn = np.where(inside, t_turn, 0.0)
        at_turn = np.select(kinds, [real(t_turn), oscillation(t_turn)], critical(t_turn))
    largest = np.maximum(np.abs(th0), np.abs(at_end))
    largest = np.where(inside, np.maximum(largest, np.abs(at_turn)), largest)
    return largest < 0.5 * np.pi


#: The nonlinear averaged equation's RK4 step, times omega0 sqrt(1 + r^2) + gamma.
_RK4_STEP = 0.05


def _nonlinear_stands(r_sq, th, v, omega0_sq, horizon, damping):
    """:func:`averaged_stands` of the nonlinear model, by RK4 (arrays of one shape)."""
    shape = th.shape
    r_sq, th, v, omega0_sq, horizon, damping = (a.reshape(-1).copy()
                                                for a in (r_sq, th, v, omega0_sq, horizon, damping))
    rate = np.sqrt(omega0_sq * (1.0 + r_sq)) + damping
    n = np.maximum(1, np.ceil(horizon * rate / _RK4_STEP)).astype(np.int64)
    h = horizon / n
    stands = np.abs(th) < 0.5 * np.pi
    # r^2 > 1: the slow potential U = omega0^2 (cos Theta + r^2 sin^2 Theta / 2) has a well about 0
    # whose rim, cos Theta = 1 / r^2, lies inside pi/2; a start inside it below the rim's
    # U = omega0^2 (r^4 + 1) / (2 r^2) stays in it (friction only lowers the energy)
    with np.errstate(divide="ignore", invalid="ignore"):
        energy = 0.5 * v * v + omega0_sq * (np.cos(th) + 0.5 * r_sq * np.sin(th) ** 2)
        held = (r_sq > 1.0) & (np.abs(th) < np.arccos(1.0 / r_sq)) & (
            energy < omega0_sq * (r_sq * r_sq + 1.0) / (2.0 * r_sq))
    going = np.flatnonzero(stands & ~held)

    def force(x, y, w2, q, g):
        return w2 * np.sin(x) * (1.0 - q * np.cos(x)) - g * y

    step = 0
    while going.size:
        going = going[n[going] > step]
        x, y, dt, w2, q, g = th[going], v[going], h[going], omega0_sq[going], r_sq[going], damping[going]
        k1x, k1y = y, force(x, y, w2, q, g)
        k2x, k2y = y + 0.5 * dt * k1y, force(x + 0.5 * dt * k1x, y + 0.5 * dt * k1y, w2, q, g)
        k3x, k3y = y + 0.5 * dt * k2y, force(x + 0.5 * dt * k2x, y + 0.5 * dt * k2y, w2, q, g)
        k4x, k4y = y + dt * k3y, force(x + dt * k3x, y + dt * k3y, w2, q, g)
        th[going] = x + dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
        v[going] = y + dt / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
        fell = np.abs(th[going]) >= 0.5 * np.pi
        stands[going[fell]] = False
        going = going[~fell]
        step += 1
    return stands.reshape(shape)
