"""Which device each arch asks for runs on, and what the engine does for the devices off the CPU,
tested on the CPU: the arch choice ("auto" never takes a Vulkan device, "gpu" no software one),
clear errors for what cannot run, the cos-free fall test, the GPU kernels' own sine run on the
CPU against the reference, and launches kept within a device's loop limit.  (On a real Vulkan
device: ``tests/engine/test_vulkan.py``.)"""

import numpy as np
import pytest
from helpers import compare_with_reference, no_kernel, random_ensemble, record_member_launches

import taichi_pend as tp
from taichi_pend._cli import main as cli
from taichi_pend._engine import _devices, _layout, _runtime, integrate, prepare_members
from taichi_pend._engine._kernels import KernelSpec
from taichi_pend._engine._lanes._funcs import lane_funcs
from taichi_pend._engine._member import _run as member_run
from taichi_pend._engine._member._kernels import loop_iterations
from taichi_pend._engine._policy import current as current_policy
from taichi_pend._engine._tifuncs import HALF_PI, step_funcs

SOFTWARE = _devices.Device(arch="vulkan", name="llvmpipe (LLVM 15.0.6, 256 bits)", kind="CPU", software=True,
                           loop_limit=65535)
NO_FLOAT64 = _devices.Device(arch="vulkan", name="Some iGPU", kind="integrated GPU", float64=False)


@pytest.fixture
def back_on_the_cpu():
    yield
    tp.init("cpu")


def _cuda_usable() -> bool:
    try:
        return tp.init("cuda") == "cuda"
    except RuntimeError:
        return False
    finally:
        tp.init("cpu")


def test_auto_never_takes_a_vulkan_device(monkeypatch, back_on_the_cpu):
    def asked():
        raise AssertionError("arch='auto' looked for a Vulkan device")

    monkeypatch.setattr(_devices, "vulkan_device", asked)
    assert tp.init("auto") in ("cpu", "cuda")


def test_a_failed_init_leaves_no_dead_runtime_behind(monkeypatch, back_on_the_cpu):
    # ti.init tears the running runtime down before it fails: afterwards nothing may use it,
    # and the next integration starts Taichi again
    omega, phi, amp, w0, n = random_ensemble(2, M=8, n_values=(3,))
    before = tp.simulate(omega, phi, amp, w0, n_sines=n, n_steps=500, theta0=0.3)
    monkeypatch.setattr(_devices, "vulkan_device", lambda: SOFTWARE)
    with pytest.raises(RuntimeError):
        tp.init("cuda" if not _cuda_usable() else "vulkan")
    assert _runtime.runtime_info()["arch"] is None
    np.testing.assert_array_equal(tp.simulate(omega, phi, amp, w0, n_sines=n, n_steps=500, theta0=0.3), before)


def test_gpu_refuses_a_software_vulkan_device(monkeypatch, back_on_the_cpu):
    if _cuda_usable():
        pytest.skip("a CUDA GPU is usable here: arch='gpu' takes it")
    monkeypatch.setattr(_devices, "vulkan_device", lambda: SOFTWARE)
    with pytest.raises(RuntimeError, match=r"arch='gpu' found no GPU.*software Vulkan device.*arch='vulkan'"):
        tp.init("gpu")


def test_vulkan_without_a_device_says_how_to_get_one(monkeypatch, back_on_the_cpu):
    monkeypatch.setattr(_devices, "vulkan_device", lambda: None)
    with pytest.raises(RuntimeError, match=r"no Vulkan device.*mesa-vulkan-drivers.*vulkaninfo"):
        tp.init("vulkan")


def test_a_device_without_64_bit_floats_is_refused_before_taichi_starts(monkeypatch, back_on_the_cpu):
    monkeypatch.setattr(_devices, "vulkan_device", lambda: NO_FLOAT64)
    before = _runtime.runtime_info()["epoch"]
    with pytest.raises(RuntimeError, match=r"'Some iGPU' has no 64-bit floats.*shaderFloat64.*arch='cpu'"):
        tp.init("vulkan")
    assert _runtime.runtime_info()["epoch"] == before and _runtime.runtime_info()["arch"] == "cpu"


