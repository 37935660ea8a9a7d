r"""What a threshold measures: the measured A0 beside the averaged dynamics' prediction over the
horizon T, theta0, gamma, N and both models (``taichi-pend reproduce --only theory``).

Every threshold of a search is survival to T.  Each part of this experiment is one
``tp.thresholds`` run at one (T, theta0) over N x gamma, and the same members' thresholds as
``tp.predict_thresholds`` gives them (the averaged equation of each member's slow part from the
start its micromotion gives it: no fit, no kernel).  Beside them, the horizon factor r*
(``tp.horizon_factor``: a slow part starting at rest) shows how much of A0 / A_c is the horizon
alone; where the undriven pendulum stands to T (r* is NaN) there is no finite-horizon threshold,
and the search finds every member standing at the bracket's bottom.
"""

from __future__ import annotations

import hashlib
import inspect
import itertools
import math

import numpy as np

from ... import _theory
from ..._analysis._amplitudes import combined_fingerprint
from ..._analysis._bootstrap import threshold_intervals
from ..._analysis._bracket import BELOW, stands
from ..._analysis._stats import wilson_interval
from ..._physics import omega0_squared
from ..._scan import _predicted
from ..._scan._predicted import predict_thresholds
from ..._scan._thresholds import thresholds, thresholds_fingerprint
from ..._theory import horizon_factor
from .._fig5_thresholds import N_BOOT
from .._figures import save_figure
from .._tables import markdown_table
from ._common import DT, search

__all__ = ["HORIZON", "horizon_analysis", "horizon_config", "horizon_figure", "horizon_fingerprint",
           "horizon_report", "horizon_run"]

#: (horizons T in s, theta0 in degrees, friction rates gamma in 1/s, N, members per cell) of the
#: experiment: quick and full size
HORIZON = {True: ((5.0, 10.0), (1.0, 10.0), (0.0, 0.5), (10,), 20),
           False: ((5.0, 10.0, 20.0, 40.0), (0.1, 1.0, 10.0), (0.0, 0.5, 1.5), (10, 40), 200)}


def horizon_config(quick: bool, model: str) -> dict:
    """``{"parts": [tp.thresholds keywords per (T, theta0)]}``: l = g, omega in [300, 600] rad/s,
    the bracket of the thresholds experiment, the sizes of :data:`HORIZON`."""
    horizons, angles, rates, n_values, runs = HORIZON[quick]
    base = {**search(quick, model, runs), "n_sines": list(n_values), "damping": list(rates), "dt": DT}
    return {"parts": [dict(base, n_steps=int(round(t / DT)), theta0=math.radians(a))
                      for t, a in itertools.product(horizons, angles)]}


def horizon_fingerprint(cfg: dict) -> str:
    """The combination of each part's ``tp.thresholds`` fingerprint, in order, and of the source of
    the prediction (``_theory`` and ``_scan._predicted``): the run keeps the predictions, so a
    change of either computes them again."""
    theory = hashlib.sha256((inspect.getsource(_theory) + inspect.getsource(_predicted)).encode()).hexdigest()
    return combined_fingerprint([*(thresholds_fingerprint(**part) for part in cfg["parts"]), theory])


def horizon_run(parts, progress=None):
    """``tp.thresholds`` of each part with its prediction (``A_star_predicted``, ``A0_predicted``,
    ``bracket_status_predicted``),
    joined along ``part`` (coordinates ``horizon`` in s and ``theta0_deg`` over it)."""
    import xarray as xr

    runs = []
    for part in parts:
        measured = thresholds(**part, progress=progress)
        predicted = predict_thresholds(measured)
        runs.append(measured.assign(A_star_predicted=predicted.A_star, A0_predicted=predicted.A0,
                                    bracket_status_predicted=predicted.bracket_status))
    out = xr.concat(runs, dim="part", combine_attrs="drop_conflicts")
    out = out.assign_coords(horizon=("part", [p["n_steps"] * p["dt"] for p in parts]),
                            theta0_deg=("part", [math.degrees(p["theta0"]) for p in parts]))
    # the cache key reproduce compares: the searches' fingerprints and the prediction's source
    out.attrs["config_fingerprint"] = horizon_fingerprint({"parts": parts})
    return out


