"""The lanes-layout kernels, bound to the fields of one workspace (see ``_workspace``):
``build_resync`` packs excitations into batches and resynchronises their sines,
``build_advance`` sums the excitation at every half step or interpolates it between coarse
points (see ``_interp``).

One thread per batch of ``ws.lanes`` excitations that share N (and K), each one SIMD lane: the
terms of one ensemble member, sin(omega_i t + phi_i), whose sum s(t) drives every pendulum that
has them, f = A s, with the pendulum's own amplitude A and omega0^2 (the cells of a scan that
differ only in amplitude, epsilon or length share their members' terms: common random
numbers).  A batch holds ``n_rows`` rows of pendulums, row g lane q the g-th pendulum of lane q's
excitation (an empty lane where it has fewer).  The kernels compute s at the half steps of a
block of steps once (``_workspace.BLOCK_STEPS`` steps of the summed scheme, or as many whole
coarse intervals as fit) and step every row through it.  With the amplitudes per term
(f = sum_i a_i sin) an excitation is one pendulum's own and A = 1.

(No ``from __future__ import annotations`` here: Taichi reads the kernel annotations.)
"""

from .. import _runtime
from .._kernels import KernelSpec, built, describe
from .._sin import phase_sine
from .._tifuncs import GRID_THREADS, exponent_funcs, fall_threshold, real_type, step_funcs
from ._funcs import lane_funcs, term_sums, track_funcs
from ._workspace import BLOCK_STEPS

__all__ = ["CPU_GRAIN", "build_resync", "build_advance", "get_lanes_kernel", "get_resync_kernel", "lanes_grain",
           "loop_iterations"]


