"""tp.predict_thresholds: every member's threshold from the averaged equation of its slow part,
against members of a known answer, against the measured thresholds of the same members, from a
result as from its keywords, and what it refuses."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import optimize, stats

import taichi_pend as tp
from taichi_pend import Numerics, Search
from taichi_pend._scan._predicted import predicted_ratios

THETA0 = math.pi / 180
#: a linear search of 100 members at N = 10 and the paper's horizon (10 s)
MEASURED = dict(omega_min=300.0, omega_max=600.0, n_sines=10, length=9.8, n_runs=100, seed=11)


def _synthetic(u, model="linear", damping=0.0, horizon=10.0):
    """Predicted A* / A_c,r of members with A_c = A_c,r = 100 1/s^2, omega0^2 = 1, S = 0 and the
    given U (s)."""
    m = np.size(u)
    ones = np.ones(m)
    numerics = Numerics(n_steps=round(horizon / 1e-4), model=model)
    ratio, status = predicted_ratios(100.0 * ones, 100.0 * ones, 0.0 * ones, np.asarray(u, float), ones,
                                     damping * ones, numerics, Search(rtol=1e-9, coarse=32))
    assert np.all(status == 0), status
    return ratio


@pytest.mark.parametrize("model, damping", [("linear", 0.0), ("linear", 0.5), ("nonlinear", 0.0), ("nonlinear", 0.5)])
def test_a_member_whose_slow_part_starts_at_rest_stands_from_the_horizon_factor(model, damping):
    # U = 0: (Theta, Theta') = (theta0, 0), whose threshold is the horizon factor
    expected = tp.horizon_factor(omega0_sq=1.0, damping=damping, model=model)
    assert _synthetic([0.0], model, damping)[0] == pytest.approx(expected, rel=1e-6)


def test_a_member_that_starts_outwards_falls_where_its_closed_form_reaches_pi_2():
    # linear, undamped, S = 0, U < 0: Theta = theta0 (cosh kt + (A |U| / k) sinh kt), k = sqrt(1 - r^2),
    # grows from the start, and the threshold is where Theta(T) = pi/2
    u = np.array([-1e-3, -4e-3, -1e-2])

    def at_horizon(r, u):
        k = math.sqrt(1.0 - r * r)
        return THETA0 * (math.cosh(10.0 * k) - 100.0 * r * u / k * math.sinh(10.0 * k)) - 0.5 * math.pi

    expected = [optimize.brentq(at_horizon, 0.3, 0.999999, args=(x,), xtol=1e-14) for x in u]
    got = _synthetic(u)
    assert np.allclose(got, expected, rtol=1e-6), f"predicted {got}, closed form {expected}"
    assert np.all(np.diff(got) > 0), "a faster start outwards needs a larger amplitude to stand"


@pytest.fixture(scope="module")
def measured():
    return tp.thresholds(**MEASURED, progress=False)


def test_the_prediction_follows_the_measured_members(measured):
    # the averaged equation with each member's own start: its thresholds rank the members as the
    # kernels do, and lie within 2 % of them for most members (A_c,r alone ranks them far worse)
    predicted = tp.predict_thresholds(measured)
    a, p = measured.A_star.values, predicted.A_star.values
    both = np.isfinite(a) & np.isfinite(p)
    assert both.sum() >= 95, f"only {both.sum()} of 100 members inside the bracket in both"
    rho = stats.spearmanr(a[both], p[both])[0]
    rho_own = stats.spearmanr(a[both], measured.A_c_member.values[both])[0]
    error = np.abs(p[both] / a[both] - 1)
    assert rho > 0.9 and rho > rho_own + 0.2, f"Spearman {rho:.3f} (A_c,r alone {rho_own:.3f})"
    assert np.median(error) < 0.02, f"median |A*_pred / A* - 1| = {np.median(error):.4f}"
    assert float(predicted.A0) == pytest.approx(float(measured.A0), rel=0.02)
    # the predicted p(A) is read as a measured one
    amplitudes = float(measured.A_c) * np.array([0.8, 0.87, 0.95])
    p_measured = tp.p_of_amplitude(measured, amplitudes).p.values
    p_predicted = tp.p_of_amplitude(predicted, amplitudes).p.values
    assert np.all(np.abs(p_measured - p_predicted) <= 0.15), f"p(A) measured {p_measured}, predicted {p_predicted}"


def test_from_a_result_as_from_its_keywords(measured, tmp_path):
    from_result = tp.predict_thresholds(measured)
    path = tmp_path / "th.nc"
    tp.save(measured, path)
    from_file = tp.predict_thresholds(tp.load(path))
    from_keywords = tp.predict_thresholds(**MEASURED)
    for other in (from_file, from_keywords):
        assert np.array_equal(other.A_star.values, from_result.A_star.values, equal_nan=True)
    assert from_result.attrs["config_fingerprint"] == measured.attrs["config_fingerprint"]
    assert "predicted_by" in from_result.attrs and "verified" not in from_result


def test_what_it_refuses(measured):
    scan = tp.scan(omega_min=300.0, omega_max=600.0, n_sines=10, n_runs=4, n_steps=100, progress=False)
    with pytest.raises(TypeError, match="tp.thresholds result"):
        tp.predict_thresholds(scan)
    with pytest.raises(TypeError, match="give no other argument"):
        tp.predict_thresholds(measured, rtol=1e-4)
    tampered = measured.copy()
    tampered.attrs = dict(measured.attrs, seed_entropy="12")
    with pytest.raises(ValueError, match="config_fingerprint"):
        tp.predict_thresholds(tampered)
    with pytest.raises(TypeError, match="omega_minn"):
        tp.predict_thresholds(omega_minn=300.0, omega_max=600.0, n_sines=10)
    # every member is held at once: a prediction larger than a scan's memory budget is refused before any draw
    with pytest.raises(ValueError, match="n_runs=1000000000: the prediction holds"):
        tp.predict_thresholds(omega_min=300.0, omega_max=600.0, n_sines=10, n_runs=10**9)
