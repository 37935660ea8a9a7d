"""The package's own sines (``_engine._sin``): the nonlinear model's polynomial, its stated error
bound over the range the RK4 stages reach and far beyond, the real type it computes in, and
survival times equal to those of NumPy's libm sine (the float64 reference) over 1e5 steps; and
the float64 phase sine of the kernels off the CPU within its bound over every phase a kernel
forms (here compiled for the CPU; ``tests/engine/test_vulkan.py`` runs the same check on Vulkan)."""

import math

import numpy as np
import pytest
from helpers import random_ensemble
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import stats

from taichi_pend import Numerics
from taichi_pend._engine import _runtime, integrate, prepare_members
from taichi_pend._engine._reference import simulate_reference
from taichi_pend._engine._sin import PHASE_RANGE, phase_sine, restoring_func

LANES = 16
#: the module docstring's bounds: |g - sin| <= ULPS ulp(sin) + per_k |k|, per precision
ULPS = 2.0
PER_K = {np.float64: 3e-26, np.float32: 1e-10}
#: where the bound is stated to hold
RANGE = {np.float64: 2.0**20, np.float32: 4096.0}

_KERNELS = {}


def evaluate(x, linear=False, real_given=True, libm=True):
    """g(x) through a Taichi kernel that applies ``restoring_func`` to lane vectors of 16 (the
    lanes kernels' shape) and, for the last ``len(x) % 16`` values, to scalars (``libm``: as in
    ``restoring_func``)."""
    ti = _runtime.taichi()
    dtype = x.dtype.type
    real = ti.f64 if dtype is np.float64 else ti.f32
    key = (dtype, linear, real_given, libm, _runtime._state["epoch"])
    if key not in _KERNELS:
        g = restoring_func(linear, real if real_given else None, libm=libm)

        @ti.kernel
        def apply(x: ti.types.ndarray(dtype=real, ndim=1), y: ti.types.ndarray(dtype=real, ndim=1)):
            nb = x.shape[0] // LANES
            for b in range(nb):
                v = ti.Vector.zero(real, LANES)
                for q in ti.static(range(LANES)):
                    v[q] = x[b * LANES + q]
                w = g(v)
                for q in ti.static(range(LANES)):
                    y[b * LANES + q] = w[q]
            for i in range(nb * LANES, x.shape[0]):
                y[i] = g(x[i])

        _KERNELS[key] = apply
    y = np.empty_like(x)
    _KERNELS[key](x, y)
    return y


def assert_within_bound(x):
    """The polynomial within the stated bound of sin, long-double NumPy as the truth."""
    dtype = x.dtype.type
    y = evaluate(x).astype(np.longdouble)
    truth = np.sin(x.astype(np.longdouble))
    k = np.abs(np.floor(x.astype(np.float64) / math.pi + 0.5))
    ulp = np.spacing(np.abs(truth).astype(dtype)).astype(np.longdouble)
    bound = ULPS * ulp + PER_K[dtype] * k
    err = np.abs(y - truth)
    worst = int(np.argmax(err - bound))
    assert np.all(err <= bound), (
        f"{dtype.__name__}: sin({x[worst]!r}) off by {float(err[worst]):.3e} = "
        f"{float(err[worst] / ulp[worst]):.2f} ulp, bound {float(bound[worst]):.3e}")


def floats_in(dtype, limit, size=64):
    width = 64 if dtype is np.float64 else 32
    return arrays(dtype, size, elements=st.floats(-limit, limit, width=width, allow_subnormal=False))


#: |theta| <= 4 rad covers standing members (|theta| <= pi/2), their stage points, the step of
#: the fall and the fast spinners of test_kernel_vs_reference (~2.2 rad); then the stated range
RANGES = [(np.float64, 4.0), (np.float64, RANGE[np.float64]), (np.float32, 4.0), (np.float32, RANGE[np.float32])]


@pytest.mark.parametrize("dtype, limit", RANGES, ids=[f"{d.__name__}-{x:g}" for d, x in RANGES])
@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_within_bound(dtype, limit, data):
    assert_within_bound(data.draw(floats_in(dtype, limit)))


@settings(max_examples=40, deadline=None)
@given(st.integers(-2**20, 2**20), st.floats(-1e-9, 1e-9))
def test_float64_near_the_multiples_of_pi(k, offset):
    # where sin is tiny, the reduction must keep pi's low part (a reassociated k A + k B gave 0)
    assert_within_bound(np.full(LANES + 1, k * math.pi + offset))


