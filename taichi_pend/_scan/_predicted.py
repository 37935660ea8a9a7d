r"""What the averaged dynamics predicts for every member's threshold: :func:`predict_thresholds`.

A member of a threshold search is its frequencies and phases (drawn from the seed, as by the
search) and its start (theta0, theta0').  The averaged equation of its slow part (``_theory``)
needs three numbers of it: its own A_c,r, and the sums S = sum_i c_i sin(phi_i) / omega_i^2 and
U = sum_i c_i cos(phi_i) / omega_i through which the drive's micromotion sets the slow part's
start (:func:`taichi_pend._theory.slow_start`).  The prediction runs the search of
``tp.thresholds`` (the same coarse pass and bisection, :func:`._thresholds.search_ratios`) with
:func:`taichi_pend._theory.averaged_stands` in place of the kernels: no kernel runs.
"""

from __future__ import annotations

import ast
import dataclasses

import numpy as np

from .._analysis._bracket import INSIDE
from .._config import PENDULUM_AXES, Grid, Numerics, Search, keyword_signature, route_keywords
from .._engine import _runtime
from .._physics import micromotion_sums
from .._theory import averaged_stands, slow_start
from ._chunked_run import Outcome, config_fingerprint, default_max_memory
from ._thresholds import (
    member_draw_sums,
    members_critical_amplitudes,
    search_dataset,
    search_identity,
    search_plan,
    search_ratios,
)

__all__ = ["predict_thresholds", "predicted_ratios"]

#: The per-pendulum parameters (``PENDULUM_AXES``) the averaged equation takes; a prediction
#: refuses a nonzero value of any other.
MODELLED_AXES = ("damping",)

#: What a prediction records as the way it was made.
PREDICTED_BY = "the averaged (Kapitza) equation of each member's slow part (taichi_pend._theory)"


