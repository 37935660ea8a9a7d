"""Survival over time, S(t), of the Fig. 5a cells (``taichi-pend reproduce --only survival``)."""

from __future__ import annotations

import numpy as np

from ..._analysis._stats import wilson_interval
from ..._analysis._survival_curves import plot_survival, survival_curve
from .._fig5 import fig5_config
from .._figures import save_figure
from .._tables import markdown_table

__all__ = ["SURVIVAL_RATIOS", "survival_analysis", "survival_config", "survival_figure", "survival_report"]

#: S(t) is drawn for these A / A_c of the Fig. 5a sweep.
SURVIVAL_RATIOS = (0.8, 0.9, 1.0, 1.1, 1.2)


def survival_config(quick: bool, model: str) -> dict:
    """The Fig. 5a sweep's keywords, with every member's fall step kept."""
    return {**fig5_config(quick, model), "keep_tau": True}


def survival_analysis(ds) -> dict:
    """The survival experiment's analysis, which its figure and report read: ``"curves"``, S(t)
    of the cells at A / A_c in SURVIVAL_RATIOS; per cell, ``"standing"`` (members standing at
    tau_max / 2) and ``"late"`` (how many of them fall before tau_max)."""
    t_max = ds.attrs["n_steps"] * ds.attrs["dt"]
    half = survival_curve(ds, times=[0.5 * t_max, t_max])
    at_half = half.n_standing.isel(time=0)
    ratios = [r for r in SURVIVAL_RATIOS if np.any(np.isclose(ds.amplitude_ratio.values, r))]
    return {"curves": survival_curve(ds.sel(amplitude_ratio=ratios, method="nearest")), "standing": at_half,
            "late": at_half - half.n_standing.isel(time=1)}


def survival_figure(ds, out_dir, model, analysis=None):
    """S(t) of the cells at A / A_c in SURVIVAL_RATIOS, a panel per N (three of them)."""
    import matplotlib.pyplot as plt

    n_values = [int(n) for n in ds.n_sines.values]
    shown_n = sorted({n_values[0], n_values[len(n_values) // 2], n_values[-1]})
    curves = (survival_analysis(ds) if analysis is None else analysis)["curves"]
    fig, axes = plt.subplots(1, len(shown_n), figsize=(4.6 * len(shown_n), 4.2), constrained_layout=True,
                             squeeze=False, sharey=True)
    for ax, n in zip(axes[0], shown_n, strict=True):
        plot_survival(curves.sel(n_sines=n), ax, dim="amplitude_ratio")
        ax.set_title(f"N = {n}")
    fig.suptitle(rf"Survival over time, $S(t) = P(\tau > t)$, of the Fig. 5a cells ({model} model, "
                 rf"$N_{{run}} = {int(ds.attrs['n_runs'])}$; bands: 95 % Wilson)")
    return save_figure(fig, out_dir, f"beyond-survival-{model}")


def survival_report(ds, model, analysis=None) -> str:
    analysis = survival_analysis(ds) if analysis is None else analysis
    standing, late = analysis["standing"], analysis["late"]
    t_max = ds.attrs["n_steps"] * ds.attrs["dt"]
    rows = []
    runs = int(ds.attrs["n_runs"])
    pooled = {}
    for n in ds.n_sines.values:
        for r in SURVIVAL_RATIOS:
            cell = dict(n_sines=n, amplitude_ratio=r)
            s_half, f_late = int(standing.sel(cell, method="nearest")), int(late.sel(cell, method="nearest"))
            low, high = wilson_interval(f_late, max(s_half, 1))
            rows.append((int(n), f"{r:g}", f"{s_half / runs:.2f}", f"{(s_half - f_late) / runs:.2f}",
                         f"{f_late / max(s_half, 1):.3f}", f"{float(low):.3f}–{float(high):.3f}"))
            pooled.setdefault(r, [0, 0])
            pooled[r][0] += s_half
            pooled[r][1] += f_late
    text = []
    for r in (SURVIVAL_RATIOS[0], 1.0, SURVIVAL_RATIOS[-1]):
        s_all, f_all = pooled[r]
        low, high = wilson_interval(f_all, max(s_all, 1))
        text.append(f"at A = {r:g} A_c {f_all} of {s_all} ({f_all / max(s_all, 1):.3f}, 95 % interval "
                    f"{float(low):.3f}–{float(high):.3f})")
    return (f"S(t) from every member's fall step: S at any horizon t ≤ {t_max:g} s is the p of a scan run to t. "
            f"Of the members standing at {t_max / 2:g} s (all N), those falling before {t_max:g} s: "
            + "; ".join(text) + ".\n\n"
            + markdown_table(("N", "A / A_c", f"p({t_max / 2:g} s)", f"p({t_max:g} s)",
                              f"of those standing at {t_max / 2:g} s, fall by {t_max:g} s", "95 % interval"), rows))

