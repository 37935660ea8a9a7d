r"""Critical amplitudes member by member: the threshold A*_r of every ensemble member.

With common random numbers (run r of a cell has the same omega_i, phi_i at every amplitude, see
``_sampling``) every member has its own threshold: the amplitude above which it survives
tau_max.  p(A) of a cell is then the empirical distribution function of its members' A*_r, for
every A at once; its median is where p = 1/2 and its maximum is the paper's numerical A_c (the
smallest A with p = 1).

Survival is not exactly monotone in A over a finite horizon: some members stand at an amplitude
and fall at a larger one, in narrow windows.  The threshold computed here is the *upper edge*:
the smallest A from which the member stands at every larger amplitude of the bracket, resolved
as follows.

1. A coarse pass over ``coarse + 1`` evenly spaced ratios A/A_c of the bracket, from the top
   down: each member is integrated at successive grid amplitudes until it first falls (the
   work policy's ``coarse_amplitudes`` of them in one launch, which share the member's
   excitation; ``_engine._policy``).  The highest grid amplitude where it falls, a_k, and the
   next one up, a_{k+1} (where it stands, as at every grid amplitude above), bracket its upper
   edge.
2. Bisection of [a_k, a_{k+1}] until the bracket is narrower than ``rtol`` times its top; A*_r
   is the top (an amplitude at which the member was seen to stand).  The policy's
   ``bisection_levels`` steps a launch, from the midpoints of every bracket they may reach,
   integrated together.

All members of all cells of a chunk advance together: one ensemble launch per coarse pass and
per bisection step, each with only the members still undecided.  A fall window narrower than the
coarse spacing above a_{k+1} is not seen (the member is then counted as standing there); a
window inside [a_k, a_{k+1}] can make the bisection settle below the true upper edge.  Both are
what :func:`thresholds` verifies: every member is integrated again at A*_r (1 + 2 rtol) (it must
stand) and A*_r (1 - 2 rtol) (it must fall), and the members that fail either are counted.

A thresholds run is a chunked run (``_chunked_run``): its chunks of cells are searched here
(:func:`search_chunk`), checkpointed, sharded and sent to executors by the frame it shares with
:func:`taichi_pend.scan`.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from .. import _spectra
from .._analysis._bracket import ABOVE, BELOW, INSIDE, NOT_COMPUTED, censored_quantile
from .._config import (
    PENDULUM_AXES,
    Grid,
    Numerics,
    RunOptions,
    Search,
    keyword_signature,
    route_keywords,
)
from .._engine import _runtime, check_exponent_axes, check_late_steps
from .._engine._policy import current as current_policy
from .._physics import averaged_threshold, inverse_square_sum
from . import _chunked_run
from ._chunked_run import ChunkedRun, Field
from ._chunks import ChunkTask, members_of, term_weights
from ._criteria import Notices, stands_at
from ._plan import plain, plan_scan
from ._sampling import draw_cells

__all__ = ["QUANTILES", "member_draw_sums", "members_critical_amplitudes", "search_chunk", "search_dataset",
           "search_identity", "search_plan", "search_ratios", "thresholds", "thresholds_fingerprint"]

#: What a chunk of a thresholds run yields, per member (shape (k, n_runs)): the threshold as a
#: ratio A*/A_c (NaN outside the bracket), the bracket status and the verification.
FIELDS = {"ratio": Field(np.float64, np.nan, per_run=True), "status": Field(np.int8, NOT_COMPUTED, per_run=True),
          "verified": Field(np.bool_, False, per_run=True)}
#: Quantiles of A*_r reported per cell (0.5 is ``A0``).
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


def _bisect(state: "_Bisection", active: np.ndarray, rtol: float, survives) -> np.ndarray:
    """The policy's ``bisection_levels`` bisection steps of the members ``active`` from one call of
    ``survives(ratios, rows)``; returns the members whose bracket is still wider than ``rtol``
    times its top."""
    levels = current_policy().bisection_levels
    low, high = state.low[active].copy(), state.high[active].copy()
    # the midpoints of every bracket the next steps may reach, in heap order: node i's bracket
    # [a, b] has midpoint m; its children are [a, m] (2i + 1: the member stands at m) and [m, b]
    points, brackets = [], [(low, high)]
    for _ in range(levels):
        following = []
        for a, b in brackets:
            m = 0.5 * (a + b)
            points.append(m)
            following += [(a, m), (m, b)]
        brackets = following
    points = np.array(points)
    stands = survives(points.reshape(-1), np.tile(active, len(points))).reshape(points.shape)
    members = np.arange(active.size)
    node = np.zeros(active.size, dtype=np.int64)
    going = np.ones(active.size, dtype=bool)
    for _ in range(levels):
        mid, up = points[node, members], stands[node, members]
        high = np.where(going & up, mid, high)
        low = np.where(going & ~up, mid, low)
        going &= high - low > rtol * high
        node = 2 * node + np.where(up, 1, 2)
    state.low[active], state.high[active] = low, high
    return active[going]


@dataclasses.dataclass
class _Bisection:
    """Bisection state of the members of one chunk (ratios A/A_c; arrays of shape (M,))."""

    low: np.ndarray  # a ratio where the member falls (or the bracket's bottom)
    high: np.ndarray  # a ratio where it stands, as at every coarse ratio above
    status: np.ndarray  # BELOW, INSIDE, ABOVE


def search_ratios(n_members: int, search: Search, survives, bar=None) -> "_Bisection":
    """The upper edges of ``n_members`` members' thresholds, as ratios A/A_c (the module's coarse
    pass from the top down, then bisection): ``survives(ratios, rows)`` says whether members
    ``rows`` stand at ``ratios`` (arrays of one shape; rows may repeat, one call per launch),
    ``bar.add(n)`` counts the launches (None: nobody counts).  Returns the final brackets and
    statuses."""
    bar = _NoProgress() if bar is None else bar
    (low, high), coarse, rtol = search.bracket, search.coarse, search.rtol
    M = n_members
    grid = np.linspace(low, high, coarse + 1)
    state = _Bisection(low=np.full(M, grid[0]), high=np.full(M, grid[-1]), status=np.full(M, BELOW, np.int8))
    undecided = np.arange(M)
    top = coarse
    together = current_policy().coarse_amplitudes or coarse + 1
    while top >= 0 and undecided.size:  # coarse pass, from the top down, ``together`` at a time
        js = np.arange(top, max(top - together, -1), -1)
        stands = survives(np.repeat(grid[js], undecided.size), np.tile(undecided, js.size)).reshape(
            js.size, undecided.size)
        falls = ~stands
        fell = falls.any(axis=0)
        j = js[np.argmax(falls, axis=0)[fell]]  # the highest grid amplitude where the member falls
        decided = undecided[fell]
        state.status[decided] = np.where(j == coarse, ABOVE, INSIDE)
        state.low[decided] = grid[j]
        state.high[decided] = grid[np.minimum(j + 1, coarse)]
        undecided = undecided[~fell]
        bar.add(int(js.size))
        top -= js.size
    active = np.flatnonzero(state.status == INSIDE)
    while active.size:  # bisection, every member in one launch per bisection_levels steps
        active = _bisect(state, active, rtol, survives)
        bar.add(current_policy().bisection_levels)
    return state


def _search_members(task, search: Search, bar) -> dict:
    """The thresholds (ratios) of one chunk's members, their status and the verification."""
    _runtime.ensure_init(task.arch, threads=task.threads)
    members = members_of(task)
    weights = term_weights(task, members.omega)
    rtol = search.rtol
    a_c = np.repeat(task.a_c, task.n_runs)
    M = a_c.size
    notices = Notices(bar)
    state = search_ratios(M, search, lambda ratios, rows: stands_at(
        members, a_c, ratios, rows, task.numerics, task.n_values, weights, notices, search.criterion), bar)
    inside = np.flatnonzero(state.status == INSIDE)
    verified = np.zeros(M, bool)
    if inside.size:  # both amplitudes in one launch: they share the member's excitation
        top = state.high[inside]
        stands = stands_at(members, a_c, np.concatenate([top * (1 + 2 * rtol), top * (1 - 2 * rtol)]),
                           np.tile(inside, 2), task.numerics, task.n_values, weights, notices,
                           search.criterion).reshape(2, inside.size)
        verified[inside] = stands[0] & ~stands[1]
    bar.add(2)  # the two verification amplitudes
    ratio = np.where(state.status == INSIDE, state.high, np.nan)
    k = task.cells.size
    return {"cells": np.asarray(task.cells, np.int64), "ratio": ratio.reshape(k, task.n_runs),
            "status": state.status.reshape(k, task.n_runs), "verified": verified.reshape(k, task.n_runs)}


