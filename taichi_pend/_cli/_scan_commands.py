"""Command-line side of large scans: ``scan`` (a job, see ``_jobs``), and ``info``, ``plot`` and
``merge`` on scan files and results (``slurm-template``: ``_slurm``)."""

from __future__ import annotations

import os

import numpy as np

from .._analysis._overview import describe, plot_scan
from .._scan import _survival
from .._scan._io import check_writable, load, save
from .._scan._scanfile import load_scan_file
from .._scan._shards import merge_shards
from ._jobs import add_job_options, run_job
from ._options import add_runtime_options, runtime_summary

__all__ = ["add_result_commands", "add_scan_command"]


def _scan(args) -> int:
    ds, elapsed = run_job(args, _survival.scan, load_scan_file(args.config))
    if elapsed is None:
        return ds
    n = int(ds["computed"].sum()) if "computed" in ds else ds.A_c.size
    print(f"done in {elapsed:.1f} s: {n} cells x {ds.attrs['n_runs']} runs; wrote {args.out}")
    return 0


def _info(args) -> int:
    if not args.files:  # the runtime: which device each arch runs on here
        text, started = runtime_summary(args)
        print(text)
        return 0 if started else 2
    for k, path in enumerate(args.files):
        if k:
            print()
        print(describe(load(path), name=path))
    return 0


def _selection(ds, pairs):
    sel = {}
    for pair in pairs or []:
        key, sep, value = pair.partition("=")
        if not sep or key not in ds.dims:
            raise ValueError(f"--sel {pair!r}: write DIM=VALUE with DIM one of {', '.join(ds.p.dims)}")
        try:
            wanted = float(value)
        except ValueError:
            raise ValueError(f"--sel {pair!r}: {value!r} is not a number") from None
        there = ds[key].values
        match = np.flatnonzero(np.isclose(there, wanted, rtol=1e-9, atol=0.0))
        if match.size == 0:
            raise ValueError(f"--sel {pair!r}: {key} = {value} is not on the grid; its values are "
                             f"{', '.join(f'{v:g}' for v in there)}")
        sel[key] = there[match[0]]
    return ds.sel(sel) if sel else ds


def _plot(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = check_writable(args.out or os.path.splitext(args.file)[0] + ".png", "--out", netcdf=False)
    ds = _selection(load(args.file), args.sel)
    fig, artists = plot_scan(ds, var=args.var)
    fig.savefig(out, dpi=130)
    plt.close(fig)
    print(f"wrote {out} ({len(artists)} panel{'s' if len(artists) != 1 else ''})")
    return 0


def _merge(args) -> int:
    check_writable(args.out, "--out")
    ds = merge_shards(args.shards)
    save(ds, args.out)
    cells = ds.A_c.size  # per cell in a scan and in a thresholds run
    print(f"merged {len(args.shards)} shards ({cells} cells) into {args.out}")
    return 0


def add_scan_command(sub) -> None:
    """Register ``scan`` on an argparse subparsers object."""
    s = sub.add_parser("scan", help="run a scan described in a TOML file, checkpointed, to NetCDF")
    s.add_argument("config", help="the scan as a TOML file: every parameter of tp.scan is a key, e.g. "
                   "omega_min = [100, 200], n_sines = 10, n_runs = 100 (the tutorial's 'A scan file from the "
                   "command line' lists them)")
    add_job_options(s)
    add_runtime_options(s)
    s.set_defaults(func=_scan)


def add_result_commands(sub) -> None:
    """Register ``info``, ``plot`` and ``merge`` on an argparse subparsers object."""
    i = sub.add_parser("info", help="dimensions, provenance and a summary of scan results; without a file, "
                       "the device each arch runs on")
    i.add_argument("files", nargs="*")
    add_runtime_options(i)
    i.set_defaults(func=_info)
    p = sub.add_parser("plot", help="draw the diagrams (or curves) a scan result holds")
    p.add_argument("file")
    p.add_argument("--out", default=None, help="PNG/PDF to write (default: FILE with .png)")
    p.add_argument("--var", default=None, help="variable to draw (default: p for a scan, A0 for a thresholds "
                   "result, drawn as its threshold map; also mean_tau, A_numerical, ...)")
    p.add_argument("--sel", action="append", metavar="DIM=VALUE", help="select one value of a dimension")
    p.set_defaults(func=_plot)
    m = sub.add_parser("merge", help="join shard results into the full scan")
    m.add_argument("shards", nargs="+", help="shard NetCDF files, e.g. shards/shard-*.nc")
    m.add_argument("--out", required=True)
    m.set_defaults(func=_merge)
