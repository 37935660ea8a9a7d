"""The lanes-layout kernels, bound to the fields of one workspace (see ``_workspace``):
``build_resync`` packs members into batches and resynchronises their sines, ``build_summed``
sums f at every half step, ``build_interpolated`` interpolates it between coarse points (see
``_interp``).  One thread per batch of ``ws.lanes`` members that share N (and K), each member one
SIMD lane.

(No ``from __future__ import annotations`` here: Taichi reads the kernel annotations.)
"""

from . import _runtime
from ._sin import phase_sine
from ._tifuncs import GRID_THREADS, lane_funcs, propagator, real_type, step_funcs, term_sums

__all__ = ["build_resync", "build_summed", "build_interpolated", "loop_iterations"]


def loop_iterations(spec, steps: int, n_terms: int, batches: int, k_max: int) -> int:
    """An upper bound on the loop iterations one thread of a lanes launch of ``steps`` steps runs
    off the CPU (one thread per batch, batches of up to ``n_terms`` terms and K <= ``k_max``;
    counted as in ``_member_kernels.loop_iterations``).  The threads of a SIMD group on a GPU
    run their loops together, so a loop runs whenever one of them needs it: with batches of
    other K in a group, the interpolation of a new interval (2 K loops of P) may come at
    every step."""
    half = n_terms // 2 + 3  # two_sums: its two loops over the terms
    if spec.points:
        P = spec.points
        per_row = steps * (2 * k_max * (P + 1) + half + 5) + P * (half + 2) + 2
    else:
        per_row = steps * (half + 1) + n_terms + 3
    return -(-batches // GRID_THREADS) * (per_row + 1)


def build_resync(ws, amp_per_term: bool, libm: bool = True):
    """The kernel that fills U, V and C of ``ws`` for the members in each lane (``libm``: the
    sines are libm's, else ``_sin.phase_sine``'s own)."""
    ti = _runtime.taichi()
    real = real_type(ws.precision)
    sine = phase_sine(libm)
    L = ws.lanes
    U, V, C = ws.u, ws.v, ws.c2
    pt = 1 if amp_per_term else 0  # amplitude column stride
    nd_f64_2 = ti.types.ndarray(dtype=ti.f64, ndim=2)
    nd_f64_1 = ti.types.ndarray(dtype=ti.f64, ndim=1)
    nd_i32_1 = ti.types.ndarray(dtype=ti.i32, ndim=1)

    @ti.kernel
    def resync_lanes(
        omega: nd_f64_2,  # (M, Nmax) omega_i, rad/s
        phi: nd_f64_2,  # (M, Nmax) phi_i, rad
        amp: nd_f64_2,  # (M, 1) or (M, Nmax) a_i, 1/s^2
        c2: ti.types.ndarray(dtype=real, ndim=2),  # (M, Nmax) 2 cos(omega_i * recurrence step)
        member: nd_i32_1,  # (B * L,) member in each lane of the packed batches, -1: empty
        t_u: nd_f64_1,  # (B * L,) time of U (the latest recurrence value) per lane, s
        t_v: nd_f64_1,  # (B * L,) time of V (the one before), s
        n_batches: ti.i32,  # B, batches packed (<= workspace batches)
        n_cols: ti.i32,  # Nmax, terms per member
    ):
        # U = a sin(omega t_u + phi), V = a sin(omega t_v + phi), C = c2 in every lane that
        # holds a member (the same formula as _reference), zero in the lanes that pad a batch
        for b, i in ti.ndrange(n_batches, n_cols):
            u = ti.Vector.zero(real, L)
            v = ti.Vector.zero(real, L)
            c = ti.Vector.zero(real, L)
            for q in ti.static(range(L)):
                m = member[b * L + q]
                if m >= 0:
                    a = amp[m, i * pt]
                    u[q] = ti.cast(a * sine(omega[m, i] * t_u[b * L + q] + phi[m, i]), real)
                    v[q] = ti.cast(a * sine(omega[m, i] * t_v[b * L + q] + phi[m, i]), real)
                    c[q] = c2[m, i]
            U[b, i] = u
            V[b, i] = v
            C[b, i] = c

    return resync_lanes


def build_summed(spec, ws):
    """The lanes kernel that sums f at every half step (``spec.points == 0``)."""
    ti = _runtime.taichi()
    real = real_type(spec.precision)
    L = ws.lanes
    U = ws.u
    vec = ti.types.vector(L, real)
    rk4, _ = step_funcs(spec.model == "linear", libm=spec.libm)
    two_sums = term_sums(ws, real)
    load, advance, store = lane_funcs(L, real)
    block_dim = spec.block_dim

    @ti.kernel
    def advance_lanes(
        n_batches: ti.i32,  # batches in this launch (<= workspace batches)
        grain: ti.i32,  # loop slots per batch (see _kernels.lanes_grain)
        n_terms: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (B,) N shared by a batch's lanes
        omega0_sq: ti.types.ndarray(dtype=ti.f64, ndim=2),  # (B, L) omega0^2, 1/s^2
        theta: ti.types.ndarray(dtype=real, ndim=2),  # (B, L) angle, rad (in/out)
        dtheta: ti.types.ndarray(dtype=real, ndim=2),  # (B, L) angular velocity (in/out)
        state: ti.types.ndarray(dtype=ti.i32, ndim=2),  # (B, L) in: 0 standing, -1 empty lane;
        #                                                 out: 1-based fall step, else unchanged
        k_start: ti.i32,  # steps already done
        n_seg: ti.i32,  # steps in this launch
        dt: ti.f64,  # step, s
    ):
        ti.loop_config(block_dim=block_dim)
        for slot in range(n_batches * grain):
            b = slot // grain
            if slot % grain != 0:
                continue
            n = n_terms[b]
            w0, th, p, alive = load(b, omega0_sq, theta, dtheta, state)
            fell_at = ti.Vector.zero(ti.i32, L)
            f0 = vec(0.0)
            for i in range(n):
                f0 += U[b, i]
            n_alive = alive.sum()
            dtr = ti.cast(dt, real)
            j = 0
            while j < n_seg and n_alive > 0:
                f1, f2 = two_sums(b, n)  # the half steps k+1, k+2
                th_new, p_new = rk4(th, p, w0, f0, f1, f2, dtr)
                f0 = f2
                j += 1
                advance(th, p, th_new, p_new, alive, fell_at, n_alive, k_start + j)
            store(b, th, p, fell_at, theta, dtheta, state)

    return advance_lanes


def _ring_funcs(ws, real, points: int):
    """``slide``: the coarse points that bring the window (a ring of ``points`` coarse points of
    f in the window field of ``ws``) on to the next interval."""
    ti = _runtime.taichi()
    P = points
    Wf = ws.window(P)[0]
    two_sums = term_sums(ws, real)

    @ti.func
    def push(b, pos, s):
        # the window is a ring of P points stored twice (slots x and x + P), so that its
        # points in time order are the contiguous slots pos .. pos + P - 1: overwrite the
        # oldest (slot pos) with s and return the new start
        Wf[b, pos] = s
        Wf[b, pos + P] = s
        return (pos + 1) % P

    @ti.func
    def slide(b, n, pos: ti.template(), need: ti.template(), pending: ti.template(),
              have: ti.template()):
        # push ``need`` coarse points; they are computed in pairs (see two_sums), the second
        # kept in ``pending`` (``have`` = 1) for the next push.  (One call site for two_sums
        # keeps the kernel small to compile.)
        while need > 0:
            s = pending
            if have:
                have = 0
            else:
                s1, s2 = two_sums(b, n)
                s = s1
                pending = s2
                have = 1
            pos = push(b, pos, s)
            need -= 1

    return slide


def _interval_funcs(spec, ws, real):
    """``fill``: f (or the linear model's RK4 propagators) at the half steps of the current
    interval, from the window of ``ws``; ``interval_step``: RK4 step r of the interval."""
    ti = _runtime.taichi()
    P = spec.points
    left = P // 2 - 1  # window index of the interval's first node
    Wf, Fb, Pm, Wt = ws.window(P)
    vec = ti.types.vector(ws.lanes, real)
    linear = spec.model == "linear"
    prop = propagator()
    rk4, _ = step_funcs(linear, libm=spec.libm)

    @ti.func
    def interpolate(b, pos, k, m):
        f = vec(0.0)
        for q in range(P):
            f += Wt[k, m, q] * Wf[b, pos + q]
        return f

    @ti.func
    def fill(b, pos, k, w0, dtr):
        # for the K RK4 steps of the current interval: the linear model's propagators
        # P11, P12, P21, P22, else f at the half steps m = 0 .. 2K (rows 0 and 2K of the
        # weights are exact: the nodes)
        f0 = Wf[b, pos + left]
        if ti.static(linear):
            f1 = vec(0.0)
            for m in range(1, 2 * k + 1):
                f = interpolate(b, pos, k, m)
                if m % 2 == 1:
                    f1 = f
                else:
                    p11, p12, p21, p22 = prop(w0, f0, f1, f, dtr)
                    r = m // 2 - 1
                    Pm[b, 4 * r] = p11
                    Pm[b, 4 * r + 1] = p12
                    Pm[b, 4 * r + 2] = p21
                    Pm[b, 4 * r + 3] = p22
                    f0 = f
        else:
            Fb[b, 0] = f0
            for m in range(1, 2 * k + 1):
                Fb[b, m] = interpolate(b, pos, k, m)

    @ti.func
    def interval_step(b, r, th, p, w0, dtr):
        # RK4 step r of the interval, from what fill stored
        th_new = th
        p_new = p
        if ti.static(linear):
            th_new = Pm[b, 4 * r] * th + Pm[b, 4 * r + 1] * p
            p_new = Pm[b, 4 * r + 2] * th + Pm[b, 4 * r + 3] * p
        else:
            th_new, p_new = rk4(th, p, w0, Fb[b, 2 * r], Fb[b, 2 * r + 1], Fb[b, 2 * r + 2], dtr)
        return th_new, p_new

    return fill, interval_step


def build_interpolated(spec, ws):
    """Lanes kernel of the interpolated scheme (see ``_interp``; ``spec.points`` = P > 0).

    Per batch the recurrence state (U, V, C) holds, per term and lane, a_i sin(omega_i T + phi_i)
    at the two latest coarse points and 2 cos(omega_i H), H = K dt; the terms are advanced two
    coarse points per pass.  The window W holds f at the P coarse points around the current
    interval (a field ring, see ``_ring_funcs``); f at each half step inside it is the
    weighted sum of W with the weights of ``_interp.weights(K)``.

    About 70 lines, as one kernel with its commented arguments: its loop is already made of
    the shared functions, and slide and fill each keep a single call site (inlined Taichi
    functions compile once per call site).
    """
    ti = _runtime.taichi()
    real = real_type(spec.precision)
    L = ws.lanes
    P = spec.points
    vec = ti.types.vector(L, real)
    load, advance, store = lane_funcs(L, real)
    slide = _ring_funcs(ws, real, P)
    fill, interval_step = _interval_funcs(spec, ws, real)
    block_dim = spec.block_dim

    # The argument list and the batch loop's head repeat advance_lanes's (build_summed) on
    # purpose: a kernel's parameters are its Python signature, which two kernels cannot share,
    # and the outermost loop must stay in the kernel for Taichi to parallelise it.
    @ti.kernel
    def advance_lanes_interp(
        n_batches: ti.i32,  # batches in this launch (<= workspace batches)
        grain: ti.i32,  # loop slots per batch (see _kernels.lanes_grain)
        n_terms: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (B,) N shared by a batch's lanes
        n_coarse: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (B,) K shared by a batch's lanes
        omega0_sq: ti.types.ndarray(dtype=ti.f64, ndim=2),  # (B, L) omega0^2, 1/s^2
        theta: ti.types.ndarray(dtype=real, ndim=2),  # (B, L) angle, rad (in/out)
        dtheta: ti.types.ndarray(dtype=real, ndim=2),  # (B, L) angular velocity (in/out)
        state: ti.types.ndarray(dtype=ti.i32, ndim=2),  # (B, L) as in advance_lanes
        k_start: ti.i32,  # steps already done
        n_seg: ti.i32,  # steps in this launch
        dt: ti.f64,  # step, s
    ):
        ti.loop_config(block_dim=block_dim)
        for slot in range(n_batches * grain):
            b = slot // grain
            if slot % grain != 0:
                continue
            n = n_terms[b]
            k = n_coarse[b]
            w0, th, p, alive = load(b, omega0_sq, theta, dtheta, state)
            fell_at = ti.Vector.zero(ti.i32, L)
            dtr = ti.cast(dt, real)
            # The host starts U (latest) and V at coarse points -P/2 and -P/2-1.  Before the
            # first interval P points fill the window (f at -P/2+1 .. P/2 around [0, 1]), before
            # each later one a single point slides it on.  (One call site for fill keeps the
            # kernel small to compile.)
            pos = 0
            need = P
            pending = vec(0.0)
            have = 0
            n_alive = alive.sum()
            j = 0
            r = k  # RK4 steps done in the current interval: start with a new one
            while j < n_seg and n_alive > 0:
                if r == k:
                    slide(b, n, pos, need, pending, have)
                    fill(b, pos, k, w0, dtr)
                    need = 1
                    r = 0
                th_new, p_new = interval_step(b, r, th, p, w0, dtr)
                r += 1
                j += 1
                advance(th, p, th_new, p_new, alive, fell_at, n_alive, k_start + j)
            store(b, th, p, fell_at, theta, dtheta, state)

    return advance_lanes_interp
