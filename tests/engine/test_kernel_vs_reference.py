"""The Taichi kernels against the float64 NumPy reference, member by member.

Which members interpolate f is forced in every test (``force_interpolation``), so that what is
tested does not depend on the tuned cost constants of ``_engine._interp``.
"""


import numpy as np
import pytest
from helpers import KERNEL_PATHS, compare_with_reference, ragged_amp, random_ensemble

import taichi_pend as tp
from taichi_pend._engine import integrate, prepare_members
from taichi_pend._engine._interp import steps_per_point
from taichi_pend._engine._reference import simulate_reference

CASES = [
    (seed, model, path, n_values)
    for seed in (0, 1, 2)
    for model in ("linear", "nonlinear")
    for path in KERNEL_PATHS
    for n_values in ((20,), (1, 4, 20))
    if not (path.endswith("-mixed") and n_values == (20,))
]


@pytest.mark.parametrize("seed,model,path,n_values", CASES,
                         ids=[f"seed{s}-{m}-{p}-N{'_'.join(map(str, n))}" for s, m, p, n in CASES])
def test_kernel_equals_reference(monkeypatch, seed, model, path, n_values):
    compare_with_reference(monkeypatch, path, random_ensemble(seed, n_values=n_values), model=model)


@pytest.mark.parametrize("path", list(KERNEL_PATHS))
def test_per_term_amplitudes_equal_reference(monkeypatch, path):
    # (M, N) amplitudes a_mi, differing term by term, through every kernel; the unused
    # columns of the ragged members hold amplitudes the kernels must ignore
    ensemble = random_ensemble(5, n_values=(1, 4, 20))
    amplitude = ensemble[2]
    rng = np.random.default_rng(50)
    amp = amplitude[:, None] * rng.uniform(0.0, 2.0, (amplitude.size, 20))
    compare_with_reference(monkeypatch, path, ensemble, amp=amp)


@pytest.mark.parametrize("path", ["lanes-interp", "lanes-mixed", "lanes-summed", "member", "member-interp"])
@pytest.mark.parametrize("resync_every, n_steps", [(3, 3000), (703, 2110)],
                         ids=["segment-shorter-than-K", "resync-not-a-multiple-of-K"])
def test_segments_shorter_than_or_not_a_multiple_of_k(monkeypatch, path, resync_every, n_steps):
    # K = 5 (omega_max dt = 0.06): resync_every = 3 makes every segment shorter than one coarse
    # interval; 703 = 140 K + 3, and 2110 = 3 * 703 + 1 steps leave a last segment of one step
    ensemble = random_ensemble(6, n_values=(1, 4, 20))
    assert steps_per_point([ensemble[0].max() * 1e-4], 1e-10)[0] == 5, "the case needs K = 5"
    compare_with_reference(monkeypatch, path, ensemble, n_steps=n_steps, resync_every=resync_every)


def test_thread_count_does_not_matter():
    omega, phi, amp, w0, n_sines = random_ensemble(11, M=64, n_values=(2, 40))
    kw = dict(n_sines=n_sines, n_steps=2000, theta0=0.3, resync_every=500)
    try:
        tp.init("cpu", threads=1)
        one = tp.simulate(omega, phi, amp, w0, **kw)
        tp.init("cpu", threads=2)
        two = tp.simulate(omega, phi, amp, w0, **kw)
    finally:
        tp.init("cpu")
    np.testing.assert_array_equal(one, two)


@pytest.mark.parametrize("theta0, dtheta0", [(1.2, 0.0), (1.55, 0.0), (1.2, 3000.0)])
def test_nonlinear_lanes_near_and_beyond_the_fall(theta0, dtheta0):
    # The nonlinear lanes kernel near the fall: starting close to pi/2, and spinning so fast
    # (3000 rad/s, 0.3 rad per step) that RK4's stages overshoot pi/2 by far, both match the
    # reference.
    omega, phi, amp, w0, n_sines = random_ensemble(7, M=40)
    numerics = tp.Numerics(n_steps=1500, model="nonlinear", theta0=theta0, dtheta0=dtheta0, resync_every=500)
    res = integrate(prepare_members(omega, phi, amp, w0, n_sines), numerics, layout="lanes")
    fallen, theta, _ = simulate_reference(omega, phi, ragged_amp(amp, n_sines, omega.shape[1]), w0, numerics,
                                          n_sines=n_sines)
    np.testing.assert_array_equal(res.tau, np.where(fallen > 0, fallen, 1500))
    np.testing.assert_allclose(res.theta, theta, rtol=1e-9, atol=1e-12)
    if dtheta0:
        assert np.all(res.tau <= 3) and np.all(np.abs(res.theta) > 1.75), "the fast case must overshoot"
