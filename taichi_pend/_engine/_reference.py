"""Slow, obviously-right float64 NumPy reference of the ensemble integration.

It mirrors the kernels operation for operation (same RK4 stages, same half-step times
t_k = k dt/2, same resynchronisation schedule of the recurrence, same survival rule) but is
vectorised over members only, with a Python loop over time.  Tests compare the Taichi kernels
against it member by member.
"""

from __future__ import annotations

import numpy as np

from .._config import PENDULUM_AXES, PENDULUM_COLUMNS, Numerics
from . import _interp

__all__ = ["simulate_reference", "exponents_reference", "excitation_direct", "interpolated_excitation"]


def excitation_direct(omega, phi, amp, t):
    """f(t) = sum_i a_i sin(omega_i t + phi_i) for each member; arrays (M, N), t a float."""
    return np.sum(amp * np.sin(omega * t + phi), axis=1)


def _restoring(theta, model):
    return theta if model == "linear" else np.sin(theta)


def interpolated_excitation(omega, phi, amp, k, k_start, n_seg, dt, points=_interp.POINTS):
    """f at the half steps t_start + m dt/2, m = 0 .. 2 n_seg, as the interpolated scheme forms
    it (see ``_interp``) for members sharing one K: the recurrence on the coarse grid
    T_j = (k_start + j K) dt started from exact sines at j = -P/2 - 1 and -P/2, then Lagrange
    interpolation through the P coarse points around each interval.

    Parameters
    ----------
    omega, phi, amp : ndarray, shape (M, N)
    k : int
        RK4 steps per coarse interval (>= 1).
    k_start, n_seg : int
        First step of the segment and its number of steps.

    Returns
    -------
    f : ndarray, shape (M, 2 n_seg + 1)
    """
    half = points // 2
    n_int = -(-n_seg // k)
    k_u = k_start - half * k
    u = amp * np.sin(omega * (k_u * dt) + phi)
    v = amp * np.sin(omega * ((k_u - k) * dt) + phi)
    c = 2.0 * np.cos(omega * (k * dt))
    coarse = np.empty((omega.shape[0], n_int + points))  # points -P/2+1 .. n_int + P/2
    for j in range(coarse.shape[1]):
        u, v = c * u - v, u
        coarse[:, j] = u.sum(axis=1)
    w = _interp.weights(k, points)  # (2K+1, P)
    f = np.empty((omega.shape[0], 2 * n_int * k + 1))
    for i in range(n_int):
        f[:, 2 * k * i:2 * k * (i + 1) + 1] = coarse[:, i:i + points] @ w.T
    return f[:, :2 * n_seg + 1]


def _recurrence_excitation(omega, phi, amp, c2, coarse_k, k_start, n_seg, dt):
    """f at the half steps k_start dt + m dt/2, m = 0 .. 2 n_seg, as the recurrence forms it,
    shape (M, 2 n_seg + 1): summed at every half step for the members with K = 0 (from exact
    sines at the segment start; ``c2`` = 2 cos(omega dt/2)), interpolated for the others."""
    M = omega.shape[0]
    h = dt * 0.5
    k = 2 * k_start
    f_half = np.empty((M, 2 * n_seg + 1))
    summed = coarse_k == 0  # the recurrence on the half-step grid
    u = amp[summed] * np.sin(omega[summed] * (k * h) + phi[summed])
    v = amp[summed] * np.sin(omega[summed] * ((k - 1) * h) + phi[summed])
    f_half[summed, 0] = u.sum(axis=1)
    c2s = c2[summed]
    for i in range(1, 2 * n_seg + 1):
        u, v = c2s * u - v, u
        f_half[summed, i] = u.sum(axis=1)
    for kk in np.unique(coarse_k[coarse_k > 0]):
        rows = coarse_k == kk
        f_half[rows] = interpolated_excitation(omega[rows], phi[rows], amp[rows], int(kk), k_start, n_seg, dt)
    return f_half


def _acceleration(pend, f, th, pt, model):
    """theta'' at a stage of (theta, theta') = (th, pt): (omega0^2 - f) g(theta) plus the
    terms of the per-pendulum parameters (``pend``: name -> (M,), every ``PENDULUM_COLUMNS``)."""
    return (pend["omega0_sq"] - f) * _restoring(th, model) - pend["damping"] * pt


def _rk4_step(th, p, pend, f0, f1, f2, dt, model):
    """One classic RK4 step of theta'' = :func:`_acceleration` with f0, f1, f2 at the step's
    start, middle and end; returns (theta, theta') after it."""
    h = dt * 0.5
    k1t = p
    k1p = _acceleration(pend, f0, th, k1t, model)
    k2t = p + h * k1p
    k2p = _acceleration(pend, f1, th + h * k1t, k2t, model)
    k3t = p + h * k2p
    k3p = _acceleration(pend, f1, th + h * k2t, k3t, model)
    k4t = p + dt * k3p
    k4p = _acceleration(pend, f2, th + dt * k3t, k4t, model)
    th_new = th + dt / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
    p_new = p + dt / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p)
    return th_new, p_new


