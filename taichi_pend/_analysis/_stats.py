"""Binomial statistics of survival counts, and the best cell of a scan."""

from __future__ import annotations

import numbers

import numpy as np
from scipy import stats

from .._validation import as_finite_array, shown

__all__ = ["DIAGRAM_ORDER", "best_cell", "check_confidence", "require_variables", "wilson_interval"]

#: The tie order of a stability diagram p(omega_min, omega_max) for :func:`best_cell`: among
#: tied maxima, the smallest omega_min, then the smallest omega_max.  The ``diagram`` command's
#: summary, the Fig. 1 report and Table I all rank by it.
DIAGRAM_ORDER = ("omega_min", "omega_max")


def require_variables(ds, names, function: str, *, what: str = "a scan result (taichi_pend.scan)",
                      dims=()) -> None:
    """Refuse ``ds`` unless it is an xarray Dataset holding the variables ``names`` and the
    dimensions ``dims``; the error names the function, what is missing and what to give."""
    import xarray as xr

    if not isinstance(ds, xr.Dataset):
        raise TypeError(f"{function}: ds must be {what}, an xarray.Dataset; got {type(ds).__name__} "
                        f"{shown(ds)}")
    missing = [name for name in names if name not in ds.variables] + [d for d in dims if d not in ds.dims]
    if missing:
        raise ValueError(f"{function}: ds must be {what}; it lacks {', '.join(map(repr, missing))} (a selection "
                         f"of its variables must keep {', '.join(map(repr, [*names, *dims]))})")


def require_members(ds, function: str) -> None:
    """Refuse a shard of a run (it holds cells it did not compute) and an empty selection (a
    dimension of length 0): the statistics of ``function`` need every member they describe."""
    if "computed" in ds.variables and not bool(ds.computed.all()):
        raise ValueError(f"{function}: ds is shard {ds.attrs.get('shard', '?')} of a run, with cells it did not "
                         "compute; join the shards first (taichi_pend.merge_shards)")
    empty = [str(d) for d, n in ds.sizes.items() if n == 0]
    if empty:
        raise ValueError(f"{function}: ds holds no members (an empty selection of {', '.join(empty)}); select at "
                         "least one value of each dimension")


def check_confidence(confidence) -> float:
    """A coverage in (0, 1), as a float; else ValueError naming ``confidence``."""
    if isinstance(confidence, bool) or not isinstance(confidence, numbers.Real) or not 0 < confidence < 1:
        raise ValueError(f"confidence={shown(confidence)} must be a number in (0, 1), e.g. 0.95")
    return float(confidence)


def wilson_interval(n_success, n_trials, confidence: float = 0.95):
    """Wilson score interval for a binomial proportion.

    Parameters
    ----------
    n_success, n_trials : array_like of int
        Successes k and trials n (broadcast together), 0 <= k <= n, n >= 1.
    confidence : float
        Two-sided coverage, default 0.95.

    Returns
    -------
    low, high : ndarray
        Bounds of p = k/n: (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n).
    """
    k = as_finite_array("n_success", n_success)
    n = as_finite_array("n_trials", n_trials)
    if np.any(n < 1) or np.any(k < 0) or np.any(k > n):
        raise ValueError("wilson_interval needs 0 <= n_success <= n_trials and n_trials >= 1")
    confidence = check_confidence(confidence)
    z = stats.norm.ppf(0.5 + confidence / 2)
    p = k / n
    denom = 1.0 + z**2 / n
    centre = (p + z**2 / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / denom
    # at k = 0 (k = n) the low (high) bound is exactly 0 (1); computed, it rounds to ~1e-18 off
    low = np.where(k == 0, 0.0, np.clip(centre - half, 0.0, 1.0))
    high = np.where(k == n, 1.0, np.clip(centre + half, 0.0, 1.0))
    return low, high


def best_cell(p, order=None) -> dict:
    """The cell where ``p`` is largest, as its coordinate values; ties go to the first in C order.

    Several cells often share the maximum (at N = 100 many have p = 1).  The one returned is
    always one of them: among the maximal cells, the first when the cells are ranked in C order
    of ``order`` (lexicographically by index, the first dimension slowest).  NaN cells (not
    computed) are ignored.

    Parameters
    ----------
    p : xarray.DataArray
        Survival probabilities (or any value), of any dimensions, each with a coordinate.
    order : sequence of str, optional
        ``p``'s dimensions in order of precedence (default ``p.dims``), e.g.
        ``("omega_min", "omega_max")``: the smallest omega_min first, then the smallest omega_max
        (for coordinates that increase).

    Returns
    -------
    dict
        Dimension -> coordinate value (Python int or float) of the cell, in the order of
        ``order``; ``p.sel(best_cell(p))`` is the maximum.  Empty for a 0-d ``p``.

    Raises
    ------
    ValueError
        If ``order`` is not a permutation of ``p.dims``, or no cell of ``p`` is finite.
    """
    dims = tuple(p.dims) if order is None else tuple(order)
    if sorted(dims) != sorted(p.dims):
        raise ValueError(f"order={tuple(order)!r} must name each dimension of p once: {tuple(p.dims)}")
    values = np.asarray(p.transpose(*dims).values, dtype=float)
    if not np.any(np.isfinite(values)):
        raise ValueError(f"no finite p to take the maximum of (shape {values.shape}); compute the cells first")
    index = np.unravel_index(int(np.nanargmax(values)), values.shape)
    return {d: p[d].values[i].item() for d, i in zip(dims, index, strict=True)}
