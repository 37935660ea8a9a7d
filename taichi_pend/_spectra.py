r"""Frequency spectra of the drive: how the N frequencies are drawn and how the amplitudes
depend on them, and the mean of (a_i / A)^2 omega_i^-2 that the averaged potential needs.

A member's frequencies omega_i come from the uniform numbers u_i of its cell's seed (the same u
for every law, so that laws compare on common random numbers):

* ``"uniform"`` (the paper's): omega = omega_min + (omega_max - omega_min) u;
* ``"log-uniform"``: omega = omega_min (omega_max / omega_min)^u, density 1 / (omega ln(b/a));
* ``"normal"``: a normal band, mean (omega_min + omega_max)/2 and standard deviation
  (omega_max - omega_min)/4, truncated to [omega_min, omega_max] (omega = F^-1(u));
* ``"comb"``: an evenly spaced comb, omega_i = omega_min + (i + 1/2)(omega_max - omega_min)/N,
  the same for every member (its phases are still drawn).

The amplitudes a_i = A (omega_i / omega_ref)^alpha, omega_ref = sqrt(omega_min omega_max) (so
alpha = 0, the default, is the paper's a_i = A).  Averaging over the fast drive (Kapitza) gives
the stability condition sum_i a_i^2 / (2 omega_i^2) > omega0^2, i.e. with the mean
M = <(a_i/A)^2 omega_i^-2> over the law

.. math:: A_c = \sqrt{\frac{2\,\omega_0^2}{N\,M}}, \qquad
          M = \frac{1}{\omega_{\min}\omega_{\max}} \text{ (uniform law, } \alpha = 0),

the paper's formula for the uniform law.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FREQUENCY_LAWS", "frequencies", "mean_inverse_square", "reference_frequency", "term_weights"]

FREQUENCY_LAWS = ("uniform", "log-uniform", "normal", "comb")
#: The normal band's standard deviation in units of the band's width, and its truncation (in
#: standard deviations either side of the centre).
NORMAL_WIDTH = 0.25
NORMAL_CUT = 2.0


def _normal(omega_min, omega_max):
    from scipy import stats

    centre, sd = 0.5 * (omega_min + omega_max), NORMAL_WIDTH * (omega_max - omega_min)
    return stats.truncnorm(-NORMAL_CUT, NORMAL_CUT, loc=centre, scale=sd)


def frequencies(law: str, omega_min: float, omega_max: float, u: np.ndarray) -> np.ndarray:
    """The frequencies (rad/s) of the uniform numbers ``u`` (shape (runs, N), in [0, 1)) under
    ``law``; the uniform law's is the paper's formula, operation for operation."""
    if law == "uniform":
        return omega_min + (omega_max - omega_min) * u
    if law == "log-uniform":
        return omega_min * (omega_max / omega_min) ** u
    if law == "normal":
        return _normal(omega_min, omega_max).ppf(u)
    if law == "comb":
        n = u.shape[-1]
        return np.broadcast_to(omega_min + (np.arange(n) + 0.5) * (omega_max - omega_min) / n, u.shape).copy()
    raise ValueError(f"frequency_law={law!r} is not one of {FREQUENCY_LAWS}")


def reference_frequency(omega_min, omega_max):
    """omega_ref = sqrt(omega_min omega_max) of the amplitude law a_i = A (omega_i/omega_ref)^alpha."""
    return np.sqrt(np.asarray(omega_min, float) * np.asarray(omega_max, float))


def term_weights(omega: np.ndarray, omega_min, omega_max, alpha: float) -> np.ndarray:
    """a_i / A = (omega_i / omega_ref)^alpha for frequencies ``omega`` (any shape)."""
    return (omega / reference_frequency(omega_min, omega_max)) ** alpha


def mean_inverse_square(law: str, omega_min, omega_max, n_sines, alpha: float = 0.0):
    r"""M = <(omega/omega_ref)^(2 alpha) omega^-2> over ``law`` on [omega_min, omega_max] (1/(rad/s)^2).

    Closed forms for the uniform and log-uniform laws (with p = 2 alpha - 2, the integral of
    omega^p over the band), the exact mean over the N teeth of the comb, quadrature for the
    normal band.  Arrays broadcast together; ``n_sines`` matters for the comb only.
    """
    a, b, n = np.broadcast_arrays(np.asarray(omega_min, float), np.asarray(omega_max, float), np.asarray(n_sines))
    ref = reference_frequency(a, b)
    out = np.empty(a.shape)
    for idx in np.ndindex(a.shape):
        lo, hi, r = float(a[idx]), float(b[idx]), float(ref[idx])
        if law == "uniform" and alpha == 0.0:
            out[idx] = 1.0 / (lo * hi)
        elif law in ("uniform", "log-uniform"):
            p = 2.0 * alpha - 2.0 if law == "uniform" else 2.0 * alpha - 3.0
            integral = np.log(hi / lo) if p == -1.0 else (hi ** (p + 1) - lo ** (p + 1)) / (p + 1)
            norm = (hi - lo) if law == "uniform" else np.log(hi / lo)
            out[idx] = integral / norm / r ** (2 * alpha)
        elif law == "comb":
            teeth = frequencies("comb", lo, hi, np.zeros((1, int(n[idx]))))[0]
            out[idx] = float(np.mean((teeth / r) ** (2 * alpha) / teeth**2))
        elif law == "normal":
            from scipy import integrate

            dist = _normal(lo, hi)
            out[idx] = integrate.quad(lambda w, d=dist, r=r: d.pdf(w) * (w / r) ** (2 * alpha) / w**2, lo, hi,
                                      epsabs=0.0, epsrel=1e-12)[0]
        else:
            raise ValueError(f"frequency_law={law!r} is not one of {FREQUENCY_LAWS}")
    return out
