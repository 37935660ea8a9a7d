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
from . import _devices

__all__ = ["init", "ensure_init", "runtime_info", "taichi", "current_device", "loop_limit", "ARCHS", "GPU_ARCHS"]

ARCHS = ("auto", "cpu", "cuda", "vulkan", "gpu")
#: the archs a runtime can be on other than "cpu": one thread per member (the member layout)
GPU_ARCHS = ("cuda", "vulkan")
#: Taichi backends that taichi-pend does not run on, with the reason said to whoever asks
UNTESTED_ARCHS = {
    "metal": "Metal has no 64-bit floats, which every kernel needs for its phases",
    "opengl": "OpenGL compute shaders are not tested here; use arch='vulkan' on the same GPU",
    "gles": "OpenGL ES has no 64-bit floats, which every kernel needs for its phases",
    "dx11": "DirectX 11 is not tested here; use arch='vulkan' on the same GPU",
    "dx12": "DirectX 12 is not tested here; use arch='vulkan' on the same GPU",
    "amdgpu": "Taichi's AMDGPU backend is not tested here; use arch='vulkan' on the same GPU",
}

#: Taichi compile options of the CPU backend.  Taichi's CFG passes (store-to-load forwarding and
#: dead-store elimination over the whole kernel) took 80 % of the nonlinear lanes kernel's
#: compile time; LLVM's own passes, which follow, do that work on the CPU, and the kernels'
#: results and speed are the same without them (BENCHMARKS.md, "Compile time").  The GPU
#: backends keep Taichi's defaults.
CPU_COMPILE_OPTIONS = {"cfg_optimization": False}

_state = {"arch": None, "asked": "auto", "threads": None, "verbose": False, "epoch": 0, "workspaces": {},
          "thread": None, "device": None}
_pool = {"executor": None, "ident": None}
_QUIET_LOCK = threading.RLock()  # one redirection of sys.stdout at a time (see _quiet)
_POOL_LOCK = threading.Lock()  # one Taichi thread per process (see _pool_call)


#: The most CPU threads ``init`` starts: Taichi creates them all at once (tens of thousands take
#: minutes and exhaust a process's thread limit).
MAX_THREADS = 1024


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


