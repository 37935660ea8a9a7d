"""Command-line side of large scans: ``scan``, ``info``, ``plot``, ``merge``, ``slurm-template``
(and ``thresholds``, in ``_thresholds_command``)."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import sys
import time

from .._analysis._overview import describe, plot_scan
from .._engine._runtime import ARCHS
from .._scan import _driver
from .._scan._io import load, save
from .._scan._progress import command_line_mode
from .._scan._scanfile import load_scan_file, parse_bytes
from .._scan._shards import merge_shards, parse_shard, shard_from_env
from .._version import __version__
from ._options import add_runtime_options, runtime_summary, start_runtime, worker_initializer

__all__ = ["add_commands"]


class _Terminated(KeyboardInterrupt):
    """SIGTERM (a scheduler's wall-time kill, ``kill``) handled like Ctrl-C: finished chunks are
    already on disk; the process stops between kernel segments."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def _raise_terminated(signum, frame):
    raise _Terminated(signum)


@contextlib.contextmanager
def sigterm_interrupts():
    """Within the block, SIGTERM raises :class:`_Terminated` (a KeyboardInterrupt), as Ctrl-C
    does; the previous handler is restored on leaving."""
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def interrupted(exc: KeyboardInterrupt, advice: str) -> int:
    """Report Ctrl-C or SIGTERM (``exc``, with the notes the run attached) on stderr with
    ``advice``; return the exit status, 128 + the signal's number."""
    signum = getattr(exc, "signum", signal.SIGINT)
    for note in getattr(exc, "__notes__", []):
        print(note, file=sys.stderr)
    print(f"taichi-pend: interrupted by {signal.Signals(signum).name}; {advice}", file=sys.stderr)
    return 128 + int(signum)


def run_job(args, run, kwargs, *, describe: str = ""):
    """The frame of ``scan`` and ``thresholds``: the shard (``--shard``, else SLURM's array
    variables), the checkpoint (``--checkpoint``, default OUT.checkpoint, removed after success),
    ``--workers`` processes, progress, the start line (``describe`` added to it), SIGTERM handled
    like Ctrl-C, and the saved result.

    ``run(**kwargs, checkpoint=, shard=, executor=, progress=)`` computes the Dataset.  Returns
    ``(dataset, seconds)``, or ``(exit status, None)`` when interrupted.
    """
    if args.max_memory is not None:
        kwargs["max_memory"] = parse_bytes(args.max_memory)
    shard = parse_shard(args.shard) if args.shard else shard_from_env()
    checkpoint = args.checkpoint or args.out + ".checkpoint"
    executor = None
    # with workers, each takes its share of the threads (they start with this process's setting)
    arch = start_runtime(args, workers=args.workers)
    if args.workers:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        executor = ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context("spawn"),
                                       initializer=worker_initializer(args))
    progress = "off" if args.quiet else command_line_mode()
    where = f"{args.workers} worker processes" if args.workers else arch
    print(f"taichi-pend {__version__}: {args.config} on {where}{describe}"
          f"{f', shard {shard[0]}/{shard[1]}' if shard else ''}; checkpoint {checkpoint}/ -> {args.out}",
          flush=True)
    t0 = time.perf_counter()
    try:
        with sigterm_interrupts():
            ds = run(**kwargs, checkpoint=checkpoint, shard=shard, executor=executor, progress=progress)
    except KeyboardInterrupt as exc:
        return interrupted(exc, "run the same command to resume"), None
    finally:
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)
    elapsed = time.perf_counter() - t0
    save(ds, args.out)
    if not args.checkpoint and not args.keep_checkpoint:
        shutil.rmtree(checkpoint, ignore_errors=True)
    return ds, elapsed


def _scan(args) -> int:
    ds, elapsed = run_job(args, _driver.scan, load_scan_file(args.config))
    if elapsed is None:
        return ds
    n = int(ds["computed"].sum()) if "computed" in ds else ds.p.size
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
    cells = ds.p.size if "p" in ds else ds.A0.size  # a scan, or thresholds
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


def add_commands(sub) -> None:
    """Register the large-scan subcommands on an argparse subparsers object."""
    s = sub.add_parser("scan", help="run a scan described in a TOML file, checkpointed, to NetCDF")
    s.add_argument("config", help="scan description (TOML; see taichi_pend._scan._scanfile)")
    s.add_argument("--out", required=True, help="NetCDF file to write")
    s.add_argument("--checkpoint", default=None,
                   help="checkpoint directory (default OUT.checkpoint, removed after success)")
    s.add_argument("--keep-checkpoint", action="store_true", help="keep the default checkpoint after success")
    s.add_argument("--shard", default=None,
                   help="i/n: compute shard i of n (default from SLURM_ARRAY_TASK_ID/COUNT when set)")
    s.add_argument("--workers", type=int, default=0, help="run chunks in K spawned worker processes")
    s.add_argument("--max-memory", default=None, help="memory budget per process, e.g. 4GiB")
    add_runtime_options(s)
    s.add_argument("--quiet", action="store_true", help="no progress output")
    s.set_defaults(func=_scan)
    from ._thresholds_command import add_thresholds_command  # it uses this module's signal handling

    add_thresholds_command(sub)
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
