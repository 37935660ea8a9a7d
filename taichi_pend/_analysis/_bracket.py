"""What each member of a :func:`taichi_pend.thresholds` result says, defined once: its
``bracket_status`` codes, its threshold with the members outside the bracket censored, whether
it stands at an amplitude, and the block size in which member resamples are drawn.

A member's search brackets its threshold A*_r in [bottom, top] of the search's amplitudes:

* ``BELOW``: it stands at the bottom, so A*_r < bottom (its value is not known, its order is);
* ``INSIDE``: ``A_star`` is its threshold, to the search's tolerance;
* ``ABOVE``: it falls at the top, so A*_r > top;
* ``NOT_COMPUTED``: another shard computes its cell.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ABOVE", "BELOW", "INSIDE", "NOT_COMPUTED", "RESAMPLE_BLOCK", "censored", "censored_quantile",
           "cells_per_block", "stands"]

#: ``bracket_status`` of a member: its threshold lies below the search bracket (it stands at the
#: bracket's bottom), inside it (``A_star`` is its value), or above it (it falls at the top).
BELOW, INSIDE, ABOVE = -1, 0, 1
#: ``bracket_status`` of the members of a cell that another shard computes.
NOT_COMPUTED = -2
#: Elements of one block of resampled members (cells x n_boot x n_runs) that an interval holds
#: at once: 32 MB per float64 array.
RESAMPLE_BLOCK = 1 << 22


def censored(values, status):
    """Thresholds with the members below the bracket at -inf and above it at +inf (their order
    is known, their value not), as A0 and A_numerical count them; ``values`` and ``status``
    broadcast together."""
    return np.where(status == BELOW, -np.inf, np.where(status == ABOVE, np.inf, values))


def censored_quantile(values: np.ndarray, status: np.ndarray, q: float) -> np.ndarray:
    """Quantile q of each row of ``values`` (members on the last axis) with the members outside
    the bracket censored (:func:`censored`): NaN where the quantile falls among them (its value
    is not known)."""
    out = np.quantile(censored(values, status), q, axis=-1, method="inverted_cdf")
    return np.where(np.isfinite(out), out, np.nan)


def stands(status, a_star, A):
    """Whether a member stands at amplitude A (1/s^2; NumPy arrays or DataArrays, broadcast
    together): its threshold lies below the bracket, or inside it and at most A."""
    return (status == BELOW) | ((status == INSIDE) & (a_star <= A))


def cells_per_block(resamples: np.ndarray) -> int:
    """Cells whose members one block of ``resamples`` (shape (n_boot, n_runs), member indices)
    takes at once, within :data:`RESAMPLE_BLOCK` elements (at least one)."""
    return max(1, RESAMPLE_BLOCK // resamples.size)
