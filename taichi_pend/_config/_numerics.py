"""How one ensemble is integrated (:class:`Numerics`), and the limits the integration checks
its inputs against."""

from __future__ import annotations

import dataclasses
import math
import numbers

from .._validation import check_choice, check_positive, check_positive_int, shown
from ._keywords import keywords_checked, toml_key

__all__ = ["DEFAULT_RESYNC", "MAX_EXCITATION_TOL", "MAX_OMEGA_DT", "MAX_STEPS", "MAX_STIFFNESS_DT", "MAX_THETA_STEP",
           "METHODS", "MODELS", "Numerics", "PRECISIONS"]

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


@keywords_checked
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

    dt: float = dataclasses.field(default=1e-4, metadata=toml_key("number"))
    n_steps: int = dataclasses.field(default=100_000, metadata=toml_key("int"))
    theta0: float = dataclasses.field(default=math.pi / 180, metadata=toml_key("number"))
    dtheta0: float = dataclasses.field(default=0.0, metadata=toml_key("number"))
    model: str = dataclasses.field(default="linear", metadata=toml_key("str"))
    method: str = dataclasses.field(default="recurrence", metadata=toml_key("str"))
    precision: str = dataclasses.field(default="float64", metadata=toml_key("str"))
    resync_every: int | None = dataclasses.field(default=None, metadata=toml_key("int"))
    excitation_tol: float = dataclasses.field(default=1e-10, metadata=toml_key("number"))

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