class _NoProgress:
    def add(self, n) -> None:
        pass


def search_chunk(task: ChunkTask, progress=None, *, search: Search) -> dict:
    """The thresholds of one chunk of cells, in any process or thread.

    Parameters
    ----------
    task : ChunkTask
        The cells (their members are drawn from the root seed, as by the scan) and their A_c.
    progress : optional
        Receives ``add(1)`` per ensemble launch.
    search : Search
        Bracket, rtol and coarse.

    Returns
    -------
    dict
        ``cells`` ((k,) int64) and the arrays of ``FIELDS``, each (k, n_runs).  They depend
        only on the cells and the run, not on the process or what else it computes.
    """
    return _runtime.on_taichi_thread(_search_members, task, search, progress or _NoProgress())


def _launches(search: Search) -> int:
    """The progress estimate of a chunk, in ensemble launches: the coarse pass, the bisection
    steps (for thresholds near A_c) and the two verification launches; a chunk's leftover
    estimate is counted when it ends."""
    (low, high), coarse, rtol = search.bracket, search.coarse, search.rtol
    return coarse + 1 + max(1, int(np.ceil(np.log2((high - low) / coarse / rtol)))) + 2


def search_identity(plan, search: Search) -> dict:
    """The identity of a thresholds run (plain JSON types): the scan plan's config (at the
    bracket's top amplitude) plus the search's fields (``criterion`` where it is not the
    default, so that the horizon's searches keep their fingerprints); its SHA-256 is the
    ``config_fingerprint``."""
    config = plan.config()
    config["thresholds"] = {f.name: plain(getattr(search, f.name)) for f in dataclasses.fields(search)
                            if f.name != "criterion" or search.criterion != "horizon"}
    return config