def predict_thresholds(grid=None, *, numerics: Numerics | None = None, search: Search | None = None,
                       **parameters):
    r"""Every member's threshold as the averaged dynamics predicts it, for the members a threshold
    search has (the same draws) or had (from its result).

    Member r's slow part obeys Theta'' + gamma Theta' = omega0^2 G(Theta) with r = A / A_c,r
    (``taichi_pend._theory``), started from (Theta_0, Theta_0') that theta0 and theta0' imply
    through the member's micromotion: for the linear model

    .. math:: \Theta_0 = \frac{\theta_0}{1 + A S_r}, \qquad
              \Theta_0' = \frac{\theta_0' - \Theta_0 A U_r}{1 + A S_r},

    S_r = sum_i c_i sin(phi_i) / omega_i^2, U_r = sum_i c_i cos(phi_i) / omega_i (a_i = A c_i).
    The member is predicted to stand at A if abs(Theta) < pi/2 up to the horizon T = n_steps dt;
    its predicted threshold is the upper edge of that, found by the search of
    :func:`taichi_pend.thresholds` (the same bracket, coarse pass and bisection to ``rtol``).
    The drive's velocity A U_r g(Theta_0) at the start is what the averaged potential alone
    (A_c,r times :func:`taichi_pend.horizon_factor`) does not see: it spreads the members'
    thresholds about r* A_c,r, and so sets the width of p(A) as much as the spread of A_c,r.

    Parameters
    ----------
    grid : Grid or xarray.Dataset, optional
        The search's grid, or a result of :func:`taichi_pend.thresholds` (or its file, loaded
        with :func:`taichi_pend.load`): then its configuration, seed included, is read from it
        (and checked against its ``config_fingerprint``), and no other argument is given.
    numerics, search, **parameters
        As for :func:`taichi_pend.thresholds`.

    Returns
    -------
    xarray.Dataset
        The variables of a thresholds result but ``verified``, predicted: per member ``A_star``
        (NaN outside the bracket), ``bracket_status`` and ``A_c_member``; per cell ``A0``,
        ``A_numerical``, ``A_quantile`` and ``A_c``.  The predicted p(A) is the share of
        members whose ``A_star`` lies below A (:func:`taichi_pend.p_of_amplitude` reads it as it
        reads a measured result).  Attributes: a thresholds result's (its
        ``config_fingerprint`` is the search's), and ``predicted_by``.
    """
    arch = None
    if grid is not None and not isinstance(grid, Grid):
        if numerics is not None or search is not None or parameters:
            raise TypeError("predict_thresholds(result): the result holds the configuration; give no other "
                            "argument (or pass the configuration alone, as to tp.thresholds)")
        result = grid
        parameters, arch = _configuration_of(result)
        grid = None
    try:
        made = route_keywords("predict_thresholds", parameters, grid=(Grid, grid), numerics=(Numerics, numerics),
                              search=(Search, search))
    except (TypeError, ValueError) as exc:
        if arch is None:
            raise
        raise ValueError(f"predict_thresholds: grid: the result's configuration is refused ({exc})") from None
    grid, numerics, search = made["grid"], made["numerics"], made["search"]
    if search.criterion != "horizon":
        raise ValueError(f"predict_thresholds: criterion={search.criterion!r}: the prediction is of the horizon's "
                         "thresholds; without a horizon the averaged equation's threshold is each member's own "
                         "A_c,r (a thresholds result's A_c_member)")
    unmodelled = [name for name in PENDULUM_AXES
                  if name not in MODELLED_AXES and np.any(np.asarray(getattr(grid, name)) != 0)]
    if unmodelled:
        raise ValueError(f"predict_thresholds: {unmodelled[0]} != 0: the averaged equation of the prediction has no "
                         f"term of it; leave {unmodelled[0]} at 0 (tp.thresholds measures it)")
    plan = search_plan(grid, numerics, search)
    plan = dataclasses.replace(plan, arch=arch or _runtime.ensure_init())
    fingerprint = config_fingerprint(search_identity(plan, search))
    if arch is not None and fingerprint != result.attrs["config_fingerprint"]:
        raise ValueError("predict_thresholds: grid: the configuration read from the result does not give its "
                         "config_fingerprint (were its attributes changed?); pass the search's parameters as keywords")
    _check_memory(plan)
    ratio, status = _predicted_ratios(plan, search)
    shape = (plan.n_cells, plan.n_runs)
    outcome = Outcome(plan=plan, arrays={"ratio": ratio.reshape(shape), "status": status.reshape(shape),
                                         "verified": np.zeros(shape, bool)},
                      computed=np.ones(plan.n_cells, bool), fingerprint=fingerprint, arch=plan.arch, shard=None)
    ds = search_dataset(outcome, search).drop_vars("verified")
    ds.attrs["title"] = "taichi-pend critical amplitudes member by member, predicted"
    ds.attrs["predicted_by"] = PREDICTED_BY
    return ds


predict_thresholds.__signature__ = keyword_signature(predict_thresholds, Grid, Numerics, Search, leading=("grid",))


def _check_memory(plan) -> None:
    """Refuse a prediction whose members (all held at once: their draws, sums and the search's
    state; 4.1 kB each measured at N = 3 and 30, taken as 8 (4 N + 560) bytes, 4.6 to 5.4 kB)
    need more than a scan's default memory budget."""
    need = plan.n_members * 8 * (4 * plan.n_max + 560)
    budget = default_max_memory()
    if need > budget:
        raise ValueError(f"predict_thresholds: n_runs={plan.n_runs}: the prediction holds its {plan.n_members} "
                         f"members at once, ~{need / 2**20:.0f} MiB, more than a scan's budget (a quarter of the "
                         f"memory available now, {budget / 2**20:.0f} MiB); lower n_runs or the grid's size")