@settings(max_examples=30, deadline=None)
@given(floats_in(np.float64, 4.0))
def test_against_math_sin(x):
    # math.sin (libm, < 1 ulp) differs from the polynomial by at most the bound plus its own ulp
    y = evaluate(x)
    ref = np.array([math.sin(v) for v in x])
    ulp = np.spacing(np.abs(ref))
    assert np.all(np.abs(y - ref) <= (ULPS + 1) * ulp + 1e-25), np.max(np.abs(y - ref) / ulp)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_libm_beyond_the_range(dtype):
    # beyond the polynomial's range, libm's sine for the whole lane vector: within an ulp of it
    # (float32: of the float32 libm sine) for every lane, the small ones of that vector included
    rng = np.random.default_rng(5)
    x = np.concatenate([np.geomspace(RANGE[dtype] * 1.01, 1e12 if dtype is np.float64 else 1e7, 4096),
                        rng.uniform(-1, 1, 4096)]).astype(dtype)
    rng.shuffle(x)
    y = evaluate(x).astype(np.float64)
    ref = np.sin(x.astype(np.float64))
    ulp = np.spacing(np.abs(ref).astype(dtype)).astype(np.float64)
    assert np.all(np.abs(y - ref) <= 1.5 * ulp), np.max(np.abs(y - ref) / ulp)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_the_argument_decides_the_real_type_when_none_is_given(dtype):
    # restoring_func(linear, None) infers the type from the argument: the same values as with
    # the type given, and float32 computed in float32 (float64 arithmetic rounded once would
    # agree with np.sin(float64) rounded to float32 far more often than it does here)
    x = np.random.default_rng(3).uniform(-4, 4, 4099).astype(dtype)
    given_type = evaluate(x, real_given=True)
    inferred = evaluate(x, real_given=False)
    np.testing.assert_array_equal(given_type, inferred)
    if dtype is np.float32:
        rounded_once = np.sin(x.astype(np.float64)).astype(np.float32)
        assert np.mean(given_type != rounded_once) > 0.05, "float32 sine computed in float64?"


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_the_linear_model_keeps_theta(dtype):
    x = np.random.default_rng(4).uniform(-10, 10, 1000).astype(dtype)
    np.testing.assert_array_equal(evaluate(x, linear=True), x)


def allowed_differences(members: int, rate: float = 1e-3, level: float = 1e-3) -> int:
    """Most members whose tau may differ when the true rate is ``rate`` (the binomial's upper
    ``level`` quantile): the issue asks for tau equal to libm's for >= 99.9 % of members."""
    return int(stats.binom.ppf(1 - level, members, rate))


def survival_against_libm(n_sines: int, members: int, n_steps: int = 100_000):
    """tau of the nonlinear lanes kernel (polynomial sine) and of the float64 NumPy reference
    (NumPy's libm sine, the same RK4 stages and excitation) for ``members`` members with
    ``n_sines`` terms each, on the paper's frequencies, omega0^2 = 1 and amplitudes 0-1.6 A_c."""
    omega, phi, amp, w0, n = random_ensemble(100 + n_sines, M=members, n_values=(n_sines,), wmin=300.0,
                                             falling=False)
    numerics = Numerics(n_steps=n_steps, model="nonlinear")
    res = integrate(prepare_members(omega, phi, amp, w0, n), numerics, layout="lanes")
    fallen, _, _ = simulate_reference(omega, phi, amp, w0, numerics, n_sines=n)
    ref_tau = np.where(fallen > 0, fallen, n_steps)
    assert 0.1 < np.mean(fallen > 0) < 0.9, f"N={n_sines}: fell fraction {np.mean(fallen > 0)} is uninformative"
    return res.tau, ref_tau


@pytest.mark.parametrize("n_sines, members", [(1, 96), (10, 96), (100, 48)])
def test_survival_times_equal_libm(n_sines, members):
    tau, ref_tau = survival_against_libm(n_sines, members)
    differ = int(np.sum(tau != ref_tau))
    allowed = allowed_differences(members)
    assert differ <= allowed, (
        f"N={n_sines}: {differ} of {members} survival times differ from libm's (at most {allowed} "
        f"for a rate <= 0.1 %), e.g. {tau[tau != ref_tau][:3]} vs {ref_tau[tau != ref_tau][:3]}")


