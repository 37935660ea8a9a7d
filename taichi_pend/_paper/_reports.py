"""The report's section of each experiment (markdown: our numbers beside the paper's), and the
comparison of the linear and nonlinear models with the paper."""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np

from .._analysis._fits import critical_amplitude_sweep
from .._analysis._stats import DIAGRAM_ORDER, best_cell, wilson_interval
from ._data import FIG1_N, PAPER_FIG5A, PAPER_TABLE1, boltzmann_fits, table1
from ._tables import markdown_table

__all__ = ["fig1", "fig2", "fig3", "fig4", "fig5a", "fig5b", "fig6", "table_1", "which_model"]


def fig1(ds, model) -> str:
    """Mean, range and best cell of p per N (ties: the smallest omega_min, then omega_max)."""
    rows = []
    for n in ds.n_sines.values:
        p = ds.p.sel(n_sines=n)
        cell = best_cell(p, order=DIAGRAM_ORDER)
        rows.append((int(n), f"{float(p.mean()):.3f}", f"{float(p.min()):.2f}–{float(p.max()):.2f}",
                     f"({cell['omega_min']:g}, {cell['omega_max']:g})"))
    return ("The paper shows p rising with N (its four N are not listed; we use "
            f"{', '.join(map(str, FIG1_N))}).\n\n" + markdown_table(("N", "mean p", "p range", "best (ω_min, ω_max)"),
                                                                     rows))


def fig2(ds, model) -> str:
    rows = []
    ratio = (ds.omega_min / ds.omega_max).transpose("omega_min", "omega_max").values.ravel()
    for n in ds.n_sines.values:
        p = ds.p.sel(n_sines=n).transpose("omega_min", "omega_max").values.ravel()
        r = np.corrcoef(ratio, p)[0, 1] if np.std(p) > 0 else float("nan")
        rows.append((int(n), f"{r:+.2f}"))
    return ("The paper reports a positive correlation of p with ω_min/ω_max.\n\n"
            + markdown_table(("N", "correlation of p with ω_min/ω_max"), rows))


def fig3(ds, model) -> str:
    rows = [(f"{eps:g}", f"{float(t.mean()):.3f}", f"{float(t.min()):.3f}")
            for eps, t in ((eps, ds.mean_tau.sel(epsilon=eps)) for eps in ds.epsilon.values)]
    return ("The paper: ⟨τ⟩ approaches τ_max as ε → 0 and grows with ω_min.\n\n"
            + markdown_table(("ε", "mean ⟨τ⟩/τ_max", "min over the grid"), rows))


def fig4(ds, model) -> str:
    return "See Table I for the maxima."


def table_1(ds, model) -> str:
    n_runs = int(ds.attrs["n_runs"])
    rows = []
    for ell, omega_min, omega_max, pmax in table1(ds):
        paper = PAPER_TABLE1.get(round(ell, 2), ("–", "–", "–"))
        low, high = wilson_interval(round(pmax * n_runs), n_runs)
        rows.append((f"{ell:g}", f"{omega_min:g}", f"{omega_max:g}", f"{pmax:.2f} ({float(low):.2f}–{float(high):.2f})",
                     *paper[:3]))
    return ("Maximum survival probability per length over the (ω_min, ω_max) grid, beside the "
            "paper's Table I (where several cells reach p_max, the one with the smallest ω_min, "
            f"then the smallest ω_max, is listed). With {n_runs} runs a cell, p_max is known to the "
            "interval beside it (95 %, Wilson) and, the largest of many cells, lies above its "
            "cell's own p; the cell itself may differ from the paper's where neighbours are as "
            "good within their intervals.\n\n"
            + markdown_table(("l (m)", "ω_min", "ω_max", "p_max (95 % interval)", "paper ω_min", "paper ω_max",
                              "paper p_max"), rows))


