"""Plot functions of the cells of a grid (diagrams over the frequency band, threshold maps) and
the labels and helpers every plot of the package shares; the points and curves against the
ratio and the amplitude are in ``_curves``.  Each takes an ``ax`` (a new figure if None) and
returns the artists it drew.

They draw one panel and label its axes with units; titles, legends and saving are the caller's.
Curves drawn per value of a dimension carry a legend label, so ``ax.legend()`` names them.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_name, shown
from ._stats import require_variables

__all__ = ["LABELS", "MAP_LABELS", "P_LIMITS", "VALUE_LABELS", "a_c_formula", "axes_or_new", "labelling_dim",
           "per_value", "value_label", "plot_diagram", "plot_diagrams", "plot_threshold_map", "ratio_norm"]

LABELS = {
    "omega_min": r"$\omega_{\min}$ (rad/s)",
    "omega_max": r"$\omega_{\max}$ (rad/s)",
    "ratio": r"$\omega_{\min}/\omega_{\max}$",
    "p": "survival probability $p$",
    "mean_tau": r"$\langle\tau\rangle/\tau_{\max}$",
    "A": r"amplitude $A$ (s$^{-2}$)",
    "sqrtN_A": r"$N^{1/2} A$ (s$^{-2}$)",
    "A_c": r"$A_c$ (s$^{-2}$)",
    "n_sines": "number of sines $N$",
}
#: Legend labels of one curve (or panel) per value of a dimension.
VALUE_LABELS = {
    "n_sines": "N = {:g}",
    "epsilon": r"$\varepsilon = {:g}$ s$^{{-2}}$",
    "length": "$l = {:g}$ m",
    "omega_min": r"$\omega_{{\min}} = {:g}$ rad/s",
    "omega_max": r"$\omega_{{\max}} = {:g}$ rad/s",
}
P_LIMITS = (-0.02, 1.05)  # room for fitted p_max slightly above 1


def axes_or_new(ax):
    """``ax``, or the axes of a new 6 x 4.5 in figure where it is None."""
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    return ax


def labelling_dim(function: str, dims, dim, what: str = "set of points"):
    """The dimension with one ``what`` per value: ``dim`` (a name) or, where it is None, the only
    one of ``dims``; ValueError naming ``function`` where other dimensions remain."""
    if dim is not None:
        check_name("dim", dim)
    if dim is None and len(dims) == 1:
        dim = dims[0]
    if [d for d in dims if d != dim]:
        raise ValueError(f"{function} draws one {what} per value of one dimension; the data lie along "
                         f"{list(dims)}: select the others first (e.g. .sel({dims[-1]}=...)) or pass dim=")
    return dim


def value_label(dim, value):
    return None if value is None else VALUE_LABELS.get(dim, dim + " = {:g}").format(value)


def per_value(ds, dim):
    """(value, sub-dataset) for each value of ``dim``; one pair if ``dim`` is not a dimension."""
    if dim is not None and dim in ds.dims:
        return [(v.item(), ds.sel({dim: v})) for v in ds[dim].values]
    value = ds[dim].item() if dim is not None and dim in ds.coords else None
    return [(value, ds)]


def a_c_formula(ds, *, times_sqrt_n: bool) -> str:
    """The paper's Eq. (Critical_A_c) in TeX, for the problem of ``ds`` (omega0^2 = g/l or 1)."""
    pendulum = ds.attrs.get("problem", "pendulum") == "pendulum"
    top = r"2 g\omega_{\max}\omega_{\min}" if pendulum else r"2\omega_{\max}\omega_{\min}"
    bottom = {(True, False): "/(N l)", (True, True): "/l", (False, False): "/N", (False, True): ""}
    lhs = "N^{1/2}A_c" if times_sqrt_n else "A_c"
    return rf"${lhs} = \sqrt{{{top}{bottom[pendulum, times_sqrt_n]}}}$"


