"""Whether members stand at an amplitude, as a threshold search asks it (:func:`stands_at`): by
the criterion of its :class:`~taichi_pend.Search`, survival to the horizon or the exponents of
the linearised equation; and what the engine's launches report to the search (:class:`Notices`).
"""

from __future__ import annotations

import numpy as np

from .._engine import exponent_run, integrate

__all__ = ["Notices", "stands_at"]


def stands_at(members, a_c, ratios, rows, numerics, n_values, weights=None, notices=None,
              criterion: str = "horizon") -> np.ndarray:
    """Whether members ``rows`` stand at amplitude ``ratios * a_c`` (one launch): survive tau_max
    (``criterion`` "horizon"), or, from an exponent run (:func:`taichi_pend.lyapunov`), their
    finite-run exponent lies below its tolerance ("exponent") or their slow part oscillates, two
    zero crossings of theta or more ("rotation"), or their state shrinks over the run's second
    half ("decay": the late exponent is negative).  ``weights``: a_i / A per term, where the
    amplitudes depend on the frequencies; ``notices``: what the engine tells of the kernels it
    compiles goes there, see :class:`Notices`."""
    amp = (ratios * a_c[rows])[:, None]
    if weights is not None:
        amp = amp * weights[rows]
    # rows of one member share its excitation: the subset's first row of it
    shared = members.excitation[rows]
    _, first, inverse = np.unique(shared, return_index=True, return_inverse=True)
    subset = members.subset(rows, amp=amp, excitation=first[inverse.ravel()].astype(np.int64))
    # a member's amplitudes share its excitation, unless the amplitudes are per term
    if criterion in ("exponent", "rotation", "decay"):
        exps = exponent_run(subset, numerics, late=criterion == "decay", n_values=n_values, shared=weights is None,
                            progress=notices)
        if criterion == "decay":
            return exps.decays
        return exps.stable if criterion == "exponent" else exps.crossings >= 2
    return ~integrate(subset, numerics, n_values=n_values, shared=weights is None, progress=notices).fell


class Notices:
    """The progress a search's launches report to: the search counts launches itself
    (``bar.add``), so the engine's member-steps are dropped, and what it says of the kernels it
    compiles goes to ``bar`` (``compiling``, ``kernels_ready``, where the bar has them)."""

    def __init__(self, bar):
        self.compiling = getattr(bar, "compiling", None)
        self.kernels_ready = getattr(bar, "kernels_ready", None)

    def update(self, member_steps) -> None:
        pass