def _member_sums(plan):
    """A_c,r (1/s^2), S (s^2) and U (s) of every member of every cell, each (n_cells * n_runs,),
    from the cells' draws (drawn again on the host, as the search drew them)."""
    s, u = np.array(member_draw_sums(plan, micromotion_sums)).reshape(plan.n_cells, 2, plan.n_runs).transpose(1, 0, 2)
    return members_critical_amplitudes(plan).reshape(-1), s.reshape(-1), u.reshape(-1)


def _predicted_ratios(plan, search: Search):
    """The predicted upper edges (ratios A/A_c; NaN outside the bracket) and statuses of every
    member of ``plan``, each (n_cells * n_runs,)."""
    a_c_member, s, u = _member_sums(plan)
    per_member = lambda a: np.repeat(np.asarray(a, float).reshape(-1), plan.n_runs)  # noqa: E731
    return predicted_ratios(per_member(plan.a_c), a_c_member, s, u, per_member(plan.cells["omega0_sq"]),
                            per_member(plan.cells["damping"]), plan.numerics, search)


def predicted_ratios(a_c, a_c_member, sin_sum, cos_sum, omega0_sq, damping, numerics: Numerics, search: Search):
    """The predicted upper edges (ratios A / a_c; NaN outside the bracket) and statuses of members
    given by their A_c (the ratios' unit), own A_c,r, S, U, omega0^2 and gamma (arrays (M,)), for
    the numerics' theta0, theta0', horizon and model and the search's bracket and rtol."""

    def survives(ratios, rows):
        amplitude = ratios * a_c[rows]
        theta, velocity = slow_start(numerics.theta0, numerics.dtheta0, amplitude, sin_sum[rows], cos_sum[rows],
                                     numerics.model)
        return averaged_stands((amplitude / a_c_member[rows]) ** 2, theta, velocity, omega0_sq=omega0_sq[rows],
                               horizon=numerics.horizon, damping=damping[rows], model=numerics.model)

    state = search_ratios(np.size(a_c), search, survives)
    return np.where(state.status == INSIDE, state.high, np.nan), state.status


def _configuration_of(result):
    """The keywords of the threshold search that made ``result`` and the arch it ran on."""
    import xarray as xr

    is_dataset = isinstance(result, xr.Dataset)
    if not is_dataset or "A_star" not in result or result.attrs.get("amplitude_mode") != "searched":
        raise TypeError(f"predict_thresholds: grid must be a tp.Grid or a tp.thresholds result, got a "
                        f"{type(result).__name__}{' without A_star' if is_dataset else ''} (a scan's result has no "
                        "members' thresholds to predict)")
    attrs = result.attrs
    plain = lambda v: v.item() if hasattr(v, "item") and np.ndim(v) == 0 else v  # noqa: E731
    kw = {}
    for f in dataclasses.fields(Grid):
        if f.name in result.coords:
            values = result[f.name].values
            kw[f.name] = values.tolist() if values.ndim else values.item()
        elif f.name in attrs and f.name != "seed":
            kw[f.name] = plain(attrs[f.name])
    try:
        kw["seed"] = np.random.SeedSequence(int(attrs["seed_entropy"]),
                                            spawn_key=tuple(ast.literal_eval(attrs["seed_spawn_key"])))
        for cls in (Numerics, Search):
            for f in dataclasses.fields(cls):
                if f.name in attrs or f.name != "criterion":  # files from before the criterion: the horizon's
                    kw[f.name] = plain(attrs[f.name])
        kw["bracket"] = tuple(float(b) for b in np.asarray(kw["bracket"]).reshape(-1))
        return kw, str(attrs["arch"])
    except KeyError as exc:
        raise ValueError(f"predict_thresholds: grid: the result has no attribute {exc}; pass the search's "
                         "parameters as keywords") from None
    except (TypeError, ValueError, SyntaxError, OverflowError) as exc:
        raise ValueError(f"predict_thresholds: grid: the result's seed_entropy {attrs.get('seed_entropy')!r} and "
                         f"seed_spawn_key {attrs.get('seed_spawn_key')!r} are not a seed ({exc})") from None
