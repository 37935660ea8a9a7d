"""The member layout (one thread per member, the GPU's default) on the CPU arch, member by
member against the float64 NumPy reference: both models, ragged N, f summed and interpolated,
resync periods that divide neither the launches nor K, float32 in bands; the standing members
re-packed between launches without changing a result; the sines resynchronised in the kernel
(a launch spans many segments); bad input refused before any kernel.

Which members interpolate f is forced (``force_interpolation``), so what is tested does not
depend on the tuned cost constants of ``_engine._interp``.
"""

import numpy as np
import pytest
from helpers import force_interpolation, no_kernel, random_ensemble, record_member_launches
from member_checks import (
    assert_equal_to_reference,
    check_float32_bands,
    check_per_term_amplitudes,
    check_repacking,
    check_resync_periods,
    run_both,
)

import taichi_pend as tp
from taichi_pend._engine import _runtime, integrate, prepare_members
from taichi_pend._engine._lanes import _run as lanes_run
from taichi_pend._engine._member import _run as member_run
from taichi_pend._engine._policy import current as current_policy
from taichi_pend._engine._policy import using as using_policy
from taichi_pend._engine._tifuncs import HALF_PI, fall_threshold, propagator

CASES = [(seed, model, scheme, n_values)
         for seed in (0, 1)
         for model in ("linear", "nonlinear")
         for scheme in ("summed", "interpolated", "mixed")
         for n_values in ((20,), (1, 4, 20))
         if not (scheme == "mixed" and n_values == (20,))]


@pytest.mark.parametrize("seed,model,scheme,n_values", CASES,
                         ids=[f"seed{s}-{m}-{sc}-N{'_'.join(map(str, n))}" for s, m, sc, n in CASES])
def test_member_layout_equals_reference(monkeypatch, seed, model, scheme, n_values):
    res, fallen, theta, numerics, k = run_both(monkeypatch, random_ensemble(seed, n_values=n_values), scheme,
                                               model=model)
    if scheme != "summed":
        assert np.any(k == 5), f"the case needs K = 5 somewhere, K {np.unique(k)}"
    assert_equal_to_reference(f"{model} {scheme}", res, fallen, theta, numerics.n_steps)


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_per_term_amplitudes_equal_reference(monkeypatch, model):
    check_per_term_amplitudes(monkeypatch, model)

@pytest.mark.parametrize("scheme", ["interpolated", "mixed", "summed"])
@pytest.mark.parametrize("resync_every, n_steps", [(3, 3000), (703, 2110), (1, 400), (2**40, 2000)],
                         ids=["segment-shorter-than-K", "resync-not-a-multiple-of-K", "resync-every-step",
                              "period-beyond-32-bits"])
def test_resync_periods_that_divide_nothing(monkeypatch, scheme, resync_every, n_steps):
    check_resync_periods(monkeypatch, scheme, resync_every, n_steps)

@pytest.mark.parametrize("method", ["recurrence", "direct"])
def test_standing_members_are_repacked_between_launches(monkeypatch, method):
    check_repacking(monkeypatch, method)

@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_results_do_not_depend_on_the_launches(monkeypatch, model):
    # one launch (no repacking), 16, and one launch per segment: bit for bit the same
    force_interpolation(monkeypatch, lambda n: n == 20)
    omega, phi, amp, w0, n_sines = random_ensemble(4, M=64, n_values=(1, 4, 20))
    members = prepare_members(omega, phi, amp, w0, n_sines)
    numerics = tp.Numerics(n_steps=3000, resync_every=70, theta0=0.3, model=model)
    out, counts = {}, {}
    launches = record_member_launches(monkeypatch)
    for wanted in (1, 16, 10**6):
        launches.clear()
        with using_policy(member_launches=wanted):
            out[wanted] = integrate(members, numerics, layout="member")
        counts[wanted] = len(launches)
    assert counts[1] == 1 and 2 < counts[16] <= 16 and counts[10**6] > counts[16], f"launches {counts}"
    assert 0.2 < out[1].fell.mean() < 0.95
    for wanted in (16, 10**6):
        np.testing.assert_array_equal(out[wanted].tau, out[1].tau, err_msg=f"{wanted} launches")
        np.testing.assert_array_equal(out[wanted].theta, out[1].theta, err_msg=f"{wanted} launches")
        np.testing.assert_array_equal(out[wanted].dtheta, out[1].dtheta, err_msg=f"{wanted} launches")


def test_a_long_float32_run_launches_few_kernels_and_uploads_no_sines(monkeypatch):
    # 1e5 float32 steps resynchronise 2000 times (every 50 steps): in the kernel, so the host
    # makes at most member_launches launch rounds and computes no sines (not 2000 launches,
    # each after NumPy sines of every term and an upload)
    force_interpolation(monkeypatch, False)
    rng = np.random.default_rng(8)
    M, N = 8, 3
    omega = rng.uniform(100.0, 300.0, (M, N))
    members = prepare_members(omega, rng.uniform(-np.pi, np.pi, (M, N)), 1.0, np.ones(M))
    numerics = tp.Numerics(precision="float32")
    assert numerics.n_steps == 100_000 and numerics.resync_every == 50
    launches = record_member_launches(monkeypatch)
    real_sin = np.sin
    calls = []

    def counting_sin(*args, **kwargs):
        calls.append(1)
        return real_sin(*args, **kwargs)

    monkeypatch.setattr(np, "sin", counting_sin)
    res = integrate(members, numerics, layout="member")
    assert len(launches) <= current_policy().member_launches, f"{len(launches)} launches for 2000 resync segments"
    assert not calls, f"the host computed sines {len(calls)} times"
    launches_span = 10 * numerics.resync_every * current_policy().member_launches
    assert res.tau.min() > launches_span, "the run must span the launches"


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
@pytest.mark.parametrize("scheme", ["summed", "interpolated"])
def test_float32_agrees_with_the_reference_in_bands(monkeypatch, model, scheme):
    check_float32_bands(monkeypatch, model, scheme)

