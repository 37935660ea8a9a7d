"""The dispatcher: pick a layout for a call, build its run (``_lanes.make_run`` or
``_member.make_run``, each a :class:`._layout.LayoutRun`) and drive it segment by segment until
every member has fallen or the horizon is reached; collect the survival times.

The layouts are the two ways of mapping members to threads: ``lanes`` (SIMD batches of
excitations, the recurrence's default on the CPU; a launch per resync segment) and ``member``
(a thread per row of pendulums, a GPU's default and the direct method's everywhere; launch
rounds of many segments).  Both re-pack the standing members between launches.  A new layout
is a subpackage with a ``make_run`` and an entry in :func:`_make_run`.
"""

from __future__ import annotations

import time

import numpy as np

from .._config import PENDULUM_COLUMNS, Numerics
from . import _lanes, _layout, _member, _runtime
from ._kernels import on_build
from ._lanes import LANES, WORKSPACE_MEMBERS, members_that_fit
from ._members import MemberResult, Members
from ._policy import LAYOUTS
from ._policy import current as current_policy
from ._tifuncs import numpy_real

__all__ = ["integrate", "member_bytes", "members_that_fit", "LANES", "WORKSPACE_MEMBERS"]


def member_bytes(n_max: int, amp_cols: int, precision: str) -> int:
    """Memory one member of up to ``n_max`` terms needs while integrated, in bytes.

    Its omega, phi and amplitude (``amp_cols`` columns) in float64 on the host and the Taichi
    side, its per-pendulum parameters (``PENDULUM_COLUMNS``: omega0^2, damping, ...) there and in
    the host's table of them, N, its state (theta, theta', fall step, tau), and the larger of the two
    layouts' per-term scratch: the lanes layout's c2 (host and Taichi side), its share of the
    workspace fields (:func:`._lanes.member_share`) and the packing arrays of a launch; the
    member layout's c2 (host and Taichi side) and the u, v scratch of its resync (Taichi side),
    within the five per term counted.  An exponent run's tracks (32 bytes a member, host and
    Taichi side) lie within the margin below.  The workspace itself, of a fixed size, is
    :func:`._lanes._workspace.floor_bytes`, held once per process; its share counted per member as well
    is a margin.
    """
    real = np.dtype(numpy_real(precision)).itemsize
    columns = len(PENDULUM_COLUMNS)
    inputs = 2 * 8 * (2 * n_max + amp_cols) + 3 * 8 * columns + 4
    state = 4 * real + 16
    # per lane: member, t_u, t_v, A, sort keys, slots, rows and the parameters; theta, theta'
    packing = (8 + columns) * 8 + 2 * real
    lanes = real * n_max * 2 + _lanes.member_share(precision, n_max) + packing
    member = real * n_max * 5
    return inputs + state + max(lanes, member)


def integrate(members: Members, numerics: Numerics, *, n_values=None, progress=None,
              layout: str | None = None, shared: bool | None = None, exponents: bool = False) -> MemberResult:
    """See :func:`_integrate`; runs on the thread Taichi may be used from."""
    return _runtime.on_taichi_thread(_integrate, members, numerics, n_values=n_values, progress=progress,
                                     layout=layout, shared=shared, exponents=exponents)


def _integrate(members: Members, numerics: Numerics, *, n_values=None, progress=None,
               layout: str | None = None, shared: bool | None = None, exponents: bool = False) -> MemberResult:
    """Launch the kernels until every member has fallen or n_steps are done.

    Parameters
    ----------
    layout : {"lanes", "member"}, optional
        Kernel layout of the recurrence (see :class:`KernelSpec`); results are the same.
        Default: the work policy's, else "lanes" on the CPU (SIMD), "member" on a GPU.
        The direct method always runs one thread per member.
    n_values : tuple of int, optional
        Distinct N of the call (default: those in ``members``); a scan passes its global set,
        which also decides which N the member layout may interpolate, the same for every chunk.
        A member whose N is not among them raises ``ValueError`` before any kernel runs.
    progress : tqdm-like, optional
        Receives ``update(member_steps)`` after every launch of the lanes layout (a resync
        segment) and every launch round of the member layout (whole segments, up to
        1/``member_launches`` of the horizon, ``_policy``).
    shared : bool, optional
        Whether pendulums share excitations, which decides the member layout's rows (up to
        the policy's ``member_group`` pendulums a thread, or one: a kernel that pays only where they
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
    if not _layout.libm_sines(arch):
        _layout.check_phase_range(members, numerics)
    if layout is None:
        layout = current_policy().layout or ("lanes" if arch == "cpu" else "member")

    def make_run():
        if numerics.method == "recurrence" and layout == "lanes":
            return _lanes.make_run(members, numerics, arch, exponents)
        return _member.make_run(members, numerics, arch, n_values=n_values, shared=shared, exponents=exponents)
    run = _run_segments(make_run, members.size, numerics, progress)
    fallen, theta, dtheta = run.state()
    fell = fallen > 0
    tau = np.where(fell, fallen, numerics.n_steps).astype(np.int64)
    return MemberResult(tau=tau, fell=fell, theta=theta.astype(np.float64), dtheta=dtheta.astype(np.float64),
                        tracks=run.tracks() if exponents else None)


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

