"""Any scan at a glance: a text summary (``taichi-pend info``) and a figure of panels
(``taichi-pend plot``), whatever its dimensions."""

from __future__ import annotations

import itertools

import numpy as np

from .._config import UNITS
from ._amplitudes import verified_fraction
from ._plotting import LABELS, VALUE_LABELS, plot_diagram, plot_threshold_map
from ._stats import best_cell

__all__ = ["describe", "plot_scan"]

MAX_PANELS = 36


def _unit(name: str) -> str:
    unit = UNITS.get(name, "")
    return "" if unit in ("", "1") else " " + unit


def _values(coord) -> str:
    v = coord.values
    if v.dtype.kind not in "iuf":  # labels (a string coordinate)
        return "{" + ", ".join(map(str, v[:6])) + (", …}" if v.size > 6 else "}")
    if v.size <= 6:
        return "{" + ", ".join(f"{x:g}" for x in v) + "}"
    step = np.diff(v)
    regular = np.allclose(step, step[0])
    return f"[{v[0]:g} … {v[-1]:g}]" + (f" step {step[0]:g}" if regular else "")


def _scalar(coord) -> str:
    """A scalar coordinate's value: a number as ``%g``, anything else (a label) as it is."""
    value = coord.values.item()
    return f"{value:g}" if isinstance(value, (int, float)) and not isinstance(value, bool) else str(value)


def describe(ds, name: str = "scan") -> str:
    """A few lines: grid, fixed parameters, numerics, provenance and, for a scan, the range of p
    with its best cell (:func:`best_cell`: among tied maxima the first in the order of
    ``ds.p.dims``), for a thresholds result the range of A0 / A_c and A_numerical / A_c and the
    verified share."""
    a = ds.attrs
    lines = [f"{name}: {a.get('title', 'dataset')}"]
    if "shard" in a:
        done = int(ds["computed"].sum())
        lines[0] += f" (shard {a['shard']}: {done} of {ds['computed'].size} cells computed; merge the shards)"
    # the cells' dimensions: A_c's in a scan and a thresholds result, those of S but time in
    # survival curves
    dims = list(ds.A_c.dims) if "A_c" in ds else [d for d in ds.S.dims if d != "time"]
    if dims:
        lines.append("dimensions: " + "; ".join(
            f"{d} {ds.sizes[d]} {_values(ds[d])}{_unit(d)}" for d in dims))
    fixed = [c for c in ds.coords if ds[c].ndim == 0]
    if fixed:
        lines.append("fixed: " + ", ".join(
            f"{c} = {_scalar(ds[c])}{_unit(c)}" for c in fixed))
    n_cells = int(np.prod([ds.sizes[d] for d in dims], dtype=np.int64))
    n_runs = int(a.get("n_runs", 0))
    lines.append(f"members: {n_cells:,} cells x {n_runs:,} runs = {n_cells * n_runs:,}; tau_max = "
                 f"{a.get('n_steps')} steps of dt = {a.get('dt')} s")
    lines.append(f"model {a.get('model')}, problem {a.get('problem')}, g = {a.get('g')} m/s^2, method "
                 f"{a.get('method')}, {a.get('precision')}, amplitude {a.get('amplitude_mode')}")
    lines.append(f"seed entropy {a.get('seed_entropy')}; arch {a.get('arch')}; created {a.get('created')}; "
                 f"taichi-pend {a.get('taichi_pend_version')}, taichi {a.get('taichi_version')}")
    if "config_fingerprint" in a:
        lines.append(f"config fingerprint {a['config_fingerprint'][:16]}…")
    if "S" in ds:  # survival curves: the fraction standing over time
        end = ds.S.isel(time=-1).values
        lines.append(f"S(t) at {len(ds.time)} times in [{float(ds.time[0]):g}, {float(ds.time[-1]):g}] s; at "
                     f"t = {float(ds.time[-1]):g} s: min {np.nanmin(end):.3f}, max {np.nanmax(end):.3f} "
                     f"({ds.attrs.get('confidence', 0.95):.0%} Wilson intervals)")
        return "\n".join(lines)
    if "A0" in ds:  # every member's threshold: how they lie against A_c
        for name in ("A0", "A_numerical"):
            ratio = (ds[name] / ds.A_c).values
            if np.any(np.isfinite(ratio)):
                lines.append(f"{name}/A_c: min {np.nanmin(ratio):.3f}, median {np.nanmedian(ratio):.3f}, "
                             f"max {np.nanmax(ratio):.3f}")
        lines.append(f"verified: {verified_fraction(ds):.1%} of the members inside the bracket")
        return "\n".join(lines)
    p = ds.p.values
    if np.any(np.isfinite(p)):
        where = ", ".join(f"{d} = {v:g}" for d, v in best_cell(ds.p).items())
        lines.append(f"p: min {np.nanmin(p):.3f}, mean {np.nanmean(p):.3f}, max {np.nanmax(p):.3f}"
                     + (f" at {where}" if where else "")
                     + f"; cells with p = 1: {np.mean(p[np.isfinite(p)] == 1):.1%}")
        lines.append(f"<tau>/tau_max: mean {np.nanmean(ds.mean_tau.values):.3f}")
    return "\n".join(lines)


