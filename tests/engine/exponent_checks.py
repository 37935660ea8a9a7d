"""The exponent runs' check against the float64 reference, shared by the CPU's tests
(``test_exponents.py``) and the Vulkan device's (``test_vulkan.py``)."""

import numpy as np

from taichi_pend._config import Numerics
from taichi_pend._engine import integrate, prepare_members
from taichi_pend._engine._reference import exponents_reference
from taichi_pend._engine._tifuncs import RESCALE_BITS


def exponent_ensemble(seed: int = 5, n_members: int = 20):
    """Ragged members from unstable to stable, some damped, and two that renormalise the state
    both ways within a short run: an undriven one that grows at 100 1/s (omega0^2 = 10^4) and a
    critically damped oscillator that decays at 100 1/s (omega0^2 = -10^4, gamma = 200)."""
    rng = np.random.default_rng(seed)
    N = 12
    omega = rng.uniform(100.0, 300.0, (n_members, N))
    phi = rng.uniform(-np.pi, np.pi, (n_members, N))
    n_sines = rng.integers(1, N + 1, n_members).astype(np.int32)
    n_sines[:4] = (1, 2, N, N)
    a_c = np.sqrt(2 * 9.8 / np.array([np.sum(omega[m, :n] ** -2.0) for m, n in enumerate(n_sines)]))
    amplitude = a_c * rng.uniform(0.5, 1.6, n_members)
    omega0_sq = np.full(n_members, 9.8)
    damping = np.where(rng.random(n_members) < 0.3, rng.uniform(0.2, 2.0, n_members), 0.0)
    amplitude[-2:], omega0_sq[-2:], damping[-2:] = 0.0, (1e4, -1e4), (0.0, 200.0)
    return prepare_members(omega, phi, amplitude, omega0_sq, n_sines, damping=damping)


def check_exponents_against_reference(layout: str, precision: str, excitation_tol: float | None = None,
                                      n_steps: int = 20_000, resync_every: int | None = None):
    """An exponent run of ``layout`` in ``precision`` against :func:`exponents_reference`, member
    by member: the state times 2^bits, the crossings and their dates; the renormalisation runs
    both ways.  Returns the run's tracks."""
    members = exponent_ensemble()
    extra = {} if excitation_tol is None else {"excitation_tol": excitation_tol}
    if resync_every is not None:
        extra["resync_every"] = resync_every
    numerics = Numerics(n_steps=n_steps, precision=precision, **extra)
    result = integrate(members, numerics, layout=layout, exponents=True)
    theta, dtheta, count, first, last = exponents_reference(members.omega, members.phi, members.amp,
                                                            members.pendulum["omega0_sq"], numerics, members.n_sines,
                                                            damping=members.pendulum["damping"])
    bits = result.tracks[:, 0]
    assert bits[-2] >= RESCALE_BITS and bits[-1] <= -RESCALE_BITS, f"no renormalisation both ways: bits {bits[-2:]}"
    assert not result.fell.any(), "an exponent run tested for falls"
    scale = 2.0 ** bits
    size = np.hypot(theta, dtheta / 100.0)
    # float32: the state to 10 % (its rounding, amplified over up to 290 bits of growth or decay),
    # so the exponent ln|y| / T to 0.1 / T
    rtol = 1e-9 if precision == "float64" else 0.1
    for name, got, want in (("theta", result.theta * scale, theta), ("theta'", result.dtheta * scale, dtheta)):
        err = np.abs(got - want) / size
        assert np.all(err < rtol), f"{layout} {precision}: {name} * 2^bits off the reference by {err.max():.3g}"
    steps = 1e-4 if precision == "float64" else 20.0  # float32 moves a crossing by its own rounding
    same = result.tracks[:, 1] == count
    assert same.mean() >= (1.0 if precision == "float64" else 0.8), (
        f"{layout} {precision}: crossings {result.tracks[:, 1]} against the reference's {count}")
    for name, got, want in (("first", result.tracks[:, 2], first), ("latest", result.tracks[:, 3], last)):
        err = np.abs(got - want)[same]
        assert np.all(err < steps), f"{layout} {precision}: the {name} crossing off by {err.max():.3g} steps"
    return result.tracks
