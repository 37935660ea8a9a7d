"""The shared test helpers do what the tests rely on."""

import numpy as np
import pytest
from helpers import band, forbid_kernels

import taichi_pend as tp


def test_forbid_kernels_stops_simulate_and_scan(monkeypatch):
    forbid_kernels(monkeypatch, "no kernel here")
    with pytest.raises(AssertionError, match="no kernel here"):
        tp.simulate(np.full((2, 3), 300.0), np.zeros((2, 3)), 1.0, 1.0, n_steps=10)
    with pytest.raises(AssertionError, match="no kernel here"):
        tp.scan(omega_min=100, omega_max=400, n_sines=3, n_runs=2, n_steps=10, seed=0)


def test_band_values_by_hand():
    # p (1 - p) (1/n1 + 1/n2) = 0.25 * 0.02 = 0.005, sqrt = 0.07071, times k = 4
    assert band(0.5, 0.5, 100, 100) == pytest.approx(0.28284, abs=1e-5)
    # p = 0 is floored at 1/min(n) = 0.01: 4 sqrt(0.01 * 0.02) = 0.05657
    assert band(0.0, 0.0, 100, 100) == pytest.approx(0.05657, abs=1e-5)


@pytest.mark.parametrize("p, n", [(0.3, 200), (0.5, 50)])
def test_band_is_a_k_sigma_test_on_binomial_draws(p, n):
    rng = np.random.default_rng(7)
    a, b = rng.binomial(n, p, (2, 20_000)) / n  # pairs with the same true p
    # k = 2: outside about 2 (1 - Phi(2)) = 4.55% of the time (normal limit of the binomial)
    outside = np.mean(np.abs(a - b) > band(a, b, n, n, k=2.0))
    assert 0.03 < outside < 0.065, f"p = {p}, n = {n}: {outside:.4f} of equal pairs outside the 2-sigma band"
    outside = np.mean(np.abs(a - b) > band(a, b, n, n))
    assert outside < 0.002, f"p = {p}, n = {n}: {outside:.4f} of equal pairs outside the 4-sigma band"


def test_band_tells_distant_proportions_apart():
    rng = np.random.default_rng(8)
    # 0.5 against 0.3 at n = 1000: a gap of about 11 sigma
    c = rng.binomial(1000, 0.5, 1000) / 1000
    d = rng.binomial(1000, 0.3, 1000) / 1000
    assert np.all(np.abs(c - d) > band(c, d, 1000, 1000)), "0.5 and 0.3 not told apart at n = 1000"


def test_band_works_element_wise():
    p = np.array([0.0, 0.5, 0.9])
    np.testing.assert_allclose(band(p, p, 200, 200), [band(float(x), float(x), 200, 200) for x in p])


def test_the_kernel_log_counts_each_distinct_kernel_and_its_first_test(tmp_path, capsys):
    from helpers import load_script

    log = tmp_path / "kernels.tsv"
    log.write_text("t.py::a\tcpu\tlinear lanes kernel (float64, summed)\n"
                   "t.py::b\tcpu\tlinear lanes kernel (float64, summed)\n"
                   "t.py::b\tvulkan\tlinear lanes kernel (float64, summed)\n")
    load_script("kernel_log").main([str(log)])
    out = capsys.readouterr().out
    assert out.startswith("3 builds of 2 distinct kernels"), out
    assert "     2  cpu     linear lanes kernel (float64, summed)  [t.py::a]" in out, out
    assert "     1  vulkan  linear lanes kernel (float64, summed)  [t.py::b]" in out, out
