r"""Stability without a horizon: each member's largest Lyapunov exponent and rotation number,
from an exponent run of the kernels (:func:`lyapunov`).

The upright position's stability is that of the linearised equation, for either model,

.. math:: \ddot\theta + \gamma \dot\theta = \bigl(\omega_0^2 - f(t)\bigr)\,\theta .

An exponent run integrates it with the recurrence's linear RK4 step (both layouts, float32 or
float64), tests no fall, renormalises the state by powers of two (exactly: the run's bits are
those of the run without it, scaled; ``_tifuncs.RESCALE_BITS``) and counts and dates theta's
zero crossings.  From its end state y_T = (theta, theta'), in the norm
norm(y)^2 = theta^2 + theta'^2 / omega0^2, after T = n_steps dt:

* the finite-run exponent lambda_T = ln(norm(y_T) / norm(y_0)) / T (1/s), which tends to the largest
  Lyapunov exponent lambda as T grows.  A bounded member's lambda_T is of the order of
  ln(max norm(y) / min norm(y) over its orbit) / T; an undamped member has lambda >= 0, a damped one
  lambda >= -gamma / 2, with equality where the motion is a damped oscillation (theta =
  e^(-gamma t / 2) u with u bounded);
* the rotation number Omega (rad/s): every crossing of theta = 0 runs the same way round the
  (theta, theta') plane (theta' != 0 there), so the state turns by pi between consecutive
  crossings.  Omega = pi (n - 1) / (t_last - t_first) from the first and latest of n >= 2
  crossings, each dated by linear interpolation within its step.  For a slow motion of period
  2 pi / Omega the error is that of the two crossing times, far below a step, over a span of at
  least (n - 1) pi / Omega: a count of crossings alone, pi n / T, resolves Omega only to pi / T
  (0.31 rad/s over 10 s).  NaN where fewer than two crossings fall within the run (Omega below
  about pi / T, or an unstable member).
* the late exponent lambda_late (1/s), of the slow part over the run's second half, from a
  second run to T/2 (its steps are the first half's, bit for bit).  At either end the slow
  state is the run's state less the micromotion xi = sum_i (a_i / omega_i^2) sin(omega_i t +
  phi_i): Theta = theta / (1 + xi), Theta' = (theta' - Theta xi') / (1 + xi), measured in the
  norm Q = (Theta' + gamma Theta / 2)^2 + s^2 Theta^2 with s^2 = abs(kappa^2 + gamma^2 / 4),
  kappa^2 = omega0^2 - sum_i a_i^2 / (2 omega_i^2): u = exp(gamma t / 2) Theta obeys u'' =
  (kappa^2 + gamma^2 / 4) u, so where the averaged equation's slow motion is a damped
  oscillation Q shrinks exactly as exp(-gamma t).  lambda_late = ln(norm(T) / norm(T/2)) / (T/2),
  norm = sqrt(Q).  Where it is not (kappa^2 + gamma^2 / 4 > 0: an overdamped or growing slow
  motion) the first half lets the start's part along the other direction die away: the two
  exponents differ by 2 s, so lambda_late is within about exp(-2 s T / 2) / (T / 2) of lambda,
  where lambda_T is off by the start's logarithm over T; at the threshold kappa^2 = 0, 2 s =
  gamma.  A damped member's sign of lambda_late (``decays``) thus settles within runs of a few
  1/gamma; undamped, a bounded member's lambda_late is of either sign.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .._config import PENDULUM_AXES, Numerics, keyword_signature, route_keywords
from .._physics import inverse_square_sum, micromotion_sums
from ._driver import integrate
from ._members import MemberResult, Members, pendulum_keywords, prepare_members

__all__ = ["Exponents", "check_exponent_axes", "check_late_steps", "exponent_run", "exponents_of",
           "exponent_tolerance", "lyapunov"]


def exponent_tolerance(omega0_sq, horizon: float):
    r"""The exponent below which a finite run of T = ``horizon`` seconds counts a member as
    stable: (1 + ln(1 + omega0 T)) / T in 1/s (omega0 = sqrt(abs(omega0_sq)), 1/s).

    A bounded member's lambda_T is ln(norm(y_T) / norm(y_0)) / T: its orbit's spread of norms over T,
    of order one, and ln(omega0 T) at most for a slow motion of frequency Omega ~ 1/T (it moves
    as Theta_0' t ~ omega0 Theta_0 t over the run).  An unstable member with exponent kappa
    passes the bar once kappa T is a few units above its own start's logarithm: the tolerance
    shrinks like (ln T) / T, and the threshold it gives approaches the member's stability
    boundary as (1/(omega0 T))^2 in A (the averaged exponent kappa = omega0 sqrt(1 - (A /
    A_c,r)^2) vanishes like a square root there)."""
    omega0 = np.sqrt(np.abs(np.asarray(omega0_sq, float)))
    return (1.0 + np.log1p(omega0 * horizon)) / horizon


@dataclasses.dataclass(frozen=True)
class Exponents:
    """Each member's exponents from one run (see the module documentation).

    Attributes
    ----------
    lyapunov : ndarray, shape (M,)
        The finite-run exponent lambda_T = ln(norm(y_T) / norm(y_0)) / T, 1/s.
    rotation : ndarray, shape (M,)
        The rotation number Omega, rad/s; NaN with fewer than two crossings.
    crossings : ndarray of int, shape (M,)
        Zero crossings of theta within the run.
    horizon : float
        The run's length T = n_steps dt, s.
    tolerance : ndarray, shape (M,)
        :func:`exponent_tolerance` of each member, 1/s.
    late : ndarray, shape (M,), or None
        The late exponent lambda_late over the run's second half, 1/s, where the run was asked
        for it (``late=True``); else None.
    """

    lyapunov: np.ndarray
    rotation: np.ndarray
    crossings: np.ndarray
    horizon: float
    tolerance: np.ndarray
    late: np.ndarray | None = None

    @property
    def stable(self) -> np.ndarray:
        """Whether each member's lambda_T lies below its tolerance: its upright position is
        stable (bounded or decaying) as far as a run of this length tells."""
        return self.lyapunov <= self.tolerance

    @property
    def decays(self) -> np.ndarray:
        """Whether each member's state shrinks over the run's second half (lambda_late < 0):
        a damped member's upright position is stable, without a tolerance."""
        if self.late is None:
            raise ValueError("decays: this run has no late exponent; ask for it with late=True")
        return self.late < 0


def exponents_of(result: MemberResult, members: Members, numerics: Numerics) -> Exponents:
    """The :class:`Exponents` of an exponent run's ``result`` (``integrate(..., exponents=True)``)."""
    bits, count, first, last = result.tracks.T
    omega0_sq = members.pendulum["omega0_sq"]
    scale_sq = np.where(omega0_sq != 0, np.abs(omega0_sq), 1.0)  # the norm's theta'^2 / omega0^2
    T = numerics.horizon
    start = 0.5 * np.log(numerics.theta0**2 + numerics.dtheta0**2 / scale_sq)
    with np.errstate(divide="ignore"):
        end = 0.5 * np.log(result.theta**2 + result.dtheta**2 / scale_sq) + bits * np.log(2.0)
    n = count.astype(np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        rotation = np.where(n >= 2, np.pi * (n - 1) / ((last - first) * numerics.dt), np.nan)
    return Exponents(lyapunov=(end - start) / T, rotation=rotation, crossings=n, horizon=T,
                     tolerance=exponent_tolerance(omega0_sq, T))


def check_late_steps(n_steps: int, where: str) -> None:
    """Refuse a late exponent of a run of fewer than two steps (``where`` names the caller)."""
    if n_steps < 2:
        raise ValueError(f"{where} with n_steps={n_steps}: the late exponent needs two halves; give n_steps >= 2")


def check_exponent_axes(pendulum: dict, where: str) -> None:
    """Refuse an exponent run of pendulums with a nonzero per-pendulum parameter whose term is
    not linear in the state (``PendulumAxis.linear``): a run that renormalises the state by
    powers of two would be wrong.  ``pendulum``: name -> value(s) of each ``PENDULUM_AXES``."""
    for name, axis in PENDULUM_AXES.items():
        if not axis.linear and np.any(np.asarray(pendulum[name]) != 0):
            raise ValueError(f"{where} with {name} != 0: its term is not linear in (theta, theta'), and the exponent "
                             f"runs renormalise the state; leave {name} at 0, or measure survival to the horizon")


def exponent_run(members: Members, numerics: Numerics, late: bool = False, **integrate_options) -> Exponents:
    """The :class:`Exponents` of an exponent run of ``members`` (the linear equation, whatever
    ``numerics.model``), with the late exponent where ``late`` (a second run, to n_steps // 2);
    ``integrate_options`` as for ``_driver.integrate``."""
    check_exponent_axes(members.pendulum, "an exponent run")
    linear = numerics.replace(model="linear")
    whole_result = integrate(members, linear, exponents=True, **integrate_options)
    whole = exponents_of(whole_result, members, linear)
    if not late:
        return whole
    half = linear.replace(n_steps=linear.n_steps // 2)
    first = integrate(members, half, exponents=True, **integrate_options)
    late = (_slow_log_norm(whole_result, members, linear.horizon)
            - _slow_log_norm(first, members, half.horizon)) / (linear.horizon - half.horizon)
    return dataclasses.replace(whole, late=late)


def _slow_log_norm(result: MemberResult, members: Members, t: float) -> np.ndarray:
    """ln norm of each member's slow state at the end t (s) of an exponent run's ``result``,
    renormalisation undone (the module documentation gives the slow state and its norm)."""
    terms = np.arange(members.omega.shape[1])[None, :] < members.n_sines[:, None]
    omega = np.where(terms, members.omega, 1.0)
    a = np.where(terms, np.broadcast_to(members.amp, omega.shape), 0.0)
    xi, dxi = micromotion_sums(omega, omega * t + members.phi, weights=a)  # xi(t), xi'(t)
    slow = result.theta / (1.0 + xi)
    dslow = (result.dtheta - slow * dxi) / (1.0 + xi)
    damping = members.pendulum["damping"]
    kappa_sq = members.pendulum["omega0_sq"] - inverse_square_sum(omega, a**2, terms) / 2
    rate_sq = np.abs(kappa_sq + damping**2 / 4)  # 0 at critical damping, where Q = u'^2 e^(-gamma t) exactly
    with np.errstate(divide="ignore"):
        return 0.5 * np.log((dslow + damping / 2 * slow) ** 2 + rate_sq * slow**2) + result.tracks[:, 0] * np.log(2.0)


def lyapunov(omega, phi, amplitude, omega0_sq, *, n_sines=None, late: bool = False,
             numerics: Numerics | None = None, **fields) -> Exponents:
    r"""Each member's largest Lyapunov exponent and rotation number over one run: stability
    without a horizon.

    Member m's linearised equation,

    .. math:: \ddot\theta + \gamma_m \dot\theta = \bigl(\omega_0^2 - f(t)\bigr)\,\theta, \qquad
              f(t) = \sum_{i=1}^{N_m} a_{mi} \sin(\omega_{mi} t + \varphi_{mi}),

    (the same for either ``model``: the upright position's stability is the linear equation's)
    is integrated by the recurrence's RK4 step from (``theta0``, ``dtheta0``) for
    T = ``n_steps`` ``dt`` seconds, renormalised as it grows, so that nothing falls.

    Parameters
    ----------
    omega, phi, amplitude, omega0_sq, n_sines, damping
        As for :func:`taichi_pend.simulate` (its per-pendulum parameters too, where their
        term is linear in the state).
    late : bool
        Also the late exponent over the run's second half (``late``, ``decays``), from a second
        run to T/2: half as much work again.
    numerics : Numerics, optional
        How to integrate; its ``model`` is not read, and its ``method`` must be "recurrence".
    **fields
        Fields of :class:`taichi_pend.Numerics` by name, and the per-pendulum parameters
        (``damping``) as for :func:`taichi_pend.simulate`.

    Returns
    -------
    Exponents
        ``lyapunov`` (lambda_T, 1/s), ``rotation`` (Omega, rad/s; NaN with fewer than two zero
        crossings), ``crossings``, ``horizon`` (s), ``tolerance`` and ``stable`` (lambda_T below
        the tolerance, :func:`exponent_tolerance`), and where ``late``, ``late`` (lambda_late,
        1/s) and ``decays`` (lambda_late < 0).  The module documentation gives how each is
        formed and how accurate a run of a given length makes it.

    Raises
    ------
    ValueError
        For ``method="direct"``, for theta0 = dtheta0 = 0 (the upright position, which never
        moves), or the inputs :func:`taichi_pend.simulate` refuses.
    """
    pendulum, fields = pendulum_keywords(fields)
    numerics = route_keywords("lyapunov", fields, numerics=(Numerics, numerics))["numerics"]
    if numerics.method != "recurrence":
        raise ValueError(f"lyapunov: method={numerics.method!r}: the exponent runs use the recurrence; "
                         "leave method at 'recurrence'")
    members = prepare_members(omega, phi, amplitude, omega0_sq, n_sines, **pendulum)
    members.check_resolution(numerics)
    if numerics.theta0 == 0.0 and numerics.dtheta0 == 0.0:
        raise ValueError("lyapunov: theta0 = dtheta0 = 0 is the upright position itself, which never moves; "
                         "give a nonzero theta0 (the default is 1 degree)")
    if not isinstance(late, (bool, np.bool_)):
        raise ValueError(f"lyapunov: late={late!r}: give True (also the late exponent) or False")
    if late:
        check_late_steps(numerics.n_steps, "lyapunov: late=True")
    return exponent_run(members, numerics, late=bool(late))


lyapunov.__signature__ = keyword_signature(lyapunov, Numerics,
                                           leading=("omega", "phi", "amplitude", "omega0_sq", "n_sines"),
                                           keywords={**dict.fromkeys(PENDULUM_AXES, 0.0), "late": False})
