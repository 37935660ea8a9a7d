"""Helpers shared by the test modules (import them with ``from helpers import ...``; pytest puts
``tests/`` on ``sys.path`` because ``tests/conftest.py`` lives there)."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import xarray as xr

import taichi_pend as tp
from taichi_pend._engine import integrate, prepare_members
from taichi_pend._engine._interp import member_steps
from taichi_pend._engine._member import _run as member_run
from taichi_pend._engine._reference import simulate_reference

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "scripts"
TOOLS = ROOT / "tools"


def forbid_kernels(monkeypatch, message: str = "a kernel ran before validation finished"):
    """Make every member-level integration raise ``AssertionError(message)``.

    Replaces the engine's ``integrate`` wherever a loaded ``taichi_pend`` module holds it
    (``_engine``, its driver, the scan's chunk runner, ...) and the driver's inner
    ``_integrate`` when there is one, so a test can show that bad input is refused before any
    kernel is launched.  Fails if it finds nothing to replace (the engine was renamed: fix
    this helper, not the test).
    """
    import taichi_pend._engine as engine

    real = engine.integrate

    def fail(*args, **kwargs):
        raise AssertionError(message)

    patched = []
    for name, module in list(sys.modules.items()):
        if module is None or not (name == "taichi_pend" or name.startswith("taichi_pend.")):
            continue
        for attr, value in list(vars(module).items()):
            if value is real or (attr == "_integrate" and callable(value) and name.endswith("._driver")
                                 and name.startswith("taichi_pend._engine")):
                monkeypatch.setattr(module, attr, fail)
                patched.append(f"{name}.{attr}")
    assert patched, "forbid_kernels found no integrate to replace: update tests/helpers.py"
    return patched


def force_interpolation(monkeypatch, use) -> None:
    """Choose which members the engine (and the reference) interpolate f for, whatever the tuned
    cost constants of ``_engine._interp`` say.

    ``use``: True (every member whose error bound allows some K >= 1), False (none: f summed at
    every half step), or a function of the members' N (ndarray of int, shape (M,)) returning
    a bool mask.  Replaces ``_interp.uses_interpolation``, which ``member_steps`` consults.
    """
    from taichi_pend._engine import _interp

    def uses_interpolation(k, n_sines, resync_every, points=_interp.POINTS):
        k = np.asarray(k)
        n = np.asarray(n_sines)
        chosen = np.asarray(use(n), dtype=bool) if callable(use) else np.full(n.shape, bool(use))
        return (k >= 1) & chosen

    monkeypatch.setattr(_interp, "uses_interpolation", uses_interpolation)


def band(p1, p2, n1: int, n2: int, k: float = 4.0):
    """k-sigma band for the difference of two independent binomial proportions.

    ``p1, p2`` (floats or arrays of the same shape) are the observed proportions of ``n1, n2``
    trials; the variance uses the pooled proportion, its p (1 - p) floored at
    ``1 / min(n1, n2)`` so that p near 0 or 1 still gets a band.  Returns a float or an array.
    """
    pbar = (np.asarray(p1) * n1 + np.asarray(p2) * n2) / (n1 + n2)
    var = np.maximum(pbar * (1 - pbar), 1.0 / min(n1, n2)) * (1 / n1 + 1 / n2)
    return k * np.sqrt(var) if np.ndim(var) else float(k * np.sqrt(var))


def same_data(a: xr.Dataset, b: xr.Dataset) -> None:
    """Assert equal values, coordinates and dtypes (attributes such as the creation time aside)."""
    xr.testing.assert_identical(a.drop_attrs(), b.drop_attrs())
    for name in a.data_vars:
        assert a[name].dtype == b[name].dtype, name


def random_ensemble(seed, M=48, n_values=(9,), *, wmin=100.0, wmax=600.0, falling=True):
    """Random member-level inputs in which a good share of members fall within ~3000 steps.

    Returns omega, phi (M, Nmax), amplitude (M,), omega0_sq (M,), n_sines (M,).
    """
    rng = np.random.default_rng(seed)
    n_max = max(n_values)
    n_sines = rng.choice(np.asarray(n_values), size=M).astype(np.int32)
    omega = rng.uniform(wmin, wmax, (M, n_max))
    phi = rng.uniform(-np.pi, np.pi, (M, n_max))
    omega0_sq = rng.uniform(100.0, 400.0, M) if falling else np.full(M, 1.0)
    a_c = np.sqrt(2 * omega0_sq * wmin * wmax / n_sines)
    amplitude = rng.uniform(0.0, 1.6, M) * a_c
    return omega, phi, amplitude, omega0_sq, n_sines


def ragged_amp(amplitude, n_sines, n_max):
    """(M, Nmax) amplitudes with the unused columns of a ragged ensemble zeroed."""
    cols = np.arange(n_max)[None, :] < np.asarray(n_sines)[:, None]
    return np.where(cols, np.asarray(amplitude)[:, None], 0.0)


def load_benchmark(name: str):
    """``benchmarks/<name>.py`` imported as ``benchmarks.<name>``, as ``python -m
    benchmarks.<name>`` runs it from the repository's root (``tests/conftest.py`` puts the root
    on ``sys.path``; its ``main(argv)`` is what the tests call)."""
    import importlib

    return importlib.import_module(f"benchmarks.{name}")


def load_script(name: str):
    """``scripts/<name>.py`` (a figure script) or ``tools/<name>.py`` (gpu_check,
    recorded_results, sin_coefficients) loaded as a module (its ``main(argv)`` is what the tests
    call)."""
    path = SCRIPTS / f"{name}.py"
    if not path.exists():
        path = TOOLS / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"script_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# path: (layout, which members interpolate f); "N20": only the N = 20 ones (K = 5 at
# omega_max dt = 0.06), so one lanes batch mixes interpolated and summed members
KERNEL_PATHS = {
    "lanes-interp": ("lanes", True),
    "lanes-summed": ("lanes", False),
    "lanes-mixed": ("lanes", lambda n: n == 20),
    "member": ("member", False),
    "member-interp": ("member", True),
    "member-mixed": ("member", lambda n: n == 20),
    "direct": (None, False),
}


def compare_with_reference(monkeypatch, path, ensemble, *, amp=None, n_steps=3000, expect_fall=(0.15, 0.95),
                           **numerics):
    """Run ``ensemble`` (from ``random_ensemble``) through the kernel of ``path`` and the
    reference; assert equal survival times and fates and final angles within 1e-9.

    ``amp``: (M, Nmax) per-term amplitudes instead of the ensemble's one per member (the unused
    columns of a ragged member are handed to the kernel as they are, to the reference zeroed).
    """
    omega, phi, amplitude, w0, n_sines = ensemble
    layout, use = KERNEL_PATHS[path]
    force_interpolation(monkeypatch, use)
    numerics = tp.Numerics(n_steps=n_steps, method="direct" if layout is None else "recurrence",
                           **{"resync_every": 700, "theta0": 0.3, **numerics})
    members = prepare_members(omega, phi, amplitude if amp is None else amp, w0, n_sines)
    k = member_steps(omega, n_sines, numerics)
    wanted = np.asarray(use(n_sines) if callable(use) else np.full(len(n_sines), use))
    assert np.all((k > 0) == wanted), f"{path}: interpolation not forced, K {np.unique(k)}"
    res = integrate(members, numerics, layout=layout or "lanes")
    # both layouts interpolate f for the members whose K > 0, as the reference does; one
    # amplitude per member is f = A s there as in the kernels
    ref_amp = amplitude if amp is None else ragged_amp(np.ones_like(amplitude), n_sines, omega.shape[1]) * amp
    fallen, theta, _ = simulate_reference(omega, phi, ref_amp, w0, numerics, n_sines=n_sines)
    ref_tau = np.where(fallen > 0, fallen, n_steps)
    lo, hi = expect_fall
    assert lo < res.fell.mean() < hi, f"{path}: fell fraction {res.fell.mean()} is uninformative"
    bad = np.flatnonzero(res.tau != ref_tau)
    assert bad.size == 0, (
        f"{path}: {bad.size} members differ, e.g. m={bad[:3]} kernel tau={res.tau[bad[:3]]} "
        f"reference {ref_tau[bad[:3]]}"
    )
    np.testing.assert_array_equal(res.fell, fallen > 0)
    np.testing.assert_allclose(res.theta, theta, rtol=1e-9, atol=1e-12, err_msg=f"{path}: final angles differ")
    return res


def record_member_launches(monkeypatch, calls=None):
    """Wrap the member kernels: record each launch round as (n_members, members, k_start, n_run),
    the members of its launches joined in launch order (the recurrence launches one kernel per
    (N, scheme) in a round, the direct method one, each in pieces of at most GRID_THREADS rows
    where the device has a loop limit; a recurrence row's pendulums in row order); ``calls`` (a
    list) receives ((spec, members), k_start) of every single launch."""
    launches = []
    real = member_run.get_advance_kernel

    def get(spec):
        kernel = real(spec)

        def launch(rows, row0, n_rows, *tail):
            # the recurrence's last arguments are (k_start, n_run, resync_every, dt), the direct
            # method's (k_start, n_run, dt)
            k_start, n_run = tail[-4:-2] if spec.method == "recurrence" else tail[-3:-1]
            args = (row0, n_rows, *tail)
            mine = rows.to_numpy()[row0:row0 + n_rows].copy()
            mine = mine[mine >= 0]  # the recurrence's rows of pendulums, flattened in launch order
            if calls is not None:
                calls.append(((spec, mine), k_start))
            if launches and launches[-1][2] == k_start:  # another (N, scheme) of the same round
                launches[-1][0] += mine.size
                launches[-1][1] = np.concatenate([launches[-1][1], mine])
            else:
                launches.append([mine.size, mine, k_start, n_run])
            return kernel(rows, *args)

        return launch

    monkeypatch.setattr(member_run, "get_advance_kernel", get)
    return launches


def no_kernel(*args, **kwargs):
    """A kernel factory that fails: for tests that bad input is refused before any kernel."""
    raise AssertionError("a kernel was built before the input was checked")


def averaged_fall_time(r, omega0_sq, theta0, damping, model, t_max, velocity=0.0):
    """When the averaged equation's slow part, from (theta0, velocity), reaches +-pi/2 (DOP853; inf
    if not by t_max): Theta'' + gamma Theta' = omega0^2 g(Theta) (1 - r^2 h(Theta)), with g, h =
    Theta, 1 (linear) or sin, cos (nonlinear); r = A / A_c,r."""
    from scipy.integrate import solve_ivp

    def rhs(_, y):
        if model == "linear":
            force = omega0_sq * (1.0 - r * r) * y[0]
        else:
            force = omega0_sq * math.sin(y[0]) * (1.0 - r * r * math.cos(y[0]))
        return [y[1], force - damping * y[1]]

    def falls(_, y):
        return abs(y[0]) - 0.5 * math.pi

    falls.terminal, falls.direction = True, 1
    sol = solve_ivp(rhs, (0.0, t_max), [theta0, velocity], method="DOP853", rtol=1e-12, atol=1e-15, events=falls)
    return float(sol.t_events[0][0]) if sol.t_events[0].size else math.inf