def fig5a(ds, model) -> str:
    rows = []
    for n, fit in boltzmann_fits(ds).items():
        paper = [f"{v:g}({e:g})" for v, e in PAPER_FIG5A[n]]
        if fit is None:
            rows.append((n, "fit failed", "", "", "", "", *paper))
            continue
        values = (fit.p_min, fit.p_max, fit.A0, fit.delta)
        ours = [f"{v:.4g} ± {e:.2g}" for v, e in zip(values, fit.stderr, strict=True)]
        rows.append((n, *ours, f"{fit.r_squared:.3f}", *paper))
    table = markdown_table(("N", "p_min", "p_max", "A0", "Δ", "R²", "paper p_min", "paper p_max", "paper A0",
                            "paper Δ"), rows)
    return ("Levenberg–Marquardt fits of p = p_max + (p_min − p_max)/(1 + exp((A − A0)/Δ)), "
            "weighted by binomial errors (the paper prints p_min and p_max swapped in its "
            "formula; its fitted values match this rising form).\n\n" + table)


def fig5b(ds, model) -> str:
    mid = []
    for n in ds.n_sines.values:
        sub = ds.sel(n_sines=n)
        x = np.sqrt(n) * sub.A.values
        mid.append(float(np.interp(0.5, np.maximum.accumulate(sub.p.values), x)))
    spread = (max(mid) - min(mid)) / np.mean(mid)
    verdict = ("the curves collapse, as in the paper" if spread < 0.1 else
               "the curves do not collapse as well as the paper's")
    return (f"Where p first reaches 1/2, N^(1/2)·A = {np.mean(mid):.1f} on average, with a "
            f"relative spread of {spread:.1%} across N = {', '.join(str(int(n)) for n in ds.n_sines.values)}: "
            f"{verdict}.")


def fig6(ds, model) -> str:
    n, numerical, analytic = critical_amplitude_sweep(ds)
    rows = [(int(k), f"{num:.2f}", f"{ana:.2f}", f"{num / ana:.3f}")
            for k, num, ana in zip(n, numerical, analytic, strict=True)]
    step = ds.amplitude_ratio.values[1] - ds.amplitude_ratio.values[0]
    return (f"Numerical A_c resolved to the sweep's step ({step:g} A_c); NaN where p never reached 1 "
            "on the sweep.\n\n" + markdown_table(("N", "numerical A_c", "analytic A_c", "ratio"), rows))


def which_model(names: Iterable[str], data: Callable) -> str:
    """A plain comparison of the linear and nonlinear runs with the paper's Table I and fits.

    Parameters
    ----------
    names : iterable of str
        The experiments of the run; Table I and Fig. 5a are compared where they are among them.
    data : callable
        ``data(name, model) -> xarray.Dataset``: the experiment's data for either model.
    """
    names = set(names)
    rows = []
    score = {}
    if "table1" in names:
        dev = {}
        for m in ("linear", "nonlinear"):
            maxima = table1(data("table1", m))
            dev[m] = float(np.mean([abs(pmax - PAPER_TABLE1[round(ell, 2)][2]) for ell, _, _, pmax in maxima]))
        rows.append(("Table I: mean abs(p_max − paper)", f"{dev['linear']:.3f}", f"{dev['nonlinear']:.3f}"))
        score["Table I"] = dev
    if "fig5a" in names:
        dev = {}
        for m in ("linear", "nonlinear"):
            fits = boltzmann_fits(data("fig5a", m))
            rel = [abs(f.A0 - PAPER_FIG5A[n][2][0]) / PAPER_FIG5A[n][2][0] for n, f in fits.items() if f]
            dev[m] = float(np.mean(rel)) if rel else float("nan")
        rows.append(("Fig. 5a: mean relative abs(A0 − paper)", f"{dev['linear']:.3f}", f"{dev['nonlinear']:.3f}"))
        score["Fig. 5a"] = dev
    verdicts = []
    for what, dev in score.items():
        if np.isnan(dev["linear"]) or np.isnan(dev["nonlinear"]):
            verdicts.append(f"{what}: a fit failed, no verdict")
        elif abs(dev["linear"] - dev["nonlinear"]) < 0.01:
            verdicts.append(f"{what}: the two models agree with the paper equally well")
        else:
            best = min(dev, key=dev.get)
            verdicts.append(f"{what}: the {best} model is closer to the paper")
    return ("## Which equation did the paper integrate?\n\n"
            + markdown_table(("comparison with the paper", "linear", "nonlinear"), rows) + "\n\n"
            + "; ".join(verdicts) + ".\n")
