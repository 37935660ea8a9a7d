"""Member-level driver: launch the segment kernels until every member has fallen or the
horizon is reached, and collect the survival times.

One loop (:func:`_run_segments`) drives both layouts through a small run object, launch by
launch: :class:`_MemberRun` (one thread per member: the member layout of the recurrence and the
direct method; a launch round spans many resynchronisation segments, :data:`MEMBER_LAUNCHES`
per integration, with one launch per (N, scheme) of the recurrence) and :class:`_LanesRun`
(the recurrence in SIMD batches of LANES members; a launch per segment).  Both re-pack the
standing members between launches.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from .._config import Numerics, keyword_signature, route_keywords
from . import _interp, _lanes_kernels, _member_kernels, _runtime, _workspace
from ._kernels import (
    KernelSpec,
    block_dim,
    get_advance_kernel,
    get_lanes_kernel,
    get_resync_kernel,
    lanes_grain,
    on_build,
)
from ._members import MemberResult, Members, prepare_members
from ._sin import PHASE_RANGE
from ._tifuncs import GRID_THREADS, numpy_real, real_type
from ._workspace import get_workspace

__all__ = ["integrate", "member_bytes", "members_that_fit", "simulate", "LANES", "MEMBER_LAUNCHES",
           "WORKSPACE_MEMBERS"]

#: Launch rounds of the member layout per integration (at most; fewer when the horizon holds
#: fewer resync segments; a round launches one kernel per (N, scheme) present, on its own range
#: of the packed members): between two, the driver reads which members fell and re-packs the
#: standing ones, so that a warp does not keep running for one standing member among 31 fallen
#: ones.  More rounds re-pack more often but wait on the host more (each round ends with a
#: device-to-host copy of the fall steps); 16 keep the idle part of a warp below ~1/16 of the
#: run for falls spread over the horizon, at 16 host round trips (one round per segment would
#: make 2000 of them in a 1e5-step float32 run, whose segments are 50 steps).  On a device that
#: ends loops early (llvmpipe) the rounds are shorter (:func:`member_stride`).  Results do not
#: depend on it.
MEMBER_LAUNCHES = 16
#: Pendulums a thread of the member layout's recurrence steps through one computation of their
#: shared excitation s(t) (a row; see :func:`_member_rows`), where members share one: the cells
#: of a scan that differ in amplitude, epsilon or length, a threshold search's amplitudes.  Each
#: row costs one s and G pendulum steps, so the excitation's work falls G-fold while the
#: threads stay many (51 amplitudes make 13 rows, not one thread).  Fall steps do not depend on
#: the width; final angles move in their last bits with it (fast math sums the terms in another
#: order), which is why a scan and a search fix it per grid (see :func:`_integrate`'s ``shared``).
MEMBER_GROUP = 4
LANES = 16  # members per SIMD batch of the lanes kernel (two AVX-512 registers of float64)
LAYOUTS = ("lanes", "member")
#: Members (lanes) the workspace holds.  A launch packs fewer: see members_that_fit.
WORKSPACE_MEMBERS = _workspace.BATCHES * LANES


def members_that_fit(n_values: int = 1) -> int:
    """Members of at most ``n_values`` distinct N that one launch of the lanes kernels holds
    (in the workspace's batches) whatever their K; more take turns.

    :func:`_pack` starts each (N, K) group at a new batch, so a launch of G groups leaves at most
    LANES - 1 lanes of each empty; G <= n_values (K_MAX + 1), and G <= the members.  A scan whose
    chunks hold at most this many members (and N <= ``_workspace.MIN_TERMS``) launches each
    segment of a chunk once per scheme.
    """
    groups = n_values * (_interp.K_MAX + 1)
    return max(_workspace.BATCHES, WORKSPACE_MEMBERS - (LANES - 1) * groups)


def member_bytes(n_max: int, amp_cols: int, precision: str) -> int:
    """Memory one member of up to ``n_max`` terms needs while integrated, in bytes.

    Its omega, phi, amplitude (``amp_cols`` columns), omega0^2 and damping in float64 on the host and
    the Taichi side, N, its state (theta, theta', fall step, tau), and the larger of the two
    layouts' per-term scratch: the lanes layout's c2 (host and Taichi side), its share of the
    workspace fields (:func:`._workspace.member_share`) and the packing arrays of a launch; the
    member layout's c2 (host and Taichi side) and the u, v scratch of its resync (Taichi side),
    within the five per term counted.  The workspace itself, of a fixed size, is
    :func:`._workspace.floor_bytes`, held once per process; its share counted per member as well
    is a margin.
    """
    real = np.dtype(numpy_real(precision)).itemsize
    inputs = 2 * 8 * (2 * n_max + amp_cols + 2) + 4
    state = 4 * real + 16
    packing = 10 * 8 + 2 * real  # per lane: member, t_u, t_v, omega0^2, A, sort keys, slots, rows; theta, theta'
    lanes = real * n_max * 2 + _workspace.member_share(precision, n_max) + packing
    member = real * n_max * 5
    return inputs + state + max(lanes, member)


def integrate(members: Members, numerics: Numerics, *, n_values=None, progress=None,
              layout: str | None = None, shared: bool | None = None) -> MemberResult:
    """See :func:`_integrate`; runs on the thread Taichi may be used from."""
    return _runtime.on_taichi_thread(_integrate, members, numerics, n_values=n_values, progress=progress,
                                     layout=layout, shared=shared)


def _integrate(members: Members, numerics: Numerics, *, n_values=None, progress=None,
               layout: str | None = None, shared: bool | None = None) -> MemberResult:
    """Launch the kernels until every member has fallen or n_steps are done.

    Parameters
    ----------
    layout : {"lanes", "member"}, optional
        Kernel layout of the recurrence (see :class:`KernelSpec`); results are the same.
        Default: "lanes" on the CPU (SIMD across members), "member" on a GPU (a thread each).
        The direct method always runs one thread per member.
    n_values : tuple of int, optional
        Distinct N of the call (default: those in ``members``); a scan passes its global set,
        which also decides which N the member layout may interpolate, the same for every chunk.
        A member whose N is not among them raises ``ValueError`` before any kernel runs.
    progress : tqdm-like, optional
        Receives ``update(member_steps)`` after every launch of the lanes layout (a resync
        segment) and every launch round of the member layout (whole segments, up to
        1/:data:`MEMBER_LAUNCHES` of the horizon).
    shared : bool, optional
        Whether pendulums share excitations, which decides the member layout's rows (up to
        :data:`MEMBER_GROUP` pendulums a thread, or one: a kernel that pays only where they
        share); default: whether any of ``members`` do (so ``simulate``'s final angles may move
        in their last bits with the other members of its call).  A scan passes whether its
        grid's cells share any, and a threshold search whether its amplitudes are one per
        member, the same for every chunk, so that a member's arithmetic does not depend on the
        chunk.
    """
    if layout is not None and layout not in LAYOUTS:
        raise ValueError(f"layout={layout!r} is not one of {LAYOUTS}; leave it out for the arch's default")
    _runtime.ensure_init()
    arch = _runtime.runtime_info()["arch"]
    if not libm_sines(arch):
        _check_phase_range(members, numerics)
    if layout is None:
        layout = "lanes" if arch == "cpu" else "member"
    if numerics.method == "recurrence" and layout == "lanes":
        def make_run():
            return _LanesRun(members, numerics, arch)
    else:
        k_of = _interp.member_steps(members.omega, members.n_sines, numerics)
        excitation = excitations(members) if numerics.method == "recurrence" else np.arange(members.size)
        if shared is None:
            shared = bool(np.unique(excitation).size < members.size)
        spec = _member_spec(members, numerics, n_values, arch, k_of, excitation, shared)

        def make_run():
            return _MemberRun(members, numerics, spec, k_of, excitation)
    run = _run_segments(make_run, members.size, numerics, progress)
    fallen, theta, dtheta = run.state()
    fell = fallen > 0
    tau = np.where(fell, fallen, numerics.n_steps).astype(np.int64)
    return MemberResult(tau=tau, fell=fell, theta=theta.astype(np.float64), dtheta=dtheta.astype(np.float64))


def _run_segments(make_run, n_members: int, numerics: Numerics, progress):
    """Build the run (``make_run()``) and call its ``segment(k_start, n_seg)`` (which returns
    the members still standing) for launches of ``run.stride`` steps (for the recurrence a
    multiple of resync_every) until none stands or n_steps are done; return the run.
    ``progress`` counts n_members steps per step, the steps the fallen members skip included.
    Kernels built (a first run compiles them) are announced to ``progress`` (its
    ``compiling(description)``, where it has one), and the time of the segment that built them
    (from the run's construction on, for the first) goes to its ``kernels_ready(seconds)``, so
    that an ETA counts the integration alone."""
    compiling = getattr(progress, "compiling", None)
    ready = getattr(progress, "kernels_ready", None)
    built = []

    def note(description):
        if compiling is not None:
            compiling(description)
        built.append(description)

    done = 0
    with on_build(note):
        before, t0 = 0, time.perf_counter()
        run = make_run()
        standing = n_members
        for k_start in range(0, numerics.n_steps, run.stride):
            if standing == 0:
                break
            n_seg = min(run.stride, numerics.n_steps - k_start)
            standing = run.segment(k_start, n_seg)
            if ready is not None and len(built) > before:
                ready(time.perf_counter() - t0)
            done = k_start + n_seg
            if progress is not None:
                progress.update(n_members * n_seg)
            before, t0 = len(built), time.perf_counter()
    if progress is not None and done < numerics.n_steps:
        progress.update(n_members * (numerics.n_steps - done))
    return run


def launch_steps(n_steps: int, resync_every: int, launches: int | None = None) -> int:
    """Steps per launch of the member layout: whole resync segments, enough of them that
    ``n_steps`` take at most ``launches`` (default :data:`MEMBER_LAUNCHES`) launches."""
    launches = MEMBER_LAUNCHES if launches is None else launches
    segments = -(-n_steps // resync_every)
    return resync_every * max(1, -(-segments // launches))


def _check_phase_range(members: Members, numerics: Numerics) -> None:
    """Refuse phases omega_i t + phi_i beyond ``_sin.PHASE_RANGE``, where the kernels' own sine
    (every arch but the CPU) no longer holds its bound: only phases phi far outside [-pi, pi]
    reach it (omega dt <= MAX_OMEGA_DT and n_steps <= MAX_STEPS keep omega t below 2.2e8 rad)."""
    cols = np.arange(members.phi.shape[1])[None, :] < members.n_sines[:, None]
    phi = float(np.max(np.abs(np.where(cols, members.phi, 0.0))))
    look_back = (_interp.POINTS // 2 + 1) * _interp.K_MAX  # the interpolation's resync starts before k
    reach = members.max_omega() * numerics.dt * (numerics.n_steps + look_back) + phi
    if reach > PHASE_RANGE:
        raise ValueError(f"phi up to {phi:.4g} rad: the phases omega_i t + phi_i reach {reach:.4g} rad, beyond "
                         f"the {PHASE_RANGE:.4g} rad over which the GPU kernels' sine holds its bound; give phi "
                         "in [-pi, pi] (phi mod 2 pi is the same excitation) or use arch='cpu'")


def libm_sines(arch: str) -> bool:
    """Whether the kernels on ``arch`` take their float64 sines from libm: on the CPU only; every
    GPU arch runs the package's own (see :class:`KernelSpec`, ``libm``)."""
    return arch == "cpu"


#: Share of a device's loop limit (``_runtime.loop_limit``) one launch may use; the kernels'
#: counts are upper bounds already, the rest is margin.
LOOP_BUDGET = 0.9


def _fit_in_loop_limit(cost, unit: int, longest: int, limit: int) -> int | None:
    """The most steps, ``longest`` or a multiple of ``unit`` below it, whose ``cost(steps)``
    stays within :data:`LOOP_BUDGET` of ``limit``; None if not even ``unit`` does.  ``cost``
    is non-decreasing in the steps."""
    budget = int(LOOP_BUDGET * limit)
    if cost(min(unit, longest)) > budget:
        return None
    if cost(longest) <= budget:
        return longest
    lo, hi = 1, longest // unit  # in units: lo fits; the largest that does
    while lo < hi:
        mid = (lo + hi + 1) // 2
        lo, hi = (mid, hi) if cost(mid * unit) <= budget else (lo, mid - 1)
    return lo * unit


def _loop_limit_error(numerics: Numerics, method: str, need: int, limit: int, period_cost) -> ValueError:
    """A run the device's loop limit cannot hold: its shortest launch needs ``need`` loop
    iterations; ``period_cost(R)`` is that with resync period R (None for the direct method,
    whose cost does not depend on it)."""
    device = _runtime.runtime_info()["device"]
    head = f"{device} ends a kernel thread's loops after {limit} iterations, silently, and "
    if period_cost is None:
        return ValueError(head + f"one step of method='direct' here runs {need}: use method='recurrence' or "
                          "arch='cpu'")
    fits = _fit_in_loop_limit(lambda r: period_cost(r), 1, numerics.resync_every, limit)
    fix = (f"use resync_every <= {fits} there (results move in their last bits with it), or arch='cpu'"
           if fits else "use arch='cpu'")
    return ValueError(head + f"one resync segment of resync_every={numerics.resync_every} steps here runs up to "
                      f"{need}: {fix}")


def member_stride(spec: KernelSpec, numerics: Numerics, members: Members, limit: int | None) -> int:
    """Steps per launch of the one-thread-per-member kernels: :func:`launch_steps`, and where
    the device ends loops after ``limit`` iterations (llvmpipe), short enough that every launch
    stays within :data:`LOOP_BUDGET` of it (the recurrence in whole resync segments, the
    direct method any length; a launch holds at most GRID_THREADS rows there, one a thread).
    Raises ``ValueError`` before any kernel where even the shortest launch is too long."""
    R = numerics.resync_every
    stride = launch_steps(numerics.n_steps, R)
    if not limit:
        return stride
    n = int(members.n_sines.max())
    rows = min(members.size, GRID_THREADS)

    def cost(steps, period=R):
        return _member_kernels.loop_iterations(spec, steps, period, n, rows)

    direct = spec.method == "direct"
    unit = 1 if direct else min(R, numerics.n_steps)  # a launch starts at a resync step
    fit = _fit_in_loop_limit(cost, unit, stride, limit)
    if fit is None:
        raise _loop_limit_error(numerics, spec.method, cost(unit), limit,
                                None if direct else (lambda r: cost(min(r, numerics.n_steps), r)))
    return fit


def _member_spec(members: Members, numerics: Numerics, n_values, arch: str, k_of: np.ndarray,
                 excitation: np.ndarray, shared: bool = True) -> KernelSpec:
    """The spec of the one-thread-per-member kernels of a call (the driver builds one kernel
    per (N, scheme) from it, :func:`_group_spec`); refuses members whose N is not among the
    call's ``n_values``.  Where the call is ``shared``, a thread of the recurrence steps up to
    :data:`MEMBER_GROUP` pendulums of one ``excitation`` (:func:`excitations`), else one.

    With a nonzero ``excitation_tol`` the N that may interpolate f (any K <= K_MAX cheaper than
    summing, :func:`._interp.uses_interpolation`) get an interpolated kernel too: that depends
    on ``n_values`` and the numerics alone, so every chunk of a scan treats an N alike.
    """
    recurrence = numerics.method == "recurrence"
    present = tuple(int(n) for n in np.unique(members.n_sines))
    if n_values is None:
        n_values = present
    n_values = tuple(sorted(set(int(n) for n in n_values)))
    missing = sorted(set(present) - set(n_values))
    if recurrence and missing:
        raise ValueError(f"members with n_sines in {missing} are not among n_values={n_values}, the "
                         "N of this call; pass n_values holding every member's N "
                         "(or leave it out)")
    points = _interp.POINTS if recurrence and numerics.excitation_tol > 0 else 0
    interpolated = ()
    if points:
        may = _interp.uses_interpolation(np.full(len(n_values), _interp.K_MAX), np.asarray(n_values),
                                         numerics.resync_every)
        interpolated = tuple(n for n, use in zip(n_values, np.atleast_1d(may), strict=True) if use)
        stray = sorted(set(int(n) for n in members.n_sines[k_of > 0]) - set(interpolated))
        if stray:  # K is non-increasing in cost, so K_MAX decides: an inconsistent cost model
            raise RuntimeError(f"members with N in {stray} interpolate f, but uses_interpolation(K_MAX) "
                               "says N never does; _interp's cost model is inconsistent")
    return KernelSpec(model=numerics.model, method=numerics.method, precision=numerics.precision,
                      layout="member", block_dim=block_dim(arch, "member"),
                      n_sines=n_values if recurrence else (), n_interpolated=interpolated,
                      points=points if interpolated else 0, amp_per_term=members.amp.shape[1] > 1,
                      group=MEMBER_GROUP if recurrence and shared else 1,
                      libm=libm_sines(arch))


def _body_spec(spec: KernelSpec, body: int) -> KernelSpec:
    """The kernel of one body (:meth:`_MemberRun.bodies`): the direct method's, damped or not;
    the recurrence's of one N, scheme and damping."""
    if spec.method == "direct":
        return dataclasses.replace(spec, damped=bool(body))
    return dataclasses.replace(_group_spec(spec, body // 4, bool(body % 2)), damped=bool(body // 2 % 2))


def _group_spec(spec: KernelSpec, n: int, interpolated: bool) -> KernelSpec:
    """The recurrence kernel of the members with N = ``n`` and f ``interpolated`` (K > 0) or
    summed (K = 0), from the spec of the whole call (which checked that every N is compiled)."""
    return dataclasses.replace(spec, n_sines=(n,), n_interpolated=(n,) if interpolated else (),
                               points=spec.points if interpolated else 0)


def _to_device(ti, arr, dtype):
    nd = ti.ndarray(dtype, arr.shape)
    nd.from_numpy(np.ascontiguousarray(arr))
    return nd


def _member_rows(key: np.ndarray, excitation: np.ndarray, live: np.ndarray, group: int) -> np.ndarray:
    """The standing members ``live`` in the rows of a member-layout launch, shape (T, group),
    -1 for an empty place: in the order of their ``key`` (the kernel and K: the rows of one
    kernel together), each excitation's pendulums of one key in rows of ``group`` (the last one
    may hold fewer), in member order within one."""
    order = live[np.lexsort((live, excitation[live], key[live]))]
    ex, kk = excitation[order], key[order]
    first = np.flatnonzero(np.r_[True, (ex[1:] != ex[:-1]) | (kk[1:] != kk[:-1])])  # one key, one excitation
    count = np.diff(np.r_[first, order.size])
    rank = np.arange(order.size) - np.repeat(first, count)  # the pendulum's place in its excitation
    per = -(-count // group)  # rows per excitation
    row = np.repeat(np.cumsum(per) - per, count) + rank // group
    rows = np.full((int(per.sum()), group), -1, dtype=np.int32)
    rows[row, rank % group] = order
    return rows


class _MemberRun:
    """One thread per member (the direct method) or per row of up to ``spec.group`` pendulums
    that share an excitation (the member layout of the recurrence: s(t) computed once a row).

    Each launch round advances the standing members, packed in the order of their body (the
    kernel: N, scheme and damping for the recurrence, damping for the direct method; a warp then
    runs one body) and K, by ``stride`` steps (whole resync segments: the recurrence kernel
    resynchronises itself at every multiple of resync_every), a launch per body on its range of
    the packed rows.  Pendulums with gamma = 0 run the undamped kernel whatever else the call
    holds.  Between rounds the host reads the fall steps back and packs the members still
    standing.  Nothing else crosses to the host: the members' arrays, c2, the weights and the
    state stay on the Taichi side.
    """

    @staticmethod
    def bodies(members: Members, k_of: np.ndarray, recurrence: bool) -> np.ndarray:
        """Each member's kernel: 4 N + 2 damped + (K > 0) for the recurrence, damped for the
        direct method."""
        damped = (members.damping > 0).astype(np.int64)
        if not recurrence:
            return damped
        return 4 * members.n_sines.astype(np.int64) + 2 * damped + (k_of > 0)

    def __init__(self, members: Members, numerics: Numerics, spec: KernelSpec, k_of: np.ndarray,
                 excitation: np.ndarray):
        ti = _runtime.taichi()
        self.numerics = numerics
        self.recurrence = spec.method == "recurrence"
        # steps per launch round first: a device's loop limit may refuse the run (before any
        # kernel); where it holds, a launch takes one row a thread
        limit = _runtime.loop_limit()
        self.stride = member_stride(spec, numerics, members, limit)
        self.max_rows = GRID_THREADS if limit else max(1, members.size)
        # a kernel per body present (see _member_kernels), built here, before the first launch
        self.body = self.bodies(members, k_of, self.recurrence)
        self.kernels = {int(b): get_advance_kernel(_body_spec(spec, int(b))) for b in np.unique(self.body)}
        real = real_type(numerics.precision)
        np_real = numpy_real(numerics.precision)
        M = members.size
        # thread order: by body, N, K, then member index (stable), see segment
        self.key = (self.body * (int(members.n_sines.max()) + 1) + members.n_sines) * (_interp.K_MAX + 1) + k_of
        self.excitation, self.width = excitation, spec.group
        self.rows = np.zeros((M, spec.group) if self.recurrence else M, dtype=np.int32)
        self.d_rows = ti.ndarray(ti.i32, self.rows.shape)
        self.d_theta = _to_device(ti, np.full(M, numerics.theta0, dtype=np_real), real)
        self.d_dtheta = _to_device(ti, np.full(M, numerics.dtheta0, dtype=np_real), real)
        self.d_fallen = _to_device(ti, np.zeros(M, dtype=np.int32), ti.i32)
        om, ph, amp = (_to_device(ti, a, ti.f64) for a in (members.omega, members.phi, members.amp))
        d_w0 = _to_device(ti, members.omega0_sq, ti.f64)
        d_gamma = _to_device(ti, members.damping, ti.f64)
        d_n = _to_device(ti, members.n_sines, ti.i32)
        state = (self.d_theta, self.d_dtheta, self.d_fallen)
        if self.recurrence:
            dt = numerics.dt
            step = np.where(k_of > 0, k_of * dt, dt * 0.5)  # the recurrence's step per member, s
            c2 = _to_device(ti, (2.0 * np.cos(members.omega * step[:, None])).astype(np_real), real)
            weights = _to_device(ti, _interp.weight_table(_interp.K_MAX, _interp.POINTS).astype(np_real), real)
            scratch = tuple(ti.ndarray(real, (members.omega.shape[1], M)) for _ in range(2))
            self.fixed = (om, ph, amp, c2, weights, *scratch, d_w0, d_gamma, d_n, _to_device(ti, k_of, ti.i32),
                          *state)
        else:
            self.fixed = (om, ph, amp, d_w0, d_gamma, d_n, *state)
        self.fallen = np.zeros(M, dtype=np.int32)

    def segment(self, k_start: int, n_seg: int) -> int:
        live = np.flatnonzero(self.fallen == 0)
        if self.recurrence:  # rows of pendulums that share an excitation
            rows = _member_rows(self.key, self.excitation, live, self.width)
            order = rows[:, 0]
        else:
            rows = order = live[np.argsort(self.key[live], kind="stable")]
        self.rows[:order.size] = rows
        self.d_rows.from_numpy(self.rows)
        R = self.numerics.resync_every
        assert not self.recurrence or k_start % R == 0, "a member-layout launch must start at a resync step"
        # the kernel holds steps in 32 bits: a period beyond 2^30 (> MAX_STEPS) resyncs only
        # at step 0 all the same
        tail = (k_start, n_seg, min(R, 1 << 30)) if self.recurrence else (k_start, n_seg)
        # a launch per body, each on its range of the sorted rows
        body = self.body[order]
        bounds = np.r_[np.flatnonzero(np.diff(body, prepend=-1)), order.size]  # where bodies begin
        ranges = [(int(lo), int(hi), self.kernels[int(body[lo])]) for lo, hi in zip(bounds[:-1], bounds[1:],
                                                                                    strict=True)]
        for lo, hi, kernel in ranges:
            for start in range(lo, hi, self.max_rows):  # one launch, or pieces a thread each
                kernel(self.d_rows, start, min(hi, start + self.max_rows) - start, *self.fixed, *tail,
                       self.numerics.dt)
        self.fallen = self.d_fallen.to_numpy()
        return int(np.count_nonzero(self.fallen == 0))

    def state(self):
        """(fall step or 0, theta, theta') per member, as NumPy arrays."""
        return self.d_fallen.to_numpy().astype(np.int64), self.d_theta.to_numpy(), self.d_dtheta.to_numpy()


#: Whether the kernels integrate every pendulum that shares an excitation from one computation
#: of it (see :func:`excitations`; the lanes layout in rows under a lane, the member layout in
#: rows of :data:`MEMBER_GROUP` a thread); fall steps do not depend on it (f = A s either way),
#: only the work does (and in the member layout of ``simulate`` the row width, see
#: :data:`MEMBER_GROUP`).  Off, every pendulum has an excitation of its own (for benchmarks).
SHARE_EXCITATIONS = True


def _row_hashes(key: np.ndarray) -> np.ndarray:
    """A 64-bit hash of each row of the uint64 array ``key`` (a weighted sum modulo 2^64)."""
    weights = np.random.default_rng(0).integers(1, 2**63, key.shape[1], dtype=np.uint64) | np.uint64(1)
    with np.errstate(over="ignore"):
        return (key * weights).sum(axis=1, dtype=np.uint64)


def excitations(members: Members) -> np.ndarray:
    """The excitation of each member, shape (M,) int64: the index of the first member with the
    same terms, so that members with equal excitations s(t) = sum_i sin(omega_i t + phi_i) share
    one (the same N, and the same omega_i and phi_i in their first N columns; bit for bit).
    Their f = A s differ in A only, and their omega0^2 may differ too: the cells of a scan that
    differ only in amplitude, epsilon or length, and the amplitudes of a threshold search.  With
    amplitudes per term (f = sum_i a_i sin) every member is its own.  ``members.excitation``,
    where its maker gives it (a scan's chunk: run r of every cell with the same draws), is
    taken as it is."""
    M = members.size
    if members.amp.shape[1] > 1 or not SHARE_EXCITATIONS or M == 1:
        return np.arange(M, dtype=np.int64)
    if members.excitation is not None:
        return members.excitation
    cols = np.arange(members.omega.shape[1])[None, :] < members.n_sines[:, None]
    key = np.ascontiguousarray(np.concatenate([members.n_sines[:, None].astype(np.float64),
                                               np.where(cols, members.omega, 0.0),
                                               np.where(cols, members.phi, 0.0)], axis=1)).view(np.uint64)
    # rows with equal hashes, checked equal bit for bit (a collision falls back to sorting the rows)
    _, first, inverse = np.unique(_row_hashes(key), return_index=True, return_inverse=True)
    shared = first[inverse.ravel()]
    if not np.array_equal(key, key[shared]):
        rows = key.view(np.dtype((np.void, key.itemsize * key.shape[1]))).ravel()
        _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
        shared = first[inverse.ravel()]
    return shared.astype(np.int64)


@dataclasses.dataclass(frozen=True)
class _Packing:
    """Standing pendulums packed into batches of LANES excitations that share (N, K).

    Lane q of batch b holds the terms of member ``member[b * LANES + q]`` (-1: an empty lane);
    batch b has ``n_rows[b]`` rows of pendulums from row ``row_start[b]``, and pendulum
    ``order[j]`` is lane ``lane[j]`` of row ``row[j]`` (the g-th pendulum of an excitation in row
    ``row_start[b] + g``); ``n_terms``, ``n_coarse``: N and K per batch."""

    order: np.ndarray
    row: np.ndarray
    lane: np.ndarray
    member: np.ndarray
    n_terms: np.ndarray
    n_coarse: np.ndarray
    row_start: np.ndarray
    n_rows: np.ndarray

    @property
    def n_batches(self) -> int:
        return int(self.n_rows.size)

    @property
    def total_rows(self) -> int:
        return int(self.n_rows.sum())


def _pack(n_sines: np.ndarray, k_of: np.ndarray, excitation: np.ndarray, rows: np.ndarray) -> _Packing:
    """Pack the pendulums ``rows``: their excitations grouped by (N, K), each group from a new
    batch, and within it by pendulum count (a batch's rows are its largest count, so that
    excitations of few standing pendulums do not share a batch with many)."""
    by_excitation = np.lexsort((rows, excitation[rows]))
    order = rows[by_excitation]
    ex = excitation[order]
    first = np.flatnonzero(np.r_[True, ex[1:] != ex[:-1]])
    count = np.diff(np.r_[first, order.size])
    rank = np.arange(order.size) - np.repeat(first, count)  # the pendulum's place in its excitation
    reps = ex[first]  # each excitation's first member, whose terms the lane holds
    nk = n_sines[reps].astype(np.int64) * (_interp.K_MAX + 1) + k_of[reps]
    e_sort = np.lexsort((count, nk))
    values, per_nk = np.unique(nk[e_sort], return_counts=True)
    per_group = -(-per_nk // LANES)  # batches per distinct (N, K)
    slot_sorted = np.empty(reps.size, dtype=np.int64)  # flat lane index of each excitation
    start_e, start_slot = 0, 0
    for n_e, nb in zip(per_nk, per_group, strict=True):
        slot_sorted[start_e:start_e + n_e] = start_slot + np.arange(n_e)
        start_e += n_e
        start_slot += nb * LANES
    slot = np.empty_like(slot_sorted)
    slot[e_sort] = slot_sorted
    n_batches = int(per_group.sum())
    batch = slot // LANES
    n_rows = np.zeros(n_batches, dtype=np.int32)
    np.maximum.at(n_rows, batch, count.astype(np.int32))
    row_start = (np.cumsum(n_rows) - n_rows).astype(np.int32)
    member = np.full(n_batches * LANES, -1, dtype=np.int32)
    member[slot] = reps
    of = np.repeat(np.arange(reps.size), count)  # each pendulum's excitation
    return _Packing(order=order, row=row_start[batch[of]] + rank, lane=slot[of] % LANES, member=member,
                    n_terms=np.repeat(values // (_interp.K_MAX + 1), per_group).astype(np.int32),
                    n_coarse=np.repeat(values % (_interp.K_MAX + 1), per_group).astype(np.int32),
                    row_start=row_start, n_rows=n_rows)


class _LanesRun:
    """The recurrence in the lanes layout: each segment packs the standing pendulums (their
    excitations into batches of LANES lanes that share N, and K for the interpolated scheme;
    see :func:`_pack`), resynchronises the excitations' sines (in a Taichi kernel) and launches
    once per scheme (summed, interpolated)."""

    def __init__(self, members: Members, numerics: Numerics, arch: str):
        self.members, self.numerics, self.arch = members, numerics, arch
        self.stride = numerics.resync_every  # a launch per segment
        M = members.size
        np_real = numpy_real(numerics.precision)
        dt = numerics.dt
        self.k_of = _interp.member_steps(members.omega, members.n_sines, numerics)
        self.excitation = excitations(members)
        # f = A s: A the member's amplitude, or 1 where the amplitudes are per term (in s)
        self.scale = members.amp[:, 0] if members.amp.shape[1] == 1 else np.ones(M)
        step = np.where(self.k_of > 0, self.k_of * dt, dt * 0.5)  # the recurrence's step per member, s
        # 2 cos(omega_i step) of the members whose terms a lane holds (the first of each excitation)
        held = np.unique(self.excitation)
        c2_all = np.zeros(members.omega.shape, dtype=np_real)
        c2_all[held] = 2.0 * np.cos(members.omega[held] * step[held, None])
        self.theta = np.full(M, numerics.theta0, dtype=np_real)
        self.dtheta = np.full(M, numerics.dtheta0, dtype=np_real)
        self.fallen = np.zeros(M, dtype=np.int32)
        self.spec = dict(model=numerics.model, method="recurrence", precision=numerics.precision,
                         layout="lanes", block_dim=block_dim(arch, "lanes"), libm=libm_sines(arch))
        # the member arrays on the Taichi side, once: each segment packs and resynchronises the
        # excitations there (see _kernels.get_resync_kernel)
        limit = _runtime.loop_limit()
        if limit:  # a launch per segment: each must stay within the device's loop limit
            batches = -(-M // LANES) + (_interp.K_MAX + 1) * np.unique(members.n_sines).size
            spec = KernelSpec(points=_interp.POINTS, **self.spec)
            k_max = int(self.k_of.max())
            rows = int(np.bincount(self.excitation).max())

            def cost(period):
                steps = min(period, numerics.n_steps)
                return _lanes_kernels.loop_iterations(spec, steps, int(members.n_sines.max()), batches, k_max, rows)

            if cost(numerics.resync_every) > LOOP_BUDGET * limit:
                raise _loop_limit_error(numerics, "recurrence", cost(numerics.resync_every), limit, cost)
        ti = _runtime.taichi()
        real = real_type(numerics.precision)
        self.device = tuple(_to_device(ti, arr, dtype) for arr, dtype in (
            (members.omega, ti.f64), (members.phi, ti.f64), (members.amp, ti.f64), (c2_all, real)))

    def segment(self, k_start: int, n_seg: int) -> int:
        live = np.flatnonzero(self.fallen == 0)
        damped = self.members.damping > 0  # a launch of their own: gamma = 0 runs the undamped step
        for friction in (False, True):
            for interpolated in (False, True):
                rows = live[((self.k_of[live] > 0) == interpolated) & (damped[live] == friction)]
                if rows.size:
                    spec = KernelSpec(points=_interp.POINTS if interpolated else 0, damped=friction, **self.spec)
                    self._launch(spec, rows, k_start, n_seg)
        return int(np.count_nonzero(self.fallen == 0))

    def _resync_times(self, member: np.ndarray, k_start: int, interpolated: bool):
        """The times of U and V (s) for the excitation in each lane (``member``, -1: empty)."""
        dt, P = self.numerics.dt, _interp.POINTS
        h = dt * 0.5
        held = member >= 0
        t_u, t_v = (np.zeros(member.size) for _ in range(2))
        if interpolated:
            # U, V start P/2 and P/2 + 1 coarse points before the segment (see the kernel)
            k = self.k_of[member[held]]
            k_u = k_start - (P // 2) * k
            t_u[held], t_v[held] = k_u * dt, (k_u - k) * dt
        else:
            t_u[held], t_v[held] = (2 * k_start) * h, (2 * k_start - 1) * h
        return t_u, t_v

    def _launch(self, spec: KernelSpec, rows: np.ndarray, k_start: int, n_seg: int) -> None:
        """Pack the pendulums ``rows``, resynchronise their excitations in the workspace, advance
        them by ``n_seg`` steps and scatter their state back.  A packing of more batches than
        the workspace holds runs in turns of its batches (each batch is independent: the
        results do not depend on the turns)."""
        members = self.members
        pack = _pack(members.n_sines, self.k_of, self.excitation, rows)
        B, order, row, lane = pack.n_batches, pack.order, pack.row, pack.lane
        n_max = members.omega.shape[1]
        ws = get_workspace(spec.precision, LANES, n_max)
        kernel = get_lanes_kernel(spec, ws)
        resync = get_resync_kernel(ws, members.amp.shape[1] > 1, spec.libm)
        t_u, t_v = self._resync_times(pack.member, k_start, bool(spec.points))
        R = pack.total_rows
        w0, amp, gamma = np.zeros((R, LANES)), np.zeros((R, LANES)), np.zeros((R, LANES))
        th = np.zeros((R, LANES), dtype=self.theta.dtype)
        pv = np.zeros((R, LANES), dtype=self.theta.dtype)
        state = np.full((R, LANES), -1, dtype=np.int32)
        w0[row, lane] = members.omega0_sq[order]
        amp[row, lane] = self.scale[order]
        if spec.damped:  # else the kernel does not read it
            gamma[row, lane] = members.damping[order]
        th[row, lane] = self.theta[order]
        pv[row, lane] = self.dtheta[order]
        state[row, lane] = 0
        turn = ws.shape[0]
        for b0 in range(0, B, turn):
            b1 = min(B, b0 + turn)
            lanes = slice(b0 * LANES, b1 * LANES)
            resync(*self.device, pack.member[lanes], t_u[lanes], t_v[lanes], b1 - b0, n_max)
            # the rows are addressed from row_start, so every turn takes the whole row arrays
            kernel(b1 - b0, lanes_grain(self.arch, b1 - b0), pack.n_terms[b0:b1], pack.n_coarse[b0:b1],
                   pack.row_start[b0:b1], pack.n_rows[b0:b1], w0, amp, gamma, th, pv, state, k_start, n_seg,
                   self.numerics.dt)
        self.theta[order] = th[row, lane]
        self.dtheta[order] = pv[row, lane]
        self.fallen[order] = state[row, lane]

    def state(self):
        """(fall step or 0, theta, theta') per member, as NumPy arrays."""
        return self.fallen.astype(np.int64), self.theta, self.dtheta


def simulate(omega, phi, amplitude, omega0_sq, *, n_sines=None, damping=0.0, numerics: Numerics | None = None,
             return_state: bool = False, **numerics_fields):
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
    **numerics_fields
        Fields of :class:`taichi_pend.Numerics` by name (``dt``, ``n_steps``, ``theta0``,
        ``dtheta0``, ``model``, ``method``, ``precision``, ``resync_every``,
        ``excitation_tol``); with ``numerics`` given too, they update it.
    return_state : bool
        Return a :class:`MemberResult` (tau, fell, final theta and dtheta) instead of tau.

    Returns
    -------
    tau : ndarray of int64, shape (M,)
        Survival time in steps; ``n_steps`` means the member never fell (a member falling at
        exactly the last step also has tau = n_steps; ``return_state`` tells them apart).
    """
    numerics = route_keywords("simulate", numerics_fields, numerics=(Numerics, numerics))["numerics"]
    members = prepare_members(omega, phi, amplitude, omega0_sq, n_sines, damping)
    numerics.check_resolution(members.max_omega(), members.max_rate_sq(), float(members.damping.max()))
    result = integrate(members, numerics)
    return result if return_state else result.tau


simulate.__signature__ = keyword_signature(simulate, Numerics,
                                           leading=("omega", "phi", "amplitude", "omega0_sq", "n_sines", "damping"))
