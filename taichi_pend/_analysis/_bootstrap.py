r"""Bootstrap intervals of the statistics of members' thresholds (:func:`taichi_pend.thresholds`).

The points of a survival curve p(A) share their members (common random numbers), so their errors
are not independent and a fit's standard errors understate the spread.  Here the members of a
cell are resampled with replacement (runs r drawn n_runs times) and every statistic is
recomputed on each replicate: the median threshold A0, the maximum A_numerical, and the
parameters of the paper's Boltzmann fit to p(A).

One array of indices, shape (n_boot, n_runs), drawn from ``SeedSequence(seed)``, serves every
cell.  So a cell's intervals depend only on its members, ``n_boot``, ``confidence`` and ``seed``
(not on the grid's shape or order: a cell alone gives the same numbers), and cells that share
their draws (differing only in l, epsilon or A, where run r is the same member) are resampled in
pairs, as a difference between them needs.
"""

from __future__ import annotations

import warnings

import numpy as np

from .._validation import as_finite_array, shown
from ._amplitudes import bracket_text, require_thresholds, search_bracket
from ._bracket import cells_per_block, censored, stands
from ._fits import fit_boltzmann
from ._stats import check_confidence

__all__ = ["boltzmann_intervals", "resampled_runs", "threshold_intervals"]

#: Most bootstrap replicates accepted (far beyond what intervals need: their error shrinks as
#: 1/sqrt(n_boot))
MAX_BOOT = 1_000_000
_PARAMETERS = ("p_min", "p_max", "A0", "delta")


def resampled_runs(n_boot, n_runs: int, seed) -> np.ndarray:
    """Resampled runs, shape (n_boot, n_runs), after validating ``n_boot`` and ``seed``."""
    if isinstance(n_boot, bool) or not isinstance(n_boot, (int, np.integer)) or not 2 <= n_boot <= MAX_BOOT:
        raise ValueError(f"n_boot={shown(n_boot)} must be an integer in [2, {MAX_BOOT:,}] (replicates; 1000 is usual)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed={shown(seed)} must be a non-negative integer")
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    return rng.integers(0, n_runs, size=(int(n_boot), n_runs))


def _members(ds):
    """A_star and bracket_status with ``run`` last, and the per-cell template DataArray."""
    require_thresholds(ds, ("A_star", "bracket_status"), "threshold_intervals")
    a_star = ds.A_star.transpose(..., "run")
    status = ds.bracket_status.transpose(..., "run")
    template = a_star.isel(run=0, drop=True).rename(None)
    template.attrs = {}  # not A_star's units and name on every variable made from it
    return a_star, status.values, template


def _summary(replicates: np.ndarray, confidence: float):
    """Percentile bounds and standard error over the last axis; NaN where a bound is infinite
    (it lies among the censored members) or, for the error, where any replicate is."""
    alpha = 1.0 - confidence
    low, high = np.quantile(replicates, [alpha / 2, 1 - alpha / 2], axis=-1, method="inverted_cdf")
    # row by row: a vectorised reduction may sum in another order for another number of rows,
    # and a cell's numbers must not depend on its neighbours
    rows = replicates.reshape(-1, replicates.shape[-1])
    se = np.array([np.std(r, ddof=1) if np.all(np.isfinite(r)) else np.nan for r in rows]).reshape(low.shape)
    return tuple(np.where(np.isfinite(x), x, np.nan) for x in (low, high, se))


def _tail_order_statistic(n: int, confidence: float) -> int:
    r"""The largest l (1-based) with P(Binomial(n, 1 - 1/n) >= l) >= confidence: X_(l) is a
    distribution-free one-sided lower bound of the (1 - 1/n) quantile; 0 if none exists."""
    from scipy import stats

    l_values = np.arange(1, n + 1)
    ok = stats.binom.sf(l_values - 1, n, 1.0 - 1.0 / n) >= confidence
    return int(l_values[ok].max()) if ok.any() else 0


