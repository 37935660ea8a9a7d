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
from helpers import band, force_interpolation, no_kernel, ragged_amp, random_ensemble, record_member_launches

import taichi_pend as tp
from taichi_pend._engine import _runtime, integrate, prepare_members
from taichi_pend._engine._lanes import _run as lanes_run
from taichi_pend._engine._member import _run as member_run
from taichi_pend._engine._interp import K_MAX, member_steps
from taichi_pend._engine._policy import current as current_policy, using as using_policy
from taichi_pend._engine._reference import simulate_reference
from taichi_pend._engine._tifuncs import HALF_PI, fall_threshold, propagator

SCHEMES = {"summed": False, "interpolated": True, "mixed": lambda n: n == 20, "N100": lambda n: n == 100}


def run_both(monkeypatch, ensemble, scheme, *, amp=None, **numerics):
    """(member-layout result, reference (fallen, theta), numerics, K) for ``ensemble``."""
    omega, phi, amplitude, w0, n_sines = ensemble
    use = SCHEMES[scheme]
    force_interpolation(monkeypatch, use)
    numerics = tp.Numerics(**{"n_steps": 3000, "resync_every": 700, "theta0": 0.3, **numerics})
    members = prepare_members(omega, phi, amplitude if amp is None else amp, w0, n_sines)
    k = member_steps(omega, n_sines, numerics)
    wanted = np.asarray(use(n_sines) if callable(use) else np.full(len(n_sines), use))
    assert np.all((k > 0) == wanted), f"{scheme}: interpolation not forced, K {np.unique(k)}"
    res = integrate(members, numerics, layout="member")
    ref_amp = amplitude if amp is None else ragged_amp(np.ones_like(amplitude), n_sines, omega.shape[1]) * amp
    fallen, theta, _ = simulate_reference(omega, phi, ref_amp, w0, numerics.replace(precision="float64"),
                                          n_sines=n_sines)
    return res, fallen, theta, numerics, k


def assert_equal_to_reference(label, res, fallen, theta, n_steps, expect_fall=(0.15, 0.95)):
    ref_tau = np.where(fallen > 0, fallen, n_steps)
    lo, hi = expect_fall
    assert lo < res.fell.mean() < hi, f"{label}: fell fraction {res.fell.mean()} is uninformative"
    bad = np.flatnonzero(res.tau != ref_tau)
    assert bad.size == 0, (f"{label}: {bad.size} members differ, e.g. m={bad[:3]} kernel tau={res.tau[bad[:3]]} "
                           f"reference {ref_tau[bad[:3]]}")
    np.testing.assert_array_equal(res.fell, fallen > 0)
    np.testing.assert_allclose(res.theta, theta, rtol=1e-9, atol=1e-12, err_msg=f"{label}: final angles differ")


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
    # (M, N) amplitudes differing term by term, ragged N (the unused columns hold amplitudes the
    # kernel must ignore), interpolated and summed members in one launch
    ensemble = random_ensemble(5, n_values=(1, 4, 20))
    rng = np.random.default_rng(50)
    amp = ensemble[2][:, None] * rng.uniform(0.0, 2.0, (ensemble[2].size, 20))
    res, fallen, theta, numerics, _ = run_both(monkeypatch, ensemble, "mixed", amp=amp, model=model)
    assert_equal_to_reference(f"{model} per-term", res, fallen, theta, numerics.n_steps)


@pytest.mark.parametrize("scheme", ["interpolated", "mixed", "summed"])
@pytest.mark.parametrize("resync_every, n_steps", [(3, 3000), (703, 2110), (1, 400), (2**40, 2000)],
                         ids=["segment-shorter-than-K", "resync-not-a-multiple-of-K", "resync-every-step",
                              "period-beyond-32-bits"])
def test_resync_periods_that_divide_nothing(monkeypatch, scheme, resync_every, n_steps):
    # K = 5: resync_every = 3 makes every segment shorter than one coarse interval; 703 =
    # 140 K + 3, and 2110 = 3 * 703 + 1 steps leave a last segment of one step; with 16 launches
    # a launch holds many segments, and the last launch is shorter than the others; 2^40 steps
    # do not fit the kernel's 32-bit step counts (one segment)
    ensemble = random_ensemble(6, n_values=(1, 4, 20))
    expect = (0.15, 0.95) if n_steps > 1000 else (0.02, 0.95)
    res, fallen, theta, numerics, _ = run_both(monkeypatch, ensemble, scheme, n_steps=n_steps,
                                               resync_every=resync_every, theta0=1.3 if n_steps < 1000 else 0.3)
    assert_equal_to_reference(f"R={resync_every}", res, fallen, theta, n_steps, expect_fall=expect)