def taichi():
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
    arch : {"auto", "cpu", "cuda", "vulkan", "gpu"}
        ``"auto"`` uses a CUDA GPU when one is usable and the CPU otherwise (never a Vulkan
        device: ask for one).  ``"cuda"`` and ``"vulkan"`` require that backend; ``"gpu"`` takes
        CUDA, else a Vulkan GPU, but not a software Vulkan device (Mesa's lavapipe runs on the
        CPU, slower than ``"cpu"``: ``"vulkan"`` still runs on it).  A Vulkan device needs 64-bit
        floats and integers (shaderFloat64, shaderInt64) for the kernels' phases, in either
        precision.  What cannot be had raises ``RuntimeError`` saying what to do, rather than
        silently falling back; Metal, OpenGL and Taichi's other backends raise ``ValueError``
        (not supported).
    threads : int, optional
        CPU worker threads, at most MAX_THREADS = 1024 (default: all cores).  Results do not
        depend on it.
    offline_cache : bool
        Keep compiled kernels on disk between processes (Taichi's offline cache).
    verbose : bool
        Let Taichi print its banner (when this call first imports taichi), its "Starting on
        arch" line and its log from the info level on.  Default: quiet.

    Returns
    -------
    str
        ``"cpu"``, ``"cuda"`` or ``"vulkan"`` (:func:`runtime_info` names the device).
    """
    if isinstance(arch, str) and arch.lower() in UNTESTED_ARCHS:
        raise ValueError(f"arch={arch!r} is not supported: {UNTESTED_ARCHS[arch.lower()]}; use one of {ARCHS}")
    check_choice("arch", arch, ARCHS)
    if threads is not None:
        check_positive_int("threads", threads, maximum=MAX_THREADS)
    if not _usable_here():
        return _pool_call(init, arch, threads=threads, offline_cache=offline_cache, verbose=verbose)
    previous = _state["verbose"]
    _state["verbose"] = bool(verbose)
    try:
        device = _start(arch, threads=threads, offline_cache=offline_cache, verbose=verbose)
    except BaseException:
        _state["verbose"] = previous  # a failed init changes no setting
        raise
    _state.update(arch=device.arch, asked=arch, threads=threads, epoch=_state["epoch"] + 1, workspaces={},
                  thread=threading.get_ident(), device=device)
    return device.arch


def _start(arch: str, *, threads, offline_cache: bool, verbose: bool) -> _devices.Device:
    """``ti.init`` on the backend ``arch`` asks for (see :func:`init`), falling back from CUDA
    to the CPU for "auto" only; returns the device used.

    A Taichi error is kept as its message only, and raised as ours outside the ``except``
    block: its traceback holds objects of the runtime ``ti.init`` has just torn down, which
    must be freed before Taichi starts again (freed later, a kernel of the next runtime crashed
    the process)."""
    ti = taichi()
    kwargs = dict(default_fp=ti.f64, offline_cache=offline_cache, unrolling_limit=0)
    if threads is not None:
        kwargs["cpu_max_num_threads"] = threads
    if verbose:
        kwargs["log_level"] = "info"
        if _state.pop("our_log_level", False) and os.environ.get("TI_LOG_LEVEL") == "error":
            del os.environ["TI_LOG_LEVEL"]  # else Taichi warns that "the environment's" level is overridden
    cuda_error = None
    if arch in ("auto", "cuda", "gpu"):
        _forget_runtime()
        try:
            with warnings.catch_warnings(), _quiet(not verbose):
                warnings.simplefilter("ignore")
                ti.init(arch=ti.cuda, enable_fallback=False, **kwargs)
            return _devices.cuda_device()
        except Exception as exc:  # Taichi raises RuntimeError or its own types here
            cuda_error = f"{type(exc).__name__}: {exc}"
        if arch == "cuda":
            raise RuntimeError(f"arch='cuda' asked for a CUDA GPU but none is usable ({cuda_error}); "
                               "use arch='cpu', 'vulkan' or 'auto'")
    if arch in ("vulkan", "gpu"):
        return _start_vulkan(ti, arch, kwargs, verbose, cuda_error)
    _forget_runtime()
    with _quiet(not verbose):
        ti.init(arch=ti.cpu, **CPU_COMPILE_OPTIONS, **kwargs)
    return _devices.cpu_device()


def _forget_runtime() -> None:
    """Before a ``ti.init``, which tears the current runtime down whether or not it succeeds:
    nothing of it may be used again (its workspaces' fields and compiled kernels die with it),
    and until an init succeeds there is no runtime (:func:`ensure_init` starts one, and the
    epoch moves on with it)."""
    for ws in _state["workspaces"].values():
        ws.kernels.clear()
    _state.update(arch=None, device=None, workspaces={})


#: How to get a Vulkan device where there is none
VULKAN_HELP = ("install a Vulkan driver for the GPU (on Debian and Ubuntu the packages libvulkan1 "
               "and mesa-vulkan-drivers, or the GPU vendor's driver) and check it with "
               "'vulkaninfo --summary' (package vulkan-tools)")


def _start_vulkan(ti, arch: str, kwargs: dict, verbose: bool, cuda_error) -> _devices.Device:
    """``ti.init`` on Vulkan after checking the device Taichi will pick (see :func:`init`)."""
    device = _devices.vulkan_device()
    if arch == "gpu" and (device is None or device.software):
        found = "no Vulkan device" if device is None else f"only the software Vulkan device {device.name!r}"
        raise RuntimeError(
            f"arch='gpu' found no GPU: CUDA is not usable ({cuda_error}) and there is {found}; "
            + ("use arch='vulkan' to run on it anyway (slower than arch='cpu'), or arch='cpu'"
               if device is not None else f"use arch='cpu', or {VULKAN_HELP}"))
    if device is None:
        raise RuntimeError(f"arch='vulkan' found no Vulkan device with a compute queue; use arch='cpu', or "
                           f"{VULKAN_HELP}")
    if not device.float64:
        raise RuntimeError(
            f"arch={arch!r}: the Vulkan device {device.name!r} has no 64-bit floats or integers (shaderFloat64, "
            "shaderInt64), which every taichi-pend kernel needs for the phases omega_i t, in float32 "
            "too; use arch='cpu', or a device that has them (TI_VISIBLE_DEVICE=i picks Vulkan device i)")
    _forget_runtime()
    error = None
    try:
        with warnings.catch_warnings(), _quiet(not verbose):
            warnings.simplefilter("ignore")
            ti.init(arch=ti.vulkan, enable_fallback=False, **kwargs)
    except Exception as exc:  # kept as its message: see _start
        error = f"{type(exc).__name__}: {exc}"
    if error is not None:
        raise RuntimeError(f"arch={arch!r}: Taichi could not start Vulkan on {device.name!r} ({error}); "
                           f"use arch='cpu', or {VULKAN_HELP}")
    return device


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
    arch in use.  An executor's worker process thus initialises Taichi once, at its first chunk.
    Where an earlier :func:`init` succeeded and a later one failed (which tears the runtime
    down), the runtime starts again as the one that succeeded (its arch and threads, which
    :func:`runtime_info` kept saying)."""
    if _state["arch"] is None:
        if _state["epoch"]:
            init(_state["asked"], threads=_state["threads"], verbose=_state["verbose"])
        else:
            init(arch, threads=threads)
    return _state["arch"]


def requested() -> tuple[str, int | None]:
    """(arch, threads) for worker processes: what this process runs on, or "auto"."""
    return (_state["arch"] or "auto"), _state["threads"]


def workspaces() -> dict:
    """Field workspaces of the current runtime (emptied, never reused, after a re-init)."""
    return _state["workspaces"]


def current_device() -> _devices.Device | None:
    """The device the runtime runs on (None before the first init, or after a failed one)."""
    return _state["device"]


def loop_limit() -> int | None:
    """Loop iterations after which the current device ends a kernel thread's loops, silently
    (``_devices.LOOP_LIMITS``: Mesa's llvmpipe), or None."""
    device = _state["device"]
    return device.loop_limit if device is not None else None


def runtime_info() -> dict:
    """Arch, device, thread setting, Taichi version and an epoch that changes at every (re-)init.

    ``device``: the device's name (the CPU's model on the CPU), ``device_kind`` ("CPU",
    "discrete GPU", ...), ``software_device``: a GPU interface implemented on the CPU (Mesa's
    lavapipe), ``device_memory``: bytes of a Vulkan device's largest device-local heap (else
    None); all None before the first init.
    """
    ti = taichi()
    device = _state["device"]
    return {
        "arch": _state["arch"],
        "device": device.name if device else None,
        "device_kind": device.kind if device else None,
        "software_device": device.software if device else None,
        "device_memory": device.memory if device else None,
        "threads": _state["threads"],
        "epoch": _state["epoch"],
        "taichi_version": ".".join(map(str, ti.__version__)),
    }

