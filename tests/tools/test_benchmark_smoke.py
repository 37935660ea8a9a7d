"""The Numba benchmark peers match the NumPy reference, and benchmarks/benchmark.py runs end to end."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from helpers import load_benchmark

from taichi_pend import Numerics
from taichi_pend._engine._reference import simulate_reference

pytest.importorskip("numba")

IMPLEMENTATIONS = {"taichi-interpolated", "taichi-recurrence", "taichi-member-recurrence", "taichi-direct",
                   "numba-best-interpolated", "numba-best-recurrence", "numba-naive-direct"}


@pytest.fixture(scope="module")
def bench():
    """benchmarks/benchmark.py, imported as ``python -m benchmarks.benchmark`` runs it."""
    return load_benchmark("benchmark")


@pytest.mark.parametrize("n", [1, 7, 33])
@pytest.mark.parametrize("peer", ["best_interpolated", "best_recurrence", "naive_direct"])
def test_numba_peers_match_reference(bench, peer, n):
    # half the members have omega0^2 = 100 and fall around step 5000, half survive; 6500 steps
    # with a resync every 1000 also cover a partial last segment
    rng = np.random.default_rng(n)
    M, n_steps, resync = 200, 6500, 1000
    omega = rng.uniform(100.0, 600.0, (M, n))
    phi = rng.uniform(-math.pi, math.pi, (M, n))
    amp = np.full(M, 0.3 * math.sqrt(2 * 9.8 * 100.0 * 600.0 / n))
    w0 = np.where(np.arange(M) % 2 == 0, 1.0, 100.0)
    numerics = Numerics(dt=1e-4, n_steps=n_steps, resync_every=resync,
                        method="direct" if peer == "naive_direct" else "recurrence",
                        excitation_tol=1e-10 if peer == "best_interpolated" else 0.0)
    fallen, _, _ = simulate_reference(omega, phi, amp[:, None], w0, numerics)
    expected = np.where(fallen > 0, fallen, n_steps)
    assert 0.3 < np.mean(expected < n_steps) < 0.7
    tau = getattr(bench.numba_peers, peer)(omega, phi, amp, w0, numerics.theta0,
                                           numerics.dtheta0, numerics.dt, n_steps, resync)
    assert tau.dtype == np.int64 and tau.shape == (M,)
    assert np.mean(tau == expected) >= 0.999


def test_benchmark_quick(bench, tmp_path):
    out = tmp_path / "bench.json"
    bench.main(["--quick", "--json", str(out)])
    report = json.loads(out.read_text())
    assert {"machine", "config", "ratios", "results", "agreement"} <= report.keys()
    n_values = report["config"]["n_sines"]
    seen = {(r["n_sines"], r["implementation"]) for r in report["results"]}
    assert seen == {(n, name) for n in n_values for name in IMPLEMENTATIONS}
    for r in report["results"]:
        assert r["member_steps_per_s"] > 0 and r["term_halfsteps_per_s"] > 0
    for a in report["agreement"]:
        assert a["taichi-interpolated vs numba-best-interpolated"] >= 0.999
        assert a["taichi-recurrence vs numba-best-recurrence"] >= 0.999
        assert a["taichi-direct vs numba-naive-direct"] >= 0.999
        assert a["taichi-interpolated vs taichi-recurrence"] >= 0.999
    for r in report["ratios"]:
        assert r["shipped_over_numba_same_algorithm"] > 0 and r["shipped_over_numba_naive"] > 0


def test_compile_time_benchmark_runs_a_call_from_an_empty_cache(tmp_path):
    # benchmarks/compile_time.py: one configuration in a fresh process with an empty Taichi
    # cache; the child reports each kernel's first call and the cache's bitcode
    compile_time = load_benchmark("compile_time")
    out = tmp_path / "compile.json"
    report = compile_time.main(["--only", "kernels", "--calls", "1", "--json", str(out)])
    (row,) = report["kernels"]
    assert row["call"] == compile_time.CALLS[1] and row["new"]["bitcode"] > 0
    kernels = [k["kernel"] for k in row["new"]["kernels"]]
    assert "resync" in kernels and any(k.startswith("lanes linear float64 points=0") for k in kernels), kernels
    assert all(k["seconds"] > 0 for k in row["new"]["kernels"])
    assert json.loads(out.read_text())["kernels"][0]["new"]["seconds"] == row["new"]["seconds"]
