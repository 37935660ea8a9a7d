"""Lazy Taichi initialisation: never at import, once per process unless the user asks again."""

from __future__ import annotations

import os
import warnings

from ._validation import check_choice, check_positive_int

__all__ = ["init", "ensure_init", "runtime_info", "ARCHS"]

ARCHS = ("auto", "cpu", "cuda", "gpu")

_state = {"arch": None, "threads": None, "epoch": 0, "workspaces": {}}


def _ti():
    os.environ.setdefault("TI_LOG_LEVEL", "error")
    import taichi as ti  # imported lazily: importing taichi prints a banner and costs ~1 s

    return ti


def init(arch: str = "auto", *, threads: int | None = None, offline_cache: bool = True) -> str:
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

    Returns
    -------
    str
        ``"cpu"`` or ``"cuda"``.
    """
    check_choice("arch", arch, ARCHS)
    if threads is not None:
        check_positive_int("threads", threads)
    ti = _ti()
    for ws in _state["workspaces"].values():
        ws.kernels.clear()  # their SNode trees die with the old runtime
    kwargs = dict(default_fp=ti.f64, offline_cache=offline_cache, unrolling_limit=0)
    if threads is not None:
        kwargs["cpu_max_num_threads"] = threads
    used = None
    if arch in ("auto", "cuda", "gpu"):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ti.init(arch=ti.cuda, enable_fallback=False, **kwargs)
            used = "cuda"
        except Exception as exc:  # Taichi raises RuntimeError or its own types here
            if arch != "auto":
                raise RuntimeError(
                    f"arch={arch!r} asked for a CUDA GPU but none is usable ({exc}); "
                    "use arch='cpu' or arch='auto'"
                ) from exc
    if used is None:
        ti.init(arch=ti.cpu, **kwargs)
        used = "cpu"
    _state.update(arch=used, threads=threads, epoch=_state["epoch"] + 1, workspaces={})
    return used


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