def threshold_intervals(ds, *, n_boot: int = 1000, confidence: float = 0.95, seed: int = 0):
    r"""Bootstrap intervals of each cell's median threshold A0 and of its maximum A_numerical.

    The runs of a cell are resampled with replacement ``n_boot`` times; on each replicate A0
    (the median of A_star, inverted CDF) and A_numerical (the maximum) are recomputed with the
    rules of :func:`taichi_pend.thresholds`: a member below the bracket counts as -inf, one
    above it as +inf, so a statistic that lands among them is not known (NaN).

    The interval of A0 is the percentile interval of its replicates.  **The bootstrap of a
    maximum is degenerate**: a replicate contains the largest member with probability
    1 - (1 - 1/n)^n ~ 0.63, so its upper bound ``A_numerical_high`` is the sample maximum itself
    and the interval never reaches above it, although the maximum of n members always lies below
    the top of their distribution and grows with n.  ``A_numerical_low``/``_high``/``_se`` are
    given for comparison only.  The honest statement is ``A_numerical_bound``: a one-sided,
    distribution-free lower confidence bound of the (1 - 1/n) quantile of the thresholds (where
    p = 1 - 1/n, the amplitude the maximum of n members estimates): the order statistic X_(l)
    with the largest l for which P(Binomial(n, 1 - 1/n) >= l) >= ``confidence`` (for n = 200 at
    0.95, the fourth largest member).  The data bound it from below only; no finite upper bound
    follows from n members.

    Parameters
    ----------
    ds : xarray.Dataset
        A result of :func:`taichi_pend.thresholds` (``A_star`` and ``bracket_status`` over the
        cells' dimensions and ``run``).
    n_boot : int
        Bootstrap replicates (>= 2).
    confidence : float
        Two-sided coverage of the percentile intervals, one-sided of ``A_numerical_bound``.
    seed : int
        Seed of the resampling, ``numpy.random.SeedSequence(seed)``: the result depends on
        nothing else.

    Returns
    -------
    xarray.Dataset
        Over the cells' dimensions, in 1/s^2: ``A0``, ``A0_low``, ``A0_high``, ``A0_se`` (standard
        deviation of the replicates), ``A_numerical``, ``A_numerical_low``, ``A_numerical_high``,
        ``A_numerical_se`` (degenerate, see above) and ``A_numerical_bound``.  Bounds are NaN
        where they lie among members outside the bracket (widen it); a standard error is NaN
        where any replicate is.  Attributes ``n_boot``, ``confidence``, ``seed``.
    """
    import xarray as xr

    confidence = check_confidence(confidence)
    a_star, status, template = _members(ds)
    n_runs = a_star.shape[-1]
    idx = resampled_runs(n_boot, n_runs, seed)
    x = censored(a_star.values, status).reshape(-1, n_runs)  # (cells, run)
    n_cells = x.shape[0]
    stats = {name: np.empty((n_cells, 4)) for name in ("A0", "A_numerical")}
    per_block = cells_per_block(idx)
    for start in range(0, n_cells, per_block):
        block = x[start:start + per_block]
        resampled = block[:, idx]  # (cells, n_boot, run)
        for name, reps, point in (("A0", np.quantile(resampled, 0.5, axis=-1, method="inverted_cdf"),
                                   np.quantile(block, 0.5, axis=-1, method="inverted_cdf")),
                                  ("A_numerical", resampled.max(axis=-1), block.max(axis=-1))):
            stats[name][start:start + per_block, 0] = np.where(np.isfinite(point), point, np.nan)
            stats[name][start:start + per_block, 1:] = np.stack(_summary(reps, confidence), axis=-1)
    rank = _tail_order_statistic(n_runs, confidence)
    bound = np.sort(x, axis=-1)[:, rank - 1] if rank else np.full(n_cells, -np.inf)
    shape = template.shape

    def cell(values, long_name):
        return template.copy(data=values.reshape(shape)).assign_attrs(long_name=long_name, units="1/s^2")

    data = {}
    for name, what in (("A0", "median A_star"), ("A_numerical", "largest A_star")):
        data[name] = cell(stats[name][:, 0], what)
        for k, suffix in enumerate(("low", "high", "se"), start=1):
            label = {"low": "lower bootstrap percentile bound", "high": "upper bootstrap percentile bound",
                     "se": "bootstrap standard error"}[suffix]
            data[f"{name}_{suffix}"] = cell(stats[name][:, k], f"{label} of the {what}")
    data["A_numerical_high"].attrs["note"] = "degenerate: equals the sample maximum (see the docstring)"
    data["A_numerical_bound"] = cell(np.where(np.isfinite(bound), bound, np.nan),
                                     f"one-sided lower confidence bound of the (1 - 1/n) quantile of A_star: "
                                     f"order statistic {rank} of {n_runs}")
    return xr.Dataset(data, attrs={"n_boot": int(n_boot), "confidence": confidence, "seed": int(seed)})


