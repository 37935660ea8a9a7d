"""Plots of points and curves against the band ratio omega_min/omega_max and the amplitude A:
p or <tau>/tau_max against the ratio (Figs. 2 and 3), p(A) with its fits (Fig. 5a), the
collapse onto (A - A0)/Delta, and the critical amplitude against N (Fig. 5b).  As every plot
function of the package, each takes an ``ax`` (a new figure if None) and returns the artists it
drew (see ``_plotting``).
"""

from __future__ import annotations

import numpy as np

from .._validation import check_name
from ._fits import amplitude_dim, critical_amplitude_sweep
from ._plotting import LABELS, P_LIMITS, a_c_formula, axes_or_new, per_value, value_label
from ._stats import require_variables

__all__ = ["plot_collapse", "plot_critical_amplitude", "plot_p_vs_amplitude", "plot_vs_ratio"]


def _along(sub, dim, func):
    """``sub`` sorted along ``dim``, after checking ``p`` depends on nothing else."""
    if sub.p.dims != (dim,):
        raise ValueError(f"{func} needs one curve per value of n_sines along {dim!r}, got p with dims "
                         f"{sub.p.dims}; select the other dimensions first, e.g. ds.sel(length=9.8)")
    return sub.sortby(dim)



def plot_vs_ratio(ds, ax=None, *, var: str = "p", dim: str | None = None):
    r"""``var`` of every cell against omega_min/omega_max, one set of points per value of ``dim``.

    The paper's Fig. 2 (p, one set per N) and Fig. 3 (<tau>/tau_max, one set per epsilon).

    Parameters
    ----------
    ds : xarray.Dataset
        A scan over omega_min and/or omega_max (rad/s), and at most one other dimension.
    ax : matplotlib Axes, optional
    var : {"p", "mean_tau"}
    dim : str, optional
        The dimension with one set of points per value (default: the one dimension of ``var``
        other than omega_min and omega_max, if any).

    Returns
    -------
    dict
        value of ``dim`` (None for a single set) -> Line2D of the points, x sorted by the ratio.
    """
    check_name("var", var)
    require_variables(ds, (var,), "plot_vs_ratio")
    ax = axes_or_new(ax)
    band = ("omega_min", "omega_max")
    if dim is None:
        others = [d for d in ds[var].dims if d not in band]
        dim = others[0] if len(others) == 1 else None
    lines = {}
    for value, sub in per_value(ds, dim):
        da = sub[var]
        if set(da.dims) - set(band):
            raise ValueError(f"plot_vs_ratio: ds.{var} must lie over (omega_min, omega_max) and one more dimension, "
                             f"got dims {ds[var].dims}; select the others first or pass dim=")
        ratio = (sub.omega_min / sub.omega_max).broadcast_like(da).transpose(*da.dims).values.ravel()
        order = np.argsort(ratio, kind="stable")
        (lines[value],) = ax.plot(ratio[order], da.values.ravel()[order], "o", ms=3,
                                  label=value_label(dim, value))
    ax.set_xlabel(LABELS["ratio"])
    ax.set_ylabel(LABELS.get(var, var))
    ax.set_ylim(-0.02, 1.02)
    return lines



def plot_p_vs_amplitude(ds, ax=None, *, fits=None, critical: bool = True):
    r"""Survival probability against the amplitude A, with 95% Wilson error bars (Fig. 5a).

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep with dims (n_sines, amplitude_ratio) or (n_sines, amplitude), as from
        ``tp.scan(..., n_sines=[10, 40], amplitude="critical", amplitude_ratio=...)``; needs
        ``p``, ``p_low``, ``p_high``, ``A`` and ``A_c``.  One curve per N.
    ax : matplotlib Axes, optional
    fits : mapping, optional
        N -> :class:`BoltzmannFit` (or any callable of A in 1/s^2, or None to skip that N): drawn
        as a line over the swept range of A, in the colour of its points.
    critical : bool
        Also draw the perturbative A_c of each N (paper's Eq. (Critical_A_c)) as a dashed
        vertical line: p rises from 0 below A_c to 1 above it.

    Returns
    -------
    dict
        ``"points"``: N -> ErrorbarContainer; ``"fits"``: N -> Line2D of the fitted curve;
        ``"A_c"``: N -> Line2D of the vertical line at A_c (empty with ``critical=False``).
    """
    require_variables(ds, ("p", "p_low", "p_high", "A"), "plot_p_vs_amplitude", what="an amplitude sweep (a scan)")
    ax = axes_or_new(ax)
    sweep = amplitude_dim(ds)
    fits = fits or {}
    drawn = {"points": {}, "fits": {}, "A_c": {}}
    for n, sub in per_value(ds, "n_sines"):
        sub = _along(sub, sweep, "plot_p_vs_amplitude")
        A, p = sub.A.values, sub.p.values
        yerr = np.clip([p - sub.p_low.values, sub.p_high.values - p], 0.0, None)
        bars = ax.errorbar(A, p, yerr=yerr, fmt="o", ms=4, capsize=2, lw=0.8, label=value_label("n_sines", n))
        color = bars.lines[0].get_color()
        drawn["points"][n] = bars
        fit = fits.get(n)
        if fit is not None:
            grid = np.linspace(A.min(), A.max(), 300)
            (drawn["fits"][n],) = ax.plot(grid, fit(grid), "-", color=color, lw=1)
        if critical:
            drawn["A_c"][n] = ax.axvline(float(sub.A_c.values[0]), color=color, ls="--", lw=0.8,
                                         label=f"perturbative $A_c$, N = {n:g}")
    ax.set_xlabel(LABELS["A"])
    ax.set_ylabel(LABELS["p"])
    ax.set_ylim(*P_LIMITS)
    return drawn



