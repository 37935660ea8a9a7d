"""Bad input gets a ValueError that names the parameter, before any kernel runs."""

import numpy as np
import pytest
from helpers import forbid_kernels

import taichi_pend as tp


@pytest.fixture(autouse=True)
def no_kernels(monkeypatch):
    forbid_kernels(monkeypatch)


OK = dict(omega_min=100, omega_max=400, n_sines=4, n_runs=4, n_steps=100, seed=0)
SCAN_CASES = [
    (dict(omega_min=400, omega_max=400), "omega_min=400 >= omega_max=400"),
    (dict(omega_min=[100, 500], omega_max=[400, 600]), "omega_min=500 >= omega_max=400"),
    (dict(omega_min=0), "omega_min must be > 0"),
    (dict(omega_min=-5), "omega_min must be > 0"),
    (dict(n_sines=0), "n_sines must be >= 1"),
    (dict(n_sines=2.5), "n_sines.*integer"),
    (dict(n_sines=[10.0, 20.0]), "n_sines.*integer"),
    (dict(dt=0), "dt=0.0 must be > 0"),
    (dict(dt=-1e-4), "dt=-0.0001 must be > 0"),
    (dict(n_steps=0), "n_steps=0 must be an integer >= 1"),
    (dict(n_steps=10.5), "n_steps=10.5 must be an integer"),
    (dict(n_runs=0), "n_runs=0 must be an integer >= 1"),
    (dict(omega_max=float("nan")), "omega_max contains NaN"),
    (dict(length=float("inf")), "length contains NaN or inf"),
    (dict(amplitude=float("nan")), "amplitude contains NaN"),
    (dict(g=float("nan")), "g=nan must be finite"),
    (dict(model="quadratic"), "model='quadratic' is not supported"),
    (dict(problem="planet"), "problem='planet' is not supported"),
    (dict(method="fft"), "method='fft' is not supported"),
    (dict(precision="float16"), "precision='float16' is not supported"),
    (dict(dt=1e-3), r"dt=0.001 s is too coarse for omega_max=400.*use dt <= 0.0005"),
    (dict(amplitude=1e9), "too coarse for omega0^2 + sum|a_i|"),
    (dict(amplitude=-1.0), "amplitude A=-1 is negative"),
    (dict(epsilon=1e6), "epsilon <= amplitude_ratio"),
    (dict(amplitude=5.0, epsilon=2.0), "apply only with amplitude='critical'"),
    (dict(amplitude="huge"), "amplitude='huge'"),
    (dict(omega_min=[100, 100]), "repeated values"),
    (dict(omega_min=[[100]]), "1-D sequence"),
    (dict(omega_min=[]), "empty sequence"),
    (dict(seed=-1), "seed=-1 must be"),
    (dict(theta0=2.0), "theta0=2.0 already has cos"),
    (dict(problem="cosmological", length=[1.0, 2.0]), "length must be a single number"),
]


@pytest.mark.parametrize("bad,message", SCAN_CASES, ids=[m[:40] for _, m in SCAN_CASES])
def test_scan_rejects(bad, message):
    with pytest.raises(ValueError, match=message):
        tp.scan(**{**OK, **bad})


def _members(M=3, N=2):
    rng = np.random.default_rng(0)
    return rng.uniform(100, 200, (M, N)), rng.uniform(-3, 3, (M, N))


