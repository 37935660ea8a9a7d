"""Figs. 1-4 and Table I: the stability diagrams over the paper's (omega_min, omega_max) grid at
A = A_c.  What each scans, the paper's numbers, its figure and its report section (markdown: our
numbers beside the paper's); Figs. 2 and Table I read the data of Figs. 1 and 4."""

from __future__ import annotations

import numpy as np

from .._analysis._curves import plot_vs_ratio
from .._analysis._stats import DIAGRAM_ORDER, best_cell, wilson_interval
from ._figures import diagram_panels, one_panel
from ._tables import markdown_table

__all__ = ["FIG1_N", "FIG3_EPSILON", "FIG4_LENGTHS", "PAPER_TABLE1", "fig1_config", "fig1_figure", "fig1_report",
           "fig2_figure", "fig2_report", "fig3_config", "fig3_figure", "fig3_report", "fig4_config", "fig4_figure",
           "fig4_report", "paper_runs", "table1", "table1_report"]


#: The paper does not list the four N of Fig. 1; we use these and say so in the report.
FIG1_N = (10, 25, 50, 100)


FIG3_EPSILON = (0.0, 2.0, 10.0)


FIG4_LENGTHS = (0.5, 1.0, 1.5, 2.0, 2.5, 9.8)


#: Table I of the paper: l -> (omega_min, omega_max, p_max)
PAPER_TABLE1 = {0.5: (180, 580, 0.24), 1.0: (200, 550, 0.34), 1.5: (190, 540, 0.50),
                2.0: (250, 600, 0.64), 2.5: (250, 600, 0.72), 9.8: (230, 440, 1.00)}


def _grid(quick: bool):
    step = 50 if quick else 10
    return np.arange(100, 301, step), np.arange(400, 601, step)


def paper_runs(quick: bool) -> int:
    """Members per cell of the paper's scans: 20 quick, 100 full (the paper's N_run)."""
    return 20 if quick else 100


def _diagram_config(quick: bool, model: str, **params) -> dict:
    """``tp.scan`` keywords of a stability diagram at A = A_c over the paper's frequency grid."""
    omega_min, omega_max = _grid(quick)
    return dict(omega_min=omega_min.tolist(), omega_max=omega_max.tolist(), **params, amplitude="critical",
                n_runs=paper_runs(quick), model=model)


def fig1_config(quick: bool, model: str) -> dict:
    """Fig. 1 (and Fig. 2): diagrams at l = g for the N of :data:`FIG1_N`."""
    return {**_diagram_config(quick, model, n_sines=list(FIG1_N), length=9.8), "seed": 1}


def fig3_config(quick: bool, model: str) -> dict:
    """Fig. 3: diagrams at N = 100 for A = A_c - epsilon, epsilon in :data:`FIG3_EPSILON` (1/s^2)."""
    return {**_diagram_config(quick, model, n_sines=100, length=9.8), "epsilon": list(FIG3_EPSILON),
            "seed": 3}


def fig4_config(quick: bool, model: str) -> dict:
    """Fig. 4 (and Table I): diagrams at N = 100 for the lengths of :data:`FIG4_LENGTHS` (m)."""
    return {**_diagram_config(quick, model, n_sines=100, length=list(FIG4_LENGTHS)), "seed": 4}


def table1(ds):
    """Rows (l, omega_min, omega_max, p_max) of the best cell per length.

    The best cell is :func:`~taichi_pend._analysis._stats.best_cell` over (omega_min, omega_max):
    where several cells reach p_max, the one with the smallest omega_min, then the smallest
    omega_max.
    """
    rows = []
    for ell in ds.length.values:
        p = ds.p.sel(length=ell)
        cell = best_cell(p, order=DIAGRAM_ORDER)
        rows.append((float(ell), float(cell["omega_min"]), float(cell["omega_max"]), float(p.sel(cell))))
    return rows


def fig1_figure(ds, out_dir, model):
    suptitle = f"Fig. 1: survival probability ({model} model, $N_{{run}} = {int(ds.attrs['n_runs'])}$)"
    return diagram_panels(ds, "n_sines", lambda n: rf"$N = {int(n)}$, $l = g = 9.8$, $A = A_c$",
                           suptitle, f"fig1-{model}", out_dir, ncols=2)


def fig2_figure(ds, out_dir, model):
    return one_panel(lambda ax: plot_vs_ratio(ds, ax, var="p", dim="n_sines"),
                      f"Fig. 2 ({model} model)", f"fig2-{model}", out_dir)


def fig3_figure(ds, out_dir, model):
    return one_panel(lambda ax: plot_vs_ratio(ds, ax, var="mean_tau", dim="epsilon"),
                      rf"Fig. 3: $A = A_c - \varepsilon$, $N = 100$ ({model} model)", f"fig3-{model}", out_dir)


def fig4_figure(ds, out_dir, model):
    suptitle = f"Fig. 4: survival probability against pendulum length ({model} model)"
    return diagram_panels(ds, "length", lambda ell: rf"$l = {ell:g}$ m, $N = 100$, $A = A_c$",
                           suptitle, f"fig4-{model}", out_dir, ncols=3)


def fig1_report(ds, model) -> str:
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


def fig2_report(ds, model) -> str:
    rows = []
    ratio = (ds.omega_min / ds.omega_max).transpose("omega_min", "omega_max").values.ravel()
    for n in ds.n_sines.values:
        p = ds.p.sel(n_sines=n).transpose("omega_min", "omega_max").values.ravel()
        r = np.corrcoef(ratio, p)[0, 1] if np.std(p) > 0 else float("nan")
        rows.append((int(n), f"{r:+.2f}"))
    return ("The paper reports a positive correlation of p with ω_min/ω_max.\n\n"
            + markdown_table(("N", "correlation of p with ω_min/ω_max"), rows))


def fig3_report(ds, model) -> str:
    rows = [(f"{eps:g}", f"{float(t.mean()):.3f}", f"{float(t.min()):.3f}")
            for eps, t in ((eps, ds.mean_tau.sel(epsilon=eps)) for eps in ds.epsilon.values)]
    return ("The paper: ⟨τ⟩ approaches τ_max as ε → 0 and grows with ω_min.\n\n"
            + markdown_table(("ε", "mean ⟨τ⟩/τ_max", "min over the grid"), rows))


def fig4_report(ds, model) -> str:
    return "See Table I for the maxima."


def table1_report(ds, model) -> str:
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
