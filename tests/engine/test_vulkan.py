"""The kernels on a Vulkan device, against the float64 reference and the CPU: the GPU layout (one
thread per member) as a GPU user runs it, since CUDA runs the same kernel code.

In CI the device is Mesa's lavapipe, a software Vulkan device on the CPU (``.ci/run`` installs
it), so these tests check Taichi's SPIR-V code generation, its device buffers and launches, and
the package's own float64 sine, on every commit.  Marked ``vulkan``; without a Vulkan device
they skip, saying why, unless ``TAICHI_PEND_REQUIRE_VULKAN`` is set (CI sets it), when they
fail.  Sizes are small: lavapipe runs float64 at a few million member-steps a
second.
"""

import os

import numpy as np
import pytest
from helpers import KERNEL_PATHS, band, compare_with_reference, no_kernel, random_ensemble, record_member_launches
from exponent_checks import check_exponents_against_reference
from member_checks import check_float32_bands, check_per_term_amplitudes, check_repacking, check_resync_periods

import taichi_pend as tp
from taichi_pend._engine import _layout, _runtime, integrate, prepare_members
from taichi_pend._engine._member import _run as member_run

pytestmark = pytest.mark.vulkan


@pytest.fixture(scope="module")
def vulkan():
    """Taichi on the Vulkan device for the module's tests, the CPU again after them."""
    try:
        tp.init("vulkan")
    except RuntimeError as exc:
        tp.init("cpu")
        if os.environ.get("TAICHI_PEND_REQUIRE_VULKAN"):  # CI: a skipped Vulkan test is a failure
            pytest.fail(f"TAICHI_PEND_REQUIRE_VULKAN is set but Vulkan cannot start: {exc}")
        pytest.skip(f"no usable Vulkan device: {exc}")
    yield _runtime.runtime_info()
    tp.init("cpu")


def test_the_runtime_names_the_vulkan_device(vulkan):
    from taichi_pend._engine._devices import vulkan_device

    device = vulkan_device()
    assert vulkan["arch"] == "vulkan" and vulkan["device"] == device.name
    assert vulkan["software_device"] == device.software
    print(f"Vulkan device: {device.describe()}")


# the member layout member by member against the float64 reference (both models, ragged N,
# summed / interpolated / mixed, per-term amplitudes), and the other kernels as well.  The lanes
# layout's nonlinear kernels run in its mixed case alone: one call holds summed and interpolated
# batches, so it compiles and checks both (its interp and summed cases differ from it in the
# excitation only, which the linear cases check; each added a minute on lavapipe)
VULKAN_CASES = [(model, path) for model in ("linear", "nonlinear") for path in KERNEL_PATHS
                if not (model == "nonlinear" and path in ("lanes-interp", "lanes-summed"))]


@pytest.mark.parametrize("model, path", VULKAN_CASES, ids=[f"{p}-{m}" for m, p in VULKAN_CASES])
def test_every_kernel_equals_the_reference(vulkan, monkeypatch, model, path):
    # the lanes layout (the CPU's) resynchronises every 100 steps here: on a GPU its batches of
    # other K make every step's loops as long as the longest's, and llvmpipe ends a thread's
    # loops after 65,535 iterations (test_a_segment_beyond_the_loop_limit_is_refused...)
    resync = {"resync_every": 100} if path.startswith("lanes") else {}
    compare_with_reference(monkeypatch, path, random_ensemble(0, n_values=(1, 4, 20)), model=model, **resync)


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_per_term_amplitudes_equal_the_reference(vulkan, monkeypatch, model):
    check_per_term_amplitudes(monkeypatch, model)


@pytest.mark.parametrize("resync_every, n_steps", [(3, 3000), (703, 2110), (1, 400)],
                         ids=["segment-shorter-than-K", "resync-not-a-multiple-of-K", "resync-every-step"])
def test_resync_periods_that_divide_nothing(vulkan, monkeypatch, resync_every, n_steps):
    check_resync_periods(monkeypatch, "mixed", resync_every, n_steps)


@pytest.mark.parametrize("method", ["recurrence", "direct"])
def test_standing_members_are_repacked_between_launches(vulkan, monkeypatch, method):
    check_repacking(monkeypatch, method)


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
@pytest.mark.parametrize("scheme", ["summed", "interpolated"])
def test_float32_agrees_with_the_reference_in_bands(vulkan, monkeypatch, model, scheme):
    check_float32_bands(monkeypatch, model, scheme)