def _amplitudes(ds, A, amplitude_ratio, template):
    """The fit's amplitudes per cell, shape (cells, K) in 1/s^2, and the ``amplitude``-like
    coordinate (name, values)."""
    if (A is None) == (amplitude_ratio is None):
        raise ValueError("give exactly one of A (1/s^2, the same for every cell) and amplitude_ratio (A / A_c)")
    name, grid = ("A", A) if A is not None else ("amplitude_ratio", amplitude_ratio)
    grid = as_finite_array(name, grid)
    if grid.ndim != 1 or np.unique(grid).size < 5:
        raise ValueError(f"{name} must be a 1-D sequence of at least 5 distinct finite values "
                         f"(4 parameters are fitted), got {shown(grid)}")
    name = "amplitude" if A is not None else name
    a_c = ds.A_c.broadcast_like(template).transpose(*template.dims).values.reshape(-1, 1)
    amps = np.broadcast_to(grid, (a_c.shape[0], grid.size)) if A is not None else grid * a_c
    low, high = search_bracket(ds)
    low, high = (b if isinstance(b, float) else
                 b.broadcast_like(template).transpose(*template.dims).values.reshape(-1, 1) for b in (low, high))
    outside = (amps < low * a_c) | (amps > high * a_c)
    if outside.any():
        raise ValueError(f"{name} reaches outside the search bracket ({bracket_text(ds)}) of some cell, where p is "
                         "not known: fit over amplitudes inside it, or search a wider bracket")
    return amps, (name, grid)


def _fit(A, p, n_runs):
    """Boltzmann parameters (p_min, p_max, A0, delta) with delta > 0, or NaN where the fit fails."""
    try:
        fit = fit_boltzmann(A, p, n_runs)
    except (RuntimeError, ValueError, np.linalg.LinAlgError):
        return np.full(4, np.nan)
    params = np.array([fit.p_min, fit.p_max, fit.A0, fit.delta])
    if params[3] < 0:  # the same curve with p_min and p_max exchanged
        params = params[[1, 0, 2, 3]] * [1, 1, 1, -1]
    return params if np.all(np.isfinite(params)) else np.full(4, np.nan)


