"""The lanes layout, the CPU's: the recurrence in SIMD batches of excitations (``_run``), its
kernels (``_kernels``, with their lane-vector pieces in ``_funcs``) and the field workspace they
are bound to (``_workspace``)."""

from ._run import LANES, WORKSPACE_MEMBERS, make_run, members_that_fit
from ._workspace import floor_bytes, member_share

__all__ = ["LANES", "WORKSPACE_MEMBERS", "floor_bytes", "make_run", "member_share", "members_that_fit"]
