"""Numba peers of the taichi_pend kernels, for benchmarks only.

The functions integrate the linear model theta'' = (omega0^2 - f(t)) theta of
:func:`taichi_pend.simulate` with the same numerics as the Taichi kernels: float64, classic RK4
with fixed ``dt``, f(t) = a sum_i sin(omega_i t + phi_i) sampled at the half steps, and the same
survival rule (a member falls at the first step after which cos(theta) < 0, tested only when
|theta| > pi/2; its survival time is that 1-based step, else ``n_steps``).  Members stop at their
fall.

* :func:`naive_direct` is the straightforward parallel loop: every term's sine at every RK4
  stage time, RK4 written stage by stage.
* :func:`best_recurrence` is the fastest Numba version of the kernels' recurrence method found.
  Like the Taichi kernel it writes the linear RK4 step as the exact 2x2 propagator
  y_{n+1} = P(f0, f1, f2) y_n (the same RK4 step up to rounding, with a shorter dependency chain).

:func:`best_recurrence` and :func:`best_interpolated` also integrate the nonlinear model
theta'' = (omega0^2 - f(t)) sin(theta) (``model="nonlinear"``): the same RK4 stages as the Taichi
kernels, with libm's sine (``sine="libm"``) or taichi_pend's polynomial (``sine="poly"``).

Numba is imported on first use, so this module imports without it; calling a peer then raises
an ImportError that says what to install.
"""

from __future__ import annotations

import functools
import math

import numpy as np

__all__ = ["naive_direct", "best_recurrence", "best_interpolated", "require_numba"]

HALF_PI = math.pi / 2


def require_numba():
    """Return the numba module, or raise an ImportError that says how to install it."""
    try:
        import numba
    except ImportError as exc:
        raise ImportError(
            "the Numba benchmark peers need numba; "
            "install it with  pip install 'taichi-pend[bench]'"
        ) from exc
    return numba


