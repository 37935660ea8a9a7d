"""What a scan computes (:class:`Grid`): its axes, their units and their checks."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from .._physics import PROBLEMS
from .._spectra import FREQUENCY_LAWS
from .._validation import (
    check_amplitude_exponent,
    check_choice,
    check_damping,
    check_positive,
    check_positive_int,
    check_seed,
    shown,
)
from ._keywords import keywords_checked, toml_key

__all__ = ["GRID_AXES", "Grid", "PENDULUM_AXES", "PENDULUM_COLUMNS", "PendulumAxis", "UNITS"]

#: Grid axes in the order their dimensions appear in a result, with their units.
UNITS = {
    "omega_min": "rad/s",
    "omega_max": "rad/s",
    "n_sines": "1",
    "length": "m",
    "damping": "1/s",
    "amplitude": "1/s^2",
    "amplitude_ratio": "1",
    "epsilon": "1/s^2",
}

GRID_AXES = tuple(UNITS)


@dataclasses.dataclass(frozen=True)
class PendulumAxis:
    """A grid axis that reaches the kernels as it is: each pendulum's value of it is a column of
    the members' table (``Members.pendulum``) of the same name, which the RK4 step reads
    (``_engine._tifuncs.step_funcs``) and the reference too (``_engine._reference``).  Its value
    0 is the paper's pendulum: a launch whose pendulums all have 0 runs a kernel that never
    reads the column, so their results do not depend on the others of the call.

    ``check(value)`` raises ``ValueError`` for a bad value (a number or an array), at the grid
    and at :func:`taichi_pend.simulate`.  ``linear``: its term is linear and homogeneous in
    (theta, theta'), as -gamma theta' is, so that the exponent runs (which renormalise the state
    by powers of two) and :func:`taichi_pend.lyapunov` take it; where not, they refuse a nonzero
    value.  Adding one: the ``Grid`` field, its unit in :data:`UNITS`, an entry here, its term
    in the step and in the reference, its keyword in ``simulate``'s docstring
    (docs/contributing.rst).
    """

    check: Callable[[Any], None]
    linear: bool = False


#: The grid axes that reach the kernels, by name (see :class:`PendulumAxis`).
PENDULUM_AXES = {
    "damping": PendulumAxis(check=check_damping, linear=True),
}

#: The columns of the members' per-pendulum table, in its order: omega0^2 (1/s^2, from the
#: problem and the length; always read) and the :data:`PENDULUM_AXES`.
PENDULUM_COLUMNS = ("omega0_sq", *PENDULUM_AXES)


def _axis(name: str, value, *, integer: bool = False):
    """A grid axis as given (number or 1-D sequence) -> a number or a tuple of numbers, checked."""
    if isinstance(value, str):
        raise ValueError(f"{name}={shown(value)} must be a number or a 1-D sequence of numbers")
    arr = np.asarray(value)
    if arr.ndim > 1:
        raise ValueError(f"{name} must be a number or a 1-D sequence, got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} is an empty sequence; give at least one value")
    if arr.dtype.kind not in "iuf" or arr.dtype.kind == "b":
        raise ValueError(f"{name}={shown(value)} must be numeric")
    if integer:
        if arr.dtype.kind == "f":
            raise ValueError(f"{name}={shown(value)} must be an integer (or a sequence of integers), not float")
        if np.any(arr < 1):
            raise ValueError(f"{name} must be >= 1, got {shown(value)}")
        arr = arr.astype(np.int64)
    else:
        arr = arr.astype(np.float64)
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} contains NaN or inf; pass finite values")
    if arr.ndim == 1 and len(np.unique(arr)) != arr.size:
        raise ValueError(f"{name} has repeated values {shown(value)}; each grid value must be unique")
    return tuple(arr.tolist()) if arr.ndim == 1 else arr.item()


@keywords_checked
@dataclasses.dataclass(frozen=True, kw_only=True)
class Grid:
    """What a scan computes: every cell of the Cartesian grid of its sequence-valued axes, each
    an ensemble of ``n_runs`` members with omega_i ~ U[omega_min, omega_max], phi_i ~ U[-pi, pi].

    Parameters
    ----------
    omega_min, omega_max : float or 1-D sequence
        Frequency band, rad/s; every cell needs 0 < omega_min < omega_max.
    n_sines : int or 1-D sequence of int
        Number of sines N (a sequence gives a ragged ensemble, still one launch).
    length : float or 1-D sequence
        Pendulum length l in m (omega0^2 = g/l); a single number for ``"cosmological"``.
    damping : float or 1-D sequence
        Friction rate gamma >= 0 in 1/s: theta'' + gamma theta' = (omega0^2 - f) g(theta).
        Default 0, the paper's undamped pendulum (its results and fingerprints unchanged).
    amplitude : "critical", float or 1-D sequence
        A in 1/s^2.  ``"critical"`` sets A = amplitude_ratio * A_c - epsilon with the
        perturbative A_c (:func:`taichi_pend.critical_amplitude`).
    amplitude_ratio, epsilon : float or 1-D sequence
        Only with ``amplitude="critical"``.  The paper's Fig. 3 uses epsilon in {0, 2, 10}.
    frequency_law : {"uniform", "log-uniform", "normal", "comb"}
        How each member's omega_i are drawn in [omega_min, omega_max] (see
        :mod:`taichi_pend._spectra`): the paper's uniform law (default), log-uniform, a normal
        band (truncated at two standard deviations of a quarter of the band) or an evenly
        spaced comb.  A_c (``"critical"``) is the general one for the law.
    amplitude_exponent : float
        alpha in a_i = A (omega_i / sqrt(omega_min omega_max))^alpha (default 0: every a_i = A,
        the paper's scaling).
    problem : {"pendulum", "cosmological"}
        Problem II (omega0^2 = g/l) or problem I (omega0^2 = 1).
    g : float
        Gravity, m/s^2.
    n_runs : int
        Ensemble members per cell, N_run.
    seed : int, numpy.random.SeedSequence or None
        Root of all draws.  Run r of a cell depends only on (seed, omega_min, omega_max, N, r),
        not on A, epsilon, l, damping (or another per-pendulum axis) or the grid, so a cell
        alone equals the cell in any scan.

    Axes are stored as a number or a tuple of numbers (floats; ints for ``n_sines``).
    """

    omega_min: Any = dataclasses.field(metadata=toml_key("grid"))
    omega_max: Any = dataclasses.field(metadata=toml_key("grid"))
    n_sines: Any = dataclasses.field(metadata=toml_key("int_grid"))
    length: Any = dataclasses.field(default=9.8, metadata=toml_key("grid"))
    damping: Any = dataclasses.field(default=0.0, metadata=toml_key("grid"))
    amplitude: Any = dataclasses.field(default="critical", metadata=toml_key("amplitude"))
    amplitude_ratio: Any = dataclasses.field(default=1.0, metadata=toml_key("grid"))
    epsilon: Any = dataclasses.field(default=0.0, metadata=toml_key("grid"))
    frequency_law: str = dataclasses.field(default="uniform", metadata=toml_key("str"))
    amplitude_exponent: float = dataclasses.field(default=0.0, metadata=toml_key("number"))
    problem: str = dataclasses.field(default="pendulum", metadata=toml_key("str"))
    g: float = dataclasses.field(default=9.8, metadata=toml_key("number"))
    n_runs: int = dataclasses.field(default=100, metadata=toml_key("int"))
    seed: Any = dataclasses.field(default=None, metadata=toml_key("int"))

    def __post_init__(self):
        put = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        check_choice("problem", self.problem, PROBLEMS)
        check_choice("frequency_law", self.frequency_law, FREQUENCY_LAWS)
        put("amplitude_exponent", check_amplitude_exponent(self.amplitude_exponent))
        put("g", check_positive("g", self.g))
        put("n_runs", check_positive_int("n_runs", self.n_runs))
        check_seed(self.seed)
        for name in ("omega_min", "omega_max", "length"):
            put(name, _axis(name, getattr(self, name)))
            values = np.atleast_1d(getattr(self, name))
            if np.any(values <= 0):
                raise ValueError(f"{name} must be > 0, got {values.tolist()}")
        for name, axis in PENDULUM_AXES.items():
            put(name, _axis(name, getattr(self, name)))
            axis.check(getattr(self, name))
        put("n_sines", _axis("n_sines", self.n_sines, integer=True))
        if isinstance(self.amplitude, str):
            if self.amplitude != "critical":
                raise ValueError(f"amplitude={shown(self.amplitude)}: use a number, a sequence, or 'critical'")
            put("amplitude_ratio", _axis("amplitude_ratio", self.amplitude_ratio))
            put("epsilon", _axis("epsilon", self.epsilon))
        else:
            if not (np.ndim(self.amplitude_ratio) == 0 and self.amplitude_ratio == 1.0
                    and np.ndim(self.epsilon) == 0 and self.epsilon == 0.0):
                raise ValueError("amplitude_ratio and epsilon apply only with amplitude='critical'")
            put("amplitude", _axis("amplitude", self.amplitude))
        if self.problem == "cosmological" and isinstance(self.length, tuple):
            raise ValueError("length must be a single number for problem='cosmological' (omega0^2 = 1)")

    @property
    def critical(self) -> bool:
        """A = amplitude_ratio * A_c - epsilon (else the given amplitudes)."""
        return self.amplitude == "critical"

    def axes(self) -> dict:
        """name -> (values as a 1-D array, is a dimension), in the order of :data:`GRID_AXES`
        (``amplitude`` or ``amplitude_ratio`` and ``epsilon``, by the amplitude mode)."""
        skip = ("amplitude",) if self.critical else ("amplitude_ratio", "epsilon")
        out = {}
        for name in GRID_AXES:
            if name in skip:
                continue
            value = getattr(self, name)
            dtype = np.int64 if name == "n_sines" else np.float64
            out[name] = (np.asarray(value, dtype=dtype).reshape(-1), isinstance(value, tuple))
        return out

