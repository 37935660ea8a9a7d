"""``taichi-pend thresholds FILE.toml --out X.nc``: every member's critical amplitude, to NetCDF.

The file holds the keys of a ``taichi-pend scan`` file without an amplitude, plus the search's
``bracket``, ``rtol`` and ``coarse`` (see ``taichi_pend._scan._scanfile``).  Like ``taichi-pend
scan`` it keeps finished chunks of cells in a checkpoint directory (default OUT.checkpoint,
removed after success), so the same command resumes an interrupted run (Ctrl-C, SIGTERM); it
computes one shard (``--shard i/n``, or from SLURM's array variables) and runs chunks in worker
processes (``--workers K``).
"""

from __future__ import annotations

import itertools

import numpy as np

from .._analysis._bracket import ABOVE, BELOW, INSIDE
from .._scan._scanfile import load_scan_file
from .._scan._thresholds import thresholds
from ._jobs import add_job_options, run_job
from ._options import add_runtime_options

__all__ = ["add_thresholds_command", "summary_lines"]


def _span(values: np.ndarray) -> str:
    """``0.912`` or ``0.912..1.05`` (ratios), ``n/a`` where every value is NaN, with the count
    of NaN cells (a statistic among members outside the bracket)."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return "n/a"
    lo, hi = finite.min(), finite.max()
    text = f"{lo:.4g}" if lo == hi else f"{lo:.4g}..{hi:.4g}"
    missing = values.size - finite.size
    return text + (f" ({missing} cells n/a)" if missing else "")


def summary_lines(ds) -> list[str]:
    """One line per group of cells (a value of each sequence-valued parameter other than
    omega_min and omega_max): cells, the ranges of A0 / A_c and A_numerical / A_c over the
    group, the verified fraction of the members inside the bracket and the members outside."""
    group_dims = [d for d in ds.A0.dims if d not in ("omega_min", "omega_max")]
    lines = []
    for index in itertools.product(*(range(ds.sizes[d]) for d in group_dims)):
        g = ds.isel(dict(zip(group_dims, index, strict=True)))
        label = ", ".join(f"{d}={g[d].item():g}" for d in group_dims) or "all cells"
        status = g.bracket_status.values
        inside = status == INSIDE
        verified = f"{100 * g.verified.values[inside].mean():.1f} %" if inside.any() else "n/a"
        cells = int(g["computed"].sum()) if "computed" in g else g.A0.size  # a shard: its own cells
        lines.append(f"{label}: {cells} cell{'s' if cells != 1 else ''} x {g.sizes['run']} runs; "
                     f"A0/A_c {_span((g.A0 / g.A_c).values)}, "
                     f"A_numerical/A_c {_span((g.A_numerical / g.A_c).values)}; "
                     f"verified {verified} of {int(inside.sum())} inside the bracket; "
                     f"{int((status == BELOW).sum())} below, {int((status == ABOVE).sum())} above it")
    return lines


def _thresholds(args) -> int:
    kwargs = load_scan_file(args.config, search=True)
    bracket = kwargs.get("bracket")
    ds, elapsed = run_job(args, thresholds, kwargs,
                          describe=f", A in [{bracket[0]:g}, {bracket[1]:g}] x A_c" if bracket else "")
    if elapsed is None:
        return ds
    for line in summary_lines(ds):
        print(line)
    n = int(ds["computed"].sum()) if "computed" in ds else ds.A_c.size
    print(f"done in {elapsed:.1f} s: {n} cells x {ds.attrs['n_runs']} runs; wrote {args.out}")
    return 0


def add_thresholds_command(sub) -> None:
    """Register ``thresholds`` on an argparse subparsers object."""
    t = sub.add_parser("thresholds", help="every member's critical amplitude (a TOML file, no amplitude), "
                                          "to NetCDF")
    t.add_argument("config", help="the scan's TOML file without amplitude, plus bracket = [low, high] "
                                  "(x A_c), rtol and coarse")
    add_job_options(t)
    add_runtime_options(t)
    t.set_defaults(func=_thresholds)