@pytest.mark.parametrize("layout, precision", [("member", "float64"), ("member", "float32"), ("lanes", "float64")])
def test_exponent_runs_equal_the_reference(vulkan, layout, precision):
    # (the lanes layout's launch is a resync segment: 100 steps keep it within llvmpipe's loop limit)
    check_exponents_against_reference(layout, precision, n_steps=5_000,
                                      resync_every=100 if layout == "lanes" else None)


def test_launches_stay_within_the_loop_limit(vulkan, monkeypatch):
    # the direct method at N = 20 runs 43 loop iterations a step: on llvmpipe one launch of its
    # 3000 steps would be cut off after 65,535; the driver splits the run so that every launch
    # stays within the limit, and the result equals the reference
    from taichi_pend._engine._member._kernels import loop_iterations

    limit = _runtime.loop_limit()
    if not limit:
        pytest.skip(f"{vulkan['device']} does not end loops early")
    calls = []
    launches = record_member_launches(monkeypatch, calls)
    res = compare_with_reference(monkeypatch, "direct", random_ensemble(0, n_values=(20,)), resync_every=3000)
    assert len(launches) > 1, "the run was not split"
    assert loop_iterations(calls[0][0][0], 3000, 3000, 20, 48) > limit, "the case needs a run beyond the limit"
    for n_rows, _, k_start, n_run in launches:
        need = loop_iterations(calls[0][0][0], n_run, 3000, 20, n_rows)
        assert need <= _layout.LOOP_BUDGET * limit, f"the launch at step {k_start} runs up to {need} loop iterations"
    assert res.fell.any()


def test_a_segment_beyond_the_loop_limit_is_refused_before_any_kernel(vulkan, monkeypatch):
    limit = _runtime.loop_limit()
    if not limit:
        pytest.skip(f"{vulkan['device']} does not end loops early")
    monkeypatch.setattr(member_run, "get_advance_kernel", no_kernel)
    omega, phi, amp, w0, n = random_ensemble(0, n_values=(20,))
    members = prepare_members(omega, phi, amp, w0, n)
    with pytest.raises(ValueError, match=r"resync_every=1000000 steps .* use resync_every <= \d+"):
        integrate(members, tp.Numerics(n_steps=2_000_000, resync_every=1_000_000), layout="member")
    with pytest.raises(ValueError, match=r"resync_every=10000 steps .* use resync_every <= \d+"):
        integrate(members, tp.Numerics(n_steps=20_000), layout="lanes")  # float64's default period


SCAN = dict(omega_min=[100.0, 250.0], omega_max=[450.0, 600.0], n_sines=[3, 20], length=0.05, n_runs=48,
            n_steps=3000, theta0=0.3, seed=5, keep_tau=True)


@pytest.fixture(scope="module")
def cpu_scans(vulkan):
    """The CPU's scans of SCAN in both precisions (the Vulkan runtime again after them)."""
    tp.init("cpu")
    try:
        return {precision: tp.scan(precision=precision, **SCAN) for precision in ("float64", "float32")}
    finally:
        tp.init("vulkan")


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_scan_on_vulkan_agrees_with_the_cpu(cpu_scans, vulkan, precision):
    gpu = tp.scan(precision=precision, **SCAN)
    cpu = cpu_scans[precision]
    assert gpu.attrs["arch"] == "vulkan" and cpu.attrs["arch"] == "cpu"
    assert gpu.attrs["config_fingerprint"] != cpu.attrs["config_fingerprint"], "the arch is part of it"
    n = SCAN["n_runs"]
    fell = float((cpu.tau < SCAN["n_steps"]).mean())
    assert 0.2 < fell < 0.9, f"uninformative: {fell:.2f} of the CPU's members fell"
    tol = band(gpu.p.values, cpu.p.values, n, n)
    assert np.all(np.abs(gpu.p.values - cpu.p.values) <= tol), (
        f"{precision}: Vulkan p {gpu.p.values.ravel()} vs CPU {cpu.p.values.ravel()}, band {tol.ravel()}")
    same_tau = float((gpu.tau == cpu.tau).mean())
    same_fate = float(((gpu.tau == SCAN["n_steps"]) == (cpu.tau == SCAN["n_steps"])).mean())
    print(f"{precision}: tau equal for {same_tau:.4f}, fate for {same_fate:.4f}")
    if precision == "float64":  # same survival times (CPU lanes layout, Vulkan member layout)
        assert same_tau == 1.0, f"float64: only {same_tau:.4f} of the survival times equal the CPU's"
    else:
        assert same_fate >= 0.95, f"float32: only {same_fate:.4f} of the fates equal the CPU's"


