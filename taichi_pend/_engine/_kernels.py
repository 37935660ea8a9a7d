"""What a Taichi kernel of the integration depends on (:class:`KernelSpec`), the words that
describe it, who is told when one is built (:func:`on_build`), and its block size.  The kernels
themselves are built by their layout, per configuration and never at import:

* ``_lanes`` (the recurrence's default on the CPU): one thread per batch of 16 excitations
  that share N, each one SIMD lane: the terms of a member, whose sum s(t) drives every pendulum
  with the same terms (f = A s; the cells of a scan that differ in amplitude, epsilon or
  length, the amplitudes of a threshold search), held in rows of pendulums under the lane.  The
  per-term state lives in a field workspace (``_lanes._workspace``) and the term loop keeps
  four independent add chains.  The host groups excitations by N, so a ragged ensemble is still
  one launch.  With ``points`` > 0 (the default, see ``_interp``) the recurrence runs on a
  coarse grid of K steps and s at the half steps is interpolated; the members with K = 0 (few
  terms) go to the kernel that sums every half step, in a second launch per segment.  A third
  small kernel packs and resynchronises the excitations.
* ``_member`` (the GPU's default): one thread per row of up to four pendulums that share an
  excitation (f = A s as in the lanes layout, so the two give the same results; s computed once
  a row), the excitation's per-term state in kernel-local vectors of static size N (kept in
  registers); one compiled kernel per N and scheme (summed, interpolated with the lanes
  layout's weights), each launched on the members of its (N, K > 0) (a GPU then sets each
  body's register count on its own, and a kernel compiles once per N).  A launch spans many
  resynchronisation segments (the kernel recomputes the sines itself), and the layout re-packs
  the standing members between launch rounds.
* the direct method (``_member._direct``): one thread per member, f(t) summed with a sine per
  term per half step.

One launch advances every standing member by ``n_seg`` RK4 steps.  Kernels are specialised at
compile time on the frozen :class:`KernelSpec` (model, method, precision, layout), so options
are ``ti.static`` branches.  The pieces every layout shares (RK4 step, propagator, fall test)
are in ``_tifuncs``.  For the linear model the RK4 step is applied as its exact 2x2
propagator.
"""

from __future__ import annotations

import contextlib
import dataclasses

from .._config import PENDULUM_AXES

__all__ = ["KernelSpec", "block_dim", "built", "describe", "on_build"]

#: Who is told when a kernel is built (see :func:`on_build`)
_BUILD_HOOKS: list = []


@contextlib.contextmanager
def on_build(callback):
    """Call ``callback(description)`` whenever a kernel is built in this process while the block
    runs: its first launch then compiles it (or loads it from Taichi's offline cache)."""
    _BUILD_HOOKS.append(callback)
    try:
        yield
    finally:
        _BUILD_HOOKS.remove(callback)


def built(description: str) -> None:
    """Tell every :func:`on_build` callback that a kernel ``description`` is being built."""
    for hook in list(_BUILD_HOOKS):
        hook(description)


#: Iterations per scheduling block of the parallel loop, by arch and layout.  On the CPU:
#: 8 members (member/direct: small blocks balance the load when members fall early) and 64
#: batches (lanes).  On a GPU a block is a thread block (CUDA) or workgroup (Vulkan): 128
#: threads = 4 whole warps of 32 (a block of 8 would leave 24 of each warp's 32 lanes idle),
#: small enough that a few blocks per SM still balance members that fall early.  block_dim
#: never changes results.
BLOCK_DIM = {("cpu", "member"): 8, ("cpu", "lanes"): 64, ("gpu", "member"): 128, ("gpu", "lanes"): 128}


def block_dim(arch: str, layout: str) -> int:
    """The parallel loop's block size for ``arch`` ("cpu", "cuda", "vulkan") and ``layout``
    ("lanes"; "member", which the direct method also uses); see :data:`BLOCK_DIM` (a Vulkan
    workgroup is a CUDA thread block's counterpart)."""
    return BLOCK_DIM[("cpu" if arch == "cpu" else "gpu", layout)]


