"""Fixtures only; the helpers shared by the test modules are in ``tests/helpers.py``."""

import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("TI_LOG_LEVEL", "error")
# the benchmarks are modules of the repository's ``benchmarks`` package (``python -m
# benchmarks.NAME`` from the root): importable in every test, whatever ran before it
ROOT = str(Path(__file__).resolve().parents[1])
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)


#: Processes of ``pytest -n auto`` (the default options): one per core, at most this many.  Each
#: holds its own Taichi runtime (about 1 GiB with the suite's kernels) on all cores.
MAX_WORKERS = 4


def pytest_xdist_auto_num_workers(config):
    """Workers of ``-n auto``: PYTEST_XDIST_AUTO_NUM_WORKERS where set, else one per core up to
    :data:`MAX_WORKERS`."""
    wanted = os.environ.get("PYTEST_XDIST_AUTO_NUM_WORKERS")
    if wanted:
        return int(wanted)
    return max(1, min(MAX_WORKERS, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                      else os.cpu_count() or 1))


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu():
    """Every default test runs on the CPU backend; a test asking for a GPU cannot fall back."""
    import taichi_pend as tp

    assert tp.init("cpu") == "cpu"
    yield


@pytest.fixture(autouse=True)
def kernel_log(request):
    """With TAICHI_PEND_KERNEL_LOG=FILE, every kernel a test builds in this process is appended
    to FILE as a line "test id, arch, kernel" (tab-separated): the specialisations the suite
    compiles, and which test compiles each first (``tools/kernel_log.py`` sums them up)."""
    path = os.environ.get("TAICHI_PEND_KERNEL_LOG")
    if not path:
        yield
        return
    from taichi_pend._engine import _kernels, _runtime

    def record(description):
        arch = _runtime.runtime_info()["arch"]
        with open(path, "a", encoding="utf-8") as log:
            log.write(f"{request.node.nodeid}\t{arch}\t{description}\n")

    with _kernels.on_build(record):
        yield