def simulate_reference(omega, phi, amp, omega0_sq, numerics: Numerics, n_sines=None, **pendulum):
    """Integrate every member with float64 NumPy.

    Parameters
    ----------
    omega, phi : ndarray, shape (M, N)
        Frequencies (rad/s) and phases (rad).
    amp : float or ndarray, shape (M,), (M, 1) or (M, N)
        Amplitudes (1/s^2).  One per member: f = A s with s = sum_i sin(omega_i t + phi_i) over
        the member's first ``n_sines`` terms, as the kernels form it.  One per term (N > 1
        columns): f = sum_i a_i sin(omega_i t + phi_i), a zero amplitude switching a term off
        (a ragged ensemble).
    omega0_sq : ndarray, shape (M,)
    numerics : Numerics
    n_sines : ndarray of int, shape (M,), optional
        N of each member (default: every column), which with its frequencies decides whether
        the recurrence of a member is interpolated (``_interp.member_steps``).
    **pendulum : float or ndarray, shape (M,)
        The per-pendulum parameters of ``PENDULUM_AXES`` (default 0): ``damping``, gamma (1/s)
        in theta'' + gamma theta' = (omega0^2 - f) g(theta).

    Returns
    -------
    fallen : ndarray of int, shape (M,)
        0 if the member never had cos(theta) < 0, else the 1-based step where it first did.
    theta, dtheta : ndarray, shape (M,)
        State after the last step, or at the fall.
    """
    pend, steps = _excitation_steps(omega, phi, amp, omega0_sq, numerics, n_sines, pendulum)
    M = pend["omega0_sq"].size
    th = np.full(M, numerics.theta0)
    p = np.full(M, numerics.dtheta0)
    fallen = np.zeros(M, dtype=np.int64)
    with np.errstate(over="ignore", invalid="ignore"):
        for k, (f0, f1, f2) in steps:
            th_new, p_new = _rk4_step(th, p, pend, f0, f1, f2, numerics.dt, numerics.model)
            alive = fallen == 0
            th = np.where(alive, th_new, th)
            p = np.where(alive, p_new, p)
            fallen = np.where(alive & (np.cos(th) < 0), k + 1, fallen)
            if np.all(fallen > 0):
                break
    return fallen, th, p