@dataclasses.dataclass(frozen=True, kw_only=True)
class KernelSpec:
    """Everything a compiled kernel depends on (its cache key).

    n_sines : tuple of int
        Member-layout recurrence only: the distinct N of a call (the driver's spec, which it
        checks the members against) or, for a compiled kernel, its one N (the direct method
        loops over terms at run time and the lanes kernels take N per batch: ``()``).
    n_interpolated : tuple of int
        Member layout with ``points`` > 0: the N of ``n_sines`` whose members may have K > 0
        (see ``_interp.uses_interpolation``); a compiled kernel with ``points`` > 0 holds the
        interpolated body of its N, one with ``points`` = 0 the summed one.
    amp_per_term : bool
        Amplitude array has one column per term (M, N) rather than one per member (M, 1)
        (member-layout kernels; the lanes resync kernel takes it separately).
    block_dim : int
        Iterations per scheduling block of the parallel loop (load balance under early exit;
        see :func:`block_dim`).
    layout : {"lanes", "member"}
        ``"member"``: one thread per member (the direct method, and the recurrence with its
        per-term state in registers, one compiled kernel per N and scheme).  ``"lanes"`` (recurrence only,
        fastest on CPUs): one thread per batch of members that share N, each member one SIMD
        lane, the state in a field workspace.
    points : int
        The recurrence only.  0: the recurrence runs on the half-step grid and f is summed at
        every half step.  P > 0: the recurrence runs on a coarse grid of K steps and f at the
        half steps in between is interpolated through P coarse points (see ``_interp``): in the
        lanes layout for every member of the launch; in the member layout the kernel of the
        members with K > 0 of its N (those with K = 0 have the kernel with ``points`` = 0).
    group : int
        Member-layout recurrence only: the pendulums a thread steps through one computation of
        their shared excitation s(t) (1: a thread per pendulum).  Rows of the launch hold the
        pendulums of one excitation, up to ``group`` of them (-1 for an empty place).
    reads : tuple of str
        The per-pendulum parameters of ``PENDULUM_AXES`` the step reads (``("damping",)``: the
        friction term -gamma theta').  One left out is 0 for every pendulum of the launch and
        not read: the step without its term, operation for operation (``()``: the paper's
        pendulum).  The layouts launch each set apart (``Members.kernel_reads``), so a
        pendulum's results never depend on the others of its call.
    exponents : bool
        An exponent run (``_exponents``): the linear step, no fall test, the state renormalised
        by powers of two and theta's zero crossings counted and dated (each pendulum's
        ``tracks``); the recurrence of the linear model only.
    libm : bool
        The float64 sines (the excitation's a_i sin(omega_i t + phi_i), the nonlinear sine's
        far range) are libm's: on the CPU.  False on every other arch: the package's own
        (``_sin.phase_sine``), since Vulkan's SPIR-V has no 64-bit sine, and CUDA runs the same
        kernels as Vulkan.  That sine is the only difference between the CPU's kernels and
        the GPUs'.
    """

    model: str
    method: str
    precision: str
    layout: str
    block_dim: int
    n_sines: tuple = ()
    n_interpolated: tuple = ()
    amp_per_term: bool = False
    points: int = 0
    group: int = 1
    reads: tuple = ()
    exponents: bool = False
    libm: bool = True

    def __post_init__(self):
        if self.layout not in ("lanes", "member"):
            raise ValueError(f"layout={self.layout!r}: use 'lanes' or 'member'")
        if self.layout == "lanes" and self.method != "recurrence":
            raise ValueError(f"layout='lanes' with method={self.method!r}: the lanes kernels run the "
                             "recurrence only; use layout='member'")
        if self.points and self.method != "recurrence":
            raise ValueError(f"points={self.points} needs method='recurrence', not {self.method!r}")
        if self.group < 1 or (self.group > 1 and (self.layout, self.method) != ("member", "recurrence")):
            raise ValueError(f"group={self.group}: a thread steps several pendulums in the member layout's "
                             "recurrence only; use group=1")
        if self.exponents and (self.method, self.model) != ("recurrence", "linear"):
            raise ValueError(f"exponents=True with method={self.method!r}, model={self.model!r}: the exponents "
                             "are the linearised equation's, run by the recurrence; use method='recurrence', "
                             "model='linear'")
        if not set(self.reads) <= set(PENDULUM_AXES):
            raise ValueError(f"reads={self.reads}: the kernels read the per-pendulum parameters {list(PENDULUM_AXES)}")
        if not set(self.n_interpolated) <= set(self.n_sines):
            raise ValueError(f"n_interpolated={self.n_interpolated} must be among n_sines={self.n_sines}")


def describe(spec: KernelSpec) -> str:
    """What a kernel of ``spec`` is, in a few words: its model, method, layout and the options
    it is specialised on (the words a build announces, see :func:`on_build`)."""
    options = [spec.precision]
    if spec.method == "recurrence":
        options.append("interpolated" if spec.points else "summed")
    if spec.layout == "member" and spec.n_sines:
        options.append("N = " + ", ".join(map(str, spec.n_sines)))
    if spec.group > 1:
        options.append(f"{spec.group} pendulums a thread")
    if spec.amp_per_term:
        options.append("amplitudes per term")
    options += [f"with {name}" for name in spec.reads]
    if spec.exponents:
        options.append("exponents")
    if not spec.libm:
        options.append("own sines")
    where = "lanes kernel" if spec.layout == "lanes" else f"{spec.method} kernel, one thread per member"
    return f"{spec.model} {where} ({', '.join(options)})"