def _panel_title(ds, sel: dict) -> str:
    parts = [VALUE_LABELS.get(d, d + " = {:g}").format(float(v)) for d, v in sel.items()]
    return ", ".join(parts)


def _line(da, ax, dim, var, ds_sel):
    x = da[dim].values
    (line,) = ax.plot(x, da.values, "o-", ms=3)
    if var == "p" and "p_low" in ds_sel:
        ax.fill_between(x, ds_sel.p_low.values, ds_sel.p_high.values, alpha=0.25, color=line.get_color(),
                        label="95% Wilson band")
    ax.set_xlabel(LABELS.get(dim, f"{dim} ({UNITS.get(dim, '')})"))
    ax.set_ylabel(LABELS.get(var, var))
    if var in ("p", "mean_tau"):
        ax.set_ylim(-0.02, 1.02)
    return line


def _image(da, ax, x, y, var):
    da = da.transpose(y, x)
    mesh = ax.pcolormesh(da[x].values, da[y].values, np.asarray(da.values, float), cmap="viridis",
                         vmin=0.0, vmax=1.0, shading="nearest")
    ax.set_xlabel(LABELS.get(x, f"{x} ({UNITS.get(x, '')})"))
    ax.set_ylabel(LABELS.get(y, f"{y} ({UNITS.get(y, '')})"))
    ax.figure.colorbar(mesh, ax=ax, label=LABELS.get(var, var))
    return mesh


def plot_scan(ds, *, var: str | None = None, max_panels: int = MAX_PANELS):
    """A figure of ``var`` for any scan or thresholds result: stability diagrams when omega_min
    and omega_max are dimensions (one panel per value of the others; for a thresholds result
    the threshold maps of :func:`taichi_pend.plot_threshold_map`), else an image over the last
    two dimensions, else p against the only dimension with its Wilson band.

    ``var``: default ``"p"`` for a scan, ``"A0"`` for a thresholds result.

    Returns
    -------
    fig : matplotlib Figure
    artists : list
        One QuadMesh or Line2D per panel.
    """
    import matplotlib.pyplot as plt

    thresholds = "bracket_status" in ds  # a tp.thresholds result
    if var is None:
        var = "A0" if thresholds else "p"
    if var not in ds:
        raise ValueError(f"var={var!r} is not in the dataset; choose one of {', '.join(ds.data_vars)}")
    threshold_map = thresholds and var in ("A0", "A_numerical")
    da = ds[var]
    dims = list(da.dims)
    if not dims:
        raise ValueError(f"a single cell has nothing to draw: {var} = {float(da):g}")
    if {"omega_min", "omega_max"} <= set(dims):
        plane = ["omega_min", "omega_max"]
    else:
        plane = dims[-2:] if len(dims) >= 2 else dims
    rest = [d for d in dims if d not in plane]
    combos = list(itertools.product(*(ds[d].values for d in rest)))
    if len(combos) > max_panels:
        raise ValueError(f"{len(combos)} panels (one per value of {', '.join(rest)}) is too many to draw; "
                         "select fewer values first, e.g. --sel n_sines=100")
    ncols = min(3, len(combos))
    nrows = -(-len(combos) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.8 * ncols, 3.9 * nrows), squeeze=False,
                             constrained_layout=True)
    artists = []
    for ax, combo in zip(axes.flat, combos, strict=False):
        sel = dict(zip(rest, combo, strict=True))
        sub = ds.sel(sel) if sel else ds
        if plane == ["omega_min", "omega_max"] and threshold_map:
            artists.append(plot_threshold_map(sub, ax=ax, var=var)[0])
        elif plane == ["omega_min", "omega_max"]:
            artists.append(plot_diagram(sub, ax=ax, var=var)[0])
        elif len(plane) == 2:
            artists.append(_image(sub[var], ax, plane[0], plane[1], var))
        else:
            artists.append(_line(sub[var], ax, plane[0], var, sub))
        if sel:
            ax.set_title(_panel_title(ds, sel))
    for ax in axes.flat[len(combos):]:
        ax.set_visible(False)
    # the parameters every panel shares (N, l, ...: scalar coordinates), then the run's numerics
    fixed = [VALUE_LABELS[c].format(float(ds[c])) for c in VALUE_LABELS if c in ds.coords and ds[c].ndim == 0]
    fig.suptitle(", ".join([*fixed, f"{ds.attrs.get('model', '')} model, N_run = {ds.attrs.get('n_runs')}, "
                                    f"tau_max = {ds.attrs.get('n_steps')} steps"]))
    return fig, artists
