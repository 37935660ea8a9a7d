"""The engine: everything that touches Taichi (runtime, kernels, workspace) and the member-level
integration built on it, with its float64 NumPy reference.

What the rest of the package uses of it is imported here; everything else is internal.
"""

from ._driver import LANES, WORKSPACE_MEMBERS, integrate, member_bytes, members_that_fit
from ._lanes import floor_bytes
from ._exponents import (Exponents, check_exponent_axes, check_late_steps, exponent_run, exponent_tolerance,
                         exponents_of, lyapunov)
from ._members import MemberResult, Members, prepare_members
from ._runtime import GPU_ARCHS, ensure_init, init, on_taichi_thread, requested, runtime_info
from ._simulate import simulate


def fixed_bytes(precision: str, n_max: int, arch: str = "cpu", method: str = "recurrence") -> int:
    """Memory the engine holds once per process whatever the members (bytes): the lanes
    workspace's minimum size (see ``_lanes._workspace.floor_bytes``) where the lanes kernels run (the
    recurrence on the CPU); nothing on a GPU or for the direct method."""
    if arch in GPU_ARCHS or method == "direct":
        return 0
    return floor_bytes(precision, LANES, n_max)


__all__ = ["Exponents", "GPU_ARCHS", "MemberResult", "Members", "WORKSPACE_MEMBERS", "check_exponent_axes",
           "check_late_steps", "ensure_init",
           "exponent_run", "exponent_tolerance", "exponents_of", "fixed_bytes", "init", "integrate", "lyapunov",
           "member_bytes", "members_that_fit", "on_taichi_thread", "prepare_members", "requested", "runtime_info",
           "simulate"]
