r"""Survival over time: S(t) = P(tau > t) of every cell of a scan, from its members' fall steps.

The paper counts survival at one horizon, tau_max.  A scan with ``keep_tau=True`` holds every
member's fall step, so it holds the whole survival function: S(t) is the fraction of a cell's
members still standing after time t (a member that falls at step k has stood for t < k dt).
Every member is followed to tau_max, so nothing is censored before it and the Kaplan-Meier
estimate is the plain fraction; its pointwise interval is the binomial (Wilson) interval of that
fraction.  A member's integration does not depend on the horizon (the same steps, resyncs and
fall test up to any step), so S at tau' <= tau_max is exactly the p of a scan with
n_steps = tau' / dt: a shorter horizon needs no new run.
"""

from __future__ import annotations

import numpy as np

from .._validation import as_finite_array, shown
from ._plotting import axes_or_new, labelling_dim, per_value, value_label
from ._stats import check_confidence, require_members, require_variables, wilson_interval

__all__ = ["plot_survival", "survival_curve"]

#: Times of :func:`survival_curve` when none are given: this many, evenly over [0, tau_max].
DEFAULT_TIMES = 201


def _horizon(ds):
    """(dt in s, n_steps) of a scan result, from its attributes."""
    try:
        dt, n_steps = float(ds.attrs["dt"]), int(ds.attrs["n_steps"])
    except KeyError as missing:
        raise ValueError(f"survival_curve: ds lacks the attribute {missing}; pass a result of taichi_pend.scan "
                         "(or taichi_pend.load of one) with its attributes") from None
    return dt, n_steps


def survival_curve(ds, times=None, *, confidence: float = 0.95):
    r"""The survival function S(t) = P(tau > t) of every cell, with pointwise intervals.

    .. math:: S(t) = \frac{1}{N_{run}} \#\{r : \tau_r\,\Delta t > t\},
              \qquad S(\tau_{max}) = p = n_{survived} / N_{run},

    where tau_r is member r's fall step (the first step after which cos theta < 0).  No
    member is censored before tau_max, so this is the Kaplan-Meier estimate; the interval is the
    Wilson interval of the fraction at each t.  S(t') is the p of the same scan with horizon
    t' (bit for bit: the integration up to a step does not depend on the horizon).

    Parameters
    ----------
    ds : xarray.Dataset
        A result of :func:`taichi_pend.scan` with ``keep_tau=True`` (variables ``tau`` and
        ``n_survived``; attributes ``dt`` and ``n_steps``).
    times : array_like of float, optional
        Times t in s, 0 <= t <= tau_max = n_steps dt (default: 201 evenly over [0, tau_max]).
        A time between two steps counts the steps before it: S(t) = S(floor(t / dt) dt).
    confidence : float
        Two-sided coverage of the pointwise interval (default 0.95).

    Returns
    -------
    xarray.Dataset
        Dimensions: the scan's cell dimensions and ``time`` (s).  ``S`` (fraction standing),
        ``S_low`` and ``S_high`` (its interval), ``n_standing`` (members), and the coordinate
        ``step`` (the whole steps before each time).  Attributes: the scan's (its configuration
        and provenance), and ``n_runs``, ``dt``, ``n_steps`` and ``confidence``.
    """
    import xarray as xr

    require_variables(ds, ("tau", "n_survived"), "survival_curve",
                      what="a scan result with keep_tau=True (taichi_pend.scan(..., keep_tau=True))", dims=("run",))
    confidence = check_confidence(confidence)
    require_members(ds, "survival_curve")
    dt, n_steps = _horizon(ds)
    tau_max = n_steps * dt
    if times is None:
        times = np.linspace(0.0, tau_max, DEFAULT_TIMES)
    times = np.atleast_1d(as_finite_array("times", times)).astype(float)
    if times.ndim != 1 or times.size == 0:
        raise ValueError(f"times must be a non-empty 1-d array of seconds; got shape {times.shape}")
    # a relative tolerance at the top: tau_max itself, computed as n_steps * dt, must pass
    if np.any(times < 0) or np.any(times > tau_max * (1 + 1e-12)):
        raise ValueError(f"times={shown(times)} must lie in [0, tau_max] = [0, {tau_max:g}] s (n_steps dt); a later "
                         "time needs a scan with more n_steps")
    steps = np.minimum(np.floor(times / dt * (1 + 1e-12)).astype(np.int64), n_steps)
    tau = ds.tau.transpose(..., "run")
    values = tau.values
    n_runs = values.shape[-1]
    # standing after step k < n_steps: fall step > k (a member that never fell has tau = n_steps);
    # after the last step: the scan's own count (a fall at the last step also has tau = n_steps)
    standing = (values[..., None, :] > steps[:, None]).sum(axis=-1)
    at_end = steps == n_steps
    standing[..., at_end] = ds.n_survived.transpose(*tau.dims[:-1]).values[..., None]
    low, high = wilson_interval(standing, np.full_like(standing, n_runs), confidence)
    dims = [*tau.dims[:-1], "time"]
    coords = {name: c for name, c in ds.coords.items() if set(c.dims) <= set(tau.dims[:-1])}  # the cells'
    coords.update({"time": ("time", times, {"units": "s"}), "step": ("time", steps)})
    attrs = {"units": "1"}
    out = xr.Dataset(
        {"S": (dims, standing / n_runs, {"long_name": "fraction of members standing after t", **attrs}),
         "S_low": (dims, low, {"long_name": f"lower bound, {confidence:.0%} Wilson interval", **attrs}),
         "S_high": (dims, high, {"long_name": f"upper bound, {confidence:.0%} Wilson interval", **attrs}),
         "n_standing": (dims, standing.astype(np.int64), {"long_name": "members standing after t"})},
        coords=coords,
        # the scan's configuration and provenance go with it (tp.save writes it, tp.load reads it back)
        attrs={**ds.attrs, "title": "survival curves S(t) of a taichi-pend scan", "n_runs": n_runs, "dt": dt,
               "n_steps": n_steps, "confidence": confidence})
    return out