def loop_iterations(spec, steps: int, n_terms: int, batches: int, k_max: int, rows: int = 1) -> int:
    """An upper bound on the loop iterations one thread of a lanes launch of ``steps`` steps runs
    off the CPU (one thread per batch, batches of up to ``n_terms`` terms, K <= ``k_max`` and up
    to ``rows`` rows of pendulums; counted as in ``_member._kernels.loop_iterations``).  The
    threads of a SIMD group on a GPU run their loops together, so a loop runs whenever one of
    them needs it: with batches of other K in a group, the interpolation of a new interval
    (2 K loops of P) and a pass over the rows may come at every step."""
    half = n_terms // 2 + 3  # two_sums: its two loops over the terms
    over_rows = 2 * rows + 1  # per step: a row's step, and the row loop of a block
    if spec.points:
        P = spec.points
        per_row = steps * (2 * k_max * (P + 1) + half + 5 + over_rows) + P * (half + 2) + 2
    else:
        per_row = steps * (half + 2 + over_rows) + n_terms + 3
    return -(-batches // GRID_THREADS) * (per_row + 1)


def build_resync(ws, amp_per_term: bool, libm: bool = True):
    """The kernel that fills U, V and C of ``ws`` for the members in each lane (``libm``: the
    sines are libm's, else ``_sin.phase_sine``'s own)."""
    ti = _runtime.taichi()
    real = real_type(ws.precision)
    sine = phase_sine(libm)
    L = ws.lanes
    U, V, C = ws.u, ws.v, ws.c2
    nd_f64_2 = ti.types.ndarray(dtype=ti.f64, ndim=2)
    nd_f64_1 = ti.types.ndarray(dtype=ti.f64, ndim=1)
    nd_i32_1 = ti.types.ndarray(dtype=ti.i32, ndim=1)

    @ti.kernel
    def resync_lanes(
        omega: nd_f64_2,  # (M, Nmax) omega_i, rad/s
        phi: nd_f64_2,  # (M, Nmax) phi_i, rad
        amp: nd_f64_2,  # (M, Nmax) a_i, 1/s^2, where per term (else (M, 1), not read)
        c2: ti.types.ndarray(dtype=real, ndim=2),  # (M, Nmax) 2 cos(omega_i * recurrence step)
        member: nd_i32_1,  # (B * L,) member whose terms each lane holds, -1: empty
        t_u: nd_f64_1,  # (B * L,) time of U (the latest recurrence value) per lane, s
        t_v: nd_f64_1,  # (B * L,) time of V (the one before), s
        n_batches: ti.i32,  # B, batches packed (<= workspace batches)
        n_cols: ti.i32,  # Nmax, terms per member
    ):
        # U = sin(omega t_u + phi), V = sin(omega t_v + phi) (times a_i where the amplitudes
        # are per term), C = c2 in every lane that holds an excitation (the formula of
        # _reference), zero in the lanes that pad a batch
        for b, i in ti.ndrange(n_batches, n_cols):
            u = ti.Vector.zero(real, L)
            v = ti.Vector.zero(real, L)
            c = ti.Vector.zero(real, L)
            for q in ti.static(range(L)):
                m = member[b * L + q]
                if m >= 0:
                    a = 1.0  # the pendulums multiply by their own A (f = A s)
                    if ti.static(amp_per_term):
                        a = amp[m, i]
                    u[q] = ti.cast(a * sine(omega[m, i] * t_u[b * L + q] + phi[m, i]), real)
                    v[q] = ti.cast(a * sine(omega[m, i] * t_v[b * L + q] + phi[m, i]), real)
                    c[q] = c2[m, i]
            U[b, i] = u
            V[b, i] = v
            C[b, i] = c

    return resync_lanes


def _rows_func(spec, ws, real):
    """``advance_rows``: every pendulum row of batch b through the J steps whose excitation s
    the block's ``halves`` field holds; returns the lanes still standing.

    A row runs the block without testing for falls, keeping its state after every step (in the
    workspace's ``theta_steps`` and ``dtheta_steps``) and the largest |theta| of each lane;
    where a standing lane passed pi/2 in it, the row replays those states from the block's
    start, testing every step (``lane_funcs``' advance), so that a fall is dated to its step and
    the lane keeps the state of its fall.  A lane's arithmetic does not depend on the others'
    (the nonlinear sine's whole-vector branches give the same bits to every lane below 2^20 rad,
    float32 4096 rad, which a lane that fell early in a block does not pass in its remaining
    steps), so the replayed states are those of a run that tests every step; a pendulum falls
    once, so the replay is rare.  (One call site of the RK4 step, and no test in its loop: the
    nonlinear step is most of the kernel's code, and its compile time.)

    An exponent run (``spec.exponents``) tests no falls: every step counts and dates theta's
    zero crossings, and the row is renormalised at the block's end (``_tifuncs.exponent_funcs``;
    its ``tracks`` per pendulum: bits, crossings, first and latest crossing in steps)."""
    ti = _runtime.taichi()
    L = ws.lanes
    Fb = ws.halves
    Th, Dth = ws.theta_steps, ws.dtheta_steps
    vec = ti.types.vector(L, real)
    bound = fall_threshold(real)
    exponents = spec.exponents
    rk4, _ = step_funcs(spec.model == "linear", libm=spec.libm, reads=spec.reads)
    load, advance, store = lane_funcs(L, real, spec.reads)
    load_tracks, store_tracks = track_funcs(L)
    cross, rescale = exponent_funcs()

    @ti.func
    def advance_rows(b, r0, n_rows, J, k0, dtr, amplitude: ti.template(), pendulum: ti.template(),
                     theta: ti.template(), dtheta: ti.template(), state: ti.template(), tracks: ti.template()):
        # row r0 + g holds pendulum g of each lane's excitation: f = A s with its own A (and
        # omega0^2, damping, ...), s at the half steps m = 0 .. 2J of the block in Fb[b, m]
        standing = 0
        g = 0
        while g < n_rows:
            r = r0 + g
            A, pend, th0, p0, alive = load(r, amplitude, pendulum, theta, dtheta, state)
            n_alive = alive.sum()
            th = th0
            p = p0
            fell_at = ti.Vector.zero(ti.i32, L)
            if ti.static(exponents):
                bits, count, first, last = load_tracks(r, tracks)
                f0 = A * Fb[b, 0]
                m = 0
                while m < J:
                    f1 = A * Fb[b, 2 * m + 1]
                    f2 = A * Fb[b, 2 * m + 2]
                    th_new, p_new = rk4(th, p, pend, f0, f1, f2, dtr)
                    cross(th, th_new, k0 + m, count, first, last)
                    th = th_new
                    p = p_new
                    f0 = f2
                    m += 1
                rescale(th, p, bits)
                store_tracks(r, bits, count, first, last, tracks)
                store(r, th, p, fell_at, theta, dtheta, state)
            elif n_alive > 0:
                largest = vec(0.0)
                f0 = A * Fb[b, 0]
                m = 0
                while m < J:  # (a while loop: see _member._kernels on a serial for before a nested while)
                    f1 = A * Fb[b, 2 * m + 1]
                    f2 = A * Fb[b, 2 * m + 2]
                    th, p = rk4(th, p, pend, f0, f1, f2, dtr)
                    f0 = f2
                    Th[b, m] = th
                    Dth[b, m] = p
                    largest = ti.max(largest, ti.abs(th))
                    m += 1
                if ((largest > ti.cast(bound, real)) & (alive != 0)).any():
                    # a fall in the block: its states again from the start, testing every step
                    th = th0
                    p = p0
                    m = 0
                    while m < J and n_alive > 0:
                        advance(th, p, Th[b, m], Dth[b, m], alive, fell_at, n_alive, k0 + m + 1)
                        m += 1
                else:
                    th = ti.select(alive != 0, th, th0)  # the fallen lanes keep their state
                    p = ti.select(alive != 0, p, p0)
                store(r, th, p, fell_at, theta, dtheta, state)
            standing += n_alive
            g += 1
        return standing

    return advance_rows


def _ring_funcs(ws, real, points: int):
    """``slide``: the coarse points that bring the window (a ring of ``points`` coarse points of
    the excitation in the window field of ``ws``) on to the next interval."""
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


def _fill_func(spec, ws, real):
    """``fill``: the excitation at the half steps of the current interval, interpolated from
    the window of ``ws`` into its ``halves`` field."""
    ti = _runtime.taichi()
    P = spec.points
    left = P // 2 - 1  # window index of the interval's first node
    Wf, Wt = ws.window(P)
    Fb = ws.halves
    vec = ti.types.vector(ws.lanes, real)

    @ti.func
    def interpolate(b, pos, k, m):
        s = vec(0.0)
        for q in range(P):
            s += Wt[k, m, q] * Wf[b, pos + q]
        return s

    @ti.func
    def fill(b, pos, k, off):
        # s at the half steps m = 0 .. 2K of the interval into halves off + m (rows 0 and 2K of
        # the weights are exact: the nodes, so that consecutive intervals agree where they meet)
        Fb[b, off] = Wf[b, pos + left]
        for m in range(1, 2 * k + 1):
            Fb[b, off + m] = interpolate(b, pos, k, m)

    return fill


def build_advance(spec, ws):
    """The lanes kernel of ``spec``: the excitation summed at every half step by the recurrence
    (``spec.points == 0``), in blocks of up to BLOCK_STEPS steps, or interpolated between coarse
    points (``spec.points`` = P > 0, see ``_interp``), in blocks of whole coarse intervals.

    Per batch the recurrence state (U, V, C) holds, per term and lane, sin(omega_i t + phi_i) at
    the two latest half steps (or coarse points) and 2 cos(omega_i dt / 2) (or of H = K dt); the
    terms are advanced two points per pass.  Summed, the sums s of a block go to ``halves``
    directly; interpolated, the window W holds s at the P coarse points around the current
    interval (a field ring, see ``_ring_funcs``) and s at each half step inside it is the
    weighted sum of W with the weights of ``_interp.weights(K)``, into ``halves``.  Every row
    of pendulums of the batch is then stepped through the block (``_rows_func``, f = A s).
    """
    ti = _runtime.taichi()
    real = real_type(spec.precision)
    L = ws.lanes
    P = spec.points
    interpolated = P > 0
    U, Fb = ws.u, ws.halves
    vec = ti.types.vector(L, real)
    slide = fill = two_sums = None  # the functions of the other scheme: never compiled (ti.static)
    if interpolated:
        slide = _ring_funcs(ws, real, P)
        fill = _fill_func(spec, ws, real)
    else:
        two_sums = term_sums(ws, real)
    advance_rows = _rows_func(spec, ws, real)
    block_dim = spec.block_dim
    block = BLOCK_STEPS

    @ti.kernel
    def advance_lanes(
        n_batches: ti.i32,  # batches in this launch (<= workspace batches)
        grain: ti.i32,  # loop slots per batch (see lanes_grain)
        n_terms: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (B,) N shared by a batch's lanes
        n_coarse: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (B,) K shared by a batch's lanes (0: summed)
        row_start: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (B,) first pendulum row of each batch
        n_rows: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (B,) pendulum rows of each batch
        amplitude: ti.types.ndarray(dtype=ti.f64, ndim=2),  # (R, L) A per pendulum: f = A s, 1/s^2
        pendulum: ti.types.ndarray(dtype=ti.f64, ndim=3),  # (R, L, P) per pendulum: omega0^2 (1/s^2), gamma
        #                                                   (1/s), ...: PENDULUM_COLUMNS, read as spec.reads
        theta: ti.types.ndarray(dtype=real, ndim=2),  # (R, L) angle, rad (in/out)
        dtheta: ti.types.ndarray(dtype=real, ndim=2),  # (R, L) angular velocity (in/out)
        state: ti.types.ndarray(dtype=ti.i32, ndim=2),  # (R, L) in: 0 standing, -1 empty lane;
        #                                                 out: 1-based fall step, else unchanged
        tracks: ti.types.ndarray(dtype=ti.f64, ndim=3),  # (R, L, 4) exponent runs: bits, crossings, first and
        #                                                  latest crossing (steps), in/out; else not read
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
            dtr = ti.cast(dt, real)
            # Summed: U holds the terms at the segment's first half step.  Interpolated: the host
            # starts U (latest) and V at coarse points -P/2 and -P/2-1; before the first interval
            # P points fill the window (s at -P/2+1 .. P/2 around [0, 1]), before each later one
            # a single point slides it on.  (One call site each for two_sums, slide, fill and
            # advance_rows keeps the kernel small to compile.)
            s0 = vec(0.0)
            if ti.static(not interpolated):
                for i in range(n):
                    s0 += U[b, i]
            pos = 0
            need = P
            pending = vec(0.0)
            have = 0
            j = 0
            standing = 1
            while j < n_seg and standing > 0:
                J = 0
                if ti.static(interpolated):
                    q = 0
                    while q < block // k and j + q * k < n_seg:  # whole intervals per block
                        slide(b, n, pos, need, pending, have)
                        need = 1
                        fill(b, pos, k, 2 * k * q)
                        q += 1
                    J = ti.min(q * k, n_seg - j)
                else:
                    J = ti.min(block, n_seg - j)
                    Fb[b, 0] = s0
                    m = 0
                    while m < J:
                        s1, s2 = two_sums(b, n)  # the half steps 2m+1, 2m+2 of the block
                        Fb[b, 2 * m + 1] = s1
                        Fb[b, 2 * m + 2] = s2
                        s0 = s2
                        m += 1
                standing = advance_rows(b, row_start[b], n_rows[b], J, k_start + j, dtr, amplitude, pendulum, theta,
                                        dtheta, state, tracks)
                j += J

    return advance_lanes


#: Taichi 1.7's CPU backend hands each thread runs of >= 512 consecutive iterations of a
#: parallel loop (block_dim does not change it), so a loop over a few hundred batches would run
#: on one core.  For few batches the lanes kernel therefore loops over n_batches * grain slots
#: and works on one slot in ``grain``: each run of 512 slots then holds one batch.
CPU_GRAIN = 512


def lanes_grain(arch: str, n_batches: int) -> int:
    """Loop slots per batch of a lanes launch: CPU_GRAIN on the CPU for fewer than 4 * CPU_GRAIN
    batches, else 1 (a plain loop over batches; on CUDA, where each slot is a GPU thread, always:
    the slots that exit at once would idle 511 of 512 threads)."""
    return CPU_GRAIN if arch == "cpu" and n_batches < 4 * CPU_GRAIN else 1


def get_lanes_kernel(spec: KernelSpec, workspace):
    """The compiled lanes-layout recurrence kernel for ``spec``, bound to ``workspace``."""
    kernel = workspace.kernels.get(spec)
    if kernel is None:
        built(f"{describe(spec)}, workspace {workspace.shape[0]} x {workspace.shape[1]}")
        kernel = workspace.kernels[spec] = build_advance(spec, workspace)
    return kernel


def get_resync_kernel(workspace, amp_per_term: bool, libm: bool = True):
    """The kernel that packs members into the lanes workspace and resynchronises their sines
    (``libm`` as in :class:`KernelSpec`)."""
    key = ("resync", amp_per_term, libm)
    kernel = workspace.kernels.get(key)
    if kernel is None:
        built(f"resync kernel ({'amplitudes per term' if amp_per_term else 'one amplitude'}"
              f"{'' if libm else ', own sines'}), workspace {workspace.shape[0]} x {workspace.shape[1]}")
        kernel = workspace.kernels[key] = build_resync(workspace, amp_per_term, libm)
    return kernel

