"""The engine's bookkeeping: its memory model against the fields it allocates, the kernel
specifications and launches the driver builds (layout, GPU block size, loop grain), refusal of
members no compiled kernel can integrate, workspace reuse across growing calls, and the
runtime's thread safety."""

import concurrent.futures
import sys
import threading
import time

import numpy as np
import pytest

import taichi_pend as tp
from taichi_pend._engine import (
    _runtime,
    integrate,
    member_bytes,
    members_that_fit,
    prepare_members,
)
from taichi_pend._engine._interp import K_MAX, POINTS
from taichi_pend._engine._lanes import _kernels as lanes_kernels
from taichi_pend._engine._lanes import _run as lanes_run
from taichi_pend._engine._lanes import _workspace
from taichi_pend._engine._member import _run as member_run


def _members(n_members, n_sines, seed=0, n_max=None):
    rng = np.random.default_rng(seed)
    n_sines = np.broadcast_to(np.asarray(n_sines, dtype=np.int32), (n_members,))
    n_max = int(n_sines.max()) if n_max is None else n_max
    omega = rng.uniform(100.0, 500.0, (n_members, n_max))
    phi = rng.uniform(0.0, 2 * np.pi, (n_members, n_max))
    amp = np.full(n_members, 60.0)
    return prepare_members(omega, phi, amp, np.full(n_members, 1.0), n_sines)


def _field_bytes(fields) -> int:
    """Bytes of Taichi fields as allocated: shape x vector length x bytes of the dtype."""
    ti = _runtime.taichi()
    total = 0
    for f in fields:
        lanes = getattr(f, "n", 1)
        total += int(np.prod(f.shape)) * lanes * np.dtype(ti.lang.util.to_numpy_type(f.dtype)).itemsize
    return total


def _workspace_fields(ws):
    ti = _runtime.taichi()
    ws.window(POINTS)
    found = [v for v in vars(ws).values() if isinstance(v, ti.Field)]
    for entry in ws._windows.values():
        found += [v for v in entry if isinstance(v, ti.Field)]
    return found


@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("n_terms", [10, 40])
def test_member_bytes_covers_the_fields_a_workspace_allocates(precision, n_terms):
    # per member: what two real workspaces (one batch count and twice it) differ by, over
    # their extra members; the weight table, the same for both, is a fixed cost
    lanes, batches = lanes_run.LANES, 64
    terms = _workspace.workspace_terms(n_terms)  # as get_workspace allocates them
    small = _workspace.Workspace(precision, lanes, batches, terms)
    large = _workspace.Workspace(precision, lanes, 2 * batches, terms)
    try:
        per_member = (_field_bytes(_workspace_fields(large)) - _field_bytes(_workspace_fields(small))) / (
            batches * lanes)
    finally:
        small.destroy()
        large.destroy()
    estimate = member_bytes(n_terms, 1, precision)
    assert per_member > 0
    assert estimate >= per_member, (
        f"member_bytes({n_terms}, 1, {precision!r}) = {estimate} B, but the workspace fields alone "
        f"take {per_member:.0f} B per member")
    assert estimate <= 4 * per_member + 1024, (
        f"member_bytes({n_terms}, 1, {precision!r}) = {estimate} B is far above the "
        f"{per_member:.0f} B per member the fields take")


def test_member_layout_refuses_members_whose_n_is_not_compiled(monkeypatch):
    def no_kernel(*args, **kwargs):
        raise AssertionError("a kernel was built before the members were checked")

    monkeypatch.setattr(member_run, "get_advance_kernel", no_kernel)
    members = _members(8, [4, 4, 4, 4, 20, 20, 20, 20])
    with pytest.raises(ValueError, match=r"n_sines.*4.*n_values"):
        integrate(members, tp.Numerics(n_steps=50), n_values=(20,), layout="member")


class _Built(Exception):
    pass


