"""taichi-pend: stochastic stability of an inverted pendulum under a random sum of sines.

Scope: integrate theta'' = (omega0^2 - f(t)) theta with f(t) = sum_i a_i sin(omega_i t + phi_i)
and random omega_i, phi_i, for whole ensembles and parameter grids at once, and compare with the
perturbative critical amplitude A_c = sqrt(2 g omega_max omega_min / (N l)) of da Silva, Prado and
Fernandes.  Nothing initialises Taichi at import; see :func:`init`.
"""

from ._analysis._amplitudes import p_of_amplitude, verified_fraction
from ._analysis._bootstrap import boltzmann_intervals, threshold_intervals
from ._analysis._curves import plot_collapse, plot_critical_amplitude, plot_p_vs_amplitude, plot_vs_ratio
from ._analysis._fits import BoltzmannFit, boltzmann, fit_boltzmann, numerical_critical_amplitude
from ._analysis._member_thresholds import compare_member_thresholds, plot_member_thresholds
from ._analysis._plotting import plot_diagram, plot_diagrams, plot_threshold_map
from ._analysis._stats import wilson_interval
from ._analysis._survival_curves import plot_survival, survival_curve
from ._config import Grid, Numerics, RunOptions, Search
from ._engine import Exponents, MemberResult, lyapunov, simulate
from ._engine._runtime import init, runtime_info
from ._paper._reproduce import experiment_config
from ._physics import critical_amplitude, member_critical_amplitude
from ._scan._io import load, save
from ._scan._predicted import predict_thresholds
from ._scan._shards import merge_shards
from ._scan._survival import scan
from ._scan._thresholds import thresholds
from ._theory import horizon_factor
from ._version import __version__

__all__ = [
    "BoltzmannFit",
    "Exponents",
    "Grid",
    "MemberResult",
    "Numerics",
    "RunOptions",
    "Search",
    "__version__",
    "boltzmann",
    "boltzmann_intervals",
    "compare_member_thresholds",
    "critical_amplitude",
    "experiment_config",
    "fit_boltzmann",
    "horizon_factor",
    "init",
    "load",
    "lyapunov",
    "member_critical_amplitude",
    "merge_shards",
    "numerical_critical_amplitude",
    "p_of_amplitude",
    "plot_collapse",
    "plot_critical_amplitude",
    "plot_diagram",
    "plot_diagrams",
    "plot_member_thresholds",
    "plot_p_vs_amplitude",
    "plot_survival",
    "plot_threshold_map",
    "plot_vs_ratio",
    "predict_thresholds",
    "runtime_info",
    "save",
    "scan",
    "simulate",
    "survival_curve",
    "thresholds",
    "threshold_intervals",
    "verified_fraction",
    "wilson_interval",
]
