r"""Beyond the paper: what friction does, how much of the members' spread of thresholds their
own frequencies explain, whether survival lasts past the paper's horizon, and other spectra.
Each experiment is one module with its configuration, cache key, analysis, figure and report
section (``taichi-pend reproduce --only beyond``): ``_damping``, ``_own``, ``_survival``,
``_spectra``; and ``_horizon`` and ``_exponents`` (``--only theory``).

* ``damping``: every member's threshold A*_r at N = 10 and 40, omega in [300, 600] rad/s,
  l = g, for friction rates gamma from 0 to 1.5 1/s; A0 / A_c (the median threshold, with its
  bootstrap interval) and p at A = A_c (Wilson interval) against gamma, beside the time the
  undriven pendulum takes to fall (friction slows it: from gamma ~ 1.7 1/s on it stands the
  10 s of tau_max even undriven, and A0 is no longer defined within the horizon).
* ``own_thresholds``: the members of the ``thresholds`` experiment at N = 10 and 40, each
  threshold A*_r against the member's own averaged-potential threshold A_c,r =
  sqrt(2 omega0^2 / sum_i c_ri^2 omega_ri^-2), here with every c = 1
  (:func:`taichi_pend.compare_member_thresholds`).
* ``survival``: the Fig. 5a sweep with every member's fall step; S(t) = P(tau > t) of its cells
  (:func:`taichi_pend.survival_curve`), and the share of the members standing at tau_max / 2
  that fall before tau_max.
* ``horizon`` (the group ``theory``, not in ``beyond``: several times its cost): the measured A0
  beside ``tp.predict_thresholds``' and the horizon factor over tau_max, theta0, gamma and N.
* ``exponents`` (the group ``theory``): each member's Lyapunov exponent and rotation number over
  A / A_c,r against the averaged equation's, and the thresholds of the three criteria without
  a horizon (``Search.criterion``: rotation, exponent and, damped, decay) over the run's length.
* ``spectra``: every member's threshold at N = 10 and 40 for other frequency laws and
  amplitude exponents (:data:`SPECTRA`), A0 against each law's general A_c and against the
  paper's uniform-law formula.
"""

from ._common import BEYOND_N, fingerprint
from ._damping import (
    DAMPING,
    damping_analysis,
    damping_config,
    damping_figure,
    damping_fingerprint,
    damping_report,
    damping_run,
    undriven_fall,
)
from ._exponents import (
    EXPONENTS,
    exponents_analysis,
    exponents_config,
    exponents_figure,
    exponents_fingerprint,
    exponents_report,
    exponents_run,
)
from ._horizon import (
    HORIZON,
    horizon_analysis,
    horizon_config,
    horizon_figure,
    horizon_fingerprint,
    horizon_report,
    horizon_run,
)
from ._own import own_analysis, own_config, own_figure, own_report
from ._spectra import (
    SPECTRA,
    spectra_analysis,
    spectra_config,
    spectra_figure,
    spectra_fingerprint,
    spectra_report,
    spectra_run,
)
from ._survival import SURVIVAL_RATIOS, survival_analysis, survival_config, survival_figure, survival_report

__all__ = ["BEYOND_N", "DAMPING", "EXPONENTS", "HORIZON", "SPECTRA", "SURVIVAL_RATIOS", "damping_analysis",
           "damping_config", "damping_figure", "damping_fingerprint", "damping_report", "damping_run",
           "exponents_analysis", "exponents_config", "exponents_figure", "exponents_fingerprint", "exponents_report",
           "exponents_run", "fingerprint", "horizon_analysis", "horizon_config", "horizon_figure",
           "horizon_fingerprint", "horizon_report", "horizon_run", "own_analysis", "own_config", "own_figure",
           "own_report", "spectra_analysis", "spectra_config", "spectra_figure", "spectra_fingerprint",
           "spectra_report", "spectra_run", "survival_analysis", "survival_config", "survival_figure",
           "survival_report", "undriven_fall"]