def _plane(da, func):
    """``da`` as (omega_max, omega_min), after checking those are its only dimensions."""
    if set(da.dims) != {"omega_min", "omega_max"}:
        raise ValueError(
            f"{func} needs a 2-D (omega_min, omega_max) array, got dims {da.dims}; "
            "select the other dimensions first, e.g. ds.sel(n_sines=100)"
        )
    return da.transpose("omega_max", "omega_min")


def _plane_mesh(ax, da, values, label, colorbar, **mesh):
    """``values`` (shaped as ``da``) as cells over the (omega_min, omega_max) plane."""
    mesh = ax.pcolormesh(da["omega_min"].values, da["omega_max"].values, np.asarray(values, float),
                         shading="nearest", **mesh)
    ax.set_xlabel(LABELS["omega_min"])
    ax.set_ylabel(LABELS["omega_max"])
    cbar = ax.figure.colorbar(mesh, ax=ax, label=label) if colorbar else None
    return mesh, cbar


def plot_diagram(data, ax=None, *, var: str = "p", cmap: str = "viridis", colorbar: bool = True):
    """Stability diagram: ``var`` over the (omega_min, omega_max) plane, like the paper's Fig. 1.

    Parameters
    ----------
    data : xarray.Dataset or xarray.DataArray
        A scan result whose remaining dimensions are exactly omega_min and omega_max.
    ax : matplotlib Axes, optional
        Axes to draw on (a new figure if None).
    var : str
        Variable of a Dataset to draw (``"p"`` or ``"mean_tau"``).
    cmap : str
        A perceptually uniform colormap; the scale is fixed to [0, 1].

    Returns
    -------
    mesh : QuadMesh
    cbar : Colorbar or None
    """
    import xarray as xr

    check_name("var", var)
    if not isinstance(data, xr.DataArray):
        require_variables(data, (var,), "plot_diagram")
    da = _plane(data[var] if isinstance(data, xr.Dataset) else data, "plot_diagram")
    return _plane_mesh(axes_or_new(ax), da, da.values, LABELS.get(var, var), colorbar, cmap=cmap, vmin=0.0, vmax=1.0)


#: Colour-bar labels of :func:`plot_threshold_map`.
MAP_LABELS = {"A0": r"$A_0 / A_c$ (median threshold: $p = 1/2$)",
              "A_numerical": r"$A_{\rm numerical} / A_c$ (largest threshold: $p = 1$)"}


def ratio_norm(values, *, cap: float = 10.0):
    """A logarithmic colour scale symmetric about 1 (x and 1/x the same distance from white),
    spanning the finite ``values`` (at least [0.99, 1.01], at most [1/cap, cap])."""
    from matplotlib.colors import LogNorm

    v = np.asarray(values, float)
    v = v[np.isfinite(v) & (v > 0)]
    r = float(np.exp(np.abs(np.log(v)).max())) if v.size else 1.1
    r = min(max(r, 1.01), cap)
    return LogNorm(vmin=1.0 / r, vmax=r)


