"""The one-thread-per-member kernels (the GPU's layout): ``build_recurrence`` (the member
layout of the recurrence, one compiled kernel per N and scheme) and ``build_direct`` (f summed
with a sine per term per half step).

A launch advances standing members of the packed ``rows`` (the driver packs them between
launch rounds, sorted by N and K, so that the threads of a warp share a body and fallen members
leave no idle lanes; a recurrence kernel takes the range of its N and scheme, the direct kernel
all of them) by ``n_run`` steps from step ``k_start``.  A thread of the recurrence takes a row
of up to G = ``spec.group`` pendulums that share one excitation (``_run.member_rows``): it
computes s(t) once per half step and steps each standing pendulum of the row through it, with
its own A and omega0^2 (f = A s); the direct method takes one member a thread.  A launch spans many
resynchronisation segments: the recurrence kernel recomputes the sines sin(omega_i t + phi_i)
itself at every step k that is a multiple of ``resync_every`` (the driver's launches start at
such steps), so the host neither computes nor uploads anything per segment.  As in the lanes
layout, f = A s with the member's amplitude A and s the sum of the sines (with amplitudes per
term, a_i multiplies each sine and A = 1), so the two layouts give the same results.

Per-term state and registers.  The recurrence keeps u, v and c2 of each term in kernel-local
vectors of static size N (``ti.static(range(N))``): 3N values per thread, kept in registers on
the CPU (SIMD) and on a GPU as far as they fit (255 32-bit registers per CUDA thread: N of
about 40 in float64, 80 in float32).  Above that the CUDA compiler spills them to local memory,
which is per thread but interleaved across a warp (coalesced) and cached in L1/L2.  We keep
that at every N rather than switch to an explicit per-term field above some N: a field would
move the same bytes per term and step (3 loads, 2 stores) through global memory without the
spill's interleaved layout and caching, and its index arithmetic is extra work; what does cut
the traffic is touching the terms less often, which the interpolated excitation does (the
terms advance once per coarse point, every K steps, instead of twice per step: 2K times fewer
accesses, K = 5 in Fig. 1); what a GPU makes of the spills is on the backends page.  The
resync's sine loop is not unrolled (one sine call site per body instead of 2N: off
the CPU the sine is ``_sin.phase_sine``, a polynomial), and writes its values to a (Nmax, rows)
scratch indexed by the thread's slot, coalesced across a warp.

(No ``from __future__ import annotations`` here: Taichi reads the kernel annotations.)
"""

from .. import _runtime
from .._sin import phase_sine
from .._tifuncs import GRID_THREADS, real_type
from ._rows import row_funcs

__all__ = ["build_recurrence", "loop_iterations", "store_funcs"]