@functools.cache
def _kernels():
    """Compile-on-first-call Numba kernels (dispatchers), keyed by peer name."""
    numba = require_numba()
    njit, prange = numba.njit, numba.prange
    from taichi_pend._engine._interp import POINTS
    from taichi_pend._engine._sin import INV_PI, PI_PARTS, SIN_COEFFICIENTS

    def make_stages(g):
        # classic RK4 for theta' = p, p' = (omega0^2 - f(t)) g(theta), f at t, t + dt/2, t + dt,
        # stage by stage, as the Taichi kernels and the reference write it (a Numba copy of
        # _tifuncs.step_funcs on purpose: the peer runs the same algorithm)
        @njit(inline="always", fastmath=True)
        def rk4(th, p, w0, f0, f1, f2, dt):
            hh = dt * 0.5
            k1t = p
            k1p = (w0 - f0) * g(th)
            k2t = p + hh * k1p
            k2p = (w0 - f1) * g(th + hh * k1t)
            k3t = p + hh * k2p
            k3p = (w0 - f1) * g(th + hh * k2t)
            k4t = p + dt * k3p
            k4p = (w0 - f2) * g(th + dt * k3t)
            sixth = dt / 6.0
            th_new = th + sixth * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
            p_new = p + sixth * (k1p + 2.0 * k2p + 2.0 * k3p + k4p)
            return th_new, p_new

        return rk4

    @njit(inline="always", fastmath=True)
    def identity(th):
        return th

    @njit(inline="always", fastmath=True)
    def libm_sin(th):
        return math.sin(th)

    # taichi_pend's polynomial sine (taichi_pend._engine._sin, the same coefficients and
    # reduction).  Not inlined by Numba (which would give it the callers' flags) and compiled
    # without reassociation, which would fold (x - k A) - k B into x - k fl(A + B); the sign
    # from k's parity in floats (Numba has no bit cast of a scalar).
    coef = SIN_COEFFICIENTS["float64"]
    pi_a, pi_b = PI_PARTS["float64"]

    @njit(fastmath={"nsz", "arcp", "contract", "afn", "ninf"})
    def poly_sin(th):
        k = math.floor(th * INV_PI + 0.5)
        r = (th - k * pi_a) - k * pi_b
        y = r * r
        q = coef[7]
        for j in range(6, -1, -1):
            q = q * y + coef[j]
        odd = k - 2.0 * math.floor(0.5 * k)
        return (r + (r * y) * q) * (1.0 - 2.0 * odd)

    rk4 = make_stages(identity)
    rk4_sin = make_stages(libm_sin)
    rk4_poly = make_stages(poly_sin)

    @njit(inline="always", fastmath=True)
    def propagator(w0, f0, f1, f2, dt):
        # the RK4 step expanded: y_{n+1} = P y_n, P built from a_j = omega0^2 - f_j alone
        a0 = w0 - f0
        a1 = w0 - f1
        a2 = w0 - f2
        d2 = dt * dt
        q = d2 / 6.0
        p11 = 1.0 + q * (a0 + 2.0 * a1 + 0.25 * d2 * a0 * a1)
        p12 = dt * (1.0 + q * a1)
        p21 = dt / 6.0 * (a0 + 4.0 * a1 + a2 + 0.5 * d2 * a1 * (a0 + a2))
        p22 = 1.0 + q * (2.0 * a1 + a2 + 0.25 * d2 * a1 * a2)
        return p11, p12, p21, p22

    @njit(inline="always", fastmath=True)
    def rk4_propagator(th, p, w0, f0, f1, f2, dt):
        p11, p12, p21, p22 = propagator(w0, f0, f1, f2, dt)
        return p11 * th + p12 * p, p21 * th + p22 * p

    @njit(inline="always", fastmath=True)
    def two_points(u, v, c, N):
        # every term two recurrence steps on (u the latest, v the one before); both sums
        s1 = 0.0
        s2 = 0.0
        for i in range(N):
            vi = c[i] * u[i] - v[i]
            ui = c[i] * vi - u[i]
            v[i] = vi
            u[i] = ui
            s1 += vi
            s2 += ui
        return s1, s2

    @njit(inline="always", fastmath=True)
    def has_fallen(th):
        return abs(th) > HALF_PI and math.cos(th) < 0.0

    @njit(inline="always", fastmath=True)
    def excitation(omega, phi, a, m, t):
        s = 0.0
        for i in range(omega.shape[1]):
            s += math.sin(omega[m, i] * t + phi[m, i])
        return a * s

    @njit(parallel=True, fastmath=True)
    def naive(omega, phi, amp, w0, theta0, dtheta0, dt, n_steps, tau):
        for m in prange(omega.shape[0]):
            a = amp[m]
            th = theta0
            p = dtheta0
            tau[m] = n_steps
            for k in range(n_steps):
                t = k * dt
                f0 = excitation(omega, phi, a, m, t)
                f1 = excitation(omega, phi, a, m, t + 0.5 * dt)
                f2 = excitation(omega, phi, a, m, t + dt)
                th, p = rk4(th, p, w0[m], f0, f1, f2, dt)
                if has_fallen(th):
                    tau[m] = k + 1
                    break

    # The best Numba form of the recurrence that side-by-side measurements found: one fused loop
    # over the terms per half step (u, v and 2 cos per member in local arrays, inline in the
    # prange), which LLVM vectorises with AVX2 and reassociated sums, and the exact 2x2
    # propagator of the linear step (1.2-1.3x the stage form at N = 1 and 10, as fast at
    # N = 100).  Separate loops, a per-member function, round-robin lanes, one (3, N) array, a
    # literal N and dynamic scheduling ran within the host's noise or slower somewhere; blocks of
    # members with their state laid out for SIMD across members (as the Taichi lanes kernel
    # does) stay scalar in Numba, which cannot prove that the accumulators do not alias the
    # state, and lose at N >= 10.
    def make_recurrence(step):
        # the recurrence kernel with the RK4 step ``step`` (the linear propagator, or the
        # nonlinear stages)
        @njit(parallel=True, fastmath=True)
        def recurrence(omega, phi, amp, w0, theta0, dtheta0, dt, n_steps, resync_every, tau):
            M, N = omega.shape
            h = dt * 0.5
            for m in prange(M):
                u = np.empty(N)  # a sin(omega_i t_k + phi_i) at the current half step k
                v = np.empty(N)  # ... at the previous half step
                c2 = np.empty(N)  # 2 cos(omega_i dt / 2)
                a = amp[m]
                for i in range(N):
                    c2[i] = 2.0 * math.cos(omega[m, i] * h)
                th = theta0
                p = dtheta0
                tau[m] = n_steps
                fell = False
                for k_start in range(0, n_steps, resync_every):
                    t_now = (2 * k_start) * h
                    t_prev = (2 * k_start - 1) * h
                    f0 = 0.0
                    for i in range(N):
                        u[i] = a * math.sin(omega[m, i] * t_now + phi[m, i])
                        v[i] = a * math.sin(omega[m, i] * t_prev + phi[m, i])
                        f0 += u[i]
                    for j in range(min(resync_every, n_steps - k_start)):
                        f1, f2 = two_points(u, v, c2, N)  # two half steps at once
                        th, p = step(th, p, w0[m], f0, f1, f2, dt)
                        f0 = f2
                        if has_fallen(th):
                            tau[m] = k_start + j + 1
                            fell = True
                            break
                    if fell:
                        break

        return recurrence

    # The interpolated scheme of taichi_pend (see taichi_pend._engine._interp): f summed only at every
    # K-th step (the recurrence on the coarse grid, two points per pass over the terms), the
    # half steps in between interpolated through the P coarse points around each interval, and
    # the K propagators of an interval built before it is stepped.  P is a compile-time constant
    # (the q loops unroll), the weights are transposed and f and the propagators are built in two
    # loops without a dependency between them: 1.15-1.25x one loop building both.
    def make_interpolated(step, nonlinear):
        # the interpolated kernel; the nonlinear model steps through the stages with f at
        # the interval's half steps (``step``), the linear one through its K propagators
        # (``nonlinear`` is a compile-time constant: the other branch is pruned)
        @njit(parallel=True, fastmath=True)
        def interpolated(omega, phi, amp, w0, theta0, dtheta0, dt, n_steps, resync_every, ks,
                         weights, tau):
            M, N = omega.shape
            P = POINTS  # a compile-time constant: the q loops unroll
            half = P // 2
            for m in prange(M):
                K = ks[m]
                u = np.empty(N)
                v = np.empty(N)
                c = np.empty(N)
                ring = np.empty(2 * P)  # f at the window's P coarse points, stored twice
                prop = np.empty((4, K))
                fv = np.empty(2 * K + 1)
                a = amp[m]
                for i in range(N):
                    c[i] = 2.0 * math.cos(omega[m, i] * (K * dt))
                th = theta0
                p = dtheta0
                tau[m] = n_steps
                fell = False
                for k_start in range(0, n_steps, resync_every):
                    k_u = k_start - half * K
                    for i in range(N):
                        u[i] = a * math.sin(omega[m, i] * (k_u * dt) + phi[m, i])
                        v[i] = a * math.sin(omega[m, i] * ((k_u - K) * dt) + phi[m, i])
                    pos = 0
                    need = P
                    pending = 0.0
                    have = False
                    r = K
                    for j in range(min(resync_every, n_steps - k_start)):
                        if r == K:
                            while need > 0:
                                if have:
                                    s = pending
                                    have = False
                                else:
                                    s, pending = two_points(u, v, c, N)
                                    have = True
                                ring[pos] = s
                                ring[pos + P] = s
                                pos = (pos + 1) % P
                                need -= 1
                            need = 1
                            r = 0
                            # f at the interval's half steps (weights transposed: (K, P, 2K+1)),
                            # then its K propagators: two loops without dependencies between
                            # iterations, which LLVM vectorises
                            for mm in range(2 * K + 1):
                                fv[mm] = 0.0
                            for q in range(P):
                                rq = ring[pos + q]
                                for mm in range(2 * K + 1):
                                    fv[mm] += weights[K, q, mm] * rq
                            if not nonlinear:
                                for st in range(K):
                                    p11, p12, p21, p22 = propagator(w0[m], fv[2 * st], fv[2 * st + 1],
                                                                    fv[2 * st + 2], dt)
                                    prop[0, st] = p11
                                    prop[1, st] = p12
                                    prop[2, st] = p21
                                    prop[3, st] = p22
                        if nonlinear:
                            th, p = step(th, p, w0[m], fv[2 * r], fv[2 * r + 1], fv[2 * r + 2], dt)
                        else:
                            th, p = (prop[0, r] * th + prop[1, r] * p, prop[2, r] * th + prop[3, r] * p)
                        r += 1
                        if has_fallen(th):
                            tau[m] = k_start + j + 1
                            fell = True
                            break
                    if fell:
                        break

        return interpolated

    return {"naive_direct": naive,
            "best_recurrence": make_recurrence(rk4_propagator),
            "interpolated": make_interpolated(rk4_propagator, False),
            "nonlinear_recurrence": make_recurrence(rk4_sin),
            "nonlinear_interpolated": make_interpolated(rk4_sin, True),
            "nonlinear_recurrence_poly": make_recurrence(rk4_poly),
            "nonlinear_interpolated_poly": make_interpolated(rk4_poly, True)}


