r"""Each member's threshold against its own perturbative prediction.

:func:`taichi_pend.thresholds` gives every member r its critical amplitude A*_r and its own
averaged-potential threshold A_c,r = sqrt(2 omega0^2 / sum_i c_ri^2 omega_ri^-2) (``A_c_member``;
a_ri = A c_ri, c = 1 unless ``amplitude_exponent`` is set).  The
spread of A*_r across members (the width of p(A)) comes from two sources: the frequencies, whose
sum of omega^-2 varies from member to member (A_c,r carries that part), and the phases and
whatever the averaging leaves out.  :func:`compare_member_thresholds` splits it, on the log
scale, over the members inside the search bracket:

* ``correlation``: Pearson's r between log A_c,r and log A*_r, and ``r_squared`` = r^2, the
  share of Var(log A*) that a straight line in log A_c,r explains;
* ``slope``: that line's slope (1 if A* follows A_c,r in proportion);
* ``explained``: 1 - Var(log(A*/A_c,r)) / Var(log A*), the share A_c,r itself explains (slope 1,
  any constant factor): negative where dividing by A_c,r widens the spread.

Intervals come from resampling members with replacement (one array of indices for every cell,
from ``SeedSequence(seed)``, as :func:`taichi_pend.threshold_intervals` does).
"""

from __future__ import annotations

import numpy as np

from ._amplitudes import require_thresholds
from ._bootstrap import resampled_runs
from ._bracket import INSIDE, cells_per_block
from ._plotting import axes_or_new, labelling_dim, per_value, value_label
from ._stats import check_confidence

__all__ = ["MEMBER_STATISTICS", "compare_member_thresholds", "plot_member_thresholds"]

#: The statistics of :func:`compare_member_thresholds`, each with ``_low`` and ``_high``.
MEMBER_STATISTICS = {
    "correlation": "Pearson r of log A_c_member and log A_star",
    "r_squared": "share of Var(log A_star) a line in log A_c_member explains",
    "slope": "slope of log A_star on log A_c_member",
    "explained": "1 - Var(log(A_star / A_c_member)) / Var(log A_star)",
    "sd_log_A_star": "standard deviation of log A_star",
    "sd_log_ratio": "standard deviation of log(A_star / A_c_member)",
}

def _statistics(x, y, used):
    """The statistics of MEMBER_STATISTICS over the last axis, counting the members where
    ``used``; NaN with fewer than three members or no spread."""
    n = used.sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = lambda a: np.where(used, a, 0.0).sum(axis=-1) / n  # noqa: E731
        mx, my = mean(x), mean(y)
        dx, dy = np.where(used, x - mx[..., None], 0.0), np.where(used, y - my[..., None], 0.0)
        vx, vy, cxy = (dx * dx).sum(-1) / (n - 1), (dy * dy).sum(-1) / (n - 1), (dx * dy).sum(-1) / (n - 1)
        r = cxy / np.sqrt(vx * vy)
        v_ratio = vy + vx - 2 * cxy  # Var(y - x)
        out = {"correlation": r, "r_squared": r * r, "slope": cxy / vx, "explained": 1.0 - v_ratio / vy,
               "sd_log_A_star": np.sqrt(vy), "sd_log_ratio": np.sqrt(np.maximum(v_ratio, 0.0))}
    few = n < 3
    return {k: np.where(few | ~np.isfinite(v), np.nan, v) for k, v in out.items()}


