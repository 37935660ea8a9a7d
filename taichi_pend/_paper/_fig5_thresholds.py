r"""Figs. 5a, 5b and 6 from every member's critical amplitude (``tp.thresholds``) instead of a
51-amplitude sweep: the experiment's configuration, its cache key, figures and report section.

The members are those of the ``fig5a`` experiment (seed 5: run r of a cell has the same omega_i,
phi_i), searched over A in [0, 1.5] A_c (``BRACKET``); p(A) at any A is the fraction of members
whose threshold is at most A (:func:`taichi_pend.p_of_amplitude`).  The Boltzmann fits are made on the paper's
grid A = 0.5 ... 1.5 A_c in steps of 0.02, with bootstrap intervals over the members
(:func:`taichi_pend.boltzmann_intervals`), both unweighted and binomially weighted.
"""

from __future__ import annotations

import numpy as np

from .._analysis._amplitudes import bracket_text, p_of_amplitude, search_bracket, verified_fraction
from .._analysis._bootstrap import boltzmann_intervals, threshold_intervals
from .._analysis._bracket import ABOVE
from .._analysis._curves import plot_collapse, plot_p_vs_amplitude
from .._analysis._fits import boltzmann
from .._analysis._plotting import LABELS, a_c_formula
from .._scan._predicted import predict_thresholds
from .._scan._thresholds import thresholds_fingerprint
from ._fig5 import FIG5_N_FULL, PAPER_FIG5A
from ._figures import save_figure
from ._tables import markdown_table

__all__ = ["BRACKET", "COARSE", "FIT_RATIOS", "N_BOOT", "THRESHOLDS_N_QUICK", "analyse", "fig5_thresholds",
           "fingerprint", "report", "thresholds_config", "which_model"]

THRESHOLDS_N_QUICK = (10, 40)
#: The paper's amplitude grid of Fig. 5a (A / A_c), on which p(A) is fitted.
FIT_RATIOS = np.round(np.arange(0.5, 1.5001, 0.02), 4)
#: The search: the paper's Fig. 5a range tops out at 1.5 A_c, and so does the bracket, with the
#: coarse spacing of tp.thresholds' default (0.1875 A_c: the same coarse amplitudes below 1.5 A_c
#: as its default bracket [0, 3] with 16 intervals).  A member still falling at 1.5 A_c is
#: counted as above the bracket, never guessed.  Why this bracket holds every threshold of the
#: experiment, and what it saves: the reproducing page.
BRACKET = (0.0, 1.5)
COARSE = 8
#: Bootstrap replicates: (quick, full).
N_BOOT = {True: 200, False: 1000}
_WEIGHTINGS = (("unweighted", False), ("binomially weighted", True))


def thresholds_config(quick: bool, model: str) -> dict:
    """``tp.thresholds`` keywords of Figs. 5a, 5b, 6: omega in [300, 600] rad/s, l = g, the
    members of the ``fig5a`` experiment (seed 5), 1000 runs per N at full size."""
    return dict(omega_min=300.0, omega_max=600.0, n_sines=list(THRESHOLDS_N_QUICK if quick else FIG5_N_FULL),
                length=9.8, n_runs=40 if quick else 1000, seed=5, model=model, bracket=list(BRACKET),
                coarse=COARSE)


def fingerprint(cfg: dict) -> str:
    """Cache key of a run of ``cfg``: the ``config_fingerprint`` ``tp.thresholds`` records (its
    inputs, the numerics, the arch and the package version)."""
    return thresholds_fingerprint(**cfg)


def analyse(ds) -> dict:
    """The thresholds experiment's analysis, which its figures, its report and the model verdict
    read: ``"members"`` (threshold_intervals, every N), and per weighting the Boltzmann fits of
    the paper's N, with their bootstrap intervals."""
    n_boot = N_BOOT[int(ds.attrs["n_runs"]) < 1000]
    paper_n = [n for n in PAPER_FIG5A if n in ds.n_sines.values]
    out = {"members": threshold_intervals(ds, n_boot=n_boot), "n_boot": n_boot, "predicted": predict_thresholds(ds)}
    for label, weighted in _WEIGHTINGS:
        out[label] = boltzmann_intervals(ds.sel(n_sines=paper_n), amplitude_ratio=FIT_RATIOS,
                                         weighted=weighted, n_boot=n_boot)
    return out