def _prepare(omega, phi, amp, omega0_sq):
    omega = np.ascontiguousarray(omega, dtype=np.float64)
    phi = np.ascontiguousarray(phi, dtype=np.float64)
    if omega.ndim != 2 or phi.shape != omega.shape:
        raise ValueError(
            f"omega and phi must have the same shape (M, N); got {omega.shape}, {phi.shape}")
    M = omega.shape[0]
    amp = np.ascontiguousarray(np.broadcast_to(np.asarray(amp, dtype=np.float64), (M,)))
    w0 = np.ascontiguousarray(np.broadcast_to(np.asarray(omega0_sq, dtype=np.float64), (M,)))
    return omega, phi, amp, w0, np.empty(M, dtype=np.int64)


def naive_direct(omega, phi, amp, omega0_sq, theta0, dtheta0, dt, n_steps, resync_every=None):
    """Survival times with every sine evaluated at every RK4 stage time (Numba, parallel).

    Parameters
    ----------
    omega, phi : array_like, shape (M, N)
        Angular frequencies (rad/s) and phases (rad) of each member's terms.
    amp : float or array_like, shape (M,)
        Amplitude a of every term of a member (1/s^2).
    omega0_sq : float or array_like, shape (M,)
        omega0^2 (1/s^2).
    theta0, dtheta0 : float
        Initial angle (rad) and angular velocity (rad/s).
    dt : float
        RK4 step (s).
    n_steps : int
        Number of steps.
    resync_every : int, optional
        Ignored (the direct method has nothing to resynchronise); accepted so that both peers
        take the same arguments.

    Returns
    -------
    tau : ndarray of int64, shape (M,)
        Survival time in steps; ``n_steps`` if the member never fell.
    """
    omega, phi, amp, w0, tau = _prepare(omega, phi, amp, omega0_sq)
    _kernels()["naive_direct"](omega, phi, amp, w0, float(theta0), float(dtheta0), float(dt),
                               int(n_steps), tau)
    return tau