def loop_iterations(spec, steps: int, resync_every: int, n_terms: int, rows: int) -> int:
    """An upper bound on the loop iterations one thread of a launch runs (every loop of the
    kernel counted, each entry with one iteration more than it runs), for ``steps`` steps from
    a resync step, members of up to ``n_terms`` terms and ``rows`` members in the launch (a
    thread takes every GRID_THREADS-th of them); see ``_devices.LOOP_LIMITS`` for the device
    that needs it.  The threads of a SIMD group run a loop while any of them needs it: the
    per-step counts hold for every thread whatever the others do (each loop runs at most once
    a step, for at most ``n_terms`` terms)."""
    if spec.method == "direct":
        # per step: the step loop, and f at two half steps, each a loop over the terms
        per_row = steps * (2 * (n_terms + 1) + 1) + n_terms + 3
    else:
        # per segment: the segment loop, the resync's loop over the terms, the window's P
        # coarse points; per step the step loop and, interpolated, one coarse point (two
        # iterations of its loop), K >= 1
        segments = -(-steps // resync_every) + 1
        per_step = 3 if spec.points else 1
        per_row = per_step * steps + segments * (n_terms + spec.points + 6) + 2
    return -(-rows // GRID_THREADS) * (per_row + 1)


def store_funcs():
    ti = _runtime.taichi()

    @ti.func
    def store(m, th, p, fell, j, theta: ti.template(), dtheta: ti.template(), fallen: ti.template(),
              k_start):
        # the member's final (or fall) state; its 1-based fall step if it fell
        theta[m] = th
        dtheta[m] = p
        if fell:
            fallen[m] = k_start + j

    return store


def _term_funcs(spec, real, N):
    """``resync``: the sines of member m's N terms at two times into slot t of the scratch;
    ``load``: them from the scratch into the register vectors u, v."""
    ti = _runtime.taichi()
    sine = phase_sine(spec.libm)

    @ti.func
    def resync(t, m, t_u, t_v, omega: ti.template(), phi: ti.template(), amp: ti.template(),
               u0: ti.template(), v0: ti.template()):
        # u = sin(omega t_u + phi), v = sin(omega t_v + phi) (times a_i where the amplitudes are
        # per term: f = A s, see _rows.row_funcs) in float64, then rounded to the real type (the formula
        # of _reference and of the lanes resync kernel); a loop, not
        # unrolled: one sine call site.  A while loop: Taichi 1.7 miscompiles a serial
        # ``for`` placed directly in a while loop's body ahead of a nested while loop (the
        # nested loop's updates were lost: tests/engine/test_member_layout.py, every member wrong)
        i = 0
        while i < N:
            a = 1.0
            if ti.static(spec.amp_per_term):
                a = amp[m, i]
            u0[i, t] = ti.cast(a * sine(omega[m, i] * t_u + phi[m, i]), real)
            v0[i, t] = ti.cast(a * sine(omega[m, i] * t_v + phi[m, i]), real)
            i += 1

    @ti.func
    def load(t, u0: ti.template(), v0: ti.template(), u: ti.template(), v: ti.template()):
        for i in ti.static(range(N)):
            u[i] = u0[i, t]
            v[i] = v0[i, t]

    return resync, load


def _summed_body(spec, N):
    """``n_run`` steps of the pendulums of one row, whose excitation has N terms, s summed at
    every half step by the recurrence (K = 0); its per-term state in registers."""
    ti = _runtime.taichi()
    real = real_type(spec.precision)
    G = spec.group
    resync, load_terms = _term_funcs(spec, real, N)
    load, load_tracks, step, store = row_funcs(spec, real)

    @ti.func
    def body(row, m, rows: ti.template(), omega: ti.template(), phi: ti.template(), amp: ti.template(),
             c2a: ti.template(), u0: ti.template(), v0: ti.template(), pendulum: ti.template(),
             theta: ti.template(), dtheta: ti.template(), fallen: ti.template(), tracks: ti.template(), k_start,
             n_run, resync_every, dt):
        # m: the member whose terms are the row's excitation
        A, pend, th, p, fell, standing = load(row, rows, amp, pendulum, theta, dtheta, fallen)
        bits, count, first, last = load_tracks(row, rows, tracks)
        u = ti.Vector.zero(real, N)  # sin(omega_i t_k + phi_i) at the current half step
        v = ti.Vector.zero(real, N)  # ... at the previous half step
        c2 = ti.Vector.zero(real, N)  # 2 cos(omega_i dt / 2)
        for i in ti.static(range(N)):
            c2[i] = c2a[m, i]
        dtr = ti.cast(dt, real)
        h = dt * 0.5  # float64, as the host's and the reference's t_k = k h
        f0 = ti.Vector.zero(real, G)  # f = A s of each pendulum at the step's first half step
        j = 0
        while j < n_run and standing > 0:
            # a segment starts (the launch starts at a multiple of resync_every): the exact
            # sines at t_2k and t_2k-1, then the recurrence up to the next resync, in a loop
            # of its own so that u and v stay in registers through it
            k = k_start + j
            resync(row, m, ti.cast(2 * k, ti.f64) * h, ti.cast(2 * k - 1, ti.f64) * h, omega, phi, amp, u0, v0)
            load_terms(row, u0, v0, u, v)
            f0 = A * u.sum()
            end = ti.min(n_run, j + resync_every - k % resync_every)
            while j < end and standing > 0:
                v = c2 * u - v  # now the half step 2k+1
                f1 = A * v.sum()
                u = c2 * v - u  # now the half step 2k+2
                f2 = A * u.sum()
                j += 1
                th, p, fell, standing = step(pend, th, p, fell, f0, f1, f2, dtr, j, k_start, bits, count, first,
                                             last)
                f0 = f2
        store(row, rows, th, p, fell, theta, dtheta, fallen, k_start, bits, count, first, last, tracks)

    return body


def _interpolated_body(spec, N):
    """``n_run`` steps of the pendulums of one row, whose excitation has N terms and K = ``kc``
    >= 1 RK4 steps per coarse interval: the recurrence advances the terms once per coarse
    point, s at the half steps is interpolated through the P coarse points around the interval
    (``_interp``), as the lanes layout's ``build_advance`` does; the window of P points is a
    shift register."""
    ti = _runtime.taichi()
    real = real_type(spec.precision)
    G = spec.group
    P = spec.points
    half = P // 2
    left = half - 1  # window index of the interval's first node
    resync, load_terms = _term_funcs(spec, real, N)
    load, load_tracks, step, store = row_funcs(spec, real)

    @ti.func
    def interpolate(wts: ti.template(), kc, mm, win):
        # s at half step mm of the interval: sum_q w[mm, q] S_q (the lanes kernel's order)
        f = ti.cast(0.0, real)
        for q in ti.static(range(P)):
            f += wts[kc, mm, q] * win[q]
        return f

    @ti.func
    def body(row, m, kc, rows: ti.template(), omega: ti.template(), phi: ti.template(), amp: ti.template(),
             c2a: ti.template(), wts: ti.template(), u0: ti.template(), v0: ti.template(),
             pendulum: ti.template(), theta: ti.template(), dtheta: ti.template(), fallen: ti.template(),
             tracks: ti.template(), k_start, n_run, resync_every, dt):
        A, pend, th, p, fell, standing = load(row, rows, amp, pendulum, theta, dtheta, fallen)
        bits, count, first, last = load_tracks(row, rows, tracks)
        u = ti.Vector.zero(real, N)  # sin(omega_i T_j + phi_i) at the latest coarse point
        v = ti.Vector.zero(real, N)  # ... at the one before
        c2 = ti.Vector.zero(real, N)  # 2 cos(omega_i K dt)
        win = ti.Vector.zero(real, P)  # s at the P coarse points around the interval, oldest first
        for i in ti.static(range(N)):
            c2[i] = c2a[m, i]
        dtr = ti.cast(dt, real)
        j = 0
        while j < n_run and standing > 0:
            # a segment starts (the launch starts at a multiple of resync_every): U and V at
            # coarse points -P/2 and -P/2 - 1 of it (exact sines), then P points fill the
            # window (s at -P/2+1 .. P/2 around [0, 1]); the steps up to the next resync in a
            # loop of their own
            k = k_start + j
            k_u = k - half * kc
            resync(row, m, ti.cast(k_u, ti.f64) * dt, ti.cast(k_u - kc, ti.f64) * dt, omega, phi, amp, u0, v0)
            load_terms(row, u0, v0, u, v)
            need = P
            r = kc  # RK4 steps done in the current interval: start a new one
            f0 = ti.Vector.zero(real, G)
            end = ti.min(n_run, j + resync_every - k % resync_every)
            while j < end and standing > 0:
                if r == kc:
                    while need > 0:  # the window slides on by ``need`` coarse points
                        nu = c2 * u - v
                        v = u
                        u = nu
                        s = u.sum()
                        for q in ti.static(range(P - 1)):
                            win[q] = win[q + 1]
                        win[P - 1] = s
                        need -= 1
                    need = 1
                    r = 0
                    f0 = A * win[left]  # the interval's first node, exact
                f1 = A * interpolate(wts, kc, 2 * r + 1, win)
                f2 = A * interpolate(wts, kc, 2 * r + 2, win)  # at r = K - 1 the next node, exact
                r += 1
                j += 1
                th, p, fell, standing = step(pend, th, p, fell, f0, f1, f2, dtr, j, k_start, bits, count, first,
                                             last)
                f0 = f2
        store(row, rows, th, p, fell, theta, dtheta, fallen, k_start, bits, count, first, last, tracks)

    return body


def build_recurrence(spec):
    """The member-layout recurrence kernel for one N and one scheme: ``spec.n_sines`` = (N,),
    and f interpolated (``spec.points`` > 0, members with K > 0) or summed at every half step
    (``spec.points`` = 0, K = 0).  The driver launches one kernel per (N, scheme) present, each
    on its own range of the packed rows (``row0``, ``n_rows``), so that on a GPU each body gets
    the register count it needs (CUDA sets one per kernel: with every body in one kernel, the
    largest N's would hold for all) and a kernel compiles once per N, whatever other N a call
    holds."""
    ti = _runtime.taichi()
    real = real_type(spec.precision)
    if len(spec.n_sines) != 1:
        raise ValueError(f"n_sines={spec.n_sines}: a member-layout recurrence kernel is built for one N")
    N = spec.n_sines[0]
    interpolated = bool(spec.points) and N in spec.n_interpolated
    summed = None if interpolated else _summed_body(spec, N)
    interp = _interpolated_body(spec, N) if interpolated else None
    block_dim = spec.block_dim
    nd_real_3 = ti.types.ndarray(dtype=real, ndim=3)
    nd_real_2 = ti.types.ndarray(dtype=real, ndim=2)
    nd_real_1 = ti.types.ndarray(dtype=real, ndim=1)
    nd_f64_2 = ti.types.ndarray(dtype=ti.f64, ndim=2)
    nd_i32_1 = ti.types.ndarray(dtype=ti.i32, ndim=1)
    nd_i32_2 = ti.types.ndarray(dtype=ti.i32, ndim=2)

    @ti.kernel
    def advance_recurrence(
        rows: nd_i32_2,  # (>= row0 + n_rows, group) the pendulums to advance, a row a thread (-1: none)
        row0: ti.i32,  # this launch's first row: thread t advances the pendulums of row row0 + t
        n_rows: ti.i32,  # rows in this launch (all with this kernel's N and scheme)
        omega: nd_f64_2,  # (M, Nmax) angular frequencies omega_i, rad/s
        phi: nd_f64_2,  # (M, Nmax) phases phi_i, rad
        amp: nd_f64_2,  # (M, 1) or (M, Nmax) amplitudes a_i, 1/s^2
        c2: nd_real_2,  # (M, Nmax) 2 cos(omega_i s), s = dt/2 (K = 0) or K dt
        weights: nd_real_3,  # (K_MAX + 1, 2 K_MAX + 1, P) interpolation weights (_interp.weight_table)
        u0: nd_real_2,  # (Nmax, >= row0 + n_rows) scratch of the resync, column = the thread's row
        v0: nd_real_2,  # (Nmax, >= row0 + n_rows) the same
        pendulum: nd_f64_2,  # (M, P) omega0^2 (1/s^2), gamma (1/s), ...: PENDULUM_COLUMNS, read as spec.reads
        n_sines: nd_i32_1,  # (M,) N of each member (uses columns [0, N))
        n_coarse: nd_i32_1,  # (M,) K of each member (0: f summed at every half step)
        theta: nd_real_1,  # (M,) angle, rad (in/out)
        dtheta: nd_real_1,  # (M,) angular velocity, rad/s (in/out)
        fallen: nd_i32_1,  # (M,) 0 while standing, else the 1-based step of the fall (in/out)
        tracks: nd_f64_2,  # (M, 4) exponent runs: bits, crossings, first and latest crossing (steps); else unread
        k_start: ti.i32,  # steps already done (a multiple of resync_every)
        n_run: ti.i32,  # steps to do in this launch
        resync_every: ti.i32,  # resynchronisation period R, steps
        dt: ti.f64,  # step, s
    ):
        ti.loop_config(block_dim=block_dim)
        for t in range(n_rows):
            row = row0 + t
            m = rows[row, 0]  # the row's first pendulum: its terms are the row's excitation
            if ti.static(interpolated):
                ti.static(interp)(row, m, n_coarse[m], rows, omega, phi, amp, c2, weights, u0, v0, pendulum, theta,
                                  dtheta, fallen, tracks, k_start, n_run, resync_every, dt)
            else:
                ti.static(summed)(row, m, rows, omega, phi, amp, c2, u0, v0, pendulum, theta, dtheta, fallen, tracks,
                                  k_start, n_run, resync_every, dt)

    return advance_recurrence