def _kind(search: Search) -> ChunkedRun:
    return ChunkedRun(name="thresholds", identity=functools.partial(search_identity, search=search), fields=FIELDS,
                      compute=functools.partial(search_chunk, search=search), units=lambda k: _launches(search),
                      unit="launch")


def search_plan(grid: Grid, numerics: Numerics, search: Search):
    """The scan plan of a thresholds run, at the top amplitude searched (so that it checks that
    dt resolves the largest amplitude); refuses a grid that sets the amplitude."""
    if not grid.critical or grid.amplitude_ratio != 1.0 or grid.epsilon != 0.0:
        raise ValueError("thresholds searches the amplitude itself: leave amplitude, amplitude_ratio and "
                         "epsilon at their defaults and give the search range as bracket=(low, high) x A_c")
    if search.criterion != "horizon" and numerics.method != "recurrence":
        raise ValueError(f"criterion={search.criterion!r} with method={numerics.method!r}: the exponent runs use the "
                         "recurrence; leave method at 'recurrence'")
    if search.criterion != "horizon":
        check_exponent_axes({name: getattr(grid, name) for name in PENDULUM_AXES}, f"criterion={search.criterion!r}")
    if search.criterion == "decay":
        check_late_steps(numerics.n_steps, "criterion='decay'")
    if search.criterion == "decay" and np.min(grid.damping) <= 0.0:
        raise ValueError(f"criterion='decay' with damping={grid.damping!r}: an undamped member's exponent is >= 0, so "
                         "its state never decays; give every damping > 0, or use criterion 'rotation' or 'exponent'")
    return plan_scan(dataclasses.replace(grid, amplitude_ratio=search.bracket[1] * (1 + 2 * search.rtol)), numerics)


def thresholds_fingerprint(grid: Grid | None = None, *, numerics: Numerics | None = None,
                           search: Search | None = None, **parameters) -> str:
    """The ``config_fingerprint`` that ``thresholds(grid, numerics=, search=, **parameters)``
    records on the arch in use (inputs are validated as by :func:`thresholds`; no kernel runs)."""
    made = route_keywords("thresholds_fingerprint", parameters, grid=(Grid, grid),
                          numerics=(Numerics, numerics), options=(RunOptions, None), search=(Search, search))
    search = made["search"]
    return _chunked_run.fingerprint_here(search_plan(made["grid"], made["numerics"], search),
                                         functools.partial(search_identity, search=search))