def _kernel(kind: str, model: str, sine: str):
    """The compiled kernel ``kind`` ("recurrence" or "interpolated") of ``model``; the nonlinear
    model's sine is libm's (``sine="libm"``) or taichi_pend's polynomial (``"poly"``)."""
    if model not in ("linear", "nonlinear") or sine not in ("libm", "poly"):
        raise ValueError(f"model={model!r}, sine={sine!r}: expected 'linear' or 'nonlinear', "
                         "and 'libm' or 'poly'")
    if model == "linear":
        return _kernels()["best_recurrence" if kind == "recurrence" else "interpolated"]
    return _kernels()[f"nonlinear_{kind}" + ("_poly" if sine == "poly" else "")]


def best_recurrence(omega, phi, amp, omega0_sq, theta0, dtheta0, dt, n_steps, resync_every,
                    model="linear", sine="libm"):
    """Survival times with the resynchronised sine recurrence (Numba, parallel).

    The recurrence u_{k+1} = 2 cos(omega_i dt/2) u_k - u_{k-1} advances every term by two half
    steps per RK4 step; every ``resync_every`` steps u and v restart from exact sines at half
    steps 2 k_start and 2 k_start - 1, as in the Taichi kernels.

    Parameters
    ----------
    omega, phi, amp, omega0_sq, theta0, dtheta0, dt, n_steps
        As for :func:`naive_direct`.
    resync_every : int
        Steps between exact resynchronisations (``taichi_pend.Numerics().resync_every`` is the
        package default).
    model : {"linear", "nonlinear"}
        g(theta) = theta (the step as its 2x2 propagator) or sin(theta) (the RK4 stages).
    sine : {"libm", "poly"}
        The nonlinear model's sine: ``math.sin`` or taichi_pend's polynomial
        (``taichi_pend._engine._sin``).

    Returns
    -------
    tau : ndarray of int64, shape (M,)
        Survival time in steps; ``n_steps`` if the member never fell.
    """
    if int(resync_every) < 1:
        raise ValueError(f"resync_every={resync_every!r} must be a positive integer")
    omega, phi, amp, w0, tau = _prepare(omega, phi, amp, omega0_sq)
    _kernel("recurrence", model, sine)(omega, phi, amp, w0, float(theta0), float(dtheta0), float(dt),
                                       int(n_steps), int(resync_every), tau)
    return tau


