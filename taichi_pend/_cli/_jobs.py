"""The frame of the commands that run a chunked job from a TOML file (``scan``, ``thresholds``):
shard, checkpoint, worker processes, progress, SIGTERM handled like Ctrl-C, the saved result."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import sys
import time

from .._scan._io import check_folder, check_writable, save
from .._scan._progress import command_line_mode
from .._scan._scanfile import parse_bytes
from .._scan._shards import parse_shard, shard_from_env
from .._version import __version__
from ._options import start_runtime, worker_initializer

__all__ = ["add_job_options", "interrupted", "run_job", "sigterm_interrupts"]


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
    if args.workers < 0:
        raise ValueError(f"--workers {args.workers}: give 0 (chunks in this process) or a number of processes")
    # a result that could not be written would be lost after hours: the paths are checked first;
    # and a finished result is never replaced unless asked
    check_writable(args.out, "--out")
    if os.path.exists(args.out) and not args.overwrite:
        raise ValueError(f"--out {args.out} exists (a finished result is never replaced unasked); give --out "
                         "another file, remove it, or add --overwrite")
    checkpoint = args.checkpoint or args.out + ".checkpoint"
    check_folder(checkpoint, "--checkpoint")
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


def add_job_options(parser) -> None:
    """The options of a job command after its config file: ``--out``, ``--overwrite``, ``--checkpoint``,
    ``--keep-checkpoint``, ``--shard``, ``--workers``, ``--max-memory`` and ``--quiet``."""
    parser.add_argument("--out", required=True, help="NetCDF file to write (not one that exists: see --overwrite)")
    parser.add_argument("--overwrite", action="store_true", help="replace --out if it exists, when the run finishes")
    parser.add_argument("--checkpoint", default=None, metavar="DIR",
                        help="checkpoint directory (default OUT.checkpoint, removed after success)")
    parser.add_argument("--keep-checkpoint", action="store_true", help="keep the default checkpoint after success")
    parser.add_argument("--shard", default=None, metavar="i/n",
                        help="compute shard i of n (default from SLURM_ARRAY_TASK_ID/COUNT when set)")
    parser.add_argument("--workers", type=int, default=0, metavar="K",
                        help="run chunks in K spawned worker processes")
    parser.add_argument("--max-memory", default=None, help="memory budget per process, e.g. 4GiB")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
