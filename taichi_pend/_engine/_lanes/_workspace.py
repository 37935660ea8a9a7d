"""Field scratch for the lanes kernels, allocated per size and reused across launches, and its
memory model.

Taichi generates far better CPU code for fields (compile-time layout, no aliasing) than for
ndarrays here, so the per-term state of the recurrence lives in three vector fields placed
together (array-of-structures) in their own SNode tree, which is destroyed when a larger one is
needed or Taichi is re-initialised.  No field exists before the first integration.

Compiled lanes kernels are bound to a workspace's fields, so a workspace of another size
compiles them again (seconds to half a minute).  A workspace therefore has :data:`BATCHES`
batches whatever the call (16384 members with 16 lanes: a scan chunk of 160 cells of 100 runs;
the driver launches a larger call's batches in turns of at most that many) and
:data:`MIN_TERMS` terms, more only for members of more terms (in steps of 64); the memory this
costs is :func:`floor_bytes`, the per-member part of it :func:`member_share`.
"""

from __future__ import annotations

import numpy as np

from .. import _runtime
from .._interp import K_MAX, POINTS, weight_table
from .._tifuncs import numpy_real, real_type

__all__ = ["Workspace", "get_workspace", "BLOCK_STEPS", "BATCHES", "MIN_TERMS", "member_share", "floor_bytes",
           "workspace_terms"]

#: Batches of every workspace: enough for the chunks of typical scans in one launch, and the same
#: for every call, so that no call after the first compiles the kernels again for another size
#: (the performance page gives what that saves).  Costs
#: :func:`floor_bytes` (about 70 MB in float64, 35 MB in float32, at N <= 128) once per process.
#: How many members fit one launch, given the padding of the driver's batches:
#: ``_lanes._run.members_that_fit``.
BATCHES = 1024
#: Smallest term count of a workspace: N <= 128 (the paper's scans go up to N = 100) after a
#: small call at any N reuses its compiled kernels (the performance page gives what that saves).
MIN_TERMS = 128


def recurrence_shapes(batches: int, n_terms: int) -> dict:
    """Shapes of the recurrence's lane-vector fields: name -> (batches, terms)."""
    return {"u": (batches, n_terms), "v": (batches, n_terms), "c2": (batches, n_terms)}


#: Steps per block of the lanes kernels: the excitation at the half steps of a block (up to
#: BLOCK_STEPS steps of the summed scheme, or as many whole coarse intervals of K <= K_MAX steps
#: as fit) is stored in the ``halves`` field, then every row of pendulums is stepped through it.
#: Longer blocks load and store a row's state less often.
BLOCK_STEPS = 32


def states_shape(batches: int) -> tuple:
    """Shape of the two lane-vector fields of a row's state after each step of a block (theta
    and theta'), which the fall test replays where a lane fell in it (see
    ``_kernels._rows_func``)."""
    return (batches, BLOCK_STEPS)


def halves_shape(batches: int) -> tuple:
    """Shape of the lane-vector field of the excitation at the half steps of one block of steps
    (see :data:`BLOCK_STEPS`)."""
    return (batches, 2 * BLOCK_STEPS + 1)


def window_shapes(batches: int, points: int) -> dict:
    """Shapes of the interpolated scheme's lane-vector fields (see :meth:`Workspace.window`)."""
    return {"window": (batches, 2 * points)}


def weights_shape(points: int) -> tuple:
    """Shape of the scalar field of interpolation weights (the same for every batch)."""
    return (K_MAX + 1, 2 * K_MAX + 1, points)


def _itemsize(precision: str) -> int:
    return np.dtype(numpy_real(precision)).itemsize


def member_share(precision: str, n_max: int, points: int = POINTS) -> int:
    """Bytes of workspace fields per member (one lane) for members of up to ``n_max`` terms: the
    recurrence's fields at the term count a workspace is allocated with and the window fields."""
    shapes = {**recurrence_shapes(1, workspace_terms(n_max)), "halves": halves_shape(1),
              "theta_steps": states_shape(1), "dtheta_steps": states_shape(1), **window_shapes(1, points)}
    return sum(int(np.prod(s)) for s in shapes.values()) * _itemsize(precision)


def floor_bytes(precision: str, lanes: int, n_max: int, points: int = POINTS) -> int:
    """Bytes a workspace holds: its :data:`BATCHES` batches and the weight table.  About 70 MB
    in float64, 35 MB in float32, at N <= 128."""
    return (BATCHES * lanes * member_share(precision, n_max, points)
            + int(np.prod(weights_shape(points))) * _itemsize(precision))