def thresholds(grid: Grid | None = None, *, numerics: Numerics | None = None, options: RunOptions | None = None,
               search: Search | None = None, **parameters):
    r"""Every member's critical amplitude A*_r: p(A) of every cell for all A from one search.

    The members are those of :func:`taichi_pend.scan` (run r of a cell has the same omega_i,
    phi_i), searched over A = x A_c for x in ``bracket``: a coarse pass over ``coarse + 1``
    ratios from the top down, then bisection to a relative width ``rtol`` (see the module
    documentation for the definition, the upper edge of the member's survival region, and what
    its verification counts).  The fraction of a cell's members with A*_r <= A is its p(A).

    Parameters
    ----------
    grid : Grid, optional
        The cells, or its fields as keywords, without an amplitude (``amplitude``,
        ``amplitude_ratio`` and ``epsilon`` stay at their defaults: the search sets A).
    numerics, options
        As for :func:`taichi_pend.scan` (of the run options, ``progress``, ``max_memory``,
        ``chunk_members``, ``checkpoint``, ``shard`` and ``executor`` apply).  A chunk of cells
        is the unit: its members' thresholds are searched by one worker (any
        ``concurrent.futures.Executor``) and written atomically to the
        checkpoint directory under the run's fingerprint (the scan plan's config plus bracket,
        rtol and coarse): a second call with the same checkpoint computes only the missing
        chunks, a checkpoint of another run is refused and a damaged chunk file is computed
        again.  Shard (i, n) computes the cells c with c % n == i; :func:`taichi_pend.merge_shards`
        joins the shards.  None of these, nor the chunk size, changes a result.
    search : Search, optional
        The search, or its fields as keywords (a given ``search`` is updated with them):
    bracket : (float, float)
        Smallest and largest A / A_c searched, 0 <= low < high (default (0, 3)).
    rtol : float
        Relative width to which each threshold is bisected (1e-12 <= rtol < 0.1; default 1e-3).
    coarse : int
        Intervals of the coarse pass (>= 2; default 16): fall windows narrower than the
        bracket / coarse above a member's threshold are not seen.
    criterion : {"horizon", "exponent", "rotation", "decay"}
        What "stands at A" means (default "horizon": cos(theta) >= 0 up to tau_max, the
        paper's).  Without a horizon, from an exponent run of the linearised equation
        (:func:`taichi_pend.lyapunov`; the same for either model): "exponent", its finite-run
        Lyapunov exponent lies below its tolerance; "rotation", its slow part oscillates (two
        zero crossings of theta or more within the run); "decay", where every damping > 0, its
        state shrinks over the run's second half (the late exponent lambda_late < 0; a second
        run to T/2 makes it half as much work again).
    **parameters
        The fields of Grid, Numerics, RunOptions and Search as keywords.

    Returns
    -------
    xarray.Dataset
        Dimensions: the sequence-valued grid parameters and ``run``.  Per member ``A_star``
        (1/s^2; NaN where outside the bracket), ``bracket_status`` (-1: stands at the bottom,
        0: inside, 1: falls at the top), ``verified`` (stands at A*(1 + 2 rtol) and falls at
        A*(1 - 2 rtol)) and ``A_c_member`` (the member's own averaged-potential threshold
        sqrt(2 omega0^2 / sum_i c_i^2 omega_i^-2), 1/s^2; every cell).  Per cell ``A0``
        (median of A*, where p = 1/2), ``A_numerical`` (the largest A*, the smallest A with
        p = 1), ``A_quantile`` (dim ``quantile``), ``A_c``; NaN where a statistic falls among
        members outside the bracket.  The attributes of a scan
        (the same provenance, ``config_fingerprint`` included) and the fields of :class:`Search`:
        ``bracket``, ``rtol``, ``coarse``.  :func:`taichi_pend.verified_fraction` gives the
        share of the members inside the bracket that passed the verification.  For a shard, a
        boolean ``computed`` per cell and the attribute ``shard`` = "i/n"; the other cells hold
        NaN, and ``bracket_status`` = -2 (``NOT_COMPUTED``).
    """
    made = route_keywords("thresholds", parameters, grid=(Grid, grid), numerics=(Numerics, numerics),
                          options=(RunOptions, options), search=(Search, search))
    grid, numerics, options, search = made["grid"], made["numerics"], made["options"], made["search"]
    plan = search_plan(grid, numerics, search)
    return search_dataset(_chunked_run.run(_kind(search), plan, options), search)


