"""Command-line side of large scans: ``scan`` (a job, see ``_jobs``), and ``info``, ``plot``,
``merge`` and ``slurm-template`` on scan files and results."""

from __future__ import annotations

import os

from .._analysis._overview import describe, plot_scan
from .._engine._runtime import ARCHS
from .._scan import _survival
from .._scan._io import load, save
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
            sel[key] = float(value)
        except ValueError:
            raise ValueError(f"--sel {pair!r}: {value!r} is not a number") from None
    return ds.sel(sel, method="nearest") if sel else ds


def _plot(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ds = _selection(load(args.file), args.sel)
    fig, artists = plot_scan(ds, var=args.var)
    out = args.out or os.path.splitext(args.file)[0] + ".png"
    fig.savefig(out, dpi=130)
    plt.close(fig)
    print(f"wrote {out} ({len(artists)} panel{'s' if len(artists) != 1 else ''})")
    return 0


def _merge(args) -> int:
    ds = merge_shards(args.shards)
    save(ds, args.out)
    cells = ds.A_c.size  # per cell in a scan and in a thresholds run
    print(f"merged {len(args.shards)} shards ({cells} cells) into {args.out}")
    return 0


SLURM_TEMPLATE = """#!/bin/bash
# taichi-pend scan as a SLURM job array: one shard per array task.
# Submit:   sbatch {script}
# Then:     sbatch --dependency=afterok:<JOBID> --wrap "taichi-pend merge {dir}/shard-*.nc --out {out}"
#SBATCH --job-name=taichi-pend
#SBATCH --array=0-{last}
#SBATCH --cpus-per-task={cpus}
#SBATCH --mem={mem}
#SBATCH --time={time}
#SBATCH --output={dir}/slurm-%A_%a.out
#SBATCH --requeue
#SBATCH --signal=B:TERM@120
{partition}
set -euo pipefail
mkdir -p {dir}
# The shard (i of n) comes from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT.  A task killed at
# its time limit (SIGTERM) or requeued resumes from its checkpoint: finished chunks are kept.
# Taichi runs as many threads as the task has CPUs (--cpus-per-task), not one per core of the node.
exec taichi-pend scan {config} --out {dir}/shard-${{SLURM_ARRAY_TASK_ID}}.nc \\
    --checkpoint {dir}/checkpoint-${{SLURM_ARRAY_TASK_ID}} --arch {arch} --threads "${{SLURM_CPUS_PER_TASK}}"
"""


def _slurm_template(args) -> int:
    load_scan_file(args.config)  # refuse a broken file now, not on the cluster
    if args.shards < 1:
        raise ValueError(f"--shards {args.shards}: need at least 1")
    print(SLURM_TEMPLATE.format(
        script="scan.sbatch", last=args.shards - 1, cpus=args.cpus, mem=args.mem, time=args.time,
        dir=args.dir, out=args.out, config=args.config, arch=args.arch,
        partition=f"#SBATCH --partition={args.partition}" if args.partition else "# (default partition)"),
        end="")
    return 0


def add_scan_command(sub) -> None:
    """Register ``scan`` on an argparse subparsers object."""
    s = sub.add_parser("scan", help="run a scan described in a TOML file, checkpointed, to NetCDF")
    s.add_argument("config", help="scan description (TOML; see taichi_pend._scan._scanfile)")
    add_job_options(s)
    add_runtime_options(s)
    s.set_defaults(func=_scan)


def add_result_commands(sub) -> None:
    """Register ``info``, ``plot``, ``merge`` and ``slurm-template`` on an argparse subparsers
    object."""
    i = sub.add_parser("info", help="dimensions, provenance and a summary of scan results; without a file, "
                       "the device each arch runs on")
    i.add_argument("files", nargs="*")
    add_runtime_options(i)
    i.set_defaults(func=_info)
    p = sub.add_parser("plot", help="draw the diagrams (or curves) a scan result holds")
    p.add_argument("file")
    p.add_argument("--out", default=None, help="PNG/PDF to write (default: FILE with .png)")
    p.add_argument("--var", default="p", help="variable to draw (p or mean_tau)")
    p.add_argument("--sel", action="append", metavar="DIM=VALUE", help="select one value of a dimension")
    p.set_defaults(func=_plot)
    m = sub.add_parser("merge", help="join shard results into the full scan")
    m.add_argument("shards", nargs="+", help="shard NetCDF files, e.g. shards/shard-*.nc")
    m.add_argument("--out", required=True)
    m.set_defaults(func=_merge)
    t = sub.add_parser("slurm-template", help="print a SLURM job-array script for a scan")
    t.add_argument("config", help="the scan's TOML file")
    t.add_argument("--shards", type=int, default=10, help="array tasks (default 10)")
    t.add_argument("--cpus", type=int, default=16)
    t.add_argument("--mem", default="16G")
    t.add_argument("--time", default="12:00:00")
    t.add_argument("--partition", default=None)
    t.add_argument("--dir", default="shards", help="folder for shard files and checkpoints")
    t.add_argument("--out", default="scan.nc", help="the merged file named in the instructions")
    t.add_argument("--arch", choices=ARCHS, default="auto")
    t.set_defaults(func=_slurm_template)