@pytest.mark.slow
@pytest.mark.parametrize("n_sines, members", [(1, 2000), (10, 2000), (100, 1000)])
def test_survival_times_equal_libm_many_members(n_sines, members):
    tau, ref_tau = survival_against_libm(n_sines, members)
    differ = int(np.sum(tau != ref_tau))
    allowed = allowed_differences(members)
    assert differ <= allowed, f"N={n_sines}: {differ} of {members} survival times differ (at most {allowed})"


@pytest.mark.parametrize("kind", ["recurrence", "interpolated"])
@pytest.mark.parametrize("sine", ["libm", "poly"])
def test_nonlinear_numba_peers_equal_reference(monkeypatch, kind, sine):
    # the nonlinear peers of benchmarks/benchmark.py integrate the same scheme (RK4 stages, the
    # recurrence or the interpolated excitation) as the kernels and the reference
    pytest.importorskip("numba")
    from helpers import force_interpolation

    from benchmarks import numba_peers

    force_interpolation(monkeypatch, kind == "interpolated")
    omega, phi, amp, w0, n = random_ensemble(21, M=48, n_values=(20,))
    numerics = Numerics(n_steps=3000, model="nonlinear", theta0=0.3, resync_every=700)
    peer = numba_peers.best_interpolated if kind == "interpolated" else numba_peers.best_recurrence
    tau = peer(omega, phi, amp, w0, numerics.theta0, numerics.dtheta0, numerics.dt, numerics.n_steps,
               numerics.resync_every, model="nonlinear", sine=sine)
    fallen, _, _ = simulate_reference(omega, phi, amp[:, None] * np.ones_like(omega), w0, numerics, n_sines=n)
    assert 0.15 < np.mean(fallen > 0) < 0.95
    np.testing.assert_array_equal(tau, np.where(fallen > 0, fallen, numerics.n_steps))


def test_benchmark_ratios_of_both_models():
    # benchmarks/benchmark.py --models both: the nonlinear model over the linear one and over the
    # fastest nonlinear Numba peer, from the rows' rates
    from helpers import load_benchmark

    bench = load_benchmark("benchmark")
    rows = [{"n_sines": 10, "model": impl.model, "implementation": impl.name, "member_steps_per_s": rate}
            for impl, rate in zip(bench.implementations(("linear", "nonlinear")), range(1, 14), strict=True)]
    rate = {(r["model"], r["implementation"]): r["member_steps_per_s"] for r in rows}
    (r,) = bench.ratios(rows)
    assert r["nonlinear_over_linear"] == rate["nonlinear", bench.SHIPPED] / rate["linear", bench.SHIPPED]
    assert r["nonlinear_over_best_numba"] == rate["nonlinear", bench.SHIPPED] / max(
        rate["nonlinear", x] for x in bench.NONLINEAR_NUMBA)
    assert r["nonlinear_over_best_numba_libm"] == rate["nonlinear", bench.SHIPPED] / max(
        rate["nonlinear", "numba-best-interpolated"], rate["nonlinear", "numba-best-recurrence"])
    assert len(rows) == 13 and r["shipped_over_numba_naive"] > 0


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_skipping_the_reduction_changes_no_bit(dtype):
    # a lane vector whose lanes all lie below NO_REDUCTION takes the polynomial alone; one lane
    # above it sends the vector through the reduction (k = 0 for the others): the same bits
    from taichi_pend._engine._sin import NO_REDUCTION

    rng = np.random.default_rng(3)
    x = rng.uniform(-NO_REDUCTION, NO_REDUCTION, 64 * LANES).astype(dtype)
    x[:LANES] = np.linspace(-NO_REDUCTION, NO_REDUCTION, LANES + 2)[1:-1].astype(dtype)  # near the edge
    forced = x.copy()
    forced[::LANES] = dtype(2.0)  # lane 0 of every vector: k = 1
    small, reduced = evaluate(x), evaluate(forced)
    keep = np.arange(x.size) % LANES != 0
    np.testing.assert_array_equal(small[keep], reduced[keep])
    assert_within_bound(x)


#: phase_sine's bound (``_engine._sin``): |s - sin x| <= PHASE_ULPS ulp(sin x) + PHASE_ABS
PHASE_ULPS, PHASE_ABS = 2.0, 2.0**-75