thresholds.__signature__ = keyword_signature(thresholds, Grid, Numerics, RunOptions, Search, leading=("grid",))


def member_draw_sums(plan, sums) -> list:
    """``sums(omega, phi, weights)`` of every cell's members, drawn again on the host as the
    chunks drew them (the draws depend on the cell's (omega_min, omega_max, N) alone; every cell,
    computed or not): a list over the cells of what ``sums`` returns, computed once per distinct
    draws.  ``weights``: c_i = a_i / A of each term (1.0 where every a_i = A)."""
    cells, alpha, kept = plan.cells, plan.grid.amplitude_exponent, {}
    draws = draw_cells(plan.root, cells["omega_min"], cells["omega_max"], cells["n_sines"], plan.n_runs,
                       plan.grid.frequency_law)
    out = []
    for c, (first, drawn) in enumerate(draws):
        if drawn is not None:  # the first cell of its draws: only the sums are kept
            omega, phi = drawn
            weights = 1.0 if alpha == 0.0 else _spectra.term_weights(
                omega, float(cells["omega_min"][c]), float(cells["omega_max"][c]), alpha)
            kept[first] = sums(omega, phi, weights)
        out.append(kept[first])
    return out


def members_critical_amplitudes(plan) -> np.ndarray:
    """A_c,r of every member of every cell, shape (n_cells, n_runs), 1/s^2: the averaged
    potential's threshold sqrt(2 omega0^2 / sum_i c_i^2 omega_i^-2) for the member's own frequencies
    (:func:`member_draw_sums`)."""
    sums = member_draw_sums(plan, lambda omega, phi, weights: inverse_square_sum(omega, weights**2))
    omega0_sq = plan.cells["omega0_sq"]
    return np.stack([averaged_threshold(omega0_sq[c], s) for c, s in enumerate(sums)])


def search_dataset(outcome, search: Search):
    """The labelled result of a thresholds run from its members' ratios (NaN and NOT_COMPUTED
    where a shard left a cell)."""
    plan, arrays = outcome.plan, outcome.arrays
    shape, dims = plan.shape, list(plan.dims)
    a_c = plan.a_c.reshape(-1)
    a_star, status = arrays["ratio"] * a_c[:, None], arrays["status"]
    cell = lambda a: a.reshape(shape + a.shape[1:])  # noqa: E731
    quantiles = np.stack([censored_quantile(a_star, status, q) for q in QUANTILES], axis=-1)
    data = {
        "A_star": (dims + ["run"], cell(a_star), {"long_name": "critical amplitude of the member (upper edge)",
                                                   "units": "1/s^2"}),
        "bracket_status": (dims + ["run"], cell(status), {"long_name": "-1: below the bracket, 0: inside, 1: above"}),
        "verified": (dims + ["run"], cell(arrays["verified"]),
                     {"long_name": "stands at A_star (1 + 2 rtol) and falls at A_star (1 - 2 rtol)"}),
        "A0": (dims, cell(quantiles[:, QUANTILES.index(0.5)]), {"long_name": "median A_star: p = 1/2",
                                                                 "units": "1/s^2"}),
        "A_numerical": (dims, cell(censored_quantile(a_star, status, 1.0)),
                        {"long_name": "largest A_star: the smallest A with p = 1", "units": "1/s^2"}),
        "A_quantile": (dims + ["quantile"], cell(quantiles), {"long_name": "quantiles of A_star", "units": "1/s^2"}),
        "A_c": (dims, cell(a_c), {"long_name": "perturbative critical amplitude", "units": "1/s^2"}),
        "A_c_member": (dims + ["run"], cell(members_critical_amplitudes(plan)),
                       {"long_name": "perturbative critical amplitude of the member's own frequencies",
                        "units": "1/s^2"}),
    }
    # the amplitude is each member's own, searched; the search's fields become attributes
    # (netCDF has no tuples: the bracket an array)
    attrs = {"amplitude_mode": "searched", **{f.name: getattr(search, f.name) for f in dataclasses.fields(search)}}
    attrs["bracket"] = np.array(attrs["bracket"])
    return outcome.dataset(data, title="taichi-pend critical amplitudes member by member", attrs=attrs,
                           coords={"quantile": ("quantile", np.array(QUANTILES))},
                           skip=("amplitude_ratio", "epsilon"))