def _sweep(ds, ratios):
    """p, Wilson bounds, A and A_c over (n_sines, amplitude_ratio), as a scan's sweep has them."""
    import xarray as xr

    parts = []
    for n in ds.n_sines.values:
        sub = ds.sel(n_sines=[n])
        a = ratios * float(sub.A_c.values[0])
        p = p_of_amplitude(sub, a).rename(amplitude="amplitude_ratio").assign_coords(amplitude_ratio=ratios)
        p["A"] = xr.DataArray(a[None, :], dims=("n_sines", "amplitude_ratio"))
        p["A_c"] = xr.full_like(p["A"], float(sub.A_c.values[0]))  # along the sweep, as in a scan
        parts.append(p)
    out = xr.concat(parts, dim="n_sines")
    out.attrs = {"problem": ds.attrs.get("problem", "pendulum")}
    return out


def _fit_curve(fits, n):
    row = fits.sel(n_sines=n)
    params = [float(row[k]) for k in ("p_min", "p_max", "A0", "delta")]
    if not np.all(np.isfinite(params)):
        return None
    return lambda A: boltzmann(A, *params)


def fig5_thresholds(ds, out_dir, model, analysis=None):
    """Figs. 5a, 5b and 6 from the thresholds, ``fig5a-thresholds-MODEL`` etc. (PNG and PDF)."""
    import matplotlib.pyplot as plt

    analysis = analyse(ds) if analysis is None else analysis
    fits = analysis["unweighted"]
    runs = int(ds.attrs["n_runs"])
    files = []
    # Fig. 5a: p(A) of the paper's N with Wilson bars, unweighted fits, A0's bootstrap interval
    paper_n = [int(n) for n in fits.n_sines.values]
    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    drawn = plot_p_vs_amplitude(_sweep(ds.sel(n_sines=paper_n), FIT_RATIOS), ax,
                                fits={n: _fit_curve(fits, n) for n in paper_n})
    for n in paper_n:
        color = drawn["points"][n].lines[0].get_color()
        low, high = float(fits.A0_low.sel(n_sines=n)), float(fits.A0_high.sel(n_sines=n))
        if np.isfinite(low) and np.isfinite(high):
            ax.axvspan(low, high, color=color, alpha=0.25, lw=0,
                       label=f"fitted $A_0$, 95% bootstrap interval, N = {n}")
    ax.legend(fontsize=7)
    ax.set_title(rf"Fig. 5a from thresholds: $N_{{run}} = {runs}$, unweighted fits ({model} model)", fontsize=9)
    files += save_figure(fig, out_dir, f"fig5a-thresholds-{model}")
    # Fig. 5b: the collapse of every N
    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    plot_collapse(_sweep(ds, np.round(np.arange(0.5, 1.5001, 0.01), 4)), ax)
    ax.legend(ncol=2, fontsize=7)
    ax.set_title(f"Fig. 5b from thresholds: collapse under A -> N^(1/2) A ({model} model)", fontsize=9)
    files += save_figure(fig, out_dir, f"fig5b-thresholds-{model}")
    # Fig. 6: A_numerical (largest threshold) and its one-sided lower bound against the analytic A_c
    members = analysis["members"]
    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    n = ds.n_sines.values
    ax.loglog(n, members.A_numerical.values, "o", label="numerical (largest threshold: smallest A with p = 1)")
    ax.loglog(n, members.A_numerical_bound.values, "^", mfc="none",
              label=f"its 95% lower confidence bound ({runs} runs)")
    ax.loglog(n, ds.A_c.values, "-", label="analytic " + a_c_formula(ds, times_sqrt_n=False))
    ax.set_xlabel(LABELS["n_sines"])
    ax.set_ylabel(LABELS["A_c"])
    ax.legend(fontsize=8)
    ax.set_title(f"Fig. 6 from thresholds ({model} model)", fontsize=9)
    files += save_figure(fig, out_dir, f"fig6-thresholds-{model}")
    return files


def _interval(fits, name, n) -> tuple:
    row = fits.sel(n_sines=n)
    return float(row[name]), float(row[f"{name}_low"]), float(row[f"{name}_high"])


