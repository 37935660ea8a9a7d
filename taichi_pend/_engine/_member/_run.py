"""The member layout (a GPU's, and the direct method's everywhere): one thread per row of up to
``member_group`` pendulums (``_policy``) that share an excitation (the recurrence; s(t) computed once a
row) or per member (the direct method), the per-term state in kernel-local vectors.

:func:`make_run` builds a call's :class:`MemberRun`: a kernel per body (N, scheme and the
per-pendulum parameters read; see :meth:`MemberRun.bodies`), the members' arrays on the Taichi
side once, and launch rounds of :func:`member_stride` steps between which the host reads the
falls and re-packs the standing members (:func:`member_rows`).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from ..._config import PENDULUM_AXES, Numerics
from .. import _interp, _layout, _policy, _runtime
from .._kernels import KernelSpec, block_dim, built, describe
from .._layout import LayoutRun, fit_in_loop_limit, loop_limit_error, to_device
from .._members import Members, excitations, reads_of
from .._tifuncs import GRID_THREADS, numpy_real, real_type
from ._direct import build_direct
from ._kernels import build_recurrence, loop_iterations

__all__ = ["MemberRun", "get_advance_kernel", "launch_steps", "make_run",
           "member_rows", "member_spec", "member_stride"]


def make_run(members: Members, numerics: Numerics, arch: str, *, n_values=None, shared: bool | None = None,
             exponents: bool = False):
    """The :class:`MemberRun` of a call (see ``_driver.integrate`` for ``n_values``, ``shared``
    and ``exponents``): each member's K, its excitation (the recurrence; the direct method gives
    each member its own) and the call's kernel spec, checked before any kernel."""
    k_of = _interp.member_steps(members.omega, members.n_sines, numerics)
    excitation = excitations(members) if numerics.method == "recurrence" else np.arange(members.size)
    if shared is None:
        shared = bool(np.unique(excitation).size < members.size)
    spec = dataclasses.replace(member_spec(members, numerics, n_values, arch, k_of, excitation, shared),
                               exponents=exponents)
    return MemberRun(members, numerics, spec, k_of, excitation)


def get_advance_kernel(spec: KernelSpec):
    """The compiled one-thread-per-member kernel for ``spec`` (direct method, or the recurrence
    in the member layout) in this runtime."""
    return _build_member(spec, _runtime.runtime_info()["epoch"])


@functools.cache
def _build_member(spec: KernelSpec, epoch: int):  # epoch: a re-init invalidates compiled kernels
    built(describe(spec))
    if spec.method == "direct":
        return build_direct(spec)
    return build_recurrence(spec)


