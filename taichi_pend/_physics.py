"""The two problems of the paper and the perturbative critical amplitude."""

from __future__ import annotations

import numpy as np

from ._spectra import FREQUENCY_LAWS, mean_inverse_square
from ._validation import as_finite_array, check_amplitude_exponent, check_band, check_choice

__all__ = ["PROBLEMS", "averaged_threshold", "critical_amplitude", "inverse_square_sum", "member_critical_amplitude",
           "micromotion_sums", "omega0_squared"]

PROBLEMS = ("pendulum", "cosmological")


def omega0_squared(problem: str, *, length=9.8, g=9.8):
    """omega0^2 in 1/s^2: g/l for the pendulum (problem II), 1 for the cosmological problem (I)."""
    check_choice("problem", problem, PROBLEMS)
    if problem == "cosmological":
        return np.ones_like(np.asarray(length, dtype=float))
    return np.asarray(g, dtype=float) / np.asarray(length, dtype=float)


def critical_amplitude(*, omega_min, omega_max, n_sines, length=9.8, g=9.8, problem="pendulum",
                       frequency_law="uniform", amplitude_exponent=0.0):
    r"""Perturbative critical amplitude A_c: the paper's equation (Critical_A_c), and its general
    form for other frequency and amplitude laws.

    Averaging theta'' = (omega0^2 - sum_i a_i sin(omega_i t + phi_i)) theta over the fast
    drive (Kapitza) leaves the restoring term omega0^2 - sum_i a_i^2 / (2 omega_i^2); with
    a_i = A c_i and the law's mean M = <c_i^2 omega_i^-2>, the upright state is stable for
    A > A_c with

    .. math:: A_c = \sqrt{\frac{2\,\omega_0^2}{N\,M}}, \qquad
              M = \frac{1}{\omega_{\min}\omega_{\max}} \text{ for the uniform law, } c_i = 1,

    \omega_0^2 = g/l (pendulum) or 1 (cosmological): the paper's sqrt(2 g omega_max omega_min /
    (N l)).  M of the other laws: :func:`taichi_pend._spectra.mean_inverse_square` (closed forms,
    the comb's exact mean, quadrature for the normal band).

    Parameters
    ----------
    omega_min, omega_max : array_like
        Bounds of the uniform frequency distribution, rad/s (broadcast together).
    n_sines : array_like of int
        Number of sines N.
    length, g : array_like
        Pendulum length l (m) and gravity g (m/s^2); unused for the cosmological problem.
    frequency_law : {"uniform", "log-uniform", "normal", "comb"}
        How the omega_i are drawn in [omega_min, omega_max] (see :class:`taichi_pend.Grid`).
    amplitude_exponent : float
        alpha in a_i = A (omega_i / sqrt(omega_min omega_max))^alpha (0: every a_i = A).

    Returns
    -------
    ndarray or float
        A_c in 1/s^2, broadcast over the inputs.
    """
    omega_min = as_finite_array("omega_min", omega_min)
    omega_max = as_finite_array("omega_max", omega_max)
    n = as_finite_array("n_sines", n_sines)
    if np.any(as_finite_array("length", length) <= 0) or np.any(as_finite_array("g", g) <= 0):
        raise ValueError("critical_amplitude needs length > 0 and g > 0")
    omega0_sq = omega0_squared(problem, length=length, g=g)
    if np.any(omega_min <= 0):
        raise ValueError("critical_amplitude needs 0 < omega_min < omega_max")
    check_band(omega_min, omega_max, " in critical_amplitude")
    if np.any(n < 1):
        raise ValueError("critical_amplitude needs n_sines >= 1")
    if np.any(omega0_sq <= 0):
        raise ValueError("critical_amplitude needs length > 0 and g > 0")
    check_choice("frequency_law", frequency_law, FREQUENCY_LAWS)
    alpha = check_amplitude_exponent(float(as_finite_array("amplitude_exponent", amplitude_exponent, ndim=(0,))))
    if frequency_law == "uniform" and alpha == 0.0:
        out = np.sqrt(2.0 * omega0_sq * omega_max * omega_min / n)  # the paper's formula, operation for operation
    else:
        out = np.sqrt(2.0 * omega0_sq / (n * mean_inverse_square(frequency_law, omega_min, omega_max, n, alpha)))
    return float(out) if out.ndim == 0 else out