def _excitation_steps(omega, phi, amp, omega0_sq, numerics: Numerics, n_sines, pendulum: dict):
    """(per-pendulum parameters, steps) of :func:`simulate_reference`'s arguments (the
    parameters: name -> (M,), every ``PENDULUM_COLUMNS``, 0 where not given); ``steps`` yields
    ``(k, (f0, f1, f2))`` for every step k = 0 .. n_steps - 1 (0-based: from t_k to t_k+1), f at
    its start, middle and end as the kernels form it (the recurrence resynchronised every
    resync_every steps, or summed with a sine per term)."""
    omega = np.asarray(omega, float)
    phi = np.asarray(phi, float)
    M, N = omega.shape
    if n_sines is None:
        n_sines = np.full(M, N)
    amp = np.asarray(amp, float)
    if amp.ndim == 2 and amp.shape[1] > 1:  # per term: f = sum_i a_i sin
        terms, scale = np.broadcast_to(amp, omega.shape), np.ones(M)
    else:  # per member: f = A s, s over the member's first n_sines terms
        scale = np.broadcast_to(amp.reshape(-1) if amp.ndim else amp, (M,))
        terms = (np.arange(N)[None, :] < np.asarray(n_sines)[:, None]).astype(float)
    unknown = sorted(set(pendulum) - set(PENDULUM_AXES))
    if unknown:
        raise TypeError(f"simulate_reference: unknown keyword {unknown[0]!r}; use any of {list(PENDULUM_AXES)}")
    given = {"omega0_sq": omega0_sq, **pendulum}
    pend = {name: np.broadcast_to(np.asarray(given.get(name, 0.0), float), omega.shape[:1])
            for name in PENDULUM_COLUMNS}
    dt = numerics.dt
    h = dt * 0.5
    c2 = 2.0 * np.cos(omega * h)
    coarse_k = _interp.member_steps(omega, n_sines, numerics)
    direct = terms * scale[:, None]  # the direct method's a_i (as its kernel forms f)

    def steps():
        for k_start in range(0, numerics.n_steps, numerics.resync_every):
            n_seg = min(numerics.resync_every, numerics.n_steps - k_start)
            k = 2 * k_start
            if numerics.method == "recurrence":
                f_half = scale[:, None] * _recurrence_excitation(omega, phi, terms, c2, coarse_k, k_start, n_seg, dt)
            for j in range(1, n_seg + 1):
                if numerics.method == "recurrence":
                    f = f_half[:, 2 * j - 2], f_half[:, 2 * j - 1], f_half[:, 2 * j]
                else:
                    f = tuple(excitation_direct(omega, phi, direct, (k + i) * h) for i in range(3))
                yield k_start + j - 1, f
                k += 2

    return pend, steps()


def exponents_reference(omega, phi, amp, omega0_sq, numerics: Numerics, n_sines=None, **pendulum):
    """An exponent run with float64 NumPy: the linear equation theta'' + gamma theta' =
    (omega0^2 - f) theta (whatever ``numerics.model``), no fall test, from (theta0, theta0').

    Arguments as :func:`simulate_reference`'s.  Every step counts the steps across which theta
    changes sign and dates each crossing by linear interpolation, k + theta_k / (theta_k -
    theta_k+1) in steps; the state is not renormalised (float64's range holds it for the runs
    the tests make: |log2| < 1000).

    Returns
    -------
    theta, dtheta : ndarray, shape (M,)
        The state after the last step.
    crossings : ndarray of int, shape (M,)
    first, last : ndarray, shape (M,)
        The first and the latest crossing, in steps (0 where there is none).
    """
    pend, steps = _excitation_steps(omega, phi, amp, omega0_sq, numerics, n_sines, pendulum)
    M = pend["omega0_sq"].size
    th = np.full(M, numerics.theta0)
    p = np.full(M, numerics.dtheta0)
    count = np.zeros(M, dtype=np.int64)
    first, last = np.zeros(M), np.zeros(M)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k, (f0, f1, f2) in steps:
            th_new, p = _rk4_step(th, p, pend, f0, f1, f2, numerics.dt, "linear")
            crossed = (th < 0) != (th_new < 0)
            when = k + th / (th - th_new)
            first = np.where(crossed & (count == 0), when, first)
            last = np.where(crossed, when, last)
            count += crossed
            th = th_new
    return th, p, count, first, last