SIM_CASES = [
    (lambda om, ph: (om[0], ph, 1.0, 1.0, {}), "omega must have 2 dimension"),
    (lambda om, ph: (om, ph[:, :1], 1.0, 1.0, {}), "phi has shape"),
    (lambda om, ph: (om, ph, np.ones(5), 1.0, {}), "amplitude has shape"),
    (lambda om, ph: (om, ph, 1.0, np.ones(4), {}), "omega0_sq has shape"),
    (lambda om, ph: (np.where(om > 150, np.nan, om), ph, 1.0, 1.0, {}), "omega contains NaN"),
    (lambda om, ph: (-om, ph, 1.0, 1.0, {}), "omega must be > 0"),
    (lambda om, ph: (om, ph, 1.0, 1.0, dict(n_sines=np.array([1, 2, 3]))), r"n_sines must lie in \[1, 2\]"),
    (lambda om, ph: (om, ph, 1.0, 1.0, dict(n_sines=np.array([1.0, 2.0, 1.0]))), "n_sines must be an integer array"),
    (lambda om, ph: (om, ph, 1.0, 1.0, dict(dt=0.01)), "too coarse for omega_max"),
    (lambda om, ph: (om, ph, 1.0, 1.0, dict(resync_every=0)), "resync_every=0"),
    (lambda om, ph: (om, ph, "a", 1.0, {}), "amplitude must be numeric"),
]


@pytest.mark.parametrize("build,message", SIM_CASES, ids=[m[:40] for _, m in SIM_CASES])
def test_simulate_rejects(build, message):
    om, ph = _members()
    omega, phi, amp, w0, kw = build(om, ph)
    with pytest.raises(ValueError, match=message):
        tp.simulate(omega, phi, amp, w0, n_steps=10, **kw)


def test_init_rejects_unknown_arch():
    with pytest.raises(ValueError, match="arch='tpu' is not supported"):
        tp.init("tpu")


def test_critical_amplitude_formula_and_broadcast():
    a = tp.critical_amplitude(omega_min=np.array([100, 300]), omega_max=600, n_sines=[10, 40], length=9.8)
    np.testing.assert_allclose(a, np.sqrt(2 * 9.8 * 600 * np.array([100, 300]) / (np.array([10, 40]) * 9.8)))
    with pytest.raises(ValueError, match="omega_min < omega_max"):
        tp.critical_amplitude(omega_min=600, omega_max=100, n_sines=1)


def test_step_counts_beyond_the_32_bit_counters_are_refused():
    # the kernels count steps in 32 bits: n_steps = 2**31 + 1000 would wrap around and give
    # standing members tau = -2147482648
    om, ph = _members()
    with pytest.raises(ValueError, match=r"n_steps=2147484648 is more than the kernels' 32-bit step counters"):
        tp.simulate(om, ph, 1.0, 1.0, n_steps=2**31 + 1000)
    with pytest.raises(ValueError, match="32-bit step counters"):
        tp.scan(**{**OK, "n_steps": 2**30})
    tp.Numerics(n_steps=2**30 - 1)  # the largest accepted


def test_an_initial_velocity_that_could_jump_over_the_fall_window_is_refused():
    om, ph = _members()
    with pytest.raises(ValueError, match=r"dtheta0=100000 rad/s moves theta by 10 rad .* fall window"):
        tp.simulate(om, ph, 1.0, 1.0, n_steps=10, dtheta0=1e5)
    with pytest.raises(ValueError, match=r"\|dtheta0\| <= 7854 rad/s"):
        tp.Numerics(dtheta0=-8000.0)
    tp.Numerics(dtheta0=7800.0)


def test_unknown_keywords_name_the_closest_parameter():
    with pytest.raises(TypeError, match="scan\\(\\) got an unexpected keyword argument 'n_run'; did you mean 'n_runs'"):
        tp.scan(**OK, n_run=3)
    om, ph = _members()
    with pytest.raises(TypeError, match="simulate\\(\\) got an unexpected keyword argument 'tau_max'"):
        tp.simulate(om, ph, 1.0, 1.0, tau_max=10)


def test_run_options_are_checked_before_any_kernel():
    for bad, message in ((dict(max_memory=0), "max_memory=0 must be an integer >= 1"),
                         (dict(chunk_members=-1), "chunk_members=-1"),
                         (dict(progress="loud"), "progress='loud'"),
                         (dict(shard="2/2"), "0 <= i < n"),
                         (dict(executor=object()), "has no submit"),
                         (dict(keep_tau="yes"), "keep_tau='yes' must be True or False")):
        with pytest.raises(ValueError, match=message):
            tp.scan(**{**OK, **bad})
