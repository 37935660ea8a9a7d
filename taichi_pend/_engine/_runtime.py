"""Lazy Taichi initialisation: never at import, once per process unless the user asks again.

Quiet by default: importing taichi prints a banner ("[Taichi] version ...") and ``ti.init`` a line
("[Taichi] Starting on arch=..."), both with Python's ``print``; they are dropped, and Taichi's
own log is set to errors only (``TI_LOG_LEVEL=error`` unless the environment says otherwise),
unless :func:`init` is called with ``verbose=True``.

Thread safety: ``sys.stdout`` is process-wide, so the quiet blocks are serialised (one lock),
and the Taichi thread of :func:`on_taichi_thread` is created under a lock, once.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import io
import os
import sys
import threading
import warnings

from .._validation import check_choice, check_positive_int

__all__ = ["init", "ensure_init", "runtime_info", "ARCHS"]

ARCHS = ("auto", "cpu", "cuda", "gpu")

_state = {"arch": None, "asked": "auto", "threads": None, "verbose": False, "epoch": 0, "workspaces": {},
          "thread": None}
_pool = {"executor": None, "ident": None}
_QUIET_LOCK = threading.RLock()  # one redirection of sys.stdout at a time (see _quiet)
_POOL_LOCK = threading.Lock()  # one Taichi thread per process (see _pool_call)


@contextlib.contextmanager
def _quiet(quiet: bool):
    """Drop what is printed to ``sys.stdout`` inside the block when ``quiet``.

    The redirection is process-wide, so quiet blocks hold a lock: two that overlapped would
    restore ``sys.stdout`` out of order and leave it pointing at a dead buffer.  (What other
    threads print meanwhile is dropped too.)
    """
    if not quiet:
        yield
        return
    with _QUIET_LOCK, contextlib.redirect_stdout(io.StringIO()):
        yield


def _ti():
    """The ``taichi`` module, imported on first use (it costs ~1 s), without its banner unless
    verbose."""
    if not _state["verbose"] and "TI_LOG_LEVEL" not in os.environ:
        os.environ["TI_LOG_LEVEL"] = "error"
        _state["our_log_level"] = True  # ours, not the user's: a verbose init may drop it
    with _quiet(not _state["verbose"] and "taichi" not in sys.modules):
        import taichi as ti

    return ti


def init(arch: str = "auto", *, threads: int | None = None, offline_cache: bool = True,
         verbose: bool = False) -> str:
    """Initialise (or re-initialise) the Taichi runtime and report the arch actually used.

    Parameters
    ----------
    arch : {"auto", "cpu", "cuda", "gpu"}
        ``"auto"`` uses a CUDA GPU when one is usable and the CPU otherwise; ``"cuda"`` and
        ``"gpu"`` require a CUDA GPU (float64 kernels need CUDA; Vulkan/Metal lack it) and raise
        ``RuntimeError`` when none is there rather than silently falling back.
    threads : int, optional
        CPU worker threads (default: all cores).  Results do not depend on it.
    offline_cache : bool
        Keep compiled kernels on disk between processes (Taichi's offline cache).
    verbose : bool
        Let Taichi print its banner (when this call first imports taichi), its "Starting on
        arch" line and its log from the info level on.  Default: quiet.

    Returns
    -------
    str
        ``"cpu"`` or ``"cuda"``.
    """
    check_choice("arch", arch, ARCHS)
    if threads is not None:
        check_positive_int("threads", threads)
    if not _usable_here():
        return _pool_call(init, arch, threads=threads, offline_cache=offline_cache, verbose=verbose)
    previous = _state["verbose"]
    _state["verbose"] = bool(verbose)
    try:
        used = _start(arch, threads=threads, offline_cache=offline_cache, verbose=verbose)
    except BaseException:
        _state["verbose"] = previous  # a failed init changes no setting
        raise
    _state.update(arch=used, asked=arch, threads=threads, epoch=_state["epoch"] + 1, workspaces={},
                  thread=threading.get_ident())
    return used


def _start(arch: str, *, threads, offline_cache: bool, verbose: bool) -> str:
    """``ti.init`` on CUDA (for ``arch`` "auto", "cuda", "gpu"), else or as a fallback of "auto"
    on the CPU; returns the arch used."""
    ti = _ti()
    for ws in _state["workspaces"].values():
        ws.kernels.clear()  # their SNode trees die with the old runtime
    kwargs = dict(default_fp=ti.f64, offline_cache=offline_cache, unrolling_limit=0)
    if threads is not None:
        kwargs["cpu_max_num_threads"] = threads
    if verbose:
        kwargs["log_level"] = "info"
        if _state.pop("our_log_level", False) and os.environ.get("TI_LOG_LEVEL") == "error":
            del os.environ["TI_LOG_LEVEL"]  # else Taichi warns that "the environment's" level is overridden
    if arch in ("auto", "cuda", "gpu"):
        try:
            with warnings.catch_warnings(), _quiet(not verbose):
                warnings.simplefilter("ignore")
                ti.init(arch=ti.cuda, enable_fallback=False, **kwargs)
            return "cuda"
        except Exception as exc:  # Taichi raises RuntimeError or its own types here
            if arch != "auto":
                raise RuntimeError(
                    f"arch={arch!r} asked for a CUDA GPU but none is usable ({exc}); "
                    "use arch='cpu' or arch='auto'"
                ) from exc
    with _quiet(not verbose):
        ti.init(arch=ti.cpu, **kwargs)
    return "cpu"


def _usable_here() -> bool:
    """Taichi may be driven from this thread: the main thread, or this process's Taichi thread."""
    return threading.current_thread() is threading.main_thread() or threading.get_ident() == _pool["ident"]


def _pool_call(fn, *args, **kwargs):
    """Run ``fn`` on this process's Taichi thread (made at the first call, under a lock: two
    threads' first calls at once must not make two) and return its result."""
    with _POOL_LOCK:
        if _pool["executor"] is None:
            executor = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="taichi-pend")
            _pool["ident"] = executor.submit(threading.get_ident).result()
            _pool["executor"] = executor
    return _pool["executor"].submit(fn, *args, **kwargs).result()