def _spec_for(monkeypatch, arch, numerics, layout):
    """The KernelSpec the driver asks for when the runtime reports ``arch``."""
    info = dict(_runtime.runtime_info(), arch=arch)
    monkeypatch.setattr(_runtime, "runtime_info", lambda: info)
    seen = []

    def record(spec):
        seen.append(spec)
        raise _Built

    monkeypatch.setattr(member_run, "get_advance_kernel", record)
    with pytest.raises(_Built):
        integrate(_members(4, 6), numerics, layout=layout)
    return seen[0]


@pytest.mark.parametrize("method", ["recurrence", "direct"])
def test_gpu_kernels_run_whole_warps(monkeypatch, method):
    spec = _spec_for(monkeypatch, "cuda", tp.Numerics(n_steps=10, method=method), "member")
    assert spec.block_dim % 32 == 0, f"{method} on CUDA: block_dim {spec.block_dim} is not whole warps of 32"


@pytest.mark.parametrize("method", ["recurrence", "direct"])
def test_member_kernel_spec_says_layout_member(monkeypatch, method):
    spec = _spec_for(monkeypatch, "cpu", tp.Numerics(n_steps=10, method=method), "member")
    assert spec.layout == "member", f"the member kernel's spec says layout={spec.layout!r}"


def _lanes_launch(monkeypatch, arch):
    """(spec, arguments) of the first lanes-kernel launch when the runtime reports ``arch``."""
    info = dict(_runtime.runtime_info(), arch=arch)
    monkeypatch.setattr(_runtime, "runtime_info", lambda: info)
    monkeypatch.setattr(lanes_run, "get_resync_kernel", lambda ws, per_term, libm: lambda *args: None)
    seen = []

    def record(spec, ws):
        def kernel(*args):
            seen.append((spec, args))
            raise _Built
        return kernel

    monkeypatch.setattr(lanes_run, "get_lanes_kernel", record)
    with pytest.raises(_Built):
        integrate(_members(4, 6), tp.Numerics(n_steps=10), layout="lanes")
    return seen[0]


def test_lanes_kernel_spec_says_layout_lanes(monkeypatch):
    spec, _ = _lanes_launch(monkeypatch, "cpu")
    assert spec.layout == "lanes", f"the lanes kernel's spec says layout={spec.layout!r}"
    assert spec.libm, "on the CPU the kernels' float64 sines are libm's"


@pytest.mark.parametrize("arch", ["cuda", "vulkan"])
def test_kernels_off_the_cpu_use_the_own_sine(monkeypatch, arch):
    # Vulkan has no 64-bit sine; CUDA runs the same kernels, so what Vulkan tests is CUDA's code
    spec, _ = _lanes_launch(monkeypatch, arch)
    assert not spec.libm, f"the lanes kernel on {arch} would call libm's sine"


def test_lanes_on_cuda_loops_over_batches_not_grain_slots(monkeypatch):
    # the CPU trick of n_batches * CPU_GRAIN loop slots (all but one per batch exit at once)
    # would waste 511 of 512 GPU threads
    _, args = _lanes_launch(monkeypatch, "cuda")
    n_batches, grain = args[:2]
    assert grain == 1, f"lanes kernel on CUDA launched with grain={grain} ({n_batches} batches)"


