"""The options of every command that runs Taichi: ``--arch``, ``--threads`` and ``--verbose``.

The thread count defaults to what the job was given, not to the cores of the whole node: a
SLURM array task with ``--cpus-per-task=16`` on a 128-core node runs 16 threads, not 128.
"""

from __future__ import annotations

import functools
import os

from .._engine._devices import vulkan_devices
from .._engine._runtime import ARCHS, current_device, init, requested, runtime_info
from .._version import __version__

__all__ = ["ArchUnavailable", "add_runtime_options", "job_threads", "runtime_summary", "start_runtime",
           "thread_count", "worker_initializer"]


def job_threads() -> int:
    """The CPUs this process may use: ``SLURM_CPUS_PER_TASK`` when set, else the size of the
    process's CPU affinity mask (``os.sched_getaffinity``: a cgroup, ``taskset`` or a scheduler
    may have narrowed it), else ``os.cpu_count()``.

    Raises
    ------
    ValueError
        If ``SLURM_CPUS_PER_TASK`` is set but is not a positive integer.
    """
    value = os.environ.get("SLURM_CPUS_PER_TASK", "").strip()
    if value:
        if not value.isdigit() or int(value) < 1:
            raise ValueError(f"SLURM_CPUS_PER_TASK={value!r} is not a positive integer; "
                             "unset it or pass --threads N")
        return int(value)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # no affinity masks on this platform (macOS, Windows)
        return os.cpu_count() or 1


def thread_count(threads: int | None = None, workers: int = 0) -> int:
    """Taichi CPU threads per process: ``threads`` (default :func:`job_threads`), shared among
    ``workers`` worker processes when there are any (at least 1 each)."""
    if threads is not None and threads < 1:
        raise ValueError(f"--threads {threads}: need at least 1 thread")
    total = job_threads() if threads is None else threads
    return max(1, total // workers) if workers else total


def add_runtime_options(parser) -> None:
    """Add ``--arch``, ``--threads`` and ``--verbose`` to an argparse (sub)parser."""
    parser.add_argument("--arch", choices=ARCHS, default="auto",
                        help="where the kernels run: auto (a CUDA GPU when one is usable, else the CPU), cpu, "
                             "cuda, vulkan, or gpu (CUDA, else a Vulkan GPU) (default %(default)s)")
    parser.add_argument("--threads", type=int, default=None, metavar="N",
                        help="CPU threads in all (default: SLURM_CPUS_PER_TASK, else the CPUs this "
                             "process may run on); shared among --workers where there are any")
    parser.add_argument("--verbose", action="store_true", help="show Taichi's banner and log lines")


class ArchUnavailable(RuntimeError):
    """The arch ``--arch`` asks for cannot start here.  ``reason`` is ``tp.init``'s message (what
    to use instead); the exception's message is that reason prefixed by the option."""

    def __init__(self, arch: str, reason: str):
        super().__init__(f"--arch {arch}: {reason}")
        self.reason = reason


def start_runtime(args, workers: int = 0) -> str:
    """Initialise Taichi as the parsed options say; return the arch in use.

    Raises
    ------
    ArchUnavailable
        If ``--arch`` names a backend this machine cannot start (no CUDA GPU, no Vulkan
        device), with ``tp.init``'s message prefixed by the option."""
    threads = thread_count(args.threads, workers)
    try:
        return init(args.arch, threads=threads, verbose=args.verbose)
    except RuntimeError as exc:
        raise ArchUnavailable(args.arch, str(exc)) from None


def worker_initializer(args):
    """The ``initializer`` of a pool of worker processes, called after :func:`start_runtime`:
    with ``--verbose``, each worker starts Taichi loudly, on the arch and thread share this
    process asks of them (what its chunks carry, so they find Taichi ready); without, None
    (a worker starts Taichi quietly at its first chunk)."""
    if not args.verbose:
        return None
    arch, threads = requested()
    return functools.partial(init, arch, threads=threads, verbose=True)


def runtime_summary(args) -> tuple[str, bool]:
    """What ``taichi-pend info`` prints without a file: the versions, the device ``--arch``
    runs on (or why it cannot start), and every Vulkan device there is; and whether ``--arch``
    started."""
    import platform

    started = True
    try:
        start_runtime(args)
        device = current_device()
        threads = f", {runtime_info()['threads'] or job_threads()} threads" if device.arch == "cpu" else ""
        where = f"runs on {device.describe()}{threads}"
    except ArchUnavailable as exc:
        where, started = f"cannot start: {exc.reason}", False
    info = runtime_info()
    lines = [f"taichi-pend {__version__}, Taichi {info['taichi_version']}, Python {platform.python_version()}",
             f"--arch {args.arch} {where}"]
    devices = vulkan_devices()
    for device, score in devices:
        usable = "" if score and device.float64 else "; not usable: no compute queue or no 64-bit floats"
        lines.append(f"Vulkan device {device.describe()}{usable}")
    if not devices:
        lines.append("Vulkan devices: none (no Vulkan loader or driver)")
    return "\n".join(lines), started
