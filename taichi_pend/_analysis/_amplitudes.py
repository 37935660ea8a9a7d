"""What members' thresholds (:func:`taichi_pend.thresholds`) say: p at any amplitude, the
verified share, and the search bracket(s) of a result, including results that join searches of
several brackets along ``n_sines`` (:func:`join_searches`, the format this module reads)."""

from __future__ import annotations

import hashlib
import json

import numpy as np

from .._validation import as_finite_array
from ._bracket import INSIDE, stands
from ._stats import require_members, require_variables, wilson_interval

__all__ = ["bracket_text", "combined_fingerprint", "join_searches", "p_of_amplitude", "require_thresholds",
           "search_bracket", "verified_fraction"]


def combined_fingerprint(fingerprints) -> str:
    """The ``config_fingerprint`` of runs joined by :func:`join_searches`: the SHA-256 of theirs,
    in order."""
    return hashlib.sha256(json.dumps(list(fingerprints)).encode()).hexdigest()


def join_searches(datasets):
    """Thresholds of the same cells and runs for different N, each searched over its own
    bracket, as one dataset along ``n_sines``.

    Parameters
    ----------
    datasets : sequence of xarray.Dataset
        Results of :func:`taichi_pend.thresholds` on the same cells and runs, one N each.

    Returns
    -------
    xarray.Dataset
        The runs along ``n_sines``.  The attributes they share are kept; ``bracket`` and
        ``coarse`` become the variables ``bracket_low``, ``bracket_high`` (A / A_c) and
        ``coarse`` over ``n_sines`` (which :func:`search_bracket` reads); ``config_fingerprint``
        is :func:`combined_fingerprint` of the runs'.
    """
    import xarray as xr

    out = xr.concat(datasets, dim="n_sines", combine_attrs="drop_conflicts")
    for name in ("bracket", "coarse"):
        out.attrs.pop(name, None)  # kept by drop_conflicts where the runs agree: per N below
    n = out.n_sines
    out["bracket_low"] = xr.DataArray([float(d.attrs["bracket"][0]) for d in datasets], coords={"n_sines": n},
                                      attrs={"long_name": "bottom of the search bracket", "units": "A_c"})
    out["bracket_high"] = xr.DataArray([float(d.attrs["bracket"][1]) for d in datasets], coords={"n_sines": n},
                                       attrs={"long_name": "top of the search bracket", "units": "A_c"})
    out["coarse"] = xr.DataArray([int(d.attrs["coarse"]) for d in datasets], coords={"n_sines": n},
                                 attrs={"long_name": "intervals of the coarse pass"})
    out.attrs.update(config_fingerprint=combined_fingerprint(d.attrs["config_fingerprint"] for d in datasets),
                     created=datasets[0].attrs["created"])
    return out


def verified_fraction(ds) -> float:
    """The share of the members inside the search bracket that passed the verification of
    :func:`taichi_pend.thresholds` (standing at A*(1 + 2 rtol), falling at A*(1 - 2 rtol));
    NaN if no member lies inside.

    Parameters
    ----------
    ds : xarray.Dataset
        A result of :func:`taichi_pend.thresholds` (its ``bracket_status`` and ``verified``), a
        merge of its shards, or a join of several searches.

    Returns
    -------
    float
        Members verified over members inside the bracket, in [0, 1].
    """
    require_thresholds(ds, ("bracket_status", "verified"), "verified_fraction", whole=False)  # info on a shard
    inside = ds.bracket_status.values == INSIDE
    return float(ds.verified.values[inside].mean()) if inside.any() else float("nan")


def search_bracket(ds):
    """(low, high): the search bracket of a thresholds dataset in units of A_c, as floats, or
    as DataArrays over ``n_sines`` where the dataset joins searches of several brackets (its
    variables ``bracket_low`` and ``bracket_high``, see :func:`join_searches`)."""
    if "bracket_high" in ds and "bracket_low" in ds:
        return ds.bracket_low, ds.bracket_high
    if "bracket" not in ds.attrs:
        raise ValueError("ds has no search bracket: give a result of taichi_pend.thresholds with its bracket "
                         "attribute, or with the variables bracket_low and bracket_high (keep them when selecting "
                         "variables)")
    low, high = (float(b) for b in ds.attrs["bracket"])
    return low, high


def bracket_text(ds) -> str:
    """The search bracket(s) of ``ds`` in words, e.g. "[0, 3] A_c" or "[0, 3] A_c at N = 10,
    [0, 1.5] A_c at N = 100"."""
    low, high = search_bracket(ds)
    if isinstance(low, float):
        return f"[{low:g}, {high:g}] A_c"
    return ", ".join(f"[{float(low.sel(n_sines=n)):g}, {float(high.sel(n_sines=n)):g}] A_c at N = {int(n)}"
                     for n in low.n_sines.values)


def require_thresholds(ds, names, function: str, *, whole: bool = True) -> None:
    """Refuse ``ds`` unless it is a :func:`taichi_pend.thresholds` result holding ``names`` over
    its ``run`` dimension (a variable subset may have dropped them) and, with ``whole``, every
    member it describes (not a shard, not an empty selection: :func:`._stats.require_members`)."""
    require_variables(ds, names, function, what="a result of taichi_pend.thresholds", dims=("run",))
    if whole:
        require_members(ds, function)


def p_of_amplitude(ds, A, *, confidence: float = 0.95):
    r"""p(A) = #{r : A*_r <= A} / n_runs of every cell, with Wilson bounds.

    A member stands at its threshold ``A_star`` and above it; where survival is not monotone in
    A (narrow fall windows above the threshold, which the search does not see, or below it), p
    from thresholds differs from a direct scan at that amplitude for those members only (their
    fraction is the ``verified`` variable's complement, to the search's resolution).  Members
    outside the search bracket count where that is known (those standing at its bottom stand at
    every A inside it, those falling at its top fall at every A inside it); outside the bracket
    p is NaN (that of each N where ``ds`` joins searches of several brackets, as its variables
    ``bracket_low`` and ``bracket_high`` over ``n_sines`` say: :func:`join_searches`).

    Parameters
    ----------
    ds : xarray.Dataset
        A result of :func:`taichi_pend.thresholds`.
    A : float or 1-D array_like
        Amplitudes in 1/s^2 (the same for every cell), a new dimension ``amplitude``.
    confidence : float
        Coverage of the Wilson interval.

    Returns
    -------
    xarray.Dataset
        ``p``, ``p_low``, ``p_high`` and ``n_survived`` over the cells' dimensions and
        ``amplitude``.
    """
    import xarray as xr

    require_thresholds(ds, ("A_star", "bracket_status", "A_c"), "p_of_amplitude")
    A = np.atleast_1d(as_finite_array("A", A, ndim=(0, 1)))
    amp = xr.DataArray(A, dims="amplitude", coords={"amplitude": A}, attrs={"units": "1/s^2"})
    low, high = search_bracket(ds)
    n_survived = stands(ds.bracket_status, ds.A_star, amp).sum("run")
    n = int(ds.sizes["run"])
    inside = (amp >= low * ds.A_c) & (amp <= high * ds.A_c)
    p_low, p_high = wilson_interval(n_survived.values, n, confidence)
    out = xr.Dataset({
        "p": (n_survived / n).where(inside),
        "p_low": n_survived.copy(data=p_low).where(inside),
        "p_high": n_survived.copy(data=p_high).where(inside),
        "n_survived": n_survived.where(inside, -1),
    })
    out.p.attrs["long_name"] = "survival probability from the members' thresholds"
    return out
