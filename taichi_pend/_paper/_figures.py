"""How the experiments' figures are saved (PNG and PDF), and the two layouts the paper's figures
share: a grid of stability diagrams and a single panel."""

from __future__ import annotations

import os

from .._analysis._plotting import plot_diagrams

__all__ = ["diagram_panels", "no_figure", "one_panel", "save_figure"]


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


def diagram_panels(ds, dim, title, suptitle, stem, out_dir, ncols):
    """One stability diagram per value of ``dim``, in a grid of ``ncols`` columns."""
    import matplotlib.pyplot as plt

    nrows = -(-ds.sizes[dim] // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.7 * ncols, 4 * nrows), constrained_layout=True,
                             squeeze=False)
    plot_diagrams(ds, axes, dim=dim, title=title)
    fig.suptitle(suptitle)
    return save_figure(fig, out_dir, stem)


def one_panel(draw, title, stem, out_dir, **legend):
    """A single-axes figure: ``draw(ax)``, a legend and a title, saved as ``stem``.png/.pdf."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    draw(ax)
    ax.legend(**legend)
    ax.set_title(title)
    return save_figure(fig, out_dir, stem)


def no_figure(ds, out_dir, model):
    """For an experiment that is a table only."""
    return []
