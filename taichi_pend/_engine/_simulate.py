"""The engine's public entry point: :func:`simulate`, an ensemble of pendulums given by their
terms, integrated by the dispatcher (``_driver``)."""

from __future__ import annotations

from .._config import PENDULUM_AXES, Numerics, keyword_signature, route_keywords
from ._driver import integrate
from ._members import pendulum_keywords, prepare_members

__all__ = ["simulate"]


def simulate(omega, phi, amplitude, omega0_sq, *, n_sines=None, numerics: Numerics | None = None,
             return_state: bool = False, **fields):
    r"""Integrate an ensemble of driven inverted pendulums, one Taichi thread per member.

    Each member m solves the paper's Eq. (General), with friction where ``damping`` > 0,

    .. math:: \ddot\theta + \gamma_m \dot\theta = \bigl(\omega_0^2 - f(t)\bigr)\,\theta, \qquad
              f(t) = \sum_{i=1}^{N_m} a_{mi} \sin(\omega_{mi} t + \varphi_{mi}),

    (``model="nonlinear"`` replaces the last theta by sin theta) with classic fixed-step RK4
    from theta(0) = ``theta0``, theta'(0) = ``dtheta0``.  A member falls at the first step
    after which cos(theta) < 0.

    Parameters
    ----------
    omega, phi : array_like, shape (M, N)
        Angular frequencies omega_i (rad/s, > 0) and phases phi_i (rad) of each member.
    amplitude : float or array_like, shape (M,) or (M, N)
        The a_i in f(t), in 1/s^2 (the pendulum with the paper's scaling A_i = l A/omega_i^2
        has a_i = A for every term).
    omega0_sq : float or array_like, shape (M,)
        omega0^2 in 1/s^2: g/l for the pendulum, 1 for the cosmological problem.
    n_sines : array_like of int, shape (M,), optional
        Ragged ensembles: member m uses only its first ``n_sines[m]`` columns.
    damping : float or array_like, shape (M,)
        The friction rate gamma >= 0 in 1/s (default 0: the paper's undamped pendulum, whose
        results do not change with the damped members beside it).
    numerics : Numerics, optional
        How to integrate (default ``Numerics()``: dt = 1e-4 s, n_steps = 1e5, theta0 = 1 degree).
    **fields
        Fields of :class:`taichi_pend.Numerics` by name (``dt``, ``n_steps``, ``theta0``,
        ``dtheta0``, ``model``, ``method``, ``precision``, ``resync_every``,
        ``excitation_tol``); with ``numerics`` given too, they update it.  The per-pendulum
        parameters above (``damping``) are keywords too: every ``Grid`` axis that reaches the
        kernels.
    return_state : bool
        Return a :class:`MemberResult` (tau, fell, final theta and dtheta) instead of tau.

    Returns
    -------
    tau : ndarray of int64, shape (M,)
        Survival time in steps; ``n_steps`` means the member never fell (a member falling at
        exactly the last step also has tau = n_steps; ``return_state`` tells them apart).
    """
    pendulum, fields = pendulum_keywords(fields)
    numerics = route_keywords("simulate", fields, numerics=(Numerics, numerics))["numerics"]
    members = prepare_members(omega, phi, amplitude, omega0_sq, n_sines, **pendulum)
    members.check_resolution(numerics)
    result = integrate(members, numerics)
    return result if return_state else result.tau


simulate.__signature__ = keyword_signature(simulate, Numerics,
                                           leading=("omega", "phi", "amplitude", "omega0_sq", "n_sines"),
                                           keywords=dict.fromkeys(PENDULUM_AXES, 0.0))