#: The cells whose p(A) the figure draws, measured beside predicted, at the smallest N: (T in s,
#: theta0 in degrees, gamma in 1/s); those the run does not have are left out
P_CELLS = ((10.0, 1.0, 0.0), (10.0, 1.0, 1.5), (40.0, 0.1, 0.0), (40.0, 10.0, 0.0))
#: The amplitudes of each cell's p(A), A / A_c
P_RATIOS = np.linspace(0.0, 1.5, 151)


def _p_curves(cell, ac: float) -> dict:
    """p(A) of one cell's members at A = ``P_RATIOS`` A_c, measured (with its 95 % Wilson interval)
    and predicted (the members' predicted thresholds), and over the amplitudes where either lies
    strictly between 0 and 1, the largest difference and the share with the prediction inside the
    measured interval."""
    amp = P_RATIOS[:, None] * ac
    n = cell.sizes["run"]
    measured = stands(cell.bracket_status.values[None, :], cell.A_star.values[None, :], amp).sum(axis=1)
    predicted = stands(cell.bracket_status_predicted.values[None, :], cell.A_star_predicted.values[None, :],
                       amp).sum(axis=1) / n
    low, high = wilson_interval(measured, n)
    p = measured / n
    open_ = ((p > 0) & (p < 1)) | ((predicted > 0) & (predicted < 1))
    return dict(p=p, p_low=np.asarray(low), p_high=np.asarray(high), p_predicted=predicted,
                p_gap=float(np.max(np.abs(p - predicted)[open_])) if open_.any() else 0.0,
                p_inside=float(np.mean(((low <= predicted) & (predicted <= high))[open_])) if open_.any() else 1.0)


def horizon_analysis(ds):
    """Per (T, theta0, N, gamma): A0 / A_c with its bootstrap interval, the predicted A0 / A_c, the
    horizon factor r*, whether the cell has a finite-horizon threshold at all, and p(A) measured
    and predicted (:func:`_p_curves`)."""
    a0 = threshold_intervals(ds, n_boot=N_BOOT[int(ds.attrs["n_runs"]) < 1000])
    omega0_sq = float(omega0_squared(ds.attrs["problem"], length=float(ds.length), g=float(ds.attrs["g"])))
    rows = {}
    for k in range(ds.sizes["part"]):
        horizon, angle = float(ds.horizon[k]), float(ds.theta0_deg[k])
        for n in ds.n_sines.values:
            for damping in ds.damping.values:
                at = dict(part=k, n_sines=n, damping=damping)
                ac = float(ds.A_c.sel(n_sines=n, damping=damping).isel(part=k))
                cell = a0.isel(part=k).sel(n_sines=n, damping=damping)
                r_star = horizon_factor(omega0_sq=omega0_sq, horizon=horizon, theta0=math.radians(angle),
                                        damping=float(damping), model=ds.attrs["model"])
                status = ds.bracket_status.sel(**at)
                rows[(horizon, angle, int(n), float(damping))] = dict(
                    a0=float(cell.A0) / ac, low=float(cell.A0_low) / ac, high=float(cell.A0_high) / ac,
                    predicted=float(ds.A0_predicted.sel(**at)) / ac, r_star=float(r_star),
                    all_stand=bool((status == BELOW).all()), falling=int((status != BELOW).sum()),
                    falling_predicted=int((ds.bracket_status_predicted.sel(**at) != BELOW).sum()),
                    runs=int(status.size), **_p_curves(ds.sel(**at), ac))
    return rows


def _panel(ax, rows, fixed, varied, label, model, omega0_sq):
    """A0 / A_c against T at the ``fixed`` (theta0, gamma) slot, one colour per value of the
    ``varied`` slot (0: theta0, 1: gamma), the horizon factor's curve through each."""
    slot, other = (1, 3) if varied == 0 else (3, 1)  # the key's slots: (T, theta0, N, gamma)
    values = sorted({key[slot] for key in rows})
    for j, value in enumerate(values):
        color = f"C{j}"
        for n, marker in zip(sorted({key[2] for key in rows}), "os^", strict=False):
            pick = sorted((k, r) for k, r in rows.items() if k[2] == n and k[slot] == value and k[other] == fixed)
            if not pick:
                continue
            t = [k[0] for k, _ in pick]
            a = np.array([r["a0"] for _, r in pick])
            ax.errorbar(t, a, yerr=[a - [r["low"] for _, r in pick], [r["high"] for _, r in pick] - a], fmt=marker,
                        color=color, capsize=3, label=f"{label.format(value)}, N = {n}")
            ax.plot(t, [r["predicted"] for _, r in pick], "x", color=color, ms=8)
        angle, damping = (value, fixed) if varied == 0 else (fixed, value)
        grid = np.geomspace(min(k[0] for k in rows) / 1.5, max(k[0] for k in rows) * 1.5, 60)
        ax.plot(grid, horizon_factor(omega0_sq=omega0_sq, horizon=grid, theta0=math.radians(angle), damping=damping,
                                     model=model), "--", color=color, lw=1)
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    ax.set_xscale("log")
    ax.set_xticks(sorted({k[0] for k in rows}))
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel(r"horizon $\tau_{max}$ (s)")
    ax.set_ylabel(r"$A_0 / A_c$")
    ax.legend(fontsize="x-small")


