"""Fits and derived quantities of survival curves p(A): the paper's Boltzmann fit and A_c."""

from __future__ import annotations

import dataclasses

import numpy as np

from .._validation import as_finite_array, check_name, shown
from ._stats import require_variables

__all__ = ["BoltzmannFit", "amplitude_dim", "boltzmann", "critical_amplitude_sweep", "fit_boltzmann",
           "numerical_critical_amplitude"]


def boltzmann(A, p_min, p_max, A0, delta):
    r"""Boltzmann sigmoid rising from ``p_min`` (A << A0) to ``p_max`` (A >> A0).

    .. math:: p(A) = p_{\max} + \frac{p_{\min} - p_{\max}}{1 + \exp((A - A_0)/\Delta)}

    This is the usual (Origin) form whose parameters the paper reports (p_min = 0.020,
    p_max = 1.003, A0 = 165.3, Delta = 9.5 for N = 10).  The paper's Eq. (Boltzmann) prints
    p_min and p_max the other way round, which with Delta > 0 would fall instead of rise.
    Every argument is checked to be finite, and ``delta`` nonzero.
    """
    A = as_finite_array("A", A)
    p_min, p_max, A0, delta = (float(as_finite_array(name, value, ndim=(0,))) for name, value in (
        ("p_min", p_min), ("p_max", p_max), ("A0", A0), ("delta", delta)))
    if delta == 0:
        raise ValueError("delta=0: the width of the transition must be nonzero")
    return _sigmoid(A, p_min, p_max, A0, delta)


def _sigmoid(A, p_min, p_max, A0, delta):
    """:func:`boltzmann` without its checks, for the fit's many evaluations."""
    z = np.clip((np.asarray(A, dtype=float) - A0) / delta, -700.0, 700.0)
    return p_max + (p_min - p_max) / (1.0 + np.exp(z))


@dataclasses.dataclass(frozen=True)
class BoltzmannFit:
    """Fitted parameters, their standard errors (same order) and the coefficient of
    determination R^2 of the (unweighted) residuals."""

    p_min: float
    p_max: float
    A0: float
    delta: float
    stderr: tuple
    r_squared: float

    def __call__(self, A):
        return boltzmann(A, self.p_min, self.p_max, self.A0, self.delta)


def fit_boltzmann(A, p, n_runs=None) -> BoltzmannFit:
    """Levenberg-Marquardt fit of :func:`boltzmann` to survival probabilities.

    Parameters
    ----------
    A : array_like, shape (K,)
        Amplitudes (1/s^2), at least 5 distinct values.
    p : array_like, shape (K,)
        Survival probabilities in [0, 1].
    n_runs : int or array_like, optional
        Members behind each p.  Points are then weighted by the binomial standard error at the
        Wilson-shrunk proportion (k + 2) / (n + 4), which stays > 0 at p = 0 or 1.

    Returns
    -------
    BoltzmannFit
        Its ``stderr`` is inf for a parameter the points do not determine (a p that never
        leaves 0 or 1 over A, say), where SciPy cannot estimate the covariance.
    """
    import warnings

    from scipy.optimize import OptimizeWarning, curve_fit

    A = as_finite_array("A", A).ravel()
    p = as_finite_array("p", p).ravel()
    if A.shape != p.shape:
        raise ValueError(f"A and p must have the same length, got {A.size} and {p.size}")
    if np.unique(A).size < 5:
        raise ValueError("fit_boltzmann needs at least 5 distinct amplitudes (4 parameters)")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(p))):
        raise ValueError("A and p must be finite")
    if np.any(p < 0) or np.any(p > 1):
        raise ValueError("p must lie in [0, 1]")
    sigma = None
    if n_runs is not None:
        n = as_finite_array("n_runs", n_runs)
        if n.ndim > 1 or (n.ndim == 1 and n.size != p.size) or np.any(n < 1):
            raise ValueError(f"n_runs={shown(n_runs)} must be the runs behind p (a number >= 1, or one per "
                             "point); leave it out for an unweighted fit")
        n = np.broadcast_to(n, p.shape)
        shrunk = (p * n + 2.0) / (n + 4.0)
        sigma = np.sqrt(shrunk * (1.0 - shrunk) / n)
    order = np.argsort(A)
    # start: A0 where p crosses its midpoint, width a tenth of the range
    mid = 0.5 * (p.min() + p.max())
    A0_guess = float(np.interp(mid, np.maximum.accumulate(p[order]), A[order]))
    span = float(A.max() - A.min())
    p0 = [p.min(), p.max(), A0_guess, span / 10.0]
    with warnings.catch_warnings():  # an undetermined parameter: inf in stderr says it
        warnings.simplefilter("ignore", OptimizeWarning)
        popt, pcov = curve_fit(_sigmoid, A, p, p0=p0, sigma=sigma, absolute_sigma=sigma is not None,
                               method="lm", maxfev=20000)
    resid = p - _sigmoid(A, *popt)
    ss_tot = float(np.sum((p - p.mean()) ** 2))
    r2 = 1.0 - float(np.sum(resid**2)) / ss_tot if ss_tot > 0 else float("nan")
    return BoltzmannFit(*map(float, popt), stderr=tuple(map(float, np.sqrt(np.diag(pcov)))),
                        r_squared=r2)


