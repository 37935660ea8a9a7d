"""CUDA against the CPU for the same seed: statistically equal p, and member-level agreement.

Marked ``gpu``: run with ``pytest -m gpu`` on a machine with a CUDA GPU.  Asking for CUDA never
falls back to the CPU (``tp.init("cuda")`` raises), so without a GPU these tests skip.
"""

import numpy as np
import pytest
from helpers import band

import taichi_pend as tp

pytestmark = pytest.mark.gpu

KW = dict(omega_min=[200, 300], omega_max=[500, 600], n_sines=[10, 100], length=[1.0, 9.8],
          n_runs=200, seed=0, keep_tau=True, n_steps=100_000)


@pytest.fixture
def cuda():
    try:
        tp.init("cuda")
    except RuntimeError as exc:
        tp.init("cpu")  # the failed attempt may have torn down the runtime
        pytest.skip(f"no CUDA GPU: {exc}")
    yield
    tp.init("cpu")


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_cuda_matches_cpu(cuda, precision):
    gpu = tp.scan(precision=precision, **KW)
    assert gpu.attrs["arch"] == "cuda"
    tp.init("cpu")
    cpu = tp.scan(**KW)  # float64 on the CPU is the reference
    n = KW["n_runs"]
    p1, p2 = gpu.p.values, cpu.p.values
    tol = band(p1, p2, n, n)
    assert np.all(np.abs(p1 - p2) <= tol), f"{precision}: CUDA p {p1.ravel()} vs CPU {p2.ravel()}, band {tol.ravel()}"
    same_fate = float(((gpu.tau == KW["n_steps"]) == (cpu.tau == KW["n_steps"])).mean())
    print(f"{precision}: member fates agree for {same_fate:.4f}, tau for "
          f"{float((gpu.tau == cpu.tau).mean()):.4f}")
    assert same_fate >= (0.999 if precision == "float64" else 0.95)
