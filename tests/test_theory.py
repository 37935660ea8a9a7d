"""The finite-horizon theory (``taichi_pend._theory``): the horizon factor against the averaged
equation integrated with SciPy, where no threshold exists, and bad input."""

import math

import numpy as np
import pytest
from helpers import averaged_fall_time

import taichi_pend as tp


CASES = [(1.0, 10.0, math.pi / 180), (4.0, 3.0, 0.05), (0.5, 25.0, 0.3)]


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
@pytest.mark.parametrize("damping", [0.0, 0.4])
@pytest.mark.parametrize("omega0_sq, horizon, theta0", CASES)
def test_at_the_horizon_factor_the_slow_part_reaches_pi_2_at_the_horizon(model, damping, omega0_sq, horizon,
                                                                            theta0):
    r = tp.horizon_factor(omega0_sq=omega0_sq, horizon=horizon, theta0=theta0, damping=damping, model=model)
    assert 0.0 < r < 1.0 / math.sqrt(math.cos(theta0)), f"r* = {r}"
    at = averaged_fall_time(r, omega0_sq, theta0, damping, model, 2 * horizon)
    assert at == pytest.approx(horizon, rel=1e-6), f"{model}, gamma={damping}: falls at {at} s, horizon {horizon} s"
    # a little below r* the member falls before the horizon, a little above it stands past it
    assert averaged_fall_time(r * (1 - 1e-3), omega0_sq, theta0, damping, model, 2 * horizon) < horizon
    assert averaged_fall_time(r * (1 + 1e-3), omega0_sq, theta0, damping, model, 2 * horizon) > horizon


def test_friction_lowers_the_factor_continuously():
    for model in ("linear", "nonlinear"):
        without = tp.horizon_factor(omega0_sq=1.0, model=model)
        assert tp.horizon_factor(omega0_sq=1.0, damping=1e-9, model=model) == pytest.approx(without, rel=1e-7)
        more = tp.horizon_factor(omega0_sq=1.0, damping=[0.1, 0.5, 1.0], model=model)
        assert np.all(np.diff(np.r_[without, more]) < 0), f"{model}: {without}, {more}"


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_no_threshold_where_the_undriven_pendulum_stands_to_the_horizon(model):
    # omega0 T below acosh(pi / (2 theta0)): undriven, the pendulum needs longer than T
    cases = dict(omega0_sq=[0.2, 1.0, 1.0], horizon=[10.0, 10.0, 10.0], damping=[0.0, 0.0, 3.0])
    r = tp.horizon_factor(**cases, model=model)
    for k, (w, t, d) in enumerate(zip(*cases.values(), strict=True)):
        stands = averaged_fall_time(0.0, w, math.pi / 180, d, model, t) == math.inf
        assert np.isnan(r[k]) == stands, f"case {k}: r* = {r[k]}, undriven stands to T: {stands}"
    assert np.isnan(r[0]) and np.isnan(r[2]) and np.isfinite(r[1])


def test_the_factor_broadcasts_over_its_inputs():
    r = tp.horizon_factor(omega0_sq=np.array([[1.0], [4.0]]), horizon=[10.0, 20.0, 40.0])
    assert r.shape == (2, 3) and np.all(np.diff(r, axis=1) > 0), r
    assert isinstance(tp.horizon_factor(omega0_sq=1.0), float)


@pytest.mark.parametrize("kw, match", [
    (dict(omega0_sq=0.0), "omega0_sq > 0"), (dict(omega0_sq=-1.0), "omega0_sq > 0"),
    (dict(omega0_sq=1.0, horizon=0.0), "horizon > 0"), (dict(omega0_sq=1.0, theta0=2.0), "theta0 < pi/2"),
    (dict(omega0_sq=1.0, theta0=0.0), "0 < theta0"), (dict(omega0_sq=1.0, damping=-0.1), "damping must be >= 0"),
    (dict(omega0_sq=1.0, model="sine"), "model"), (dict(omega0_sq=float("nan")), "omega0_sq"),
])
def test_bad_input_is_refused_by_name(kw, match):
    with pytest.raises(ValueError, match=match):
        tp.horizon_factor(**kw)


def test_extreme_inputs_answer_at_once_and_within_range():
    # friction near the float64 maximum once overflowed, and a horizon so long that
    # any growth reaches pi/2 left the root search without a bracket
    assert np.isnan(tp.horizon_factor(omega0_sq=1.0, theta0=0.02, damping=9e307))
    assert tp.horizon_factor(omega0_sq=1e300, damping=1.0) == 1.0
    assert tp.horizon_factor(omega0_sq=1.0, damping=1e-300, horizon=1e300) == 1.0
    with pytest.raises(ValueError, match="nonlinear model with friction needs omega0 horizon"):
        tp.horizon_factor(omega0_sq=1.0, damping=0.5, horizon=1e5, model="nonlinear")
