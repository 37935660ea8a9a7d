"""Each member's threshold against its own A_c,r (``taichi-pend reproduce --only own_thresholds``)."""

from __future__ import annotations

from ..._analysis._member_thresholds import compare_member_thresholds, plot_member_thresholds
from .._fig5_thresholds import N_BOOT
from .._figures import save_figure
from .._tables import markdown_table
from ._common import search

__all__ = ["own_analysis", "own_config", "own_figure", "own_report"]

def own_config(quick: bool, model: str) -> dict:
    """``tp.thresholds`` keywords: the ``thresholds`` experiment's members at N = 10 and 40."""
    return search(quick, model, 40 if quick else 1000)


def own_analysis(ds):
    """The own-threshold experiment's analysis: :func:`taichi_pend.compare_member_thresholds`."""
    return compare_member_thresholds(ds, n_boot=N_BOOT[int(ds.attrs["n_runs"]) < 1000])


def own_figure(ds, out_dir, model, analysis=None):
    """A*_r / A_c against A_c,r / A_c, one panel per N."""
    import matplotlib.pyplot as plt

    stats = own_analysis(ds) if analysis is None else analysis
    n_values = [int(n) for n in ds.n_sines.values]
    fig, axes = plt.subplots(1, len(n_values), figsize=(5 * len(n_values), 4.5), constrained_layout=True,
                             squeeze=False)
    for ax, n in zip(axes[0], n_values, strict=True):
        plot_member_thresholds(ds.sel(n_sines=[n]), ax)
        s = stats.sel(n_sines=n)
        ax.set_title(f"N = {n}: r = {float(s.correlation):.2f}, explained {float(s.explained):.2f}")
    fig.suptitle(rf"Each member's threshold against its own $A_{{c,r}}$ ({model} model, "
                 rf"$N_{{run}} = {int(ds.attrs['n_runs'])}$)")
    return save_figure(fig, out_dir, f"beyond-own-thresholds-{model}")


def own_report(ds, model, analysis=None) -> str:
    s = own_analysis(ds) if analysis is None else analysis
    rows = []

    def cell(row, k):
        return f"{float(row[k]):.2f} ({float(row[k + '_low']):.2f}–{float(row[k + '_high']):.2f})"

    for n in s.n_sines.values:
        row = s.sel(n_sines=n)
        rows.append((int(n), int(row.n_inside), cell(row, "correlation"), cell(row, "r_squared"), cell(row, "slope"),
                     cell(row, "explained"), f"{float(row.sd_log_A_star):.3f}", f"{float(row.sd_log_ratio):.3f}"))
    first = s.isel(n_sines=0)
    return (f"A_c,r = sqrt(2 ω0² / Σ ω_i⁻²) for each member's own frequencies; 95 % intervals from {s.attrs['n_boot']} "
            f"bootstrap replicates of the members. At N = {int(first.n_sines)} the member's own A_c,r explains "
            f"{cell(first, 'explained')} of the variance of log A* (r² = {cell(first, 'r_squared')}); the rest is "
            "the phases' and what the averaging leaves out.\n\n"
            + markdown_table(("N", "members", "r", "r²", "slope", "explained", "sd log A*", "sd log(A*/A_c,r)"), rows))