def test_member_layout_equals_the_lanes_layout(monkeypatch):
    # the same algorithm in both layouts, f interpolated for the N = 20 members: the same tau
    force_interpolation(monkeypatch, lambda n: n == 20)
    omega, phi, amp, w0, n_sines = random_ensemble(9, M=64, n_values=(1, 4, 20))
    members = prepare_members(omega, phi, amp, w0, n_sines)
    numerics = tp.Numerics(n_steps=3000, resync_every=700, theta0=0.3, model="nonlinear")
    member = integrate(members, numerics, layout="member")
    lanes = integrate(members, numerics, layout="lanes")
    np.testing.assert_array_equal(member.tau, lanes.tau)
    np.testing.assert_allclose(member.theta, lanes.theta, rtol=1e-9, atol=1e-12)


def test_the_float32_fall_bound_is_the_float64_test():
    # |theta| > fall_threshold(f32) in float32 is |theta| > pi/2 in float64, for every float32
    # near pi/2 (the pre-test of the fall may then stay in float32)
    ti = _runtime.taichi()
    centre = np.float32(HALF_PI)
    near = centre + np.arange(-50, 51, dtype=np.float32) * np.spacing(centre)
    bound = np.float32(fall_threshold(ti.f32))
    assert float(bound) == fall_threshold(ti.f32), "the bound must be a float32"
    np.testing.assert_array_equal(np.abs(near) > bound, np.abs(near.astype(np.float64)) > HALF_PI)
    assert fall_threshold(ti.f64) == HALF_PI


@pytest.mark.parametrize("real", ["f32", None], ids=["f32", "from-the-arguments"])
def test_float32_propagator_computes_in_float32(real):
    # with default_fp = f64 a Python literal made float32 arithmetic float64: the linear RK4
    # propagator of float32 inputs, written to a float64 array unrounded, then held values no
    # float32 can (it failed so before the literals were cast to the real type)
    ti = _runtime.taichi()
    tp.init("cpu")
    prop = propagator(getattr(ti, real) if real else None)

    @ti.kernel
    def entries(x: ti.types.ndarray(dtype=ti.f32, ndim=2), out: ti.types.ndarray(dtype=ti.f64, ndim=2)):
        for i in range(x.shape[0]):
            p11, p12, p21, p22 = prop(x[i, 0], x[i, 1], x[i, 2], x[i, 3], x[i, 4])
            out[i, 0] = p11
            out[i, 1] = p12
            out[i, 2] = p21
            out[i, 3] = p22

    rng = np.random.default_rng(3)
    x = np.column_stack([rng.uniform(-300, 300, (64, 4)), rng.uniform(1e-4, 1e-2, 64)]).astype(np.float32)
    out = np.zeros((64, 4))
    entries(x, out)
    np.testing.assert_array_equal(out, out.astype(np.float32).astype(np.float64),
                                  err_msg="float32 propagator entries that are no float32")


@pytest.mark.parametrize("call, match", [
    (lambda m: integrate(m, tp.Numerics(n_steps=50), n_values=(20,), layout="member"), r"n_sines.*\[4\].*n_values"),
    (lambda m: integrate(m, tp.Numerics(n_steps=50), layout="members"), r"layout='members'"),
], ids=["n-not-compiled", "bad-layout"])
def test_bad_input_is_refused_before_any_kernel(monkeypatch, call, match):
    monkeypatch.setattr(member_run, "get_advance_kernel", no_kernel)
    monkeypatch.setattr(lanes_run, "get_lanes_kernel", no_kernel)
    omega, phi, amp, w0, _ = random_ensemble(2, M=8, n_values=(20,))
    members = prepare_members(omega, phi, amp, w0, np.array([4, 4, 4, 4, 20, 20, 20, 20]))
    with pytest.raises(ValueError, match=match):
        call(members)


@pytest.mark.slow
@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_member_layout_equals_reference_at_n_100(monkeypatch, model):
    # Fig. 1's N with f interpolated (K = 5) and summed members in one launch, ragged
    ensemble = random_ensemble(12, M=96, n_values=(10, 100))
    res, fallen, theta, numerics, _ = run_both(monkeypatch, ensemble, "N100", model=model, n_steps=5000,
                                               resync_every=1300)
    assert_equal_to_reference(f"{model} N=100", res, fallen, theta, numerics.n_steps)


@pytest.mark.slow
def test_gpu_check_dry_run_on_the_cpu(capsys):
    # tools/gpu_check.py on the CPU arch at its quick size: every check passes and the table
    # names each layout
    from helpers import load_script

    gpu_check = load_script("gpu_check")
    try:
        status = gpu_check.main(["--arch", "cpu", "--quick", "--models", "linear"])
    finally:
        tp.init("cpu")
    out = capsys.readouterr().out
    assert status == 0, out
    assert "member float64   linear    PASS" in out and "lanes  float32   linear    PASS" in out, out
    assert "QUICK: not the Fig. 1 panel" in out
