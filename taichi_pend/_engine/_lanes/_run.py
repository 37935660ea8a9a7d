"""The lanes layout (the CPU's): the recurrence in SIMD batches of :data:`LANES` excitations
that share N (and K), each excitation one lane, its pendulums in rows under it.

:func:`make_run` builds a call's :class:`LanesRun`: the members' arrays on the Taichi side
once; each segment packs the standing pendulums (:func:`pack`), resynchronises their
excitations' sines in the workspace (``_workspace``) and launches once per scheme (summed,
interpolated) and set of per-pendulum parameters read (``Members.kernel_reads``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..._config import Numerics
from .. import _interp, _layout, _runtime
from .._kernels import KernelSpec, block_dim
from .._layout import LOOP_BUDGET, LayoutRun, loop_limit_error, to_device
from .._members import Members, excitations, reads_of
from .._tifuncs import numpy_real, real_type
from ._kernels import get_lanes_kernel, get_resync_kernel, lanes_grain, loop_iterations
from ._workspace import BATCHES, get_workspace

__all__ = ["LANES", "WORKSPACE_MEMBERS", "LanesRun", "Packing", "make_run", "members_that_fit", "pack"]

LANES = 16  # members per SIMD batch of the lanes kernel (two AVX-512 registers of float64)

#: Members (lanes) the workspace holds.  A launch packs fewer: see members_that_fit.
WORKSPACE_MEMBERS = BATCHES * LANES



def members_that_fit(n_values: int = 1) -> int:
    """Members of at most ``n_values`` distinct N that one launch of the lanes kernels holds
    (in the workspace's batches) whatever their K; more take turns.

    :func:`pack` starts each (N, K) group at a new batch, so a launch of G groups leaves at most
    LANES - 1 lanes of each empty; G <= n_values (K_MAX + 1), and G <= the members.  A scan whose
    chunks hold at most this many members (and N <= ``_workspace.MIN_TERMS``) launches each
    segment of a chunk once per scheme.
    """
    groups = n_values * (_interp.K_MAX + 1)
    return max(BATCHES, WORKSPACE_MEMBERS - (LANES - 1) * groups)



@dataclasses.dataclass(frozen=True)
class Packing:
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



def pack(n_sines: np.ndarray, k_of: np.ndarray, excitation: np.ndarray, rows: np.ndarray) -> Packing:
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
    return Packing(order=order, row=row_start[batch[of]] + rank, lane=slot[of] % LANES, member=member,
                    n_terms=np.repeat(values // (_interp.K_MAX + 1), per_group).astype(np.int32),
                    n_coarse=np.repeat(values % (_interp.K_MAX + 1), per_group).astype(np.int32),
                    row_start=row_start, n_rows=n_rows)



class LanesRun(LayoutRun):
    """The recurrence in the lanes layout: each segment packs the standing pendulums (their
    excitations into batches of LANES lanes that share N, and K for the interpolated scheme;
    see :func:`pack`), resynchronises the excitations' sines (in a Taichi kernel) and launches
    once per scheme (summed, interpolated)."""

    def __init__(self, members: Members, numerics: Numerics, arch: str, exponents: bool = False):
        self.members, self.numerics, self.arch = members, numerics, arch
        self.stride = numerics.resync_every  # a launch per segment
        M = members.size
        np_real = numpy_real(numerics.precision)
        dt = numerics.dt
        self.k_of = _interp.member_steps(members.omega, members.n_sines, numerics)
        self.excitation = excitations(members)
        self.reads = members.kernel_reads()
        self.table = members.table()  # the per-pendulum parameters, (M, P)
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
        # exponent runs: bits, crossings, first and latest crossing (none for any other run)
        self.tracks_ = np.zeros((M, 4) if exponents else (0, 4))
        self.spec = dict(model=numerics.model, method="recurrence", precision=numerics.precision,
                         layout="lanes", block_dim=block_dim(arch, "lanes"), libm=_layout.libm_sines(arch),
                         exponents=exponents)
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
                return loop_iterations(spec, steps, int(members.n_sines.max()), batches, k_max, rows)

            if cost(numerics.resync_every) > LOOP_BUDGET * limit:
                raise loop_limit_error(numerics, "recurrence", cost(numerics.resync_every), limit, cost)
        ti = _runtime.taichi()
        real = real_type(numerics.precision)
        self.device = tuple(to_device(ti, arr, dtype) for arr, dtype in (
            (members.omega, ti.f64), (members.phi, ti.f64), (members.amp, ti.f64), (c2_all, real)))

    def segment(self, k_start: int, n_seg: int) -> int:
        live = np.flatnonzero(self.fallen == 0)
        # a launch per set of per-pendulum parameters read: damping = 0 runs the undamped step
        for bits in np.unique(self.reads[live]):
            for interpolated in (False, True):
                rows = live[((self.k_of[live] > 0) == interpolated) & (self.reads[live] == bits)]
                if rows.size:
                    spec = KernelSpec(points=_interp.POINTS if interpolated else 0, reads=reads_of(bits), **self.spec)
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
        packing = pack(members.n_sines, self.k_of, self.excitation, rows)
        B, order, row, lane = packing.n_batches, packing.order, packing.row, packing.lane
        n_max = members.omega.shape[1]
        ws = get_workspace(spec.precision, LANES, n_max)
        kernel = get_lanes_kernel(spec, ws)
        resync = get_resync_kernel(ws, members.amp.shape[1] > 1, spec.libm)
        t_u, t_v = self._resync_times(packing.member, k_start, bool(spec.points))
        R = packing.total_rows
        amp, pendulum = np.zeros((R, LANES)), np.zeros((R, LANES, self.table.shape[1]))
        th = np.zeros((R, LANES), dtype=self.theta.dtype)
        pv = np.zeros((R, LANES), dtype=self.theta.dtype)
        state = np.full((R, LANES), -1, dtype=np.int32)
        amp[row, lane] = self.scale[order]
        pendulum[row, lane] = self.table[order]
        th[row, lane] = self.theta[order]
        pv[row, lane] = self.dtheta[order]
        state[row, lane] = 0
        tracks = np.zeros((R, LANES, 4) if spec.exponents else (1, 1, 4))
        if spec.exponents:
            tracks[row, lane] = self.tracks_[order]
        turn = ws.shape[0]
        for b0 in range(0, B, turn):
            b1 = min(B, b0 + turn)
            lanes = slice(b0 * LANES, b1 * LANES)
            resync(*self.device, packing.member[lanes], t_u[lanes], t_v[lanes], b1 - b0, n_max)
            # the rows are addressed from row_start, so every turn takes the whole row arrays
            kernel(b1 - b0, lanes_grain(self.arch, b1 - b0), packing.n_terms[b0:b1], packing.n_coarse[b0:b1],
                   packing.row_start[b0:b1], packing.n_rows[b0:b1], amp, pendulum, th, pv, state, tracks,
                   k_start, n_seg, self.numerics.dt)
        if spec.exponents:
            self.tracks_[order] = tracks[row, lane]
        self.theta[order] = th[row, lane]
        self.dtheta[order] = pv[row, lane]
        self.fallen[order] = state[row, lane]

    def state(self):
        """(fall step or 0, theta, theta') per member, as NumPy arrays."""
        return self.fallen.astype(np.int64), self.theta, self.dtheta

    def tracks(self):
        return self.tracks_



def make_run(members: Members, numerics: Numerics, arch: str, exponents: bool = False) -> LanesRun:
    """The :class:`LanesRun` of a call of the recurrence (checked against the device's loop
    limit before any kernel); ``exponents``: an exponent run (see ``KernelSpec``)."""
    return LanesRun(members, numerics, arch, exponents)
