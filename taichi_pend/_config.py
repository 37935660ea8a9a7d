"""Frozen configuration objects, the single source of every parameter.

* :class:`Numerics`: how one ensemble is integrated (dt, steps, initial state, model, method,
  precision, resynchronisation, excitation tolerance).
* :class:`Grid`: what a scan computes: the grid of frequency bands, N, lengths and amplitudes,
  the problem, g, the ensemble size and the seed.
* :class:`RunOptions`: how a scan is run (memory, chunking, checkpoint, shard, executor,
  progress) and whether it keeps every member's survival time.
* :class:`Search`: how :func:`taichi_pend.thresholds` searches each member's critical amplitude
  (bracket, rtol, coarse), with the codes of ``bracket_status`` in its result.

Their fields drive everything else: the keyword arguments of :func:`taichi_pend.scan`,
:func:`taichi_pend.thresholds` and :func:`taichi_pend.simulate` (:func:`route_keywords`,
:func:`keyword_signature`), the keys of a TOML scan file (``toml`` in a field's metadata), the
attributes of a result and its config fingerprint.  A new option is one field.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import inspect
import math
import numbers
from typing import Any

import numpy as np

from ._physics import PROBLEMS
from ._spectra import FREQUENCY_LAWS
from ._validation import check_choice, check_positive, check_positive_int, check_seed, shown

__all__ = ["Grid", "Numerics", "RunOptions", "Search", "MODELS",
           "METHODS", "PRECISIONS", "MAX_OMEGA_DT", "MAX_STIFFNESS_DT", "MAX_EXCITATION_TOL", "MAX_STEPS",
           "MAX_THETA_STEP", "GRID_AXES", "UNITS", "keyword_signature", "parse_shard", "route_keywords",
           "unknown_keyword"]

MODELS = ("linear", "nonlinear")
METHODS = ("recurrence", "direct")
PRECISIONS = ("float64", "float32")

#: Largest accepted ``omega_max * dt``.  RK4 samples f(t) at the half steps, so 0.2 means at
#: least ~31 steps per period of the fastest excitation term; RK4's relative phase error per
#: period is then ~1e-4.  Beyond it the integration no longer resolves the drive.
MAX_OMEGA_DT = 0.2
#: Largest accepted ``sqrt(|omega0^2| + sum_i |a_i|) * dt``: the instantaneous rate of the
#: parametric term.  RK4's stability limit is 2.8; 0.5 keeps its error small.
MAX_STIFFNESS_DT = 0.5

#: Default resynchronisation period of the sine recurrence, in RK4 steps, per precision.
#: In float64 the three-term recurrence drifts ~ k * eps / sin(omega dt / 2); 10000 steps keep
#: the excitation within ~1e-10 of sum|a_i| of the direct sum for omega <= 1000 rad/s (tested);
#: float32 needs far more frequent resyncs.
DEFAULT_RESYNC = {"float64": 10000, "float32": 50}
#: Loosest accepted ``excitation_tol`` (relative error of f(t)).
MAX_EXCITATION_TOL = 1e-6
#: Most steps the kernels count: they hold step numbers in 32 bits, and the direct method forms
#: half-step indices 2k + 2, so 2**30 - 1 steps (about 1.1e5 s at the default dt).
MAX_STEPS = 2**30 - 1
#: Largest accepted ``|dtheta0| * dt`` in rad: the fall is detected at the first step with
#: cos(theta) < 0, which needs theta to land inside the fall window (pi/2, 3pi/2), pi wide, rather
#: than jump over it; a first step of at most pi/4 keeps far from that.
MAX_THETA_STEP = math.pi / 4


def _toml(kind: str, **more) -> dict:
    """Field metadata: how the field is written in a TOML scan file (see ``_scan._scanfile``)."""
    return {"toml": kind, **more}


def unknown_keyword(function: str, key: str, valid) -> TypeError:
    """The TypeError of an unexpected keyword argument ``key`` of ``function``, naming the
    closest of ``valid`` (or all of them)."""
    valid = list(valid)
    close = difflib.get_close_matches(key, valid, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else f"; its keywords are {', '.join(valid)}"
    return TypeError(f"{function}() got an unexpected keyword argument {key!r}{hint}")


def _keywords_checked(cls):
    """Class decorator for the dataclasses below: an unknown keyword raises :func:`unknown_keyword`'s
    TypeError (Python's own names no field to use instead)."""
    init = cls.__init__
    names = [f.name for f in dataclasses.fields(cls) if f.init]

    @functools.wraps(init)
    def __init__(self, *args, **kwargs):
        for key in kwargs:
            if key not in names:
                raise unknown_keyword(cls.__name__, key, names)
        init(self, *args, **kwargs)

    # the same dict, not a copy: a default changed through cls.__init__.__kwdefaults__ (as the
    # dataclass's own __init__ allows) reaches the __init__ that uses it
    __init__.__kwdefaults__ = init.__kwdefaults__
    cls.__init__ = __init__
    return cls


@_keywords_checked
@dataclasses.dataclass(frozen=True, kw_only=True)
class Numerics:
    """How one ensemble is integrated.

    Parameters
    ----------
    dt : float
        RK4 time step in seconds (> 0).  Default 1e-4 s.
    n_steps : int
        Number of RK4 steps, tau_max (>= 1).  Default 1e5, a 10 s horizon at the default dt.
    theta0, dtheta0 : float
        Initial angle (rad, default 1 degree = pi/180) and angular velocity (rad/s, default 0).
    model : {"linear", "nonlinear"}
        ``"linear"``: theta'' = (omega0^2 - f(t)) theta, the paper's Eq. (General).
        ``"nonlinear"``: theta'' = (omega0^2 - f(t)) sin(theta), Eq. (geral) before the
        small-angle limit.
    method : {"recurrence", "direct"}
        How f(t) = sum_i a_i sin(omega_i t + phi_i) is evaluated on the half-step grid
        t_k = k dt / 2.  ``"direct"`` calls sin for every term at every half step (the
        reference); ``"recurrence"`` uses the exact three-term recurrence
        s_{k+1} = 2 cos(omega_i dt / 2) s_k - s_{k-1}, resynchronised to the exact value every
        ``resync_every`` steps.
    precision : {"float64", "float32"}
        Floating-point type of the integration state.  Phases are always formed in float64.
    resync_every : int or None
        Steps between exact resynchronisations of the recurrence (and between kernel launches,
        which is also the granularity of progress reports).  None picks 10000 (float64) or
        50 (float32).
    excitation_tol : float
        Recurrence on the CPU (lanes layout) only.  f(t) is band-limited (no frequency above
        omega_max), so it is summed only every K steps and interpolated through 12 of those
        coarse points at the half steps in between; K is the largest step count whose bound on
        the interpolation error, (omega_max K dt)^12 / 12! times a node factor, stays below
        ``excitation_tol`` relative to ``sum_i |a_i|`` (see ``taichi_pend._engine._interp``).  Default
        1e-10: K = 5 at omega_max dt = 0.06, about a third of the cost per step at N = 100.
        0 sums f at every half step.  Members with few terms (where summing is cheaper) are
        always summed.
    """

    dt: float = dataclasses.field(default=1e-4, metadata=_toml("number"))
    n_steps: int = dataclasses.field(default=100_000, metadata=_toml("int"))
    theta0: float = dataclasses.field(default=math.pi / 180, metadata=_toml("number"))
    dtheta0: float = dataclasses.field(default=0.0, metadata=_toml("number"))
    model: str = dataclasses.field(default="linear", metadata=_toml("str"))
    method: str = dataclasses.field(default="recurrence", metadata=_toml("str"))
    precision: str = dataclasses.field(default="float64", metadata=_toml("str"))
    resync_every: int | None = dataclasses.field(default=None, metadata=_toml("int"))
    excitation_tol: float = dataclasses.field(default=1e-10, metadata=_toml("number"))

    def __post_init__(self):
        check_positive("dt", self.dt)
        check_positive_int("n_steps", self.n_steps)
        if self.n_steps > MAX_STEPS:
            raise ValueError(
                f"n_steps={self.n_steps} is more than the kernels' 32-bit step counters hold "
                f"(at most {MAX_STEPS} = 2**30 - 1); use a larger dt for the same horizon, or split it"
            )
        for name in ("theta0", "dtheta0"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
                raise ValueError(f"{name}={shown(value)} must be a finite real number (radians)")
        if abs(self.theta0) >= math.pi / 2:
            raise ValueError(
                f"theta0={self.theta0} already has cos(theta0) <= 0, i.e. the pendulum starts fallen; "
                "use |theta0| < pi/2 (the paper uses pi/180)"
            )
        if abs(self.dtheta0) * self.dt > MAX_THETA_STEP:
            raise ValueError(
                f"dtheta0={self.dtheta0:g} rad/s moves theta by {abs(self.dtheta0) * self.dt:.3g} rad in "
                f"the first step of dt={self.dt:g} s, so it could jump over the fall window (pi/2, 3pi/2) "
                f"unnoticed; use |dtheta0| * dt <= pi/4, i.e. |dtheta0| <= {MAX_THETA_STEP / self.dt:.4g} rad/s"
            )
        check_choice("model", self.model, MODELS)
        check_choice("method", self.method, METHODS)
        check_choice("precision", self.precision, PRECISIONS)
        if self.resync_every is None:
            object.__setattr__(self, "resync_every", DEFAULT_RESYNC[self.precision])
        check_positive_int("resync_every", self.resync_every)
        tol = check_positive("excitation_tol", self.excitation_tol, allow_zero=True)
        if tol > MAX_EXCITATION_TOL:
            raise ValueError(
                f"excitation_tol={tol:g} is too loose: the interpolation error of f(t) relative to "
                f"sum|a_i| must stay <= {MAX_EXCITATION_TOL:g}; use e.g. 1e-10 (default), or 0 to "
                "sum f(t) at every half step"
            )
        object.__setattr__(self, "excitation_tol", tol)
        object.__setattr__(self, "dt", float(self.dt))
        object.__setattr__(self, "n_steps", int(self.n_steps))
        object.__setattr__(self, "theta0", float(self.theta0))
        object.__setattr__(self, "dtheta0", float(self.dtheta0))

    def replace(self, **changes) -> Numerics:
        """A copy with ``changes`` (as ``dataclasses.replace``), except that ``resync_every``
        follows a changed ``precision`` to its default unless it was set to something else:
        ``Numerics().replace(precision="float32")`` resynchronises every 50 steps, like
        ``Numerics(precision="float32")``."""
        if ("precision" in changes and "resync_every" not in changes
                and self.resync_every == DEFAULT_RESYNC[self.precision]):
            changes["resync_every"] = None
        return dataclasses.replace(self, **changes)

    @property
    def horizon(self) -> float:
        """Integrated time span n_steps * dt in seconds."""
        return self.n_steps * self.dt

    def check_resolution(self, omega_max: float, max_rate_sq: float, max_damping: float = 0.0) -> None:
        """Refuse a step too coarse for the fastest drive term, for the excitation amplitude or
        for the friction.

        Parameters
        ----------
        omega_max : float
            Largest angular frequency in the ensemble (rad/s).
        max_rate_sq : float
            Largest |omega0^2| + sum_i |a_i| over members (1/s^2).
        max_damping : float
            Largest damping gamma (1/s).
        """
        if max_damping * self.dt > MAX_STIFFNESS_DT:
            raise ValueError(
                f"dt={self.dt:g} s is too coarse for damping={max_damping:g} 1/s: damping*dt="
                f"{max_damping * self.dt:.3g} > {MAX_STIFFNESS_DT}; use dt <= {MAX_STIFFNESS_DT / max_damping:.3g} s "
                "or less damping"
            )
        if omega_max * self.dt > MAX_OMEGA_DT:
            raise ValueError(
                f"dt={self.dt:g} s is too coarse for omega_max={omega_max:g} rad/s: "
                f"omega_max*dt={omega_max * self.dt:.3g} > {MAX_OMEGA_DT}; "
                f"use dt <= {MAX_OMEGA_DT / omega_max:.3g} s"
            )
        rate = math.sqrt(max_rate_sq)
        if rate * self.dt > MAX_STIFFNESS_DT:
            raise ValueError(
                f"dt={self.dt:g} s is too coarse for omega0^2 + sum|a_i| = {max_rate_sq:.3g} 1/s^2 (from the "
                f"length, g or omega0_sq and the amplitude, amplitude_ratio or epsilon): "
                f"sqrt(|omega0^2| + sum|a_i|)*dt={rate * self.dt:.3g} > {MAX_STIFFNESS_DT}; "
                f"use dt <= {MAX_STIFFNESS_DT / rate:.3g} s, or a smaller amplitude or longer length"
            )


# --- the grid of a scan ----------------------------------------------------------------------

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


@_keywords_checked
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
        not on A, epsilon, l or the grid, so a cell alone equals the cell in any scan.

    Axes are stored as a number or a tuple of numbers (floats; ints for ``n_sines``).
    """

    omega_min: Any = dataclasses.field(metadata=_toml("grid"))
    omega_max: Any = dataclasses.field(metadata=_toml("grid"))
    n_sines: Any = dataclasses.field(metadata=_toml("int_grid"))
    length: Any = dataclasses.field(default=9.8, metadata=_toml("grid"))
    damping: Any = dataclasses.field(default=0.0, metadata=_toml("grid"))
    amplitude: Any = dataclasses.field(default="critical", metadata=_toml("amplitude"))
    amplitude_ratio: Any = dataclasses.field(default=1.0, metadata=_toml("grid"))
    epsilon: Any = dataclasses.field(default=0.0, metadata=_toml("grid"))
    frequency_law: str = dataclasses.field(default="uniform", metadata=_toml("str"))
    amplitude_exponent: float = dataclasses.field(default=0.0, metadata=_toml("number"))
    problem: str = dataclasses.field(default="pendulum", metadata=_toml("str"))
    g: float = dataclasses.field(default=9.8, metadata=_toml("number"))
    n_runs: int = dataclasses.field(default=100, metadata=_toml("int"))
    seed: Any = dataclasses.field(default=None, metadata=_toml("int"))

    def __post_init__(self):
        put = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        check_choice("problem", self.problem, PROBLEMS)
        check_choice("frequency_law", self.frequency_law, FREQUENCY_LAWS)
        exponent = self.amplitude_exponent
        if isinstance(exponent, bool) or not isinstance(exponent, numbers.Real) or not math.isfinite(exponent) \
                or abs(exponent) > 10:
            raise ValueError(f"amplitude_exponent={shown(exponent)} must be a real number in [-10, 10] (alpha in "
                             "a_i = A (omega_i / omega_ref)^alpha; 0: every a_i = A)")
        put("amplitude_exponent", float(exponent))
        put("g", check_positive("g", self.g))
        put("n_runs", check_positive_int("n_runs", self.n_runs))
        check_seed(self.seed)
        for name in ("omega_min", "omega_max", "length"):
            put(name, _axis(name, getattr(self, name)))
            values = np.atleast_1d(getattr(self, name))
            if np.any(values <= 0):
                raise ValueError(f"{name} must be > 0, got {values.tolist()}")
        put("damping", _axis("damping", self.damping))
        if np.any(np.atleast_1d(self.damping) < 0):
            raise ValueError(f"damping must be >= 0 (the friction rate gamma in 1/s), got {shown(self.damping)}")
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


# --- how a scan is run -----------------------------------------------------------------------

PROGRESS = (True, False, None, "bar", "log", "off")


@_keywords_checked
@dataclasses.dataclass(frozen=True, kw_only=True)
class RunOptions:
    """How a scan is run.  None of these changes a result, except ``keep_tau`` (what it holds).

    Parameters
    ----------
    keep_tau : bool
        Also return every member's survival time as ``tau`` (dims ... x run).
    max_memory : int, optional
        Byte budget for the members in flight in one process (default: a quarter of the
        available RAM, and on a GPU at most half its memory: CUDA's free memory, Vulkan's largest
        device-local heap).
    allow_chunking : bool
        Split the cells into chunks that fit ``max_memory``.  Results are identical either way;
        with False, a scan over budget raises ValueError.
    chunk_members : int, optional
        Upper bound on the members of one chunk (whole cells, at least one).  Default: on the
        CPU what the engine's workspace holds in one launch (about 16,000 members of N <= 128),
        2**20 on a GPU; fewer where ``max_memory`` demands.
    progress : bool, "bar", "log" or None
        A tqdm bar of members done, rate and ETA (True or "bar"), a plain log line on stderr
        every 30 s ("log"), nothing (False); None: a bar on a terminal, else nothing.
    checkpoint : str or path, optional
        Directory where every finished chunk is written atomically.  Calling ``scan`` again
        with the same arguments and directory (after a crash, Ctrl-C or a kill) does only the
        unfinished cells; the result is bit-identical to an uninterrupted run.
    shard : "i/n" or (i, n), optional
        Compute only shard i of n (cells with flat index c % n == i); join the shards with
        :func:`taichi_pend.merge_shards`.
    executor : concurrent.futures.Executor, optional
        Run the chunks on it (a spawn-based ``ProcessPoolExecutor``, Dask's
        ``Client.get_executor()``, an MPI pool).  Results equal the in-process ones bit for bit.
    """

    keep_tau: bool = dataclasses.field(default=False, metadata=_toml("bool"))
    max_memory: int | None = dataclasses.field(default=None, metadata=_toml("bytes"))
    allow_chunking: bool = dataclasses.field(default=True, metadata=_toml("bool"))
    chunk_members: int | None = dataclasses.field(default=None, metadata=_toml("int"))
    progress: Any = dataclasses.field(default=None,
                                      metadata=_toml(None, flag="shown by default; --quiet turns it off"))
    checkpoint: Any = dataclasses.field(default=None, metadata=_toml(None, flag="--checkpoint DIR"))
    shard: Any = dataclasses.field(default=None, metadata=_toml(None, flag="--shard i/n"))
    executor: Any = dataclasses.field(default=None, metadata=_toml(None, flag="--workers K"))

    def __post_init__(self):
        if not isinstance(self.keep_tau, bool):
            raise ValueError(f"keep_tau={shown(self.keep_tau)} must be True or False")
        if not isinstance(self.allow_chunking, bool):
            raise ValueError(f"allow_chunking={shown(self.allow_chunking)} must be True or False")
        for name in ("max_memory", "chunk_members"):
            if getattr(self, name) is not None:
                check_positive_int(name, getattr(self, name))
        if not any(self.progress is p for p in PROGRESS) and not (isinstance(self.progress, str)
                                                                    and self.progress in PROGRESS):
            raise ValueError(f"progress={shown(self.progress)}: use True, False, None, 'bar' or 'log'")
        if self.shard is not None:
            object.__setattr__(self, "shard", parse_shard(self.shard))
        if self.executor is not None and not callable(getattr(self.executor, "submit", None)):
            raise ValueError(f"executor={shown(self.executor)} has no submit(); pass a concurrent.futures.Executor")


def parse_shard(spec) -> tuple[int, int]:
    """``"i/n"`` or ``(i, n)`` -> (i, n) with 0 <= i < n."""
    if isinstance(spec, str):
        parts = spec.split("/")
        try:
            i, n = (int(p) for p in parts)
        except ValueError:
            raise ValueError(f"shard={shown(spec)}: write it as i/n, e.g. 0/4 (shards are numbered from 0)") from None
    else:
        try:
            i, n = spec
            i, n = int(i), int(n)
        except (TypeError, ValueError):
            raise ValueError(f"shard={shown(spec)}: give 'i/n' or a pair (i, n)") from None
    if n < 1 or not 0 <= i < n:
        raise ValueError(f"shard={i}/{n}: need n >= 1 and 0 <= i < n (shards are numbered 0..n-1)")
    return i, n


# --- the search of a member's critical amplitude ---------------------------------------------



@_keywords_checked
@dataclasses.dataclass(frozen=True, kw_only=True)
class Search:
    """How :func:`taichi_pend.thresholds` searches each member's critical amplitude (also the keys
    ``bracket``, ``rtol`` and ``coarse`` of a ``taichi-pend thresholds`` TOML file, and attributes
    of its result).

    Parameters
    ----------
    bracket : (float, float)
        Smallest and largest A / A_c searched, 0 <= low < high (dimensionless; default (0, 3)).
    rtol : float
        Relative width to which each threshold is bisected, 0 < rtol < 0.1 (default 1e-3).
    coarse : int
        Intervals of the coarse pass, >= 2 (default 16): fall windows narrower than
        (high - low) / coarse above a member's threshold are not seen.

    Raises
    ------
    ValueError
        Naming the field, the value and the valid range.
    """

    bracket: tuple = dataclasses.field(default=(0.0, 3.0), metadata=_toml("pair"))
    rtol: float = dataclasses.field(default=1e-3, metadata=_toml("number"))
    coarse: int = dataclasses.field(default=16, metadata=_toml("int"))

    def __post_init__(self):
        bracket = self.bracket
        try:
            low, high = (float(b) for b in bracket)
        except (TypeError, ValueError):
            low = high = math.nan
        if not (np.isfinite(low) and np.isfinite(high) and 0.0 <= low < high):
            raise ValueError(f"bracket={shown(bracket)}: give (low, high) with 0 <= low < high, in units of A_c")
        object.__setattr__(self, "bracket", (low, high))
        if isinstance(self.rtol, bool) or not isinstance(self.rtol, (int, float, np.floating)) \
                or not 0.0 < self.rtol < 0.1:
            raise ValueError(f"rtol={shown(self.rtol)} must lie in (0, 0.1); e.g. 1e-3")
        object.__setattr__(self, "rtol", float(self.rtol))
        coarse = self.coarse
        if isinstance(coarse, bool) or not isinstance(coarse, (int, np.integer)) or not 2 <= coarse <= 10_000:
            raise ValueError(f"coarse={shown(coarse)} must be an integer in [2, 10000] (intervals of the coarse pass)")
        object.__setattr__(self, "coarse", int(coarse))


# --- keyword arguments from the fields -------------------------------------------------------

def route_keywords(function: str, kwargs: dict, **targets) -> dict:
    """Split ``kwargs`` by the fields of the dataclasses in ``targets`` (name -> (class, given
    instance or None)) and build each: a given instance is updated with its keywords
    (``dataclasses.replace``).  Returns name -> instance.  An unknown keyword raises TypeError
    naming the closest valid one."""
    owner = {f.name: name for name, (cls, _) in targets.items() for f in dataclasses.fields(cls)}
    unknown = [k for k in kwargs if k not in owner]
    if unknown:
        raise unknown_keyword(function, unknown[0], owner)
    for name, (cls, given) in targets.items():
        if given is not None and not isinstance(given, cls):
            raise TypeError(f"{function}(): {name}={shown(given)} must be a taichi_pend.{cls.__name__} "
                            f"(tp.{cls.__name__}(...)), or give its fields as keywords")
    out = {}
    for name, (cls, given) in targets.items():
        mine = {k: v for k, v in kwargs.items() if owner[k] == name}
        if given is None:
            out[name] = cls(**mine)
        else:  # a class may know better than dataclasses.replace how its fields depend on each other
            out[name] = given.replace(**mine) if hasattr(given, "replace") else dataclasses.replace(given, **mine)
    return out


def keyword_signature(function, *classes, leading=()) -> inspect.Signature:
    """``function``'s signature with the fields of ``classes`` spelled out as keyword-only
    parameters (after ``leading`` names of its own), for ``help()`` and editors."""
    own = inspect.signature(function).parameters
    params = [own[name] for name in leading]
    seen = set(leading)
    for cls in classes:
        for f in dataclasses.fields(cls):
            if f.name in seen:
                continue
            seen.add(f.name)
            default = f.default if f.default is not dataclasses.MISSING else inspect.Parameter.empty
            params.append(inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=default))
    params += [p for name, p in own.items() if name not in seen and p.kind is not inspect.Parameter.VAR_KEYWORD]
    return inspect.Signature(params)
