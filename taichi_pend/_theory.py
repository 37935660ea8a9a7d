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

__all__ = ["horizon_factor"]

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