def member_critical_amplitude(omega, *, n_sines=None, length=9.8, g=9.8, problem="pendulum", weights=None):
    r"""Each member's own perturbative threshold A_c,r: the averaged potential for its own
    frequencies.

    Averaging theta'' = (omega0^2 - A sum_i sin(omega_i t + phi_i)) theta over the fast
    oscillations (Kapitza) gives the effective restoring term omega0^2 - A^2 sum_i 1/(2 omega_i^2),
    whatever the phases; the member stands above

    .. math:: A_{c,r} = \sqrt{\frac{2\,\omega_0^2}{\sum_{i=1}^{N} c_{ri}^2\,\omega_{ri}^{-2}}},

    with a_ri = A c_ri (c = 1: every a_i = A), which is :func:`critical_amplitude` with the
    member's own sum in place of its mean N M over the law.

    Parameters
    ----------
    omega : array_like, shape (..., N)
        The member's angular frequencies omega_i, rad/s (> 0).
    n_sines : array_like of int, shape (...), optional
        Ragged members: member r uses only its first ``n_sines[r]`` columns (default all N).
    length, g, problem
        As for :func:`critical_amplitude` (broadcast over the members).
    weights : array_like, shape of ``omega``, optional
        c_i = a_i / A of each term (default 1).

    Returns
    -------
    ndarray, shape (...)
        A_c,r in 1/s^2.
    """
    omega = as_finite_array("omega", omega)
    if omega.ndim < 1 or omega.shape[-1] < 1:
        raise ValueError(f"omega must hold each member's frequencies along its last axis; got shape {omega.shape}")
    n = omega.shape[-1] if n_sines is None else as_finite_array("n_sines", n_sines)
    if np.any(np.asarray(n) < 1) or np.any(np.asarray(n) > omega.shape[-1]) or np.any(n != np.round(n)):
        raise ValueError(f"n_sines must be integers in [1, {omega.shape[-1]}] (the columns of omega)")
    if np.ndim(n) and np.shape(n) != omega.shape[:-1]:
        raise ValueError(f"n_sines of shape {np.shape(n)} must have omega's shape without its last axis, "
                         f"{omega.shape[:-1]}")
    used = np.arange(omega.shape[-1]) < np.asarray(n)[..., None]
    if np.any(np.where(used, omega, 1.0) <= 0):
        raise ValueError("member_critical_amplitude needs omega > 0")
    if np.any(as_finite_array("length", length) <= 0) or np.any(as_finite_array("g", g) <= 0):
        raise ValueError("member_critical_amplitude needs length > 0 and g > 0")
    c_sq = 1.0
    if weights is not None:
        c = as_finite_array("weights", weights)
        if c.shape != omega.shape:
            raise ValueError(f"weights has shape {c.shape}; give one per term, omega's shape {omega.shape}")
        c_sq = c**2
        if np.any(~np.any(used & (c_sq > 0), axis=-1)):
            raise ValueError("member_critical_amplitude: weights are 0 for every term of a member, which is then "
                             "not driven (no A_c,r); give each member a nonzero weight")
    members = omega.shape[:-1]
    for name, value in (("length", length), ("g", g)):
        try:
            fits = np.broadcast_shapes(np.shape(value), members) == members
        except ValueError:
            fits = False
        if not fits:
            raise ValueError(f"member_critical_amplitude: {name} of shape {np.shape(value)} does not broadcast "
                             f"over the members, shape {members}; give one value or one per member")
    out = averaged_threshold(omega0_squared(problem, length=length, g=g), inverse_square_sum(omega, c_sq, used))
    if not np.all(np.isfinite(out)):
        raise ValueError("member_critical_amplitude: omega (or length, g) so large or small that A_c,r overflows; "
                         "give frequencies in rad/s")
    return out


def inverse_square_sum(omega, c_sq=1.0, used=None):
    """sum_i c_i^2 omega_i^-2 over the last axis of ``omega`` (rad/s; the terms ``used``, a mask
    of its shape, or all of them): what the averaged potential of a member's drive sees."""
    if used is None:
        return (c_sq / omega**2).sum(axis=-1)
    return np.where(used, c_sq / np.where(used, omega, 1.0) ** 2, 0.0).sum(axis=-1)


def micromotion_sums(omega, phi, weights=1.0):
    """S = sum_i c_i sin(phi_i) / omega_i^2 (s^2) and U = sum_i c_i cos(phi_i) / omega_i (s) over
    the last axis (omega in rad/s, phi in rad, c_i = a_i / A the ``weights``): with a_i = A c_i the
    micromotion xi = sum_i (a_i / omega_i^2) sin(omega_i t + phi_i) starts at A S with rate A U."""
    return (weights * np.sin(phi) / omega**2).sum(axis=-1), (weights * np.cos(phi) / omega).sum(axis=-1)


def averaged_threshold(omega0_sq, inverse_sq_sum):
    """sqrt(2 omega0^2 / sum_i omega_i^-2): the amplitude A at which the averaged potential's
    A^2 sum_i 1/(2 omega_i^2) balances omega0^2 (1/s^2), for every a_i = A."""
    return np.sqrt(2.0 * np.asarray(omega0_sq, dtype=float) / inverse_sq_sum)