def plot_threshold_map(ds, ax=None, *, var: str = "A0", norm=None, cmap: str = "RdBu_r",
                       colorbar: bool = True):
    """A critical amplitude of every cell over the (omega_min, omega_max) plane, in units of the
    perturbative A_c: ``var / A_c`` of a :func:`taichi_pend.thresholds` result.

    1 (white in the default diverging colormap) is where the perturbative
    A_c = sqrt(2 g omega_max omega_min / (N l)) predicts the numerical value; red cells need a
    larger amplitude than A_c, blue ones a smaller, on a logarithmic scale (x and 1/x equally
    coloured).  Cells whose statistic is not known (it falls
    among members outside the search bracket: NaN) are hatched.

    Parameters
    ----------
    ds : xarray.Dataset
        A thresholds result whose cell dimensions are exactly omega_min and omega_max (select
        the others first, e.g. ``ds.sel(n_sines=100)``).
    ax : matplotlib Axes, optional
        Axes to draw on (a new figure if None).
    var : {"A0", "A_numerical"}
        The median threshold (p = 1/2) or the largest one (the smallest A with p = 1).
    norm : matplotlib.colors.Normalize, optional
        Colour scale (default :func:`ratio_norm` of the cells), e.g. to share one scale between
        panels.
    cmap : str
        A diverging colormap.
    colorbar : bool
        Draw a colour bar.

    Returns
    -------
    mesh : QuadMesh
    cbar : Colorbar or None
    hatched : int
        The number of hatched cells (statistic not known).
    """
    if not isinstance(var, str) or var not in MAP_LABELS:
        raise ValueError(f"var={shown(var)}: use one of {', '.join(MAP_LABELS)}")
    require_variables(ds, (var, "A_c"), "plot_threshold_map", what="a result of taichi_pend.thresholds")
    da = _plane(ds[var] / ds["A_c"], "plot_threshold_map")
    values = np.asarray(da.values, float)
    norm = ratio_norm(values) if norm is None else norm
    ax = axes_or_new(ax)
    mesh, cbar = _plane_mesh(ax, da, values, MAP_LABELS[var], colorbar, cmap=cmap, norm=norm)
    if cbar is not None and norm.vmin > 0:
        from matplotlib.ticker import NullLocator, ScalarFormatter

        cbar.ax.yaxis.set_minor_locator(NullLocator())
        ticks = np.round(np.geomspace(norm.vmin, norm.vmax, 7), 2)
        ticks[0], ticks[-1] = np.ceil(norm.vmin * 100) / 100, np.floor(norm.vmax * 100) / 100  # inside
        cbar.set_ticks(np.unique(ticks))
        cbar.ax.yaxis.set_major_formatter(ScalarFormatter())
    x, y = da["omega_min"].values, da["omega_max"].values
    dx = np.diff(x).min() if x.size > 1 else 1.0
    dy = np.diff(y).min() if y.size > 1 else 1.0
    unknown = np.argwhere(~np.isfinite(values))
    from matplotlib.patches import Rectangle

    for j, i in unknown:
        ax.add_patch(Rectangle((x[i] - dx / 2, y[j] - dy / 2), dx, dy, fill=False, hatch="///", lw=0,
                               color="0.4"))
    return mesh, cbar, len(unknown)


def plot_diagrams(ds, axes, *, dim: str, title=None, var: str = "p", cmap: str = "viridis"):
    """One stability diagram per value of ``dim`` (Figs. 1 and 4), on successive axes.

    Parameters
    ----------
    ds : xarray.Dataset
        A scan with dims (omega_min, omega_max, ``dim``).
    axes : sequence or array of matplotlib Axes
        At least ``ds.sizes[dim]`` axes, filled in order (``axes.flat`` order for an array);
        the spare ones are hidden.
    dim : str
        The dimension with one panel per value, e.g. ``"n_sines"`` or ``"length"``.
    title : callable, optional
        ``title(value) -> str`` for each panel (default e.g. ``"N = 10"``).
    var, cmap
        As in :func:`plot_diagram` (the colour scale is [0, 1]).

    Returns
    -------
    list of (QuadMesh, Colorbar)
        One pair per value of ``dim``, in the order of ``ds[dim]``.
    """
    check_name("var", var)
    check_name("dim", dim)
    require_variables(ds, (var,), "plot_diagrams")
    if dim not in ds.dims:
        raise ValueError(f"plot_diagrams: dim={dim!r} is not a dimension of ds; its dimensions are {tuple(ds.dims)}")
    axes = list(np.ravel(np.asarray(axes, dtype=object)))
    values = ds[dim].values
    if len(axes) < values.size:
        raise ValueError(f"plot_diagrams needs {values.size} axes for the values of {dim!r}, got {len(axes)}")
    drawn = []
    for ax, value in zip(axes, values.tolist(), strict=False):
        drawn.append(plot_diagram(ds.sel({dim: value}), ax=ax, var=var, cmap=cmap))
        ax.set_title(title(value) if title else value_label(dim, value))
    for ax in axes[values.size:]:
        ax.set_visible(False)
    return drawn