def boltzmann_intervals(ds, A=None, *, amplitude_ratio=None, weighted: bool = False, n_boot: int = 1000,
                        confidence: float = 0.95, seed: int = 0):
    r"""The paper's Boltzmann fit to p(A) from the thresholds, with bootstrap intervals.

    p(A) of each cell is computed from its members' thresholds (as :func:`taichi_pend.p_of_amplitude`)
    on the amplitude grid and fitted with :func:`taichi_pend.fit_boltzmann`,

    .. math:: p(A) = p_{\max} + \frac{p_{\min} - p_{\max}}{1 + \exp((A - A_0)/\Delta)}.

    For the intervals the runs are resampled with replacement ``n_boot`` times (the indices of
    :func:`threshold_intervals`), p(A) recomputed on the same grid and refitted.  Replicates
    whose fit fails (no convergence, non-finite parameters) are skipped and counted
    (``n_failed``); the intervals are percentile intervals of the others.  A fit with Delta < 0
    is the same curve with p_min and p_max exchanged and is reported that way (Delta > 0).

    Parameters
    ----------
    ds : xarray.Dataset
        A result of :func:`taichi_pend.thresholds`.
    A : 1-D array_like, optional
        Amplitudes in 1/s^2, the same for every cell (at least 5 distinct).
    amplitude_ratio : 1-D array_like, optional
        Instead of ``A``: amplitudes A / A_c, scaled by each cell's A_c (cells with different N).
        The grid must lie inside the search bracket of every cell.
    weighted : bool
        Weight the points by their binomial errors (``fit_boltzmann(..., n_runs)``); default
        unweighted, as the paper's fits appear to be.
    n_boot, confidence, seed
        As for :func:`threshold_intervals`.

    Returns
    -------
    xarray.Dataset
        Over the cells' dimensions: ``p_min``, ``p_max`` (probabilities), ``A0``, ``delta``
        (1/s^2) of the fit to the members themselves (NaN where it fails), each with ``_low``,
        ``_high`` (percentile bounds) and ``_se`` (standard deviation of the replicates);
        ``n_failed`` (replicates skipped); ``p`` (cells x the grid's dimension) the fitted p(A).
        Attributes ``n_boot``, ``confidence``, ``seed``, ``weighted``.
    """
    import xarray as xr

    require_thresholds(ds, ("A_star", "bracket_status", "A_c"), "boltzmann_intervals")
    confidence = check_confidence(confidence)
    a_star, status, template = _members(ds)
    n_runs = a_star.shape[-1]
    amps, (grid_name, grid) = _amplitudes(ds, A, amplitude_ratio, template)
    idx = resampled_runs(n_boot, n_runs, seed)
    # multiplicity of each run in each replicate: p* = counts @ stands / n_runs
    counts = np.zeros((idx.shape[0], n_runs))
    np.add.at(counts, (np.arange(idx.shape[0])[:, None], idx), 1.0)
    a = a_star.values.reshape(-1, n_runs)
    s = status.reshape(-1, n_runs)
    n_cells = a.shape[0]
    weights = n_runs if weighted else None
    point = np.empty((n_cells, 4))
    summary = np.empty((n_cells, 4, 3))
    n_failed = np.empty(n_cells, dtype=int)
    p_point = np.empty((n_cells, grid.size))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # covariance warnings of curve_fit: its errors are not used
        for c in range(n_cells):
            standing = stands(s[c][:, None], a[c][:, None], amps[c][None, :]).astype(float)  # (run, K)
            p_point[c] = standing.mean(axis=0)
            point[c] = _fit(amps[c], p_point[c], weights)
            reps = np.array([_fit(amps[c], p, weights) for p in counts @ standing / n_runs])  # (n_boot, 4)
            ok = np.all(np.isfinite(reps), axis=1)
            n_failed[c] = int((~ok).sum())
            if ok.sum() >= 2:
                summary[c] = np.stack(_summary(reps[ok].T, confidence), axis=-1)
            else:
                summary[c] = np.nan
    shape = template.shape
    units = {"p_min": "", "p_max": "", "A0": "1/s^2", "delta": "1/s^2"}
    data = {}
    for k, name in enumerate(_PARAMETERS):
        data[name] = template.copy(data=point[:, k].reshape(shape)).assign_attrs(
            long_name=f"Boltzmann fit {name}", units=units[name])
        for j, suffix in enumerate(("low", "high", "se")):
            data[f"{name}_{suffix}"] = template.copy(data=summary[:, k, j].reshape(shape)).assign_attrs(
                long_name=f"bootstrap {suffix} of the Boltzmann fit {name}", units=units[name])
    data["n_failed"] = template.copy(data=n_failed.reshape(shape)).assign_attrs(
        long_name="bootstrap replicates whose fit failed (skipped)")
    data["p"] = xr.DataArray(p_point.reshape(shape + (grid.size,)), dims=template.dims + (grid_name,),
                             coords={**template.coords, grid_name: grid},
                             attrs={"long_name": "survival probability from the members' thresholds"})
    attrs = {"n_boot": int(n_boot), "confidence": confidence, "seed": int(seed), "weighted": int(bool(weighted))}
    return xr.Dataset(data, attrs=attrs)