def best_interpolated(omega, phi, amp, omega0_sq, theta0, dtheta0, dt, n_steps, resync_every,
                      excitation_tol=None, model="linear", sine="libm"):
    """Survival times with taichi_pend's interpolated excitation (Numba, parallel).

    The same algorithm as the Taichi lanes kernel's interpolated scheme (``taichi_pend._engine._interp``):
    per member the K of ``taichi_pend._engine._interp.member_steps``; members with K = 0 (where summing
    every half step is cheaper) run :func:`best_recurrence`.

    Parameters
    ----------
    omega, phi, amp, omega0_sq, theta0, dtheta0, dt, n_steps, resync_every, model, sine
        As for :func:`best_recurrence`.
    excitation_tol : float, optional
        As in ``taichi_pend.Numerics`` (default: its default).

    Returns
    -------
    tau : ndarray of int64, shape (M,)
    """
    from taichi_pend import Numerics
    from taichi_pend._engine import _interp

    omega, phi, amp, w0, tau = _prepare(omega, phi, amp, omega0_sq)
    numerics = Numerics(dt=dt, n_steps=n_steps, resync_every=resync_every,
                        excitation_tol=Numerics().excitation_tol if excitation_tol is None else excitation_tol)
    ks = _interp.member_steps(omega, np.full(omega.shape[0], omega.shape[1]), numerics).astype(np.int64)
    interp = ks > 0
    if np.any(~interp):
        rows = np.flatnonzero(~interp)
        tau[rows] = best_recurrence(omega[rows], phi[rows], amp[rows], w0[rows], theta0, dtheta0, dt,
                                    n_steps, resync_every, model, sine)
    if np.any(interp):
        rows = np.flatnonzero(interp)
        sub = np.empty(rows.size, dtype=np.int64)
        table = np.ascontiguousarray(_interp.weight_table(_interp.K_MAX).transpose(0, 2, 1))
        _kernel("interpolated", model, sine)(
            np.ascontiguousarray(omega[rows]), np.ascontiguousarray(phi[rows]), amp[rows], w0[rows],
            float(theta0), float(dtheta0), float(dt), int(n_steps), int(resync_every), ks[rows], table, sub)
        tau[rows] = sub
    return tau