def _inside(value, low, high) -> str:
    if not (np.isfinite(low) and np.isfinite(high)):
        return "no interval"
    return "yes" if low <= value <= high else "no"


def _distance(value, point, low, high) -> float:
    """|value − point| in units of the interval's half-width on value's side."""
    half = (high - point) if value >= point else (point - low)
    return abs(value - point) / half if half > 0 else float("inf")


def report(ds, model, analysis=None) -> str:
    """A0 and Delta with bootstrap intervals beside the paper's, both weightings; A0 per N."""
    analysis = analyse(ds) if analysis is None else analysis
    runs, n_boot = int(ds.attrs["n_runs"]), analysis["n_boot"]
    lines = [f"Every member's threshold A*_r from one bisection (`tp.thresholds`, {runs} runs per N, bracket "
             f"{bracket_text(ds)}, "
             f"rtol {float(ds.attrs['rtol']):g}; {verified_fraction(ds):.1%} of the "
             "members verified: standing at A*(1 + 2 rtol), falling at A*(1 − 2 rtol)). p(A) is the fraction "
             "of members with A*_r ≤ A; the Boltzmann fit is made on the paper's grid A = 0.5 … 1.5 A_c in "
             f"steps of 0.02, with 95% percentile intervals from {n_boot} bootstrap resamplings of the runs.\n",
             f"![fig5b-thresholds](fig5b-thresholds-{model}.png)\n",
             f"![fig6-thresholds](fig6-thresholds-{model}.png)\n"]
    fit_rows = []
    consistent = {}
    for label, _ in _WEIGHTINGS:
        fits = analysis[label]
        ok = []
        for n in fits.n_sines.values:
            n = int(n)
            (pa0, ea0), (pd, ed) = PAPER_FIG5A[n][2], PAPER_FIG5A[n][3]
            a0, d = _interval(fits, "A0", n), _interval(fits, "delta", n)
            in_a0, in_d = _inside(pa0, *a0[1:]), _inside(pd, *d[1:])
            ok += [in_a0 == "yes", in_d == "yes"]
            fit_rows.append((label, n, f"{a0[0]:.2f} [{a0[1]:.2f}, {a0[2]:.2f}]",
                             f"{d[0]:.2f} [{d[1]:.2f}, {d[2]:.2f}]", f"{pa0:g}({ea0:g})", f"{pd:g}({ed:g})", in_a0,
                             in_d))
        consistent[label] = (sum(ok), len(ok))
    lines.append(markdown_table(("fit", "N", "A0 [95% interval]", "Δ [95% interval]", "paper A0", "paper Δ",
                                 "paper A0 inside", "paper Δ inside"), fit_rows))
    counts = ", ".join(f"{label} {k} of {total}" for label, (k, total) in consistent.items())
    good = [label for label, (k, total) in consistent.items() if total and k == total]
    if len(good) == 1:
        verdict = (f"The paper's A0 and Δ for both N fall inside our {good[0]} intervals only ({counts}): its "
                   f"values are consistent with the {good[0]} fit.")
    elif good:
        verdict = (f"The paper's A0 and Δ fall inside our intervals with either weighting ({counts}): the data "
                   "do not tell which the paper used.")
    else:
        best = max(consistent.values())
        closer = [label for label, v in consistent.items() if v == best]
        lean = (f"; the {closer[0]} fit holds more of them" if len(closer) == 1 else "")
        verdict = (f"The paper's values inside our intervals: {counts}. Neither weighting makes our fit "
                   f"consistent with all the paper's values{lean}.")
    members = analysis["members"]
    predicted = analysis["predicted"]
    rows = []
    held = 0
    top = search_bracket(ds)[1]
    for n in ds.n_sines.values:
        a_c = float(ds.A_c.sel(n_sines=n))
        m = members.sel(n_sines=n)
        a0, num = float(m.A0), float(m.A_numerical)
        above = int((ds.bracket_status.sel(n_sines=n) == ABOVE).sum())
        shown = ((f"{num:.2f}", f"{float(m.A_numerical_bound):.2f}", f"{num / a_c:.3f}") if not above else
                 (f"> {top:g} A_c ({above} members fall at the bracket's top)", f"{float(m.A_numerical_bound):.2f}",
                  f"> {top:g}"))
        guess = float(predicted.A0.sel(n_sines=n))
        held += int(float(m.A0_low) <= guess <= float(m.A0_high))
        rows.append((int(n), f"{a_c:.2f}", f"{a0:.2f} [{float(m.A0_low):.2f}, {float(m.A0_high):.2f}]",
                     f"{a0 / a_c:.3f}", f"{guess / a_c:.3f}", *shown))
    table = markdown_table(("N", "analytic A_c", "A0 = median A* [95% interval]", "A0 / A_c", "predicted A0 / A_c",
                            "A_numerical", "its 95% lower bound", "A_numerical / A_c"), rows)
    return ("\n".join(lines) + "\n\n" + verdict + "\n\nThe median threshold and the largest one per N (the "
            "paper's numerical A_c, with a one-sided distribution-free lower bound of the (1 − 1/n) quantile; "
            "the bootstrap of a maximum gives no upper bound), and the median threshold that the averaged "
            "equation of each member's slow part predicts from its start (`tp.predict_thresholds`, no fit: "
            f"inside the measured A0's interval for {held} of {ds.n_sines.size} N):\n\n" + table)