def plot_collapse(ds, ax=None, *, critical: bool = True):
    r"""Survival probability against N^{1/2} A: the finite-size collapse of the paper's Fig. 5b.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep as for :func:`plot_p_vs_amplitude` (one frequency band and length).
    ax : matplotlib Axes, optional
    critical : bool
        Also draw the perturbative N^{1/2} A_c = sqrt(2 omega0^2 omega_max omega_min), the same
        for every N (omega0^2 = g/l), as one dashed vertical line.

    Returns
    -------
    dict
        ``"points"``: N -> Line2D of p against N^{1/2} A (1/s^2); ``"A_c"``: Line2D of the
        vertical line at N^{1/2} A_c, or None with ``critical=False``.

    Raises
    ------
    ValueError
        If N^{1/2} A_c differs between the N of ``ds`` (several bands or lengths mixed).
    """
    require_variables(ds, ("p", "A"), "plot_collapse", what="an amplitude sweep (a scan)")
    ax = axes_or_new(ax)
    sweep = amplitude_dim(ds)
    drawn = {"points": {}, "A_c": None}
    scaled_a_c = []
    for n, sub in per_value(ds, "n_sines"):
        sub = _along(sub, sweep, "plot_collapse")
        (drawn["points"][n],) = ax.plot(np.sqrt(n) * sub.A.values, sub.p.values, "o-", ms=3, lw=0.8,
                                        label=value_label("n_sines", n))
        scaled_a_c.append(np.sqrt(n) * float(sub.A_c.values[0]))
    if critical and scaled_a_c:
        if not np.allclose(scaled_a_c, scaled_a_c[0], rtol=1e-9):
            raise ValueError(f"N^1/2 A_c differs between the N of the dataset ({scaled_a_c}); plot one "
                             "frequency band and length at a time, or pass critical=False")
        drawn["A_c"] = ax.axvline(scaled_a_c[0], color="k", ls="--", lw=0.8,
                                  label="perturbative " + a_c_formula(ds, times_sqrt_n=True))
    ax.set_xlabel(LABELS["sqrtN_A"])
    ax.set_ylabel(LABELS["p"])
    ax.set_ylim(*P_LIMITS)
    return drawn



def plot_critical_amplitude(ds, ax=None):
    r"""Numerical against perturbative critical amplitude as a function of N, log-log (Fig. 6).

    The numerical A_c is the smallest swept A with p = 1 (:func:`numerical_critical_amplitude`);
    the analytic one is A_c = sqrt(2 g omega_max omega_min / (N l)), the paper's
    Eq. (Critical_A_c), a line of slope -1/2.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep as for :func:`plot_p_vs_amplitude`, over several N.
    ax : matplotlib Axes, optional

    Returns
    -------
    dict
        ``"numerical"``: Line2D of the points (N, A_c in 1/s^2; NaN where p never reached 1);
        ``"analytic"``: Line2D of the perturbative A_c at the same N.
    """
    require_variables(ds, ("p", "A", "A_c"), "plot_critical_amplitude", what="an amplitude sweep (a scan)")
    ax = axes_or_new(ax)
    n, numerical, analytic = critical_amplitude_sweep(ds)
    (num_line,) = ax.loglog(n, numerical, "o", label="numerical (smallest A with p = 1)")
    (ana_line,) = ax.loglog(n, analytic, "-", label="analytic " + a_c_formula(ds, times_sqrt_n=False))
    ax.set_xlabel(LABELS["n_sines"])
    ax.set_ylabel(LABELS["A_c"])
    return {"numerical": num_line, "analytic": ana_line}

