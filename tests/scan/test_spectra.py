"""Other frequency spectra and amplitude laws (``frequency_law``, ``amplitude_exponent`` of
``tp.Grid``): each law's draws against its distribution (Kolmogorov-Smirnov at the 0.1 % level),
the general A_c's mean <c^2 omega^-2> against Monte Carlo, the uniform law bit for bit the
paper's, and scans and searches that carry the laws through."""

import numpy as np
import pytest
from scipy import stats

import taichi_pend as tp
from taichi_pend import _spectra
from taichi_pend._scan._sampling import cell_seed, draw_cell
from taichi_pend._scan._survival import scan_fingerprint

ROOT = np.random.SeedSequence(11)
A, B = 300.0, 600.0


def _cdf(law):
    # written out here, not taken from the package: the normal band of the docs, centre
    # (A + B)/2, standard deviation (B - A)/4, truncated at two of them (the band's edges)
    if law == "uniform":
        return stats.uniform(A, B - A).cdf
    if law == "log-uniform":
        return lambda w: np.log(w / A) / np.log(B / A)
    return stats.truncnorm(-2.0, 2.0, loc=0.5 * (A + B), scale=0.25 * (B - A)).cdf


@pytest.mark.parametrize("law", ["uniform", "log-uniform", "normal"])
def test_each_law_draws_its_distribution(law):
    omega, phi = draw_cell(ROOT, A, B, 50, 400, law)
    assert omega.shape == (400, 50) and np.all((omega >= A) & (omega <= B))
    result = stats.kstest(omega.ravel(), _cdf(law))
    assert result.pvalue > 1e-3, f"{law}: KS p = {result.pvalue:.2g} at the 0.1 % level"
    # the phases, and the uniform numbers behind the frequencies, are the uniform law's
    omega_u, phi_u = draw_cell(ROOT, A, B, 50, 400)
    np.testing.assert_array_equal(phi, phi_u)
    np.testing.assert_array_equal(np.argsort(omega, axis=1), np.argsort(omega_u, axis=1))


def test_the_uniform_law_is_the_papers_formula_bit_for_bit():
    root = np.random.SeedSequence(3)
    raw = np.random.default_rng(cell_seed(root, 150.0, 450.0, 5)).random((7, 2, 5))
    omega, _ = draw_cell(root, 150.0, 450.0, 5, 7)
    np.testing.assert_array_equal(omega, 150.0 + (450.0 - 150.0) * raw[:, 0, :])
    for n in (1, 10, 100):
        assert tp.critical_amplitude(omega_min=A, omega_max=B, n_sines=n, length=0.7) == \
            np.sqrt(2.0 * (9.8 / 0.7) * B * A / n)


def test_the_comb_is_evenly_spaced_inside_the_band():
    omega, phi = draw_cell(ROOT, A, B, 4, 3, "comb")
    np.testing.assert_allclose(omega, np.broadcast_to([337.5, 412.5, 487.5, 562.5], (3, 4)))
    assert np.unique(phi).size == 12, "the comb's phases are still drawn"


@pytest.mark.parametrize("law", ["uniform", "log-uniform", "normal", "comb"])
@pytest.mark.parametrize("alpha", [-1.0, 0.0, 0.5, 1.0, 2.0])
def test_the_mean_of_the_general_a_c_is_the_monte_carlo_mean(law, alpha):
    omega, _ = draw_cell(ROOT, A, B, 40, 500, law)
    sample = (_spectra.term_weights(omega, A, B, alpha) ** 2 / omega**2).ravel()
    exact = float(_spectra.mean_inverse_square(law, A, B, 40, alpha))
    if law == "comb":  # the teeth at the midpoints of N equal parts of the band
        teeth = A + (np.arange(40) + 0.5) * (B - A) / 40
        np.testing.assert_allclose(omega[0], teeth, rtol=1e-14)
        np.testing.assert_allclose(exact, np.mean((teeth / np.sqrt(A * B)) ** (2 * alpha) / teeth**2), rtol=1e-12)
        return
    se = sample.std(ddof=1) / np.sqrt(sample.size)
    assert abs(sample.mean() - exact) < 4 * se + 1e-12 * exact, \
        f"{law}, alpha={alpha}: MC {sample.mean():.6g} vs {exact:.6g}"
    a_c = tp.critical_amplitude(omega_min=A, omega_max=B, n_sines=40, frequency_law=law, amplitude_exponent=alpha)
    np.testing.assert_allclose(a_c, np.sqrt(2 * 1.0 / (40 * exact)), rtol=1e-12)


def test_a_scan_and_a_search_carry_the_laws():
    cfg = dict(omega_min=300.0, omega_max=600.0, n_sines=[5, 20], length=0.05, amplitude_ratio=[0.7, 1.3], n_runs=16,
               seed=2, n_steps=3000, theta0=0.3, keep_tau=True)
    plain = tp.scan(**cfg)
    assert scan_fingerprint(**cfg, frequency_law="uniform", amplitude_exponent=0.0) == scan_fingerprint(**cfg)
    for law, alpha in (("log-uniform", 0.0), ("normal", 1.0), ("comb", -1.0)):
        ds = tp.scan(**cfg, frequency_law=law, amplitude_exponent=alpha)
        assert ds.attrs["frequency_law"] == law and ds.attrs["amplitude_exponent"] == alpha
        assert scan_fingerprint(**cfg, frequency_law=law, amplitude_exponent=alpha) != scan_fingerprint(**cfg)
        np.testing.assert_allclose(ds.A_c.sel(amplitude_ratio=1.3).values, tp.critical_amplitude(
            omega_min=300.0, omega_max=600.0, n_sines=np.array([5, 20]), length=0.05, frequency_law=law,
            amplitude_exponent=alpha))
        # one cell against simulate with the members' own per-term amplitudes
        omega, phi = draw_cell(np.random.SeedSequence(2), 300.0, 600.0, 20, 16, law)
        a = 1.3 * float(ds.A_c.sel(n_sines=20, amplitude_ratio=1.3)) * _spectra.term_weights(omega, 300.0, 600.0, alpha)
        tau = tp.simulate(omega, phi, a, 9.8 / 0.05, n_steps=3000, theta0=0.3)
        np.testing.assert_array_equal(ds.tau.sel(n_sines=20, amplitude_ratio=1.3).values, tau)
    assert 0 < float(plain.p.mean()) < 1
    th = tp.thresholds(omega_min=300.0, omega_max=600.0, n_sines=10, n_runs=8, seed=4, n_steps=2000, theta0=0.3,
                       length=0.05, frequency_law="log-uniform", amplitude_exponent=1.0, rtol=0.02)
    omega, _ = draw_cell(np.random.SeedSequence(4), 300.0, 600.0, 10, 8, "log-uniform")
    np.testing.assert_allclose(th.A_c_member.values.ravel(), tp.member_critical_amplitude(
        omega, length=0.05, weights=_spectra.term_weights(omega, 300.0, 600.0, 1.0)), rtol=1e-12)


def test_bad_laws_are_refused_by_name():
    with pytest.raises(ValueError, match="frequency_law"):
        tp.Grid(omega_min=1.0, omega_max=2.0, n_sines=3, frequency_law="pink")
    with pytest.raises(ValueError, match="amplitude_exponent"):
        tp.Grid(omega_min=1.0, omega_max=2.0, n_sines=3, amplitude_exponent=float("nan"))
    with pytest.raises(ValueError, match="frequency_law"):
        tp.critical_amplitude(omega_min=1.0, omega_max=2.0, n_sines=3, frequency_law=3)