def launch_steps(n_steps: int, resync_every: int, launches: int | None = None) -> int:
    """Steps per launch of the member layout: whole resync segments, enough of them that
    ``n_steps`` take at most ``launches`` (default: the policy's ``member_launches``) launches."""
    launches = _policy.current().member_launches if launches is None else launches
    segments = -(-n_steps // resync_every)
    return resync_every * max(1, -(-segments // launches))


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
        return loop_iterations(spec, steps, period, n, rows)

    direct = spec.method == "direct"
    unit = 1 if direct else min(R, numerics.n_steps)  # a launch starts at a resync step
    fit = fit_in_loop_limit(cost, unit, stride, limit)
    if fit is None:
        raise loop_limit_error(numerics, spec.method, cost(unit), limit,
                                None if direct else (lambda r: cost(min(r, numerics.n_steps), r)))
    return fit


def member_spec(members: Members, numerics: Numerics, n_values, arch: str, k_of: np.ndarray,
                 excitation: np.ndarray, shared: bool = True) -> KernelSpec:
    """The spec of the one-thread-per-member kernels of a call (the driver builds one kernel
    per (N, scheme) from it, :func:`group_spec`); refuses members whose N is not among the
    call's ``n_values``.  Where the call is ``shared``, a thread of the recurrence steps up to
    the policy's ``member_group`` pendulums of one ``excitation`` (:func:`excitations`), else one.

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
                      group=_policy.current().member_group if recurrence and shared else 1,
                      libm=_layout.libm_sines(arch))


#: The sets of per-pendulum parameters a kernel may read (``Members.kernel_reads``)
READ_SETS = 1 << len(PENDULUM_AXES)


def body_spec(spec: KernelSpec, body: int) -> KernelSpec:
    """The kernel of one body (:meth:`MemberRun.bodies`): the direct method's of one set of
    per-pendulum parameters read; the recurrence's of one N, scheme and such set."""
    if spec.method == "direct":
        return dataclasses.replace(spec, reads=reads_of(body))
    return dataclasses.replace(group_spec(spec, body // (2 * READ_SETS), bool(body % 2)),
                               reads=reads_of(body // 2 % READ_SETS))


def group_spec(spec: KernelSpec, n: int, interpolated: bool) -> KernelSpec:
    """The recurrence kernel of the members with N = ``n`` and f ``interpolated`` (K > 0) or
    summed (K = 0), from the spec of the whole call (which checked that every N is compiled)."""
    return dataclasses.replace(spec, n_sines=(n,), n_interpolated=(n,) if interpolated else (),
                               points=spec.points if interpolated else 0)


def member_rows(key: np.ndarray, excitation: np.ndarray, live: np.ndarray, group: int) -> np.ndarray:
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


class MemberRun(LayoutRun):
    """One thread per member (the direct method) or per row of up to ``spec.group`` pendulums
    that share an excitation (the member layout of the recurrence: s(t) computed once a row).

    Each launch round advances the standing members, packed in the order of their body (the
    kernel: N, scheme and parameters read for the recurrence, parameters read for the direct
    method; a warp then runs one body) and K, by ``stride`` steps (whole resync segments: the
    recurrence kernel resynchronises itself at every multiple of resync_every), a launch per
    body on its range of the packed rows.  Pendulums with gamma = 0 (and every other
    per-pendulum parameter of ``PENDULUM_AXES`` at 0) run the paper's kernel whatever else the
    call holds.  Between rounds the host reads the fall steps back and packs the members still
    standing.  Nothing else crosses to the host: the members' arrays, c2, the weights and the
    state stay on the Taichi side.
    """

    @staticmethod
    def bodies(members: Members, k_of: np.ndarray, recurrence: bool) -> np.ndarray:
        """Each member's kernel: 2 (S N + reads) + (K > 0) for the recurrence, reads for the
        direct method (reads: its ``Members.kernel_reads``, one of S = :data:`READ_SETS`)."""
        reads = members.kernel_reads()
        if not recurrence:
            return reads
        return 2 * (READ_SETS * members.n_sines.astype(np.int64) + reads) + (k_of > 0)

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
        # a kernel per body present (see _kernels and _direct), built here, before the first launch
        self.body = self.bodies(members, k_of, self.recurrence)
        self.kernels = {int(b): get_advance_kernel(body_spec(spec, int(b))) for b in np.unique(self.body)}
        real = real_type(numerics.precision)
        np_real = numpy_real(numerics.precision)
        M = members.size
        # thread order: by body, N, K, then member index (stable), see segment
        self.key = (self.body * (int(members.n_sines.max()) + 1) + members.n_sines) * (_interp.K_MAX + 1) + k_of
        self.excitation, self.width = excitation, spec.group
        self.rows = np.zeros((M, spec.group) if self.recurrence else M, dtype=np.int32)
        self.d_rows = ti.ndarray(ti.i32, self.rows.shape)
        self.d_theta = to_device(ti, np.full(M, numerics.theta0, dtype=np_real), real)
        self.d_dtheta = to_device(ti, np.full(M, numerics.dtheta0, dtype=np_real), real)
        self.d_fallen = to_device(ti, np.zeros(M, dtype=np.int32), ti.i32)
        om, ph, amp = (to_device(ti, a, ti.f64) for a in (members.omega, members.phi, members.amp))
        d_pendulum = to_device(ti, members.table(), ti.f64)
        d_n = to_device(ti, members.n_sines, ti.i32)
        state = (self.d_theta, self.d_dtheta, self.d_fallen)
        # an exponent run's tracks (bits, crossings, first, latest crossing); one unread row else
        self.d_tracks = to_device(ti, np.zeros((M if spec.exponents else 1, 4)), ti.f64)
        if self.recurrence:
            dt = numerics.dt
            step = np.where(k_of > 0, k_of * dt, dt * 0.5)  # the recurrence's step per member, s
            c2 = to_device(ti, (2.0 * np.cos(members.omega * step[:, None])).astype(np_real), real)
            weights = to_device(ti, _interp.weight_table(_interp.K_MAX, _interp.POINTS).astype(np_real), real)
            scratch = tuple(ti.ndarray(real, (members.omega.shape[1], M)) for _ in range(2))
            self.fixed = (om, ph, amp, c2, weights, *scratch, d_pendulum, d_n, to_device(ti, k_of, ti.i32),
                          *state, self.d_tracks)
        else:
            self.fixed = (om, ph, amp, d_pendulum, d_n, *state)
        self.fallen = np.zeros(M, dtype=np.int32)

    def segment(self, k_start: int, n_seg: int) -> int:
        live = np.flatnonzero(self.fallen == 0)
        if self.recurrence:  # rows of pendulums that share an excitation
            rows = member_rows(self.key, self.excitation, live, self.width)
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

    def tracks(self):
        return self.d_tracks.to_numpy()
