r"""Beyond the paper: where is the perturbative A_c a good predictor?

Maps of A0 / A_c (the median threshold, p = 1/2) and A_numerical / A_c (the largest threshold,
the smallest A with p = 1) over the Fig. 1 plane (omega_min x omega_max) for N = 10 and 100,
from every member's critical amplitude (``tp.thresholds``).  The members are those of the
``fig1`` experiment (seed 1, the same runs per cell, on every second cell of its grid at full
size), so the fraction of members with A*_r <= A_c must reproduce Fig. 1's survival counts at
A = A_c: :func:`agreement` checks it member count by member count.

Each N is searched over its own bracket (:data:`SEARCH`), one ``tp.thresholds`` run per N,
joined along ``n_sines`` by ``_analysis._amplitudes.join_searches`` (the brackets become the
variables ``bracket_low``, ``bracket_high`` and ``coarse`` over ``n_sines``, which
``tp.p_of_amplitude`` and the bootstrap read).
"""

from __future__ import annotations

import numpy as np

from .._analysis._amplitudes import bracket_text, combined_fingerprint, join_searches, verified_fraction
from .._analysis._bootstrap import threshold_intervals
from .._analysis._bracket import ABOVE, stands
from .._analysis._plotting import plot_threshold_map
from .._analysis._stats import DIAGRAM_ORDER, best_cell
from .._scan._predicted import predict_thresholds
from .._scan._thresholds import thresholds, thresholds_fingerprint
from ._diagrams import paper_runs
from ._figures import save_figure
from ._tables import markdown_table

__all__ = ["MAP_N", "RATIO_BINS", "SEARCH", "agreement", "figure", "fingerprint", "maps_config", "report", "run"]

#: The N of the maps (two of Fig. 1's).
MAP_N = (10, 100)
#: The search of each N: bracket (A / A_c) and coarse intervals, all with the coarse spacing of
#: tp.thresholds' default, 0.1875 A_c.  At N = 10 thresholds reach 2.97 A_c and some members
#: still fall at 3 A_c (full size, either model), so N = 10 keeps the default [0, 3].  At N = 100
#: every one of the 12,100 thresholds per model lies below 1.17 A_c (searched over [0, 3]), so
#: [0, 1.5] with 8 intervals gives each of them bit for bit (the same coarse amplitudes below
#: 1.5 A_c; a member falling at 1.5 A_c would be counted above the bracket, never guessed) and
#: saves the 8 coarse amplitudes above 1.5 A_c at which every N = 100 member stands: about a
#: fifth of the maps' member-steps.
SEARCH = {10: {"bracket": [0.0, 3.0], "coarse": 16}, 100: {"bracket": [0.0, 1.5], "coarse": 8}}
#: Bins of omega_min / omega_max in which the report summarises the maps.
RATIO_BINS = (0.15, 0.3, 0.45, 0.76)
#: |A_numerical / A_c - 1| below which the report counts A_c as a good predictor.
GOOD = 0.1


def maps_config(quick: bool, model: str) -> dict:
    """The maps' runs, ``{"parts": [tp.thresholds keywords per N]}``: the Fig. 1 plane at l = g,
    seed 1 (the members of ``fig1``), N in :data:`MAP_N` with its :data:`SEARCH`; full size every
    second cell of Fig. 1's grid (steps of 20 rad/s, 121 cells) with its 100 runs, quick size
    Fig. 1's quick grid and 20 runs."""
    step = 50 if quick else 20
    common = dict(omega_min=np.arange(100, 301, step).tolist(), omega_max=np.arange(400, 601, step).tolist(),
                  length=9.8, n_runs=paper_runs(quick), seed=1, model=model)
    return {"parts": [dict(common, n_sines=[n], **SEARCH[n]) for n in MAP_N]}


def fingerprint(cfg: dict) -> str:
    """Cache key of a run of ``cfg``: the combination of the ``config_fingerprint`` that
    ``tp.thresholds`` records for each part, in order (what :func:`run` records)."""
    return combined_fingerprint(thresholds_fingerprint(**part) for part in cfg["parts"])


def run(parts, progress=None):
    """``tp.thresholds`` of each part, joined along ``n_sines`` (``join_searches``)."""
    return join_searches([thresholds(**part, progress=progress) for part in parts])


def _top(ds, n) -> float:
    """Top of the search bracket of N = n (A / A_c)."""
    return float(ds.bracket_high.sel(n_sines=n))