@pytest.mark.parametrize("method", ["recurrence", "direct"])
def test_standing_members_are_repacked_between_launches(monkeypatch, method):
    # each launch hands the kernel exactly the members still standing, sorted by (N, K) (one
    # body per warp), and the launches cover the horizon in whole resync segments
    force_interpolation(monkeypatch, lambda n: n == 20)
    omega, phi, amp, w0, n_sines = random_ensemble(3, M=64, n_values=(1, 4, 20))
    numerics = tp.Numerics(n_steps=3000, resync_every=70, theta0=0.3, method=method)
    members = prepare_members(omega, phi, amp, w0, n_sines)
    calls = []
    launches = record_member_launches(monkeypatch, calls)
    res = integrate(members, numerics, layout="member")
    assert 0.3 < res.fell.mean() < 0.95, f"uninformative: fell {res.fell.mean()}"
    k = member_steps(omega, n_sines, numerics)
    key = n_sines.astype(np.int64) * (K_MAX + 1) + k
    assert 2 < len(launches) <= current_policy().member_launches
    if method == "recurrence":  # each kernel: the members of its N and scheme, only those, in one
        schemes = set()         # launch per round
        per_round = {}
        for (spec, rows), k_start in calls:
            group = (spec.n_sines[0], bool(spec.points))
            assert group not in per_round.setdefault(k_start, set()), f"{group} launched twice at {k_start}"
            per_round[k_start].add(group)
            assert spec.n_sines == (n_sines[rows[0]],) and np.all(n_sines[rows] == spec.n_sines[0]), spec
            assert np.all((k[rows] > 0) == bool(spec.points)), f"{spec}: members of the other scheme"
            schemes.add(group)
        assert schemes == {(1, False), (4, False), (20, True)}, schemes
    next_start = 0
    for n_rows, rows, k_start, n_run in launches:
        standing = np.flatnonzero((res.tau > k_start) | ~res.fell)  # those that had not fallen by k_start
        assert n_rows == standing.size
        np.testing.assert_array_equal(np.sort(rows), standing, err_msg=f"launch at step {k_start}")
        assert np.all(np.diff(key[rows]) >= 0), f"launch at step {k_start}: rows not sorted by (N, K)"
        assert k_start == next_start and k_start % numerics.resync_every == 0, f"launch at step {k_start}"
        next_start = k_start + n_run
    assert launches[-1][0] < launches[0][0], "no member fell: the repacking was not exercised"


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
    assert res.tau.min() > 10 * numerics.resync_every * current_policy().member_launches, "the run must span the launches"


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
@pytest.mark.parametrize("scheme", ["summed", "interpolated"])
def test_float32_agrees_with_the_reference_in_bands(monkeypatch, model, scheme):
    # float32 state, phases formed in float64, resync every 50 steps: the survival probability
    # within a 4-sigma band of the float64 reference's and most members share its fate
    force_interpolation(monkeypatch, SCHEMES[scheme])
    rng = np.random.default_rng(21)
    M, N = 300, 30
    omega = rng.uniform(100.0, 400.0, (M, N))
    phi = rng.uniform(-np.pi, np.pi, (M, N))
    a_c = np.sqrt(2 * 200.0 * 100.0 * 400.0 / N)
    numerics = tp.Numerics(precision="float32", n_steps=3000, theta0=0.3, model=model)
    k = member_steps(omega, np.full(M, N), numerics)
    assert np.all((k > 0) == SCHEMES[scheme]), f"unexpected K {np.unique(k)}"
    res = integrate(prepare_members(omega, phi, a_c, np.full(M, 200.0)), numerics, layout="member")
    fallen, _, _ = simulate_reference(omega, phi, a_c, np.full(M, 200.0), numerics.replace(precision="float64"))
    p64, p32 = 1 - (fallen > 0).mean(), 1 - res.fell.mean()
    assert 0.1 < p64 < 0.9, f"uninformative case p={p64}"
    tol = band(p64, p32, M, M)
    assert abs(p32 - p64) <= tol, f"float32 p={p32:.3f} vs float64 p={p64:.3f}, band +-{tol:.3f}"
    same = np.mean(res.fell == (fallen > 0))
    assert same >= 0.95, f"only {same:.3f} of members have the same fate in float32"
    both = res.fell & (fallen > 0)
    close = np.mean(np.abs(res.tau[both] - fallen[both]) <= 0.01 * fallen[both])
    assert close >= 0.9, f"only {close:.3f} of the fallen members fall within 1 % of the reference's step"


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