def numerical_critical_amplitude(ds, *, dim: str = "amplitude", var: str = "p"):
    """The smallest amplitude with p = 1, along ``dim`` of a scan (NaN where none reaches 1).

    This is the paper's numerical A_c (section 3.1): on a sweep that shares its random draws
    across amplitudes (as :func:`taichi_pend.scan` does), the first A where every member survives.

    Parameters
    ----------
    ds : xarray.Dataset
        A scan with an amplitude-like dimension ``dim`` (``"amplitude"`` or ``"amplitude_ratio"``).
    dim : str
    var : str

    Returns
    -------
    xarray.DataArray
        Over the remaining dimensions, in units of ``dim``.  Use ``ds.A`` to convert a ratio.
    """
    check_name("var", var)
    check_name("dim", dim)
    require_variables(ds, (var,), "numerical_critical_amplitude")
    if dim not in ds.dims:
        raise ValueError(f"dim={dim!r}: the dataset has no such dimension; its dimensions are {tuple(ds.dims)}")
    da = ds[var].sortby(dim)
    full = da >= 1.0
    values = da[dim]
    return values.where(full).min(dim).rename(f"numerical_critical_{dim}")


def amplitude_dim(ds) -> str:
    """The amplitude-like dimension of a sweep: ``"amplitude_ratio"`` or ``"amplitude"``.

    Raises
    ------
    ValueError
        If ``ds`` has neither dimension.
    """
    for dim in ("amplitude_ratio", "amplitude"):
        if dim in ds.dims:
            return dim
    raise ValueError(f"the dataset has no amplitude or amplitude_ratio dimension (dims {tuple(ds.dims)}); "
                     "scan with a sequence of amplitude or amplitude_ratio")


def critical_amplitude_sweep(ds):
    """Numerical and perturbative A_c against N, from a sweep over n_sines and the amplitude.

    Parameters
    ----------
    ds : xarray.Dataset
        A scan with dims (n_sines, amplitude_ratio) or (n_sines, amplitude), like the paper's
        Figs. 5 and 6 (n_sines may also be a scalar coordinate).

    Returns
    -------
    n : ndarray of int, shape (K,)
        Number of sines N.
    numerical : ndarray, shape (K,)
        :func:`numerical_critical_amplitude` converted to 1/s^2 (NaN where p never reached 1).
    analytic : ndarray, shape (K,)
        The perturbative A_c of the scan (the ``A_c`` variable), 1/s^2.
    """
    dim = amplitude_dim(ds)
    numerical = numerical_critical_amplitude(ds, dim=dim)
    analytic = ds.A_c.isel({dim: 0})
    if dim == "amplitude_ratio":
        numerical = numerical * analytic
    return tuple(np.atleast_1d(np.asarray(x)) for x in (ds.n_sines.values, numerical.values, analytic.values))
