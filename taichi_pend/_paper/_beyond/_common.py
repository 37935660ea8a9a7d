"""What the experiments beyond the paper share: their N, their members' search and cache key."""

from __future__ import annotations

from ..._scan._thresholds import thresholds_fingerprint
from .._fig5_thresholds import BRACKET, COARSE

__all__ = ["BEYOND_N", "DT", "FREE_BRACKET", "FREE_COARSE", "fingerprint", "search"]

BEYOND_N = (10, 40)
#: The step of the experiments' runs, s
DT = 1e-4
#: The bracket (A / A_c) and coarse pass of the searches without a horizon: wider than the
#: horizon's, whose thresholds lie below A_c; weak instabilities reach 2 A_c,r
FREE_BRACKET, FREE_COARSE = (0.25, 2.5), 18


def fingerprint(cfg: dict) -> str:
    """Cache key of a ``tp.thresholds`` run of ``cfg``: the fingerprint it records."""
    return thresholds_fingerprint(**cfg)


def search(quick: bool, model: str, runs: int) -> dict:
    """``tp.thresholds`` keywords of ``runs`` members at N = 10 and 40, omega in [300, 600] rad/s, l = g."""
    return dict(omega_min=300.0, omega_max=600.0, n_sines=list(BEYOND_N), length=9.8, n_runs=runs, seed=5,
                model=model, bracket=list(BRACKET), coarse=COARSE)