def figure(ds, out_dir, model):
    """``maps-MODEL.png``/``.pdf``: rows N, columns A0 / A_c and A_numerical / A_c."""
    import matplotlib.pyplot as plt

    n_values = [int(n) for n in ds.n_sines.values]
    fig, axes = plt.subplots(len(n_values), 2, figsize=(10, 4 * len(n_values)), constrained_layout=True,
                             squeeze=False)
    for row, n in zip(axes, n_values, strict=True):
        sub = ds.sel(n_sines=n)
        for ax, var in zip(row, ("A0", "A_numerical"), strict=True):
            _, _, hatched = plot_threshold_map(sub, ax, var=var)  # each its own scale
            note = f"; hatched: > {_top(ds, n):g} $A_c$" if hatched else ""
            ax.set_title(rf"$N = {n}$: {'median' if var == 'A0' else 'largest'} threshold{note}", fontsize=9)
            omega_min = np.linspace(100, 300, 2)
            for r in (0.3, 0.45):  # the report's bins of omega_min / omega_max
                ax.plot(omega_min, omega_min / r, ":", color="0.3", lw=0.8)
            ax.set_ylim(float(ds.omega_max.min()) - 10, float(ds.omega_max.max()) + 10)
    fig.suptitle(f"Critical amplitudes over the Fig. 1 plane in units of the perturbative $A_c$ ({model} model, "
                 rf"$N_{{run}} = {int(ds.attrs['n_runs'])}$, $l = g$); dotted: $\omega_{{\min}}/\omega_{{\max}}$ = "
                 "0.3, 0.45", fontsize=9)
    return save_figure(fig, out_dir, f"maps-{model}")


def _ratio_of_cells(ds):
    """omega_min / omega_max of every cell, shaped (omega_min, omega_max)."""
    return ds.omega_min.values[:, None] / ds.omega_max.values[None, :]


def _range(values) -> str:
    v = values[np.isfinite(values)]
    return "–" if not v.size else f"{v.min():.3f} – {np.median(v):.3f} – {v.max():.3f}"


def _predicted_a0(ds, model):
    """N -> the predicted A0 of every cell (``tp.predict_thresholds`` of the maps' run at the size
    whose fingerprint ``ds`` records), or None where ``ds`` is no run of :func:`maps_config`."""
    for quick in (True, False):
        cfg = maps_config(quick, model)
        if fingerprint(cfg) == ds.attrs.get("config_fingerprint"):
            return {int(part["n_sines"][0]): predict_thresholds(**part).A0.sel(n_sines=part["n_sines"][0])
                    for part in cfg["parts"]}
    return None


def report(ds, model) -> str:
    """Per N: the range of both ratios over the plane, the bootstrap resolution of A0, where A_c
    predicts A_numerical within 10 %, and both ratios by omega_min / omega_max."""
    runs = int(ds.attrs["n_runs"])
    intervals = threshold_intervals(ds, n_boot=200)
    ratio = _ratio_of_cells(ds)
    lines = [f"Every member's threshold over the Fig. 1 plane (`tp.thresholds`, the members of Fig. 1: seed 1, "
             f"{runs} runs per cell, {ds.sizes['omega_min']} × {ds.sizes['omega_max']} cells, "
             f"brackets {bracket_text(ds)}, "
             f"rtol {float(ds.attrs['rtol']):g}; {verified_fraction(ds):.1%} of the members "
             "verified). Ranges are min – median – max over the cells. The predicted A0 is the median of the "
             "thresholds that the averaged equation of each member's slow part gives from its start "
             "(`tp.predict_thresholds`, no fit).\n"]
    columns = ("N", "A0 / A_c", "A0's 95% interval, median half-width", "predicted − measured A0 / A_c",
               "cells with the predicted A0 in the interval", "A_numerical / A_c",
               f"cells with \\|A_numerical / A_c − 1\\| ≤ {GOOD:g}", "cells with members above the bracket")
    rows, bins = [], []
    predicted = _predicted_a0(ds, model)
    for n in ds.n_sines.values:
        sub, iv = ds.sel(n_sines=n), intervals.sel(n_sines=n)
        a_c = sub.A_c.transpose("omega_min", "omega_max").values
        a0 = sub.A0.transpose("omega_min", "omega_max").values / a_c
        num = sub.A_numerical.transpose("omega_min", "omega_max").values / a_c
        half = 0.5 * (iv.A0_high - iv.A0_low).transpose("omega_min", "omega_max").values / a_c
        above = int((sub.bracket_status == ABOVE).any("run").sum())
        good = np.isfinite(num) & (np.abs(num - 1) <= GOOD)
        guess, held = "not computed", "–"
        if predicted is not None:
            pred = predicted[int(n)].transpose("omega_min", "omega_max").values / a_c
            low = iv.A0_low.transpose("omega_min", "omega_max").values / a_c
            high = iv.A0_high.transpose("omega_min", "omega_max").values / a_c
            guess = _range(pred - a0)
            held = f"{int(((low <= pred) & (pred <= high)).sum())} of {pred.size}"
        rows.append((int(n), _range(a0), f"{np.nanmedian(half):.3f} A_c", guess, held, _range(num),
                     f"{int(good.sum())} of {num.size}", above))
        for name, values in (("A0 / A_c", a0), ("A_numerical / A_c", num)):
            cells = []
            for a, b in zip(RATIO_BINS[:-1], RATIO_BINS[1:], strict=True):
                inside = (ratio >= a) & (ratio < b)
                v = values[inside]
                unknown = int((~np.isfinite(v)).sum())
                median = f"{np.nanmedian(v):.3f}" if np.isfinite(v).any() else "–"
                cells.append(f"{median} ({inside.sum()} cells{f', {unknown} above' if unknown else ''})")
            bins.append((int(n), name, *cells))
    by_ratio = markdown_table(("N", "statistic", *(f"ω_min/ω_max in [{a:g}, {b:g})" for a, b in
                                                   zip(RATIO_BINS[:-1], RATIO_BINS[1:], strict=True))), bins)
    return ("\n".join(lines) + "\n" + markdown_table(columns, rows) + "\n\nMedian of each ratio over the cells, by "
            "ω_min/ω_max (cells whose statistic lies above the bracket count as above it):\n\n" + by_ratio + "\n\n"
            + _reading(ds))