def horizon_figure(ds, out_dir, model, analysis=None):
    """A0 / A_c against T: left over gamma at theta0 = 1 degree (or the first theta0), right over
    theta0 without friction; crosses the prediction, dashed the horizon factor r*."""
    import matplotlib.pyplot as plt

    rows = horizon_analysis(ds) if analysis is None else analysis
    angles = sorted({k[1] for k in rows})
    angle = 1.0 if 1.0 in angles else angles[0]
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True, sharey=True)
    omega0_sq = float(omega0_squared(ds.attrs["problem"], length=float(ds.length), g=float(ds.attrs["g"])))
    _panel(left, rows, angle, 1, "γ = {:g} 1/s", model, omega0_sq)
    left.set_title(rf"$\theta_0 = {angle:g}°$, over the friction $\gamma$", fontsize=10)
    _panel(right, rows, 0.0, 0, "θ0 = {:g}°", model, omega0_sq)
    right.set_title(r"$\gamma = 0$, over $\theta_0$", fontsize=10)
    fig.suptitle(rf"What a threshold measures: $A_0/A_c$ (points, 95 % intervals), predicted (×), and $r^*$ of "
                 rf"a slow part from rest (dashed); {model} model, $N_{{run}} = {int(ds.attrs['n_runs'])}$",
                 fontsize=10)
    paths = save_figure(fig, out_dir, f"theory-horizon-{model}")
    return paths + _p_figure(rows, out_dir, model, int(ds.attrs["n_runs"]))


def _p_cells(rows) -> list:
    """The keys of :data:`P_CELLS` that ``rows`` has (at its smallest N) and that have a threshold."""
    n = min(k[2] for k in rows)
    return [(t, a, n, g) for t, a, g in P_CELLS if (t, a, n, g) in rows and np.isfinite(rows[(t, a, n, g)]["r_star"])]


def _p_figure(rows, out_dir, model, n_runs):
    """p(A) measured (steps, 95 % Wilson band) and predicted (dashed) in the cells of :data:`P_CELLS`."""
    import matplotlib.pyplot as plt

    keys = _p_cells(rows)
    if not keys:
        return []
    fig, axes = plt.subplots(1, len(keys), figsize=(3.6 * len(keys), 3.6), constrained_layout=True, sharey=True,
                             squeeze=False)
    for ax, key in zip(axes[0], keys, strict=True):
        r = rows[key]
        ax.fill_between(P_RATIOS, r["p_low"], r["p_high"], step="post", color="C0", alpha=0.25, lw=0)
        ax.step(P_RATIOS, r["p"], where="post", color="C0", label="measured")
        ax.step(P_RATIOS, r["p_predicted"], where="post", color="C3", ls="--", label="predicted")
        ax.set_title(rf"$\tau_{{max}}$ = {key[0]:g} s, $\theta_0$ = {key[1]:g}°, γ = {key[3]:g} 1/s, N = {key[2]}",
                     fontsize=9)
        ax.set_xlabel(r"$A / A_c$")
    axes[0][0].set_ylabel("p(A)")
    axes[0][0].legend(fontsize="small", loc="upper left")
    fig.suptitle(f"p(A) measured (95 % Wilson band) and predicted member by member ({model} model, "
                 f"$N_{{run}} = {n_runs}$)", fontsize=10)
    return save_figure(fig, out_dir, f"theory-p-of-A-{model}")