def test_scan_seeds_are_invariant_on_vulkan(vulkan):
    # a cell alone equals the same cell inside the larger scan, and the same seed repeats
    whole = tp.scan(**SCAN)
    alone = tp.scan(**dict(SCAN, omega_min=250.0, omega_max=600.0, n_sines=20))
    np.testing.assert_array_equal(alone.tau.values, whole.tau.sel(omega_min=250.0, omega_max=600.0,
                                                                 n_sines=20).values)
    np.testing.assert_array_equal(tp.scan(**SCAN).tau.values, whole.tau.values)


THRESHOLDS = dict(omega_min=300.0, omega_max=600.0, n_sines=[10, 40], length=0.05, n_runs=12, seed=1,
                  n_steps=3000, theta0=0.3, bracket=(0.2, 2.2), rtol=1e-2)


@pytest.fixture(scope="module")
def cpu_thresholds(vulkan):
    tp.init("cpu")
    try:
        return tp.thresholds(**THRESHOLDS)
    finally:
        tp.init("vulkan")


def test_thresholds_on_vulkan_agree_with_the_cpu(cpu_thresholds, vulkan):
    gpu = tp.thresholds(**THRESHOLDS)
    cpu = cpu_thresholds
    assert gpu.attrs["arch"] == "vulkan"
    a, b = gpu.A_star.values, cpu.A_star.values
    assert np.mean(np.isfinite(b)) >= 0.5, "uninformative: most members have no threshold in the bracket"
    np.testing.assert_array_equal(gpu.bracket_status.values, cpu.bracket_status.values)
    same = float(np.mean((a == b) | (np.isnan(a) & np.isnan(b))))
    assert same >= 0.95, f"only {same:.3f} of the members' thresholds equal the CPU's: {a} vs {b}"


def test_gpu_check_quick_passes_on_vulkan(vulkan, capsys):
    from helpers import load_script

    status = load_script("gpu_check").main(["--arch", "vulkan", "--quick"])
    out = capsys.readouterr().out
    assert status == 0, f"gpu_check --arch vulkan --quick failed:\n{out}"
    assert "checks passed" in out


def test_the_own_sine_keeps_its_bound_on_vulkan(vulkan):
    import test_sin

    test_sin.assert_phase_sine_within_bound(test_sin.phase_arguments(20_000))


@pytest.mark.slow
@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_a_thousand_ragged_members_over_1e5_steps_fall_as_on_the_cpu(vulkan, model):
    # float64 survival times identical to the CPU member layout's, member by member
    rng = np.random.default_rng(12)
    M = 1000
    n = rng.choice(np.array([10, 100]), M).astype(np.int32)
    omega = rng.uniform(100.0, 600.0, (M, 100))
    phi = rng.uniform(-np.pi, np.pi, (M, 100))
    a_c = tp.critical_amplitude(omega_min=100.0, omega_max=600.0, n_sines=n, length=9.8)
    members = prepare_members(omega, phi, rng.uniform(0.6, 1.0, M) * a_c, np.full(M, 1.0), n)
    numerics = tp.Numerics(n_steps=100_000, model=model)
    gpu = integrate(members, numerics, layout="member")
    tp.init("cpu")
    try:
        cpu = integrate(members, numerics, layout="member")
    finally:
        tp.init("vulkan")
    assert 0.2 < cpu.fell.mean() < 0.9, f"uninformative: {cpu.fell.mean():.2f} fell"
    differ = np.flatnonzero(gpu.tau != cpu.tau)
    assert differ.size == 0, f"{model}: {differ.size} of {M} survival times differ, e.g. {differ[:5]}"
    rel = np.abs(gpu.theta - cpu.theta) / np.maximum(np.abs(cpu.theta), np.pi / 180)
    print(f"{model}: final angles within {rel.max():.2e} relative")
    assert rel.max() < 1e-8, f"{model}: final angles {rel.max():.2e} apart (measured 1.2e-9)"
