"""Boltzmann fits and the numerical critical amplitude on synthetic data with known answers."""

import numpy as np
import pytest
import xarray as xr

import taichi_pend as tp


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fit_recovers_known_parameters_from_binomial_data(seed):
    truth = dict(p_min=0.02, p_max=1.0, A0=165.3, delta=9.5)  # the paper's N = 10 fit
    A = np.linspace(100, 240, 29)
    n = 400
    rng = np.random.default_rng(seed)
    p = rng.binomial(n, tp.boltzmann(A, **truth)) / n
    fit = tp.fit_boltzmann(A, p, n_runs=n)
    for name, se in zip(("p_min", "p_max", "A0", "delta"), fit.stderr, strict=True):
        got, want = getattr(fit, name), truth[name]
        assert abs(got - want) <= 4 * se + 1e-3, f"seed {seed}: {name}={got:.4f}+-{se:.4f}, truth {want}"
    assert fit.r_squared > 0.99, f"R^2 = {fit.r_squared}"


def test_boltzmann_rises_from_p_min_to_p_max():
    assert tp.boltzmann(0.0, 0.1, 0.9, 50.0, 2.0) == pytest.approx(0.1)
    assert tp.boltzmann(1e4, 0.1, 0.9, 50.0, 2.0) == pytest.approx(0.9)
    assert tp.boltzmann(50.0, 0.1, 0.9, 50.0, 2.0) == pytest.approx(0.5)


def test_fit_rejects_too_few_points():
    with pytest.raises(ValueError, match="at least 5 distinct"):
        tp.fit_boltzmann([1, 2, 3], [0, 0.5, 1])


def test_numerical_critical_amplitude_is_first_amplitude_with_p_one():
    A = np.array([10.0, 20.0, 30.0, 40.0, 50.0])
    p = np.array([[0.0, 0.5, 1.0, 0.99, 1.0],     # first p = 1 at 30, even though 40 dips
                  [0.0, 0.1, 0.5, 0.9, 0.95]])    # never reaches 1 -> NaN
    ds = xr.Dataset({"p": (("n_sines", "amplitude"), p)},
                    coords={"n_sines": [10, 40], "amplitude": A})
    ac = tp.numerical_critical_amplitude(ds.isel(amplitude=slice(None, None, -1)))  # descending A
    assert float(ac.sel(n_sines=10)) == 30.0
    assert np.isnan(float(ac.sel(n_sines=40)))
    with pytest.raises(ValueError, match="dim=.epsilon.: the dataset has no such dimension"):
        tp.numerical_critical_amplitude(ds, dim="epsilon")


def test_a_fit_the_points_do_not_determine_says_so_in_its_errors_without_a_warning():
    import warnings

    A = np.linspace(50.0, 250.0, 21)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # SciPy's OptimizeWarning reached the user before
        fit = tp.fit_boltzmann(A, np.ones_like(A))  # p = 1 everywhere: no A0, no width
    assert np.all(np.isinf(fit.stderr)), fit.stderr
