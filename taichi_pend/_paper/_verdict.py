"""Which equation the paper integrated: the linear and nonlinear runs against its Table I and
its Boltzmann fits, as a section of the report."""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np

from ._diagrams import PAPER_TABLE1, table1
from ._fig5 import PAPER_FIG5A, boltzmann_fits
from ._tables import markdown_table

__all__ = ["which_model"]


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