@pytest.mark.parametrize("arch", ["metal", "opengl", "gles", "dx12", "Metal"])
def test_untested_backends_are_refused(arch):
    with pytest.raises(ValueError, match=rf"arch={arch!r} is not supported: .*use one of"):
        tp.init(arch)


def test_runtime_info_names_the_device():
    info = _runtime.runtime_info()
    assert info["arch"] == "cpu" and info["device"] and info["device_kind"] == "CPU"
    assert info["software_device"] is False


def test_info_without_a_file_names_the_devices(capsys, monkeypatch, back_on_the_cpu):
    assert cli(["info", "--arch", "cpu"]) == 0
    out = capsys.readouterr().out
    assert "--arch cpu runs on cpu:" in out and "Vulkan device" in out
    monkeypatch.setattr(_devices, "vulkan_device", lambda: None)
    assert cli(["info", "--arch", "vulkan"]) == 2
    assert "--arch vulkan cannot start: arch='vulkan' found no Vulkan device" in capsys.readouterr().out


def _fall_tests(dtype):
    """has_fallen (scalars: the member layout) and the lanes' check_falls (lane vectors) on
    ``theta`` through a kernel: 1 where a member falls."""
    ti = _runtime.taichi()
    real = ti.f64 if dtype is np.float64 else ti.f32
    _, has_fallen = step_funcs(True, real)
    _, advance, _ = lane_funcs(16, real)
    vec = ti.types.vector(16, real)

    @ti.kernel
    def apply(th: ti.types.ndarray(dtype=real, ndim=1), scalar: ti.types.ndarray(dtype=ti.i32, ndim=1),
              lanes: ti.types.ndarray(dtype=ti.i32, ndim=1)):
        for b in range(th.shape[0] // 16):
            x = vec(0.0)
            for q in ti.static(range(16)):
                x[q] = th[b * 16 + q]
                scalar[b * 16 + q] = has_fallen(th[b * 16 + q])
            keep = vec(0.0)
            p = vec(0.0)
            alive = ti.Vector([1] * 16, ti.i32)
            fell_at = ti.Vector.zero(ti.i32, 16)
            n_alive = 16
            advance(keep, p, x, p, alive, fell_at, n_alive, 7)
            for q in ti.static(range(16)):
                lanes[b * 16 + q] = 1 if fell_at[q] == 7 else 0

    def run(theta):
        scalar, lanes = np.zeros(theta.size, np.int32), np.zeros(theta.size, np.int32)
        apply(theta, scalar, lanes)
        return scalar, lanes

    return run


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_the_fall_test_decides_as_the_cosine(dtype):
    # the kernels' |theta| > bound is cos(theta) < 0 for every theta of the type in [0, 3 pi / 2)
    rng = np.random.default_rng(0)
    near = []
    for centre in (HALF_PI, 3 * HALF_PI):
        for direction in (0.0, 10.0):
            x = dtype(centre)
            for _ in range(200):
                near.append(x)
                x = np.nextafter(x, dtype(direction))
    theta = np.concatenate([np.array(near, dtype=dtype), rng.uniform(0, 3 * HALF_PI, 20000).astype(dtype)])
    theta = theta[theta.astype(np.float64) < 3 * HALF_PI]
    theta = np.concatenate([theta, -theta])
    theta = np.ascontiguousarray(theta[: theta.size // 16 * 16])
    cos_negative = (np.cos(theta.astype(np.longdouble)) < 0).astype(np.int32)
    scalar, lanes = _fall_tests(dtype)(theta)
    np.testing.assert_array_equal(scalar, cos_negative)
    np.testing.assert_array_equal(lanes, cos_negative)
    assert 0.2 < cos_negative.mean() < 0.8


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
@pytest.mark.parametrize("path", ["member", "member-interp", "direct", "lanes-mixed"])
def test_the_gpu_kernels_own_sine_equals_the_reference_on_the_cpu(monkeypatch, model, path):
    # the kernels every GPU arch runs (the own float64 sine instead of libm's), compiled here
    monkeypatch.setattr(_layout, "libm_sines", lambda arch: False)
    compare_with_reference(monkeypatch, path, random_ensemble(1, n_values=(1, 4, 20)), model=model)


def _ensemble(seed=3):
    omega, phi, amp, w0, n = random_ensemble(seed, M=64, n_values=(1, 4, 20))
    return prepare_members(omega, phi, amp, w0, n)


@pytest.mark.parametrize("method", ["recurrence", "direct"])
def test_a_loop_limit_splits_launches_and_changes_no_result(monkeypatch, method):
    members = _ensemble()
    numerics = tp.Numerics(n_steps=3000, resync_every=70, theta0=0.3, method=method)
    free = integrate(members, numerics, layout="member")
    limit = 9000 if method == "direct" else 1500
    monkeypatch.setattr(_runtime, "loop_limit", lambda: limit)
    calls = []
    launches = record_member_launches(monkeypatch, calls)
    capped = integrate(members, numerics, layout="member")
    np.testing.assert_array_equal(capped.tau, free.tau)
    np.testing.assert_array_equal(capped.theta, free.theta)
    spec = max((c[0][0] for c in calls), key=lambda sp: (sp.n_sines or (20,))[0] + sp.points)
    assert loop_iterations(spec, 3000, 70, 20, 64) > limit, "the case needs a run beyond the limit"
    assert len(launches) > current_policy().member_launches if method == "direct" else len(launches) > 1
    for n_rows, _, k_start, n_run in launches:
        need = loop_iterations(spec, n_run, 70, 20, n_rows)
        assert need <= _layout.LOOP_BUDGET * limit, f"launch at step {k_start}: {need} loop iterations"
        if method == "recurrence":
            assert k_start % 70 == 0 and (n_run % 70 == 0 or k_start + n_run == 3000)


def test_a_segment_beyond_a_loop_limit_is_refused_before_any_kernel(monkeypatch):
    monkeypatch.setattr(_runtime, "loop_limit", lambda: 9000)
    real = member_run.get_advance_kernel
    monkeypatch.setattr(member_run, "get_advance_kernel", no_kernel)
    with pytest.raises(ValueError, match=r"ends a kernel thread's loops after 9000 iterations, silently, and one "
                                         r"resync segment of resync_every=10000 steps here runs up to \d+: "
                                         r"use resync_every <= (\d+) there") as refused:
        integrate(_ensemble(), tp.Numerics(n_steps=20_000, theta0=0.3), layout="member")
    fits = int(refused.value.args[0].split("resync_every <= ")[1].split()[0])
    # the suggested period fits, one step more does not
    monkeypatch.setattr(member_run, "get_advance_kernel", real)
    integrate(_ensemble(), tp.Numerics(n_steps=2 * fits, resync_every=fits, theta0=0.3), layout="member")
    with pytest.raises(ValueError, match="resync segment"):
        integrate(_ensemble(), tp.Numerics(n_steps=2 * fits + 2, resync_every=fits + 1, theta0=0.3), layout="member")


def test_the_loop_bounds_grow_with_every_loop():
    spec = KernelSpec(model="linear", method="recurrence", precision="float64", layout="member",
                              block_dim=128, n_sines=(20,), n_interpolated=(20,), points=12)
    summed = KernelSpec(model="linear", method="recurrence", precision="float64", layout="member",
                                block_dim=128, n_sines=(20,))
    direct = KernelSpec(model="linear", method="direct", precision="float64", layout="member",
                                block_dim=128)
    # the direct method's 43 a step at N = 20 (measured on llvmpipe: 1500 steps ran, 1600 did not)
    assert loop_iterations(direct, 1500, 10**6, 20, 1) < 65535 < loop_iterations(direct, 1600, 10**6, 20, 1)
    assert loop_iterations(spec, 1000, 100, 20, 1) > loop_iterations(summed, 1000, 100, 20, 1)
    assert loop_iterations(summed, 1000, 100, 40, 1) > loop_iterations(summed, 1000, 100, 20, 1)
    assert loop_iterations(summed, 1000, 10, 20, 1) > loop_iterations(summed, 1000, 100, 20, 1)
    # more rows than a launch has threads: a thread advances several
    assert loop_iterations(summed, 1000, 100, 20, 3 << 17) == 3 * loop_iterations(summed, 1000, 100, 20, 1)
