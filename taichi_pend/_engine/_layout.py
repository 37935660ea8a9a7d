"""What a layout of the kernels implements (:class:`LayoutRun`) and the host-side pieces every
layout uses: arrays to the Taichi side, the arch's sines, and the loop limit of devices that end
a kernel thread's loops early (llvmpipe).

A layout is a way of mapping members to threads: ``_lanes`` (SIMD batches of excitations, the
CPU's) and ``_member`` (a thread per row of pendulums, a GPU's, and the direct method's).  Each
gives a ``make_run`` that builds its :class:`LayoutRun` for one call; the dispatcher
(``_driver``) picks the layout and drives the run segment by segment.
"""

from __future__ import annotations

import abc

import numpy as np

from .._config import Numerics
from . import _interp, _runtime
from ._members import Members
from ._sin import PHASE_RANGE

__all__ = ["LayoutRun", "LOOP_BUDGET", "check_phase_range", "fit_in_loop_limit", "libm_sines", "loop_limit_error",
           "to_device"]


class LayoutRun(abc.ABC):
    """One call's integration in one layout, built before the first launch (its kernels
    compiled, its arrays on the Taichi side) and advanced by the dispatcher.

    Attributes
    ----------
    stride : int
        Steps per :meth:`segment` (the last one may be shorter): a resync period for the lanes
        layout, whole resync segments up to a launch round's length for the member layout.
    """

    stride: int

    @abc.abstractmethod
    def segment(self, k_start: int, n_seg: int) -> int:
        """Advance every standing member from step ``k_start`` by ``n_seg`` steps (or to its
        fall); return how many still stand."""

    @abc.abstractmethod
    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(fall step or 0, theta, theta') per member, as NumPy arrays of shape (M,)."""

    @abc.abstractmethod
    def tracks(self) -> np.ndarray:
        """An exponent run's (bits, crossings, first crossing, latest crossing) per member, shape
        (M, 4) float64 (see ``_tifuncs.exponent_funcs``); zeros for any other run."""


def libm_sines(arch: str) -> bool:
    """Whether the kernels on ``arch`` take their float64 sines from libm: on the CPU only; every
    GPU arch runs the package's own (see :class:`KernelSpec`, ``libm``)."""
    return arch == "cpu"


def check_phase_range(members: Members, numerics: Numerics) -> None:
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


#: Share of a device's loop limit (``_runtime.loop_limit``) one launch may use; the kernels'
#: counts are upper bounds already, the rest is margin.
LOOP_BUDGET = 0.9


def fit_in_loop_limit(cost, unit: int, longest: int, limit: int) -> int | None:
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


def loop_limit_error(numerics: Numerics, method: str, need: int, limit: int, period_cost) -> ValueError:
    """A run the device's loop limit cannot hold: its shortest launch needs ``need`` loop
    iterations; ``period_cost(R)`` is that with resync period R (None for the direct method,
    whose cost does not depend on it)."""
    device = _runtime.runtime_info()["device"]
    head = f"{device} ends a kernel thread's loops after {limit} iterations, silently, and "
    if period_cost is None:
        return ValueError(head + f"one step of method='direct' here runs {need}: use method='recurrence' or "
                          "arch='cpu'")
    fits = fit_in_loop_limit(lambda r: period_cost(r), 1, numerics.resync_every, limit)
    fix = (f"use resync_every <= {fits} there (results move in their last bits with it), or arch='cpu'"
           if fits else "use arch='cpu'")
    return ValueError(head + f"one resync segment of resync_every={numerics.resync_every} steps here runs up to "
                      f"{need}: {fix}")


def to_device(ti, arr, dtype):
    nd = ti.ndarray(dtype, arr.shape)
    nd.from_numpy(np.ascontiguousarray(arr))
    return nd
