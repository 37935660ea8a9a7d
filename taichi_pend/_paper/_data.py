"""What the paper's experiments scan, the paper's own numbers, and the numbers derived from a
scan that the figures and the report both use (Table I's best cells, the Boltzmann fits)."""

from __future__ import annotations

import numpy as np

from .._analysis._fits import fit_boltzmann
from .._analysis._stats import DIAGRAM_ORDER, best_cell

__all__ = ["FIG1_N", "FIG3_EPSILON", "FIG4_LENGTHS", "FIG5_N_FULL", "FIG5_N_QUICK", "PAPER_FIG5A",
           "PAPER_TABLE1", "boltzmann_fits", "fig1_config", "fig3_config", "fig4_config", "fig5_config",
           "table1"]

#: The paper does not list the four N of Fig. 1; we use these and say so in the report.
FIG1_N = (10, 25, 50, 100)
FIG3_EPSILON = (0.0, 2.0, 10.0)
FIG4_LENGTHS = (0.5, 1.0, 1.5, 2.0, 2.5, 9.8)
#: Table I of the paper: l -> (omega_min, omega_max, p_max)
PAPER_TABLE1 = {0.5: (180, 580, 0.24), 1.0: (200, 550, 0.34), 1.5: (190, 540, 0.50),
                2.0: (250, 600, 0.64), 2.5: (250, 600, 0.72), 9.8: (230, 440, 1.00)}
FIG5_N_FULL = tuple(range(10, 101, 10))
FIG5_N_QUICK = (10, 40, 100)
#: The paper's Boltzmann fits (Fig. 5a): N -> (value, error) for p_min, p_max, A0, Delta
PAPER_FIG5A = {10: ((0.020, 0.007), (1.003, 0.005), (165.3, 0.4), (9.5, 0.3)),
               40: ((0.032, 0.006), (1.004, 0.004), (82.21, 0.17), (4.15, 0.15))}


def _grid(quick: bool):
    step = 50 if quick else 10
    return np.arange(100, 301, step), np.arange(400, 601, step)


def _runs(quick: bool) -> int:
    return 20 if quick else 100


def _diagram_config(quick: bool, model: str, **params) -> dict:
    """``tp.scan`` keywords of a stability diagram at A = A_c over the paper's frequency grid."""
    omega_min, omega_max = _grid(quick)
    return dict(omega_min=omega_min.tolist(), omega_max=omega_max.tolist(), **params, amplitude="critical",
                n_runs=_runs(quick), model=model)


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


def fig5_config(quick: bool, model: str) -> dict:
    """Figs. 5a, 5b and 6: p against A/A_c in [0.5, 1.5] for several N, omega in [300, 600] rad/s."""
    ratios = np.round(np.arange(0.5, 1.5001, 0.1 if quick else 0.02), 4)
    return dict(omega_min=300.0, omega_max=600.0, n_sines=list(FIG5_N_QUICK if quick else FIG5_N_FULL),
                length=9.8, amplitude="critical", amplitude_ratio=ratios.tolist(),
                n_runs=_runs(quick), seed=5, model=model)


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
