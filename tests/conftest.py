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