def test_one_workspace_and_its_kernels_serve_calls_of_every_size(monkeypatch):
    # a small call at N = 10, a scan chunk of 16,000 members at N = 100 (members of many K),
    # then 20,000 members, more batches than the workspace holds: all reuse the first call's
    # workspace and so its compiled kernels, and the large call, which runs in turns of the
    # workspace's batches, gives its members' results bit for bit as calls of a quarter do
    monkeypatch.setitem(_runtime._state, "workspaces", {})
    made, built = [], []

    class Counting(_workspace.Workspace):
        def __init__(self, *args):
            made.append(args)
            super().__init__(*args)

    def counting(build):
        def wrapped(spec, ws):
            built.append(spec)
            return build(spec, ws)
        return wrapped

    monkeypatch.setattr(_workspace, "Workspace", Counting)
    monkeypatch.setattr(lanes_kernels, "build_advance", counting(lanes_kernels.build_advance))
    numerics = tp.Numerics(n_steps=4, resync_every=2)
    M = 20_000
    assert M > _workspace.BATCHES * lanes_run.LANES
    try:
        integrate(_members(4, 10), numerics, layout="lanes")
        integrate(_members(16_000, 100, seed=1), numerics, layout="lanes")
        rng = np.random.default_rng(2)
        omega, phi = rng.uniform(100.0, 500.0, (M, 10)), rng.uniform(0.0, 2 * np.pi, (M, 10))

        def members(part):
            return prepare_members(omega[part], phi[part], np.full(omega[part].shape[0], 60.0), 1.0)

        whole = integrate(members(slice(None)), numerics, layout="lanes")
        quarters = [integrate(members(slice(q, q + M // 4)), numerics, layout="lanes") for q in range(0, M, M // 4)]
    finally:
        for ws in _runtime._state["workspaces"].values():
            ws.destroy()
    assert len(made) == 1, f"workspaces allocated (precision, lanes, batches, terms): {made}"
    again = [spec for i, spec in enumerate(built) if spec in built[:i]]
    assert not again, f"lanes kernels compiled again: {again}"
    for name in ("theta", "dtheta"):
        parts = np.concatenate([getattr(r, name) for r in quarters])
        moved = np.count_nonzero(getattr(whole, name) != parts)
        assert moved == 0, f"{name} of {moved} of {M} members differ between one call in turns and four calls"


@pytest.mark.parametrize("n_values", [1, 3])
def test_members_that_fit_fill_at_most_the_workspace(n_values):
    # the worst packing: every (N, K) group of the n_values N present, all but one of them a
    # single member (LANES - 1 empty lanes each), the rest of the members in the last
    M = members_that_fit(n_values)
    groups = [(10 + n, k) for n in range(n_values) for k in range(K_MAX + 1)]
    counts = np.full(len(groups), 1)
    counts[0] += M - counts.sum()
    n_sines = np.repeat([n for n, _ in groups], counts)
    k_of = np.repeat([k for _, k in groups], counts)
    pack = lanes_run.pack(n_sines, k_of, np.arange(M), np.arange(M))  # each its own excitation
    assert pack.n_batches <= _workspace.BATCHES, (
        f"members_that_fit({n_values}) = {M} members packed into {pack.n_batches} batches, more "
        f"than the workspace's {_workspace.BATCHES}")


def test_overlapping_quiet_blocks_leave_stdout_as_it_was():
    # two threads' quiet blocks, the first ending while the second is open: with a process-wide
    # redirection that is not serialised, sys.stdout ends as the first block's dead buffer
    original = sys.stdout
    second_in, first_out = threading.Event(), threading.Event()

    def first():
        with _runtime._quiet(True):
            second_in.wait(1.0)  # serialised blocks: the second cannot start; go on after 1 s
        first_out.set()

    def second():
        with _runtime._quiet(True):
            second_in.set()
            first_out.wait(1.0)

    one = threading.Thread(target=first)
    one.start()
    time.sleep(0.1)
    two = threading.Thread(target=second)
    two.start()
    one.join()
    two.join()
    now = sys.stdout
    sys.stdout = original
    assert now is original, f"sys.stdout is {now!r} after the quiet blocks, was {original!r}"


def test_concurrent_first_calls_make_one_taichi_thread(monkeypatch):
    made = []

    class Counting(concurrent.futures.ThreadPoolExecutor):
        def __init__(self, *args, **kwargs):
            made.append(self)
            time.sleep(0.05)  # widen the window between the check and the assignment
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(concurrent.futures, "ThreadPoolExecutor", Counting)
    monkeypatch.setitem(_runtime._pool, "executor", None)
    monkeypatch.setitem(_runtime._pool, "ident", None)
    start = threading.Barrier(4)
    idents = []

    def call():
        start.wait()
        idents.append(_runtime._pool_call(threading.get_ident))

    threads = [threading.Thread(target=call) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for executor in made:
        executor.shutdown()
    assert len(made) == 1, f"{len(made)} Taichi threads (executors) made by 4 concurrent first calls"
    assert len(set(idents)) == 1, f"calls ran on threads {set(idents)}"


def test_failed_init_keeps_the_verbose_setting(monkeypatch):
    class Refusing:
        f64 = cpu = cuda = None

        def init(self, **kwargs):
            raise RuntimeError("no runtime")

    monkeypatch.setattr(_runtime, "taichi", lambda: Refusing())
    monkeypatch.setitem(_runtime._state, "verbose", False)
    monkeypatch.setitem(_runtime._state, "workspaces", {})
    with pytest.raises(RuntimeError, match="no runtime"):
        _runtime.init("cpu", verbose=True)
    assert _runtime._state["verbose"] is False, "init(verbose=True) raised but left verbose on"


@pytest.mark.parametrize("n_max", [10, 100])
def test_fixed_bytes_covers_the_workspace(n_max):
    ws = _workspace.Workspace("float64", lanes_run.LANES, _workspace.BATCHES,
                              _workspace.workspace_terms(n_max))
    try:
        allocated = _field_bytes(_workspace_fields(ws))
    finally:
        ws.destroy()
    fixed = tp._engine.fixed_bytes("float64", n_max)
    assert allocated <= fixed <= allocated + 1024, (
        f"fixed_bytes('float64', {n_max}) = {fixed} B, the workspace allocates {allocated} B")
    assert tp._engine.fixed_bytes("float64", n_max, "cpu", "direct") == 0, "the direct method uses no workspace"
    assert tp._engine.fixed_bytes("float64", n_max, "cuda") == 0, "CUDA runs the member layout"


def test_verbose_init_after_a_quiet_one_does_not_warn_about_our_log_level():
    # the quiet default sets TI_LOG_LEVEL=error itself; a later init(verbose=True) must not make
    # Taichi warn that "the environment variable" is overridden (the user never set it)
    import os
    import subprocess

    env = {k: v for k, v in os.environ.items() if k != "TI_LOG_LEVEL"}
    code = "import taichi_pend as tp; tp.init(); tp.init(verbose=True)"
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "overridden" not in done.stderr + done.stdout, done.stderr
    assert "Starting on arch=x64" in done.stdout + done.stderr, "the verbose init printed nothing"


def test_after_a_failed_init_the_runtime_starts_again_as_the_last_good_one():
    # init("cpu", threads=1), then an init that fails (tearing the runtime down): the next call
    # starts the runtime again on one thread, as runtime_info() kept saying, not on every core
    tp.init("cpu", threads=1)
    try:
        try:
            tp.init("cuda")
            pytest.skip("a CUDA GPU is usable here")
        except RuntimeError:
            pass
        assert tp.runtime_info()["threads"] == 1
        tp.simulate(np.full((2, 1), 300.0), np.zeros((2, 1)), 10.0, 1.0, n_steps=10)
        info = tp.runtime_info()
        cfg = _runtime.taichi().lang.impl.current_cfg()
        assert (info["arch"], info["threads"], cfg.cpu_max_num_threads) == ("cpu", 1, 1), (
            f"restarted as {info['arch']} with {cfg.cpu_max_num_threads} threads; runtime_info says {info['threads']}")
    finally:
        tp.init("cpu")


def test_a_work_policy_change_holds_for_its_block_only():
    from taichi_pend._engine import _policy

    before = _policy.current()
    with pytest.raises(RuntimeError, match="inside"):
        with _policy.using(member_group=1, coarse_amplitudes=3) as inside:
            assert _policy.current() is inside and inside.member_group == 1 and inside.coarse_amplitudes == 3
            assert inside.member_launches == before.member_launches
            raise RuntimeError("inside")
    assert _policy.current() == before, "the previous policy must return, even after an error"
    for bad in (dict(member_group=0), dict(member_launches=True), dict(coarse_amplitudes=0),
                dict(bisection_levels=1.5), dict(layout="gpu")):
        with pytest.raises(ValueError, match=next(iter(bad))):
            _policy.WorkPolicy(**bad)