def plot_survival(curves, ax=None, *, dim: str | None = None, band: bool = True):
    """S(t) of each cell as a step curve, with its pointwise interval as a band.

    Parameters
    ----------
    curves : xarray.Dataset
        :func:`survival_curve`'s result, or a scan with ``keep_tau=True`` (its survival curve is
        taken at the default times).  Its cells must lie along at most one dimension besides
        ``time`` (select the others first).
    ax : matplotlib Axes, optional
    dim : str, optional
        The dimension with one curve per value (default: the one besides ``time``, if any).
    band : bool
        Draw the interval (default True).

    Returns
    -------
    dict
        value of ``dim`` (None for a single curve) -> Line2D of the curve.
    """
    if not isinstance(band, bool):
        raise TypeError(f"band={shown(band)} must be True or False")
    import xarray as xr

    if not isinstance(curves, xr.Dataset):
        raise TypeError(f"plot_survival: curves={shown(curves)} must be a survival curve (taichi_pend.survival_curve) "
                        "or a scan with keep_tau=True, an xarray.Dataset")
    if "S" not in curves.variables:
        curves = survival_curve(curves)  # a scan's (its messages name it ds)
    require_variables(curves, ("S", "S_low", "S_high"), "plot_survival",
                      what="a survival curve (taichi_pend.survival_curve)", dims=("time",))
    dim = labelling_dim("plot_survival", [d for d in curves.S.dims if d != "time"], dim, "curve")
    ax = axes_or_new(ax)
    lines = {}
    for value, one in per_value(curves, dim):
        t = one.time.values
        (lines[value],) = ax.step(t, one.S.values, where="post", label=value_label(dim, value))
        if band:
            ax.fill_between(t, one.S_low.values, one.S_high.values, step="post", alpha=0.2,
                            color=lines[value].get_color(), linewidth=0)
    ax.set_xlabel("time $t$ (s)")
    ax.set_ylabel(r"$S(t) = P(\tau > t)$")
    ax.set_ylim(-0.02, 1.02)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small")
    return lines
