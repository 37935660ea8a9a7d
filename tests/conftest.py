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