def workspace_terms(n_terms: int) -> int:
    """Terms a workspace for ``n_terms`` is allocated with: MIN_TERMS, or the next multiple of 64
    above it."""
    return max(MIN_TERMS, -(-n_terms // 64) * 64)


class Workspace:
    """u, v, c2 of the recurrence as (batches, n_terms) fields of ``lanes``-vectors, the
    excitation at the half steps of a block, ``halves``, (batches, 2 BLOCK_STEPS + 1), and a
    row's theta and theta' after each step of a block, ``theta_steps`` and ``dtheta_steps``,
    (batches, BLOCK_STEPS).

    u, v : sin(omega_i t_k + phi_i) (times a_i where the amplitudes are per term) at the current
    and previous half steps (or coarse points);  c2 : 2 cos(omega_i dt / 2) (or of K dt);
    halves : the sum s of the terms at the half steps of the block the pendulums are stepped
    through.  Lane l of batch b is one excitation (the terms of one ensemble member, shared by
    every pendulum that has them).
    """

    def __init__(self, precision: str, lanes: int, batches: int, n_terms: int):
        self.precision = precision
        self.lanes = lanes
        self.shape = (batches, n_terms)
        self.dtype = numpy_real(precision)
        self._real = real_type(precision)
        fields, self._tree = self._allocate(recurrence_shapes(batches, n_terms), True,
                                            halves=halves_shape(batches), states=states_shape(batches))
        self.u, self.v, self.c2, self.halves = fields["u"], fields["v"], fields["c2"], fields["halves"]
        self.theta_steps, self.dtheta_steps = fields["theta_steps"], fields["dtheta_steps"]
        self.kernels = {}
        self._windows = {}  # points -> (window, halves, steps, weights, tree), see window()

    def _allocate(self, shapes: dict, together: bool, weights: tuple | None = None, halves: tuple | None = None,
                  states: tuple | None = None):
        """Lane-vector fields of ``shapes`` (placed together, array-of-structures, if
        ``together``: they share one shape), a lane-vector field of shape ``halves``, two of
        shape ``states`` placed together (``theta_steps``, ``dtheta_steps``) and a scalar field
        of shape ``weights``, in one new SNode tree; returns ({name: field}, tree)."""
        ti = _runtime.taichi()
        builder = ti.FieldsBuilder()
        fields = {}
        for name in shapes:
            fields[name] = ti.Vector.field(self.lanes, self._real)
        if together:
            builder.dense(ti.ij, next(iter(shapes.values()))).place(*fields.values())
        else:
            for name, shape in shapes.items():
                builder.dense(ti.ij, shape).place(fields[name])
        if halves is not None:
            fields["halves"] = ti.Vector.field(self.lanes, self._real)
            builder.dense(ti.ij, halves).place(fields["halves"])
        if states is not None:
            fields["theta_steps"] = ti.Vector.field(self.lanes, self._real)
            fields["dtheta_steps"] = ti.Vector.field(self.lanes, self._real)
            builder.dense(ti.ij, states).place(fields["theta_steps"], fields["dtheta_steps"])
        if weights is not None:
            fields["weights"] = ti.field(self._real)
            builder.dense(ti.ijk, weights).place(fields["weights"])
        return fields, builder.finalize()

    def window(self, points: int):
        """The interpolated scheme's scratch: the window of the excitation at the coarse points,
        a field of lane vectors (batches, 2 * points), and the interpolation weights of every K,
        (K_MAX + 1, 2 * K_MAX + 1, points) (see ``_interp.weight_table``)."""
        if points not in self._windows:
            fields, tree = self._allocate(window_shapes(self.shape[0], points), False,
                                          weights_shape(points))
            fields["weights"].from_numpy(weight_table(K_MAX, points).astype(self.dtype))
            self._windows[points] = (*fields.values(), tree)
        return self._windows[points][:2]

    def fits(self, n_terms: int) -> bool:
        return n_terms <= self.shape[1]

    def destroy(self) -> None:
        self.kernels.clear()
        for *_, tree in self._windows.values():
            tree.destroy()
        self._windows.clear()
        self._tree.destroy()


def get_workspace(precision: str, lanes: int, n_terms: int) -> Workspace:
    """The workspace of the current runtime for members of up to ``n_terms`` terms: BATCHES
    batches of :func:`workspace_terms` terms, reused while calls fit; when one does not (more
    terms), the new workspace covers both it and the old one."""
    cache = _runtime.workspaces()
    key = (precision, lanes)
    ws = cache.get(key)
    if ws is not None and ws.fits(n_terms):
        return ws
    if ws is not None:
        n_terms = max(n_terms, ws.shape[1])
        ws.destroy()
    ws = Workspace(precision, lanes, BATCHES, workspace_terms(n_terms))
    cache[key] = ws
    return ws
