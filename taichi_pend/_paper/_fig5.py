"""Figs. 5a, 5b and 6: p against A / A_c for several N at omega in [300, 600] rad/s, l = g.  The
scan, the paper's Boltzmann fits, each figure and its report section; Figs. 5b and 6 read the
data of Fig. 5a."""

from __future__ import annotations

import numpy as np

from .._analysis._curves import plot_collapse, plot_critical_amplitude, plot_p_vs_amplitude
from .._analysis._fits import critical_amplitude_sweep, fit_boltzmann
from ._diagrams import paper_runs
from ._figures import one_panel
from ._tables import markdown_table

__all__ = ["FIG5_N_FULL", "FIG5_N_QUICK", "PAPER_FIG5A", "boltzmann_fits", "fig5_config", "fig5a_figure",
           "fig5a_report", "fig5b_figure", "fig5b_report", "fig6_figure", "fig6_report"]


FIG5_N_FULL = tuple(range(10, 101, 10))


FIG5_N_QUICK = (10, 40, 100)


#: The paper's Boltzmann fits (Fig. 5a): N -> (value, error) for p_min, p_max, A0, Delta
PAPER_FIG5A = {10: ((0.020, 0.007), (1.003, 0.005), (165.3, 0.4), (9.5, 0.3)),
               40: ((0.032, 0.006), (1.004, 0.004), (82.21, 0.17), (4.15, 0.15))}


def fig5_config(quick: bool, model: str) -> dict:
    """Figs. 5a, 5b and 6: p against A/A_c in [0.5, 1.5] for several N, omega in [300, 600] rad/s."""
    ratios = np.round(np.arange(0.5, 1.5001, 0.1 if quick else 0.02), 4)
    return dict(omega_min=300.0, omega_max=600.0, n_sines=list(FIG5_N_QUICK if quick else FIG5_N_FULL),
                length=9.8, amplitude="critical", amplitude_ratio=ratios.tolist(),
                n_runs=paper_runs(quick), seed=5, model=model)


def boltzmann_fits(ds) -> dict:
    """N -> :class:`~taichi_pend.BoltzmannFit` (or None where the fit did not converge) for the
    N = 10 and 40 of the paper's Fig. 5a that ``ds`` holds."""
    out = {}
    for n in PAPER_FIG5A:
        if n in ds.n_sines.values:
            sub = ds.sel(n_sines=n)
            try:
                out[n] = fit_boltzmann(sub.A.values, sub.p.values, n_runs=int(ds.attrs["n_runs"]))
            except (RuntimeError, ValueError):  # no convergence on coarse data
                out[n] = None
    return out


def fig5a_figure(ds, out_dir, model):
    fits = boltzmann_fits(ds)
    return one_panel(lambda ax: plot_p_vs_amplitude(ds.sel(n_sines=list(fits)), ax, fits=fits),
                      rf"Fig. 5a: $\omega \in [300, 600]$, $l = g$, Boltzmann fits ({model} model)",
                      f"fig5a-{model}", out_dir, fontsize=8)


def fig5b_figure(ds, out_dir, model):
    return one_panel(lambda ax: plot_collapse(ds, ax),
                      f"Fig. 5b: collapse under A -> N^(1/2) A ({model} model)", f"fig5b-{model}", out_dir,
                      ncol=2, fontsize=8)


def fig6_figure(ds, out_dir, model):
    return one_panel(lambda ax: plot_critical_amplitude(ds, ax), f"Fig. 6 ({model} model)",
                      f"fig6-{model}", out_dir)


def fig5a_report(ds, model) -> str:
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


def fig5b_report(ds, model) -> str:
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


def fig6_report(ds, model) -> str:
    n, numerical, analytic = critical_amplitude_sweep(ds)
    rows = [(int(k), f"{num:.2f}", f"{ana:.2f}", f"{num / ana:.3f}")
            for k, num, ana in zip(n, numerical, analytic, strict=True)]
    step = ds.amplitude_ratio.values[1] - ds.amplitude_ratio.values[0]
    return (f"Numerical A_c resolved to the sweep's step ({step:g} A_c); NaN where p never reached 1 "
            "on the sweep.\n\n" + markdown_table(("N", "numerical A_c", "analytic A_c", "ratio"), rows))
