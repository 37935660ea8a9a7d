"""The finite-horizon theory (``taichi_pend._theory``): the horizon factor against the averaged
equation integrated with SciPy, where no threshold exists, and bad input; a member's slow start
and whether its slow part stands to the horizon, against the same integration."""

import math

import numpy as np
import pytest
from helpers import averaged_fall_time
from hypothesis import given, settings
from hypothesis import strategies as st

import taichi_pend as tp
from taichi_pend import _theory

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


# --- the averaged slow part of one member: its start and whether it stands to the horizon ---

@pytest.mark.parametrize("model", ["linear", "nonlinear"])
@settings(max_examples=25, deadline=None)
@given(r=st.floats(0.0, 2.0), theta=st.floats(-1.5, 1.5), velocity=st.floats(-3.0, 3.0),
       omega0_sq=st.floats(0.2, 5.0), horizon=st.floats(0.5, 20.0), damping=st.sampled_from([0.0, 0.3, 2.5]))
def test_averaged_stands_as_the_integrated_equation(model, r, theta, velocity, omega0_sq, horizon, damping):
    # the closed form (linear) and RK4 (nonlinear) against DOP853 at 1e-12; a case whose largest
    # |Theta| lies within 1e-5 of pi/2 may go either way
    stands = _theory.averaged_stands(r * r, theta, velocity, omega0_sq=omega0_sq, horizon=horizon,
                                     damping=damping, model=model)
    fall = averaged_fall_time(r, omega0_sq, theta, damping, model, horizon, velocity=velocity)
    near = [averaged_fall_time(r, omega0_sq, theta * (1 + q), damping, model, horizon, velocity=velocity * (1 + q))
            for q in (-1e-5, 1e-5)]
    if (near[0] == math.inf) == (near[1] == math.inf):
        assert bool(stands) == (fall == math.inf), (
            f"{model}: r={r}, start ({theta}, {velocity}), omega0^2={omega0_sq}, T={horizon}, gamma={damping}: "
            f"stands {bool(stands)}, DOP853 falls at {fall}")


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
@pytest.mark.parametrize("damping", [0.0, 0.5])
def test_averaged_stands_changes_at_the_horizon_factor(model, damping):
    # from (theta0, 0) the slow part stands above r* and falls below it
    r = tp.horizon_factor(omega0_sq=1.0, damping=damping, model=model)
    q = np.array([1 - 1e-4, 1 + 1e-4]) * r
    stands = _theory.averaged_stands(q**2, math.pi / 180, 0.0, omega0_sq=1.0, horizon=10.0, damping=damping,
                                     model=model)
    assert stands.tolist() == [False, True], f"{model}, gamma={damping}: r* = {r}, stands at r* (1 -+ 1e-4): {stands}"


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_the_slow_start_gives_back_theta0_and_its_velocity(model):
    # theta = Theta + g(Theta) A S and theta' = Theta' (1 + g'(Theta) A S) + g(Theta) A U at t = 0
    rng = np.random.default_rng(3)
    amplitude, s, u = rng.uniform(50, 200, 40), rng.normal(0, 2e-5, 40), rng.normal(0, 1e-2, 40)
    theta0, dtheta0 = rng.uniform(0.01, 1.0, 40), rng.normal(0, 0.5, 40)
    theta, velocity = _theory.slow_start(theta0, dtheta0, amplitude, s, u, model)
    g, dg = (theta, 1.0) if model == "linear" else (np.sin(theta), np.cos(theta))
    assert np.allclose(theta + g * amplitude * s, theta0, rtol=0, atol=1e-15)
    assert np.allclose(velocity * (1 + dg * amplitude * s) + g * amplitude * u, dtheta0, rtol=0, atol=1e-14)
