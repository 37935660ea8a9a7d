"""The paper's figures, drawn from the data of its experiments and saved as PNG and PDF.

Each ``figN(ds, out_dir, model)`` writes ``figN-MODEL.png`` and ``.pdf`` into ``out_dir`` and
returns their paths.
"""

from __future__ import annotations

import os

from .._analysis._curves import plot_collapse, plot_critical_amplitude, plot_p_vs_amplitude, plot_vs_ratio
from .._analysis._plotting import plot_diagrams
from ._data import boltzmann_fits

__all__ = ["fig1", "fig2", "fig3", "fig4", "fig5a", "fig5b", "fig6", "no_figure", "save_figure"]


def save_figure(fig, out_dir, stem) -> list:
    """``stem``.png and .pdf in ``out_dir``; closes ``fig`` and returns the two paths."""
    import matplotlib.pyplot as plt

    paths = []
    for ext in ("png", "pdf"):
        path = os.path.join(out_dir, f"{stem}.{ext}")
        fig.savefig(path, dpi=130)
        paths.append(path)
    plt.close(fig)
    return paths


def _diagram_panels(ds, dim, title, suptitle, stem, out_dir, ncols):
    """One stability diagram per value of ``dim``, in a grid of ``ncols`` columns."""
    import matplotlib.pyplot as plt

    nrows = -(-ds.sizes[dim] // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.7 * ncols, 4 * nrows), constrained_layout=True,
                             squeeze=False)
    plot_diagrams(ds, axes, dim=dim, title=title)
    fig.suptitle(suptitle)
    return save_figure(fig, out_dir, stem)


def _one_panel(draw, title, stem, out_dir, **legend):
    """A single-axes figure: ``draw(ax)``, a legend and a title, saved as ``stem``.png/.pdf."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    draw(ax)
    ax.legend(**legend)
    ax.set_title(title)
    return save_figure(fig, out_dir, stem)


def fig1(ds, out_dir, model):
    suptitle = f"Fig. 1: survival probability ({model} model, $N_{{run}} = {int(ds.attrs['n_runs'])}$)"
    return _diagram_panels(ds, "n_sines", lambda n: rf"$N = {int(n)}$, $l = g = 9.8$, $A = A_c$",
                           suptitle, f"fig1-{model}", out_dir, ncols=2)


def fig2(ds, out_dir, model):
    return _one_panel(lambda ax: plot_vs_ratio(ds, ax, var="p", dim="n_sines"),
                      f"Fig. 2 ({model} model)", f"fig2-{model}", out_dir)


def fig3(ds, out_dir, model):
    return _one_panel(lambda ax: plot_vs_ratio(ds, ax, var="mean_tau", dim="epsilon"),
                      rf"Fig. 3: $A = A_c - \varepsilon$, $N = 100$ ({model} model)", f"fig3-{model}", out_dir)


def fig4(ds, out_dir, model):
    suptitle = f"Fig. 4: survival probability against pendulum length ({model} model)"
    return _diagram_panels(ds, "length", lambda ell: rf"$l = {ell:g}$ m, $N = 100$, $A = A_c$",
                           suptitle, f"fig4-{model}", out_dir, ncols=3)


def fig5a(ds, out_dir, model):
    fits = boltzmann_fits(ds)
    return _one_panel(lambda ax: plot_p_vs_amplitude(ds.sel(n_sines=list(fits)), ax, fits=fits),
                      rf"Fig. 5a: $\omega \in [300, 600]$, $l = g$, Boltzmann fits ({model} model)",
                      f"fig5a-{model}", out_dir, fontsize=8)


def fig5b(ds, out_dir, model):
    return _one_panel(lambda ax: plot_collapse(ds, ax),
                      f"Fig. 5b: collapse under A -> N^(1/2) A ({model} model)", f"fig5b-{model}", out_dir,
                      ncol=2, fontsize=8)


def fig6(ds, out_dir, model):
    return _one_panel(lambda ax: plot_critical_amplitude(ds, ax), f"Fig. 6 ({model} model)",
                      f"fig6-{model}", out_dir)


def no_figure(ds, out_dir, model):
    """For an experiment that is a table only."""
    return []