def on_taichi_thread(fn, *args, **kwargs):
    """Call ``fn`` where Taichi can run it.

    Taichi's LLVM runtime must be used from the thread that initialised it.  Calls from the main
    thread run directly; calls from other threads (a Dask worker's task threads, a thread pool)
    are handed to one dedicated thread of this process, which also serialises them.  If the
    runtime was initialised on a different thread than the one that runs the call, it is
    initialised again there with the same settings.
    """
    if not _usable_here():
        return _pool_call(on_taichi_thread, fn, *args, **kwargs)
    if _state["arch"] is not None and _state["thread"] != threading.get_ident():
        init(_state["asked"], threads=_state["threads"], verbose=_state["verbose"])
    return fn(*args, **kwargs)


def ensure_init(arch: str = "auto", *, threads: int | None = None) -> str:
    """Initialise with ``arch`` (and ``threads``) if nobody in this process has yet; return the
    arch in use.  An executor's worker process thus initialises Taichi once, at its first chunk."""
    if _state["arch"] is None:
        init(arch, threads=threads)
    return _state["arch"]


def requested() -> tuple[str, int | None]:
    """(arch, threads) for worker processes: what this process runs on, or "auto"."""
    return (_state["arch"] or "auto"), _state["threads"]


def workspaces() -> dict:
    """Field workspaces of the current runtime (emptied, never reused, after a re-init)."""
    return _state["workspaces"]


def runtime_info() -> dict:
    """Arch, thread setting, Taichi version and an epoch that changes at every (re-)init."""
    ti = _ti()
    return {
        "arch": _state["arch"],
        "threads": _state["threads"],
        "epoch": _state["epoch"],
        "taichi_version": ".".join(map(str, ti.__version__)),
    }
