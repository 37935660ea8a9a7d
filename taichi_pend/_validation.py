"""Input checks shared by the public entry points.

Every check raises :class:`ValueError` naming the parameter, the offending value and
what to do instead, so that no Taichi traceback ever reaches a user for bad input.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = [
    "shown",
    "check_name",
    "as_finite_array",
    "check_choice",
    "check_positive",
    "check_positive_int",
    "check_seed",
    "as_seed_sequence",
    "MAX_AMPLITUDE_EXPONENT",
    "check_amplitude_exponent",
    "check_band",
    "check_damping",
]


def shown(value) -> str:
    """``repr(value)`` on one line, cut to 60 characters, for an error message."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:57] + "..."


def check_name(name: str, value) -> str:
    """A variable or dimension name: a string, else TypeError naming the parameter."""
    if not isinstance(value, str):
        raise TypeError(f"{name}={shown(value)} must be a name (a string)")
    return value


def check_choice(name: str, value, choices) -> str:
    """Return ``value`` if it is one of ``choices``, else raise a ValueError listing them."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(
            f"{name}={shown(value)} is not supported; use one of {', '.join(map(repr, choices))}"
        )
    return value


def check_positive(name: str, value, *, allow_zero: bool = False) -> float:
    """A finite real number > 0 (or >= 0 with ``allow_zero``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}={shown(value)} must be a real number")
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"{name}={value} must be finite (got NaN or inf)")
    if value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name}={value} must be {bound}")
    return value


def check_positive_int(name: str, value, *, minimum: int = 1, maximum: int | None = None) -> int:
    """An integer >= ``minimum`` (and <= ``maximum``); floats with an integral value are refused
    (say what you mean)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(
            f"{name}={shown(value)} must be an integer >= {minimum} (got {type(value).__name__})"
        )
    if value < minimum:
        raise ValueError(f"{name}={int(value)} must be an integer >= {minimum}")
    if maximum is not None and value > maximum:
        raise ValueError(f"{name}={int(value)} is more than {maximum:,}, the most accepted")
    return int(value)


def as_finite_array(name: str, value, *, dtype=np.float64, ndim: tuple[int, ...] | None = None):
    """Convert to an array of ``dtype`` and refuse NaN, inf, non-numeric data and wrong ranks."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric, got {shown(value)}") from None
    if np.iscomplexobj(raw):
        raise ValueError(f"{name} has complex values ({shown(value)}); give real numbers")
    if raw.dtype.kind not in "biuf":  # strings, objects (None, dicts, ragged lists): not numbers
        raise ValueError(f"{name} must be numeric, got {shown(value)}")
    arr = raw.astype(dtype)
    if ndim is not None and arr.ndim not in ndim:
        raise ValueError(
            f"{name} must have {' or '.join(map(str, ndim))} dimension(s), got shape {arr.shape}"
        )
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(
            f"{name} contains NaN or inf (first at index {tuple(int(i) for i in bad)}); "
            "pass finite values"
        )
    return arr


def check_seed(seed):
    """None (fresh entropy), a non-negative int, or a numpy SeedSequence; returned unchanged."""
    if isinstance(seed, np.random.SeedSequence) or seed is None:
        return seed
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ValueError(f"seed={shown(seed)} must be None, a non-negative int or a numpy SeedSequence")
    return seed


def as_seed_sequence(seed) -> np.random.SeedSequence:
    """The root SeedSequence of ``seed`` (see :func:`check_seed`); None draws fresh entropy."""
    seed = check_seed(seed)
    if isinstance(seed, np.random.SeedSequence):
        return seed
    return np.random.SeedSequence() if seed is None else np.random.SeedSequence(int(seed))


# --- rules of the physics' parameters, one function each, for every entry point ------------------

#: Largest |alpha| of the amplitude law a_i = A (omega_i / omega_ref)^alpha.
MAX_AMPLITUDE_EXPONENT = 10


def check_amplitude_exponent(value) -> float:
    """``value`` as a float if it is a real number in [-MAX_AMPLITUDE_EXPONENT, MAX_AMPLITUDE_EXPONENT]."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) \
            or abs(value) > MAX_AMPLITUDE_EXPONENT:
        raise ValueError(f"amplitude_exponent={shown(value)} must be a real number in [-{MAX_AMPLITUDE_EXPONENT}, "
                         f"{MAX_AMPLITUDE_EXPONENT}] (alpha in a_i = A (omega_i / omega_ref)^alpha; 0: every a_i = A)")
    return float(value)


def check_damping(value) -> None:
    """Refuse a friction rate gamma below 0 (``value``: a number or an array of them, 1/s)."""
    if np.any(np.asarray(value) < 0):
        raise ValueError(f"damping must be >= 0 (the friction rate gamma in 1/s; 0: none), got {shown(value)}")


def check_band(omega_min, omega_max, where: str = "") -> None:
    """Refuse a frequency band with omega_min >= omega_max (arrays broadcast together, rad/s);
    ``where`` says where the band is ("in a grid cell")."""
    low, high = np.broadcast_arrays(np.asarray(omega_min, dtype=float), np.asarray(omega_max, dtype=float))
    bad = low >= high
    if np.any(bad):
        i = tuple(int(x) for x in np.argwhere(bad)[0])
        raise ValueError(f"omega_min={low[i]:g} >= omega_max={high[i]:g}{where}; every band needs "
                         "0 < omega_min < omega_max (choose omega_min values all below the omega_max values)")