def which_model(analysis_of) -> str:
    """The "which equation" verdict of Fig. 5a re-decided on the bootstrap intervals of A0.

    Parameters
    ----------
    analysis_of : callable
        ``analysis_of(model) -> dict``: :func:`analyse` of either model's thresholds.
    """
    rows = []
    verdicts = []
    for label, _ in _WEIGHTINGS:
        fits = {m: analysis_of(m)[label] for m in ("linear", "nonlinear")}
        inside, dist = {"linear": 0, "nonlinear": 0}, {"linear": [], "nonlinear": []}
        n_values = [int(n) for n in fits["linear"].n_sines.values]
        for n in n_values:
            paper = PAPER_FIG5A[n][2][0]
            cells = []
            for m in ("linear", "nonlinear"):
                point, low, high = _interval(fits[m], "A0", n)
                inside[m] += _inside(paper, low, high) == "yes"
                dist[m].append(_distance(paper, point, low, high) if np.isfinite(low + high) else np.nan)
                cells.append(f"{point:.2f} [{low:.2f}, {high:.2f}]")
            rows.append((label, n, f"{paper:g}", *cells, f"{dist['linear'][-1]:.1f}", f"{dist['nonlinear'][-1]:.1f}"))
        mean = {m: float(np.mean(d)) for m, d in dist.items()}
        if np.isnan(mean["linear"]) or np.isnan(mean["nonlinear"]):
            verdicts.append(f"{label}: an interval is missing (a fit failed), no verdict")
        elif inside["linear"] != inside["nonlinear"]:
            best = max(inside, key=inside.get)
            verdicts.append(f"{label}: the {best} model's intervals contain the paper's A0 for {inside[best]} of "
                            f"{len(n_values)} N, the other's for {min(inside.values())}: the {best} model is closer")
        elif inside["linear"] == len(n_values):
            verdicts.append(f"{label}: both models' intervals contain the paper's A0: Fig. 5a does not decide")
        elif min(mean.values()) > 0.5 * max(mean.values()):
            verdicts.append(f"{label}: both models miss the paper's A0 by similar distances ({mean['linear']:.1f} "
                            f"and {mean['nonlinear']:.1f} half-widths on average): Fig. 5a does not decide")
        else:
            best = min(mean, key=mean.get)
            verdicts.append(f"{label}: the {best} model is closer to the paper's A0 ({mean[best]:.1f} against "
                            f"{max(mean.values()):.1f} half-widths of its interval on average)")
    table = markdown_table(("fit", "N", "paper A0", "linear A0 [95%]", "nonlinear A0 [95%]", "distance linear",
                            "distance nonlinear"), rows)
    return ("## Which equation? Fig. 5a from thresholds, on bootstrap intervals\n\n" + table + "\n\nDistance: "
            "|paper A0 − our A0| in half-widths of our interval on the paper's side. Verdict: "
            + "; ".join(verdicts) + ".\n")