def _reading(ds) -> str:
    """One sentence per N, from the numbers: the cell where A_numerical / A_c is farthest from 1."""
    out = []
    for n in ds.n_sines.values:
        sub = ds.sel(n_sines=n)
        num = (sub.A_numerical / sub.A_c).fillna(np.inf)  # above the bracket: farthest
        worst = best_cell(abs(num - 1), order=DIAGRAM_ORDER)
        value = float(num.sel(worst))
        shown = f"> {_top(ds, n):g}" if not np.isfinite(value) else f"{value:.2f}"
        a0 = (sub.A0 / sub.A_c).values
        out.append(f"N = {int(n)}: A0 / A_c lies between {np.nanmin(a0):.2f} and {np.nanmax(a0):.2f}; "
                   f"A_numerical / A_c is farthest from 1 at ω_min = {float(worst['omega_min']):g}, "
                   f"ω_max = {float(worst['omega_max']):g} rad/s ({shown}).")
    return " ".join(out)


def agreement(scan, maps) -> str:
    """Fig. 1's survival counts at A = A_c against the members' thresholds (the same members).

    Parameters
    ----------
    scan : xarray.Dataset
        The ``fig1`` experiment's scan (A = A_c, seed 1).
    maps : xarray.Dataset
        The maps' thresholds, on cells and N that ``scan`` holds.

    Returns
    -------
    str
        A markdown paragraph: members standing at A_c by the scan and by A*_r <= A_c, the cells
        whose counts differ, and the largest difference.
    """
    cells = {d: maps[d].values for d in ("omega_min", "omega_max", "n_sines")}
    n_scan = scan.n_survived.sel(cells).transpose("omega_min", "omega_max", "n_sines").values
    status = maps.bracket_status.transpose("omega_min", "omega_max", "n_sines", "run").values
    a_star = maps.A_star.transpose("omega_min", "omega_max", "n_sines", "run").values
    a_c = maps.A_c.transpose("omega_min", "omega_max", "n_sines").values[..., None]
    n_thr = stands(status, a_star, a_c).sum(-1)
    diff = np.abs(n_thr - n_scan)
    members = status.size
    return (f"Check: the maps' members are Fig. 1's. At A = A_c the Fig. 1 scan counts {int(n_scan.sum())} of "
            f"{members} members standing, the thresholds (A*_r ≤ A_c) {int(n_thr.sum())}: "
            f"{int((diff > 0).sum())} of {diff.size} cells differ, by at most {int(diff.max())} members "
            f"({int(diff.sum())} members in all, {diff.sum() / members:.2%}; a member whose survival changes "
            "more than once in A, or whose threshold lies within the bisection tolerance of A_c, can differ).")
