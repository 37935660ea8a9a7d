"""The two problems of the paper and the perturbative critical amplitude."""

from __future__ import annotations

import numpy as np

from ._validation import as_finite_array, check_choice

__all__ = ["PROBLEMS", "critical_amplitude", "omega0_squared"]

PROBLEMS = ("pendulum", "cosmological")


def omega0_squared(problem: str, *, length=9.8, g=9.8):
    """omega0^2 in 1/s^2: g/l for the pendulum (problem II), 1 for the cosmological problem (I)."""
    check_choice("problem", problem, PROBLEMS)
    if problem == "cosmological":
        return np.ones_like(np.asarray(length, dtype=float))
    return np.asarray(g, dtype=float) / np.asarray(length, dtype=float)


def critical_amplitude(*, omega_min, omega_max, n_sines, length=9.8, g=9.8, problem="pendulum"):
    r"""Perturbative critical amplitude A_c: the paper's equation (Critical_A_c).

    .. math:: A_c = \sqrt{\frac{2\,\omega_0^2\,\omega_{\max}\,\omega_{\min}}{N}},
              \qquad \omega_0^2 = g/l \text{ (pendulum) or } 1 \text{ (cosmological)},

    i.e. sqrt(2 g omega_max omega_min / (N l)) for the pendulum.  A >= A_c is the
    mean-field stability condition omega0^2 < N A^2 / (2 omega_max omega_min).

    Parameters
    ----------
    omega_min, omega_max : array_like
        Bounds of the uniform frequency distribution, rad/s (broadcast together).
    n_sines : array_like of int
        Number of sines N.
    length, g : array_like
        Pendulum length l (m) and gravity g (m/s^2); unused for the cosmological problem.

    Returns
    -------
    ndarray or float
        A_c in 1/s^2, broadcast over the inputs.
    """
    wmin = as_finite_array("omega_min", omega_min)
    wmax = as_finite_array("omega_max", omega_max)
    n = as_finite_array("n_sines", n_sines)
    if np.any(as_finite_array("length", length) <= 0) or np.any(as_finite_array("g", g) <= 0):
        raise ValueError("critical_amplitude needs length > 0 and g > 0")
    w0 = omega0_squared(problem, length=length, g=g)
    if np.any(wmin <= 0) or np.any(wmax <= wmin):
        raise ValueError("critical_amplitude needs 0 < omega_min < omega_max")
    if np.any(n < 1):
        raise ValueError("critical_amplitude needs n_sines >= 1")
    if np.any(w0 <= 0):
        raise ValueError("critical_amplitude needs length > 0 and g > 0")
    out = np.sqrt(2.0 * w0 * wmax * wmin / n)
    return float(out) if out.ndim == 0 else out