def horizon_report(ds, model, analysis=None) -> str:
    rows = horizon_analysis(ds) if analysis is None else analysis
    lines = []
    held, cells, none, worst, missed = 0, 0, [], 0.0, []
    for (t, angle, n, damping), r in sorted(rows.items()):
        if not np.isfinite(r["r_star"]):
            none.append((t, angle, damping, r["all_stand"]))
            lines.append((f"{t:g}", f"{angle:g}", n, f"{damping:g}", f"none: {r['falling']} of {r['runs']} members "
                          "fall in the bracket", "–", f"{r['falling_predicted']} of {r['runs']} predicted to fall",
                          "none"))
            continue
        cells += 1
        inside = r["low"] <= r["predicted"] <= r["high"]
        held += int(inside)
        if not inside:
            missed.append(r)
        if np.isfinite(r["a0"]) and np.isfinite(r["predicted"]):
            worst = max(worst, abs(r["predicted"] - r["a0"]))
        lines.append((f"{t:g}", f"{angle:g}", n, f"{damping:g}", f"{r['a0']:.3f}", f"{r['low']:.3f}–{r['high']:.3f}",
                      f"{r['predicted']:.3f}", f"{r['r_star']:.3f}"))
    standing = sorted({(t, a, d) for t, a, d, _ in none})
    gone = "; ".join(f"τ_max = {t:g} s, θ0 = {a:g}°, γ = {d:g} 1/s" for t, a, d in standing)
    ok = all(stand for *_, stand in none)
    text = (f"Each cell is one threshold search of {int(ds.attrs['n_runs'])} members (l = g, ω in [300, 600] rad/s) "
            "at its horizon τ_max and start θ0; the prediction is the median of the members' thresholds from the "
            "averaged equation of each one's slow part, started where its micromotion puts it "
            "(`tp.predict_thresholds`: no fit, no kernel), r* that of a slow part starting at rest "
            f"(`tp.horizon_factor`). The prediction lies inside the measured A0's 95 % interval in {held} of "
            f"{cells} cells with a threshold (largest difference {worst:.3f} A_c). ")
    if missed:
        above = sum(r["a0"] > 1.0 for r in missed)
        under = sum(r["predicted"] < r["low"] for r in missed)
        text += (f"Of the {len(missed)} cells it misses, {above} have the measured A0 above A_c and in {under} the "
                 "prediction lies below the interval: members that fall above their own A_c,r, where the averaged "
                 "equation's slow part is stable, are what it cannot give. ")
    if standing:
        text += (f"Where even the undriven pendulum stands to τ_max ({gone}) there is no finite-horizon threshold: "
                 + ("the search finds every member standing at the bracket's bottom there. " if ok else
                    "from rest the slow part stands, yet members whose start moves outwards fall (the table "
                    "counts them, measured and predicted). "))
    n, angle = min(k[2] for k in rows), min(k[1] for k in rows)
    trend = sorted((k[0], r) for k, r in rows.items() if k[1:] == (angle, n, 0.0) and np.isfinite(r["a0"]))
    if len(trend) >= 2:
        (t0, a), (t1, b) = trend[0], trend[-1]
        text += (f"Without friction at θ0 = {angle:g}° and N = {n}, A0 / A_c goes from {a['a0']:.3f} "
                 f"({a['low']:.3f}–{a['high']:.3f}) at τ_max = {t0:g} s to {b['a0']:.3f} ({b['low']:.3f}–"
                 f"{b['high']:.3f}) at {t1:g} s, predicted {a['predicted']:.3f} and {b['predicted']:.3f}; a slow "
                 f"part from rest gives r* = {a['r_star']:.3f} and {b['r_star']:.3f}: a threshold below A_c "
                 "measured to a finite horizon is that horizon's, not the upright pendulum's stability.")
    keys = _p_cells(rows)
    if keys:
        text += (" p(A) itself (the figure of p(A); over the amplitudes where p is neither 0 nor 1): " + "; ".join(
            f"τ_max = {k[0]:g} s, θ0 = {k[1]:g}°, γ = {k[3]:g} 1/s, N = {k[2]}: predicted within "
            f"{rows[k]['p_gap']:.2f} of measured, inside its 95 % interval at {100 * rows[k]['p_inside']:.0f} % of "
            "the amplitudes" for k in keys) + f".\n\n![p(A) measured and predicted](theory-p-of-A-{model}.png)")
    return text + "\n\n" + markdown_table(("τ_max (s)", "θ0 (°)", "N", "γ (1/s)", "A0 / A_c", "95 % interval",
                                            "predicted A0 / A_c", "r* (from rest)"), lines)