def evaluate_phase(x, libm=False):
    """The kernels' float64 phase sine of ``x`` (float64 array) through a kernel on the current
    arch: the own one, or with ``libm`` libm's."""
    ti = _runtime.taichi()
    key = ("phase", libm, _runtime._state["epoch"])
    if key not in _KERNELS:
        sine = phase_sine(libm=libm)

        @ti.kernel
        def apply(x: ti.types.ndarray(dtype=ti.f64, ndim=1), y: ti.types.ndarray(dtype=ti.f64, ndim=1)):
            for i in range(x.shape[0]):
                y[i] = sine(x[i])

        _KERNELS[key] = apply
    y = np.empty_like(x)
    _KERNELS[key](x, y)
    return y


def phase_arguments(size: int, seed: int = 0) -> np.ndarray:
    """Phases over the whole range the kernels form: uniform in [-2^28, 2^28] and [-200, 200]
    (the paper's phases), magnitudes log-uniform from 1e-30, and the float64 values nearest
    k pi / 2 for k up to 2^28 / (pi / 2), where sin x or cos x is tiny."""
    rng = np.random.default_rng(seed)
    q = size // 4
    k = rng.integers(-int(PHASE_RANGE / (math.pi / 2)), int(PHASE_RANGE / (math.pi / 2)), q)
    near = np.float64(k) * (math.pi / 2)
    near = near + rng.integers(-3, 4, q) * np.spacing(np.abs(near))
    return np.concatenate([rng.uniform(-PHASE_RANGE, PHASE_RANGE, q), rng.uniform(-200.0, 200.0, q),
                           rng.choice([-1.0, 1.0], q) * np.exp(rng.uniform(math.log(1e-30), math.log(PHASE_RANGE), q)),
                           np.clip(near, -PHASE_RANGE, PHASE_RANGE), [0.0, -0.0, PHASE_RANGE, -PHASE_RANGE]])


def assert_phase_sine_within_bound(x):
    """The own phase sine within its stated bound of sin, long-double NumPy as the truth."""
    y = evaluate_phase(np.ascontiguousarray(x, dtype=np.float64)).astype(np.longdouble)
    truth = np.sin(x.astype(np.longdouble))
    ulp = np.spacing(np.abs(truth).astype(np.float64)).astype(np.longdouble)
    bound = PHASE_ULPS * ulp + PHASE_ABS
    err = np.abs(y - truth)
    worst = int(np.argmax(err / bound))
    assert np.all(err <= bound), (f"sin({x[worst]!r}) off by {float(err[worst]):.3e} = "
                                  f"{float(err[worst] / ulp[worst]):.2f} ulp, bound {float(bound[worst]):.3e}")


def test_the_phase_sine_within_its_bound():
    assert_phase_sine_within_bound(phase_arguments(20_000))


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, 64, elements=st.floats(-PHASE_RANGE, PHASE_RANGE, allow_subnormal=False)))
def test_the_phase_sine_within_its_bound_anywhere_in_range(x):
    assert_phase_sine_within_bound(x)


def test_the_phase_sine_with_libm_is_libm():
    # on the CPU the kernels keep libm's sine: the C library's, which math.sin calls too
    x = phase_arguments(4000, seed=1)
    np.testing.assert_array_equal(evaluate_phase(x, libm=True), np.array([math.sin(v) for v in x]))


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_beyond_the_range_without_libm_the_phase_sine(dtype):
    # off the CPU the nonlinear sine beyond its polynomial's range is the phase sine in float64
    # (rounded to float32 for float32): within the phase sine's bound, plus float32's rounding
    x = np.geomspace(RANGE[dtype] * 1.01, PHASE_RANGE, 64 * LANES + 3).astype(dtype)
    y = evaluate(x, libm=False)
    truth = np.sin(x.astype(np.longdouble))
    ulp64 = np.spacing(np.abs(truth).astype(np.float64)).astype(np.longdouble)
    bound = PHASE_ULPS * ulp64 + PHASE_ABS
    if dtype is np.float32:
        bound = bound + np.spacing(np.abs(truth).astype(np.float32)).astype(np.longdouble)
    err = np.abs(y.astype(np.longdouble) - truth)
    assert np.all(err <= bound), float(np.max(err / bound))