def compare_member_thresholds(ds, *, n_boot: int = 1000, confidence: float = 0.95, seed: int = 0):
    r"""How much of the members' spread of thresholds A*_r their own A_c,r explains.

    On the members inside the bracket (``bracket_status`` = 0), with x = log A_c,r and
    y = log A*_r:

    .. math:: r = \frac{\mathrm{cov}(x, y)}{\sigma_x \sigma_y}, \qquad
              \mathrm{slope} = \frac{\mathrm{cov}(x, y)}{\sigma_x^2}, \qquad
              \mathrm{explained} = 1 - \frac{\mathrm{Var}(y - x)}{\mathrm{Var}(y)},

    with r^2 (``r_squared``) the share of Var(y) a line in x explains, and ``explained`` the share
    x explains as the theory has it (slope 1).

    Parameters
    ----------
    ds : xarray.Dataset
        A result of :func:`taichi_pend.thresholds` (``A_star``, ``bracket_status`` and
        ``A_c_member`` over the cells' dimensions and ``run``).
    n_boot : int
        Bootstrap replicates (members resampled with replacement; >= 2).
    confidence : float
        Two-sided coverage of the percentile intervals (default 0.95).
    seed : int
        Seed of the resampling, ``numpy.random.SeedSequence(seed)``.

    Returns
    -------
    xarray.Dataset
        Over the cells' dimensions: each statistic of :data:`MEMBER_STATISTICS` with ``_low`` and
        ``_high``, and ``n_inside`` (members used); NaN with fewer than three members inside the
        bracket.  Attributes ``n_boot``, ``confidence``, ``seed``.
    """
    import xarray as xr

    require_thresholds(ds, ("A_star", "bracket_status", "A_c_member"), "compare_member_thresholds")
    confidence = check_confidence(confidence)
    a_star = ds.A_star.transpose(..., "run")
    cells = a_star.dims[:-1]
    n_runs = a_star.shape[-1]
    idx = resampled_runs(n_boot, n_runs, seed)
    status = ds.bracket_status.transpose(*cells, "run").values.reshape(-1, n_runs)
    y = np.log(a_star.values.reshape(-1, n_runs))
    x = np.log(ds.A_c_member.transpose(*cells, "run").values.reshape(-1, n_runs))
    used = (status == INSIDE) & np.isfinite(x) & np.isfinite(y)
    point = _statistics(x, y, used)
    alpha = 1.0 - confidence
    bounds = {k: np.empty((x.shape[0], 2)) for k in MEMBER_STATISTICS}
    per_block = cells_per_block(idx)
    for start in range(0, x.shape[0], per_block):
        rows = slice(start, start + per_block)
        replicates = _statistics(x[rows][:, idx], y[rows][:, idx], used[rows][:, idx])  # (cells, n_boot)
        for k, v in replicates.items():
            # a replicate without three members or spread is NaN: the bounds then are too
            finite = np.all(np.isfinite(v), axis=-1)
            q = np.quantile(np.where(np.isfinite(v), v, 0.0), [alpha / 2, 1 - alpha / 2], axis=-1).T
            bounds[k][rows] = np.where(finite[:, None], q, np.nan)
    shape = a_star.shape[:-1]
    data = {"n_inside": (cells, used.sum(axis=-1).reshape(shape), {"long_name": "members inside the bracket"})}
    for k, text in MEMBER_STATISTICS.items():
        data[k] = (cells, point[k].reshape(shape), {"long_name": text})
        data[f"{k}_low"] = (cells, bounds[k][:, 0].reshape(shape), {"long_name": f"{text}: lower bound"})
        data[f"{k}_high"] = (cells, bounds[k][:, 1].reshape(shape), {"long_name": f"{text}: upper bound"})
    coords = {name: c for name, c in ds.coords.items() if set(c.dims) <= set(cells)}
    return xr.Dataset(data, coords=coords, attrs={"n_boot": int(n_boot), "confidence": confidence, "seed": int(seed)})


def plot_member_thresholds(ds, ax=None, *, dim: str | None = None):
    """Each member's threshold against its own prediction: A*_r / A_c against A_c,r / A_c, the
    members inside the bracket, with the line A* = A_c,r.

    Parameters
    ----------
    ds : xarray.Dataset
        A result of :func:`taichi_pend.thresholds` whose cells lie along at most one dimension
        (select the others first).
    ax : matplotlib Axes, optional
    dim : str, optional
        The dimension with one set of points per value (default: the one besides ``run``, if
        any).

    Returns
    -------
    dict
        value of ``dim`` (None for a single set) -> PathCollection of the points.
    """
    require_thresholds(ds, ("A_star", "bracket_status", "A_c_member", "A_c"), "plot_member_thresholds")
    dim = labelling_dim("plot_member_thresholds", [d for d in ds.A_star.dims if d != "run"], dim)
    ax = axes_or_new(ax)
    points, lo, hi = {}, np.inf, -np.inf
    for value, one in per_value(ds, dim):
        inside = one.bracket_status.values == INSIDE
        x = (one.A_c_member / one.A_c).values[inside]
        y = (one.A_star / one.A_c).values[inside]
        points[value] = ax.scatter(x, y, s=6, alpha=0.5, label=value_label(dim, value))
        if x.size:
            lo, hi = min(lo, x.min(), y.min()), max(hi, x.max(), y.max())
    if np.isfinite(lo):
        ax.plot([lo, hi], [lo, hi], color="0.3", lw=1, ls="--", label=r"$A^*_r = A_{c,r}$")
    ax.set_xlabel(r"$A_{c,r}/A_c$ (the member's own prediction)")
    ax.set_ylabel(r"$A^*_r/A_c$ (the member's threshold)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small")
    return points
