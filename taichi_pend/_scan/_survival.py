"""Survival statistics over a grid: :func:`taichi_pend.scan`, the paper's stability diagrams and
sweeps, as labelled xarray Datasets.  A scan is a chunked run (``_chunked_run``) whose chunks
integrate their members at the cells' amplitudes (``_chunks.run_chunk``)."""

from __future__ import annotations

import numpy as np

from .._analysis._stats import wilson_interval
from .._config import Grid, Numerics, RunOptions, keyword_signature, route_keywords
from . import _chunked_run
from ._chunked_run import ChunkedRun, Field
from ._chunks import run_chunk
from ._plan import ScanPlan, plan_scan

__all__ = ["scan", "scan_fingerprint"]

#: What a chunk of a scan yields per cell: the members that never fell, the sum of their
#: survival times (steps) and, with ``keep_tau``, every member's survival time.
FIELDS = {"n_survived": Field(np.int64, -1), "tau_sum": Field(np.int64, -1)}
TAU = {"tau": Field(np.int64, -1, per_run=True)}


def _kind(plan: ScanPlan) -> ChunkedRun:
    return ChunkedRun(name="scan", identity=ScanPlan.config, fields={**FIELDS, **(TAU if plan.keep_tau else {})},
                      compute=run_chunk, units=lambda k: k * plan.n_runs)


def scan(grid: Grid | None = None, *, numerics: Numerics | None = None, options: RunOptions | None = None,
         **parameters):
    r"""Survival statistics over a grid of parameters: the paper's stability diagrams and sweeps.

    For every cell of the Cartesian grid of the sequence-valued parameters, ``n_runs`` members
    draw omega_i ~ U[omega_min, omega_max] and phi_i ~ U[-pi, pi] (i = 1..N) and integrate
    theta'' = (omega0^2 - f(t)) theta, f(t) = A sum_i sin(omega_i t + phi_i) (the paper's
    Eq. (General) with a_i = A; problem II uses the scaling A_i = l A / omega_i^2; with
    ``damping`` gamma > 0 the left side is theta'' + gamma theta'), all cells and runs in one
    kernel launch per time segment.

    Parameters
    ----------
    grid : Grid, optional
        What to compute (see :class:`Grid`), or give its fields as keywords: ``omega_min``,
        ``omega_max`` (rad/s), ``n_sines``, ``length`` (m), the per-pendulum parameters of
        :class:`Grid` (``damping``, the friction gamma in 1/s, ...),
        ``amplitude`` (1/s^2 or ``"critical"``), ``amplitude_ratio``, ``epsilon`` (1/s^2),
        ``frequency_law`` and ``amplitude_exponent`` (the drive's spectrum), ``problem``, ``g``
        (m/s^2), ``n_runs``, ``seed``.  Every sequence-valued one becomes a dimension.
    numerics : Numerics, optional
        How each member is integrated (see :class:`Numerics`: ``dt`` = 1e-4 s, ``n_steps`` =
        tau_max = 1e5, ``theta0``, ``dtheta0``, ``model``, ``method``, ``precision``,
        ``resync_every``, ``excitation_tol``), or its fields as keywords.
    options : RunOptions, optional
        How the scan runs (see :class:`RunOptions`: ``keep_tau``, ``max_memory``,
        ``allow_chunking``, ``chunk_members``, ``progress``, ``checkpoint``, ``shard``,
        ``executor``), or its fields as keywords.  None changes a result.
    **parameters
        Fields of the three, by name; with an object given too, they update it.

    Returns
    -------
    xarray.Dataset
        One dimension per sequence-valued parameter, named as the parameter, in the order
        omega_min, omega_max, n_sines, length, amplitude, amplitude_ratio, epsilon; scalar
        parameters are scalar coordinates.  Variables: ``p`` = n_survived / n_runs, ``p_low``,
        ``p_high`` (95% Wilson interval), ``n_survived``, ``mean_tau`` = <tau>/tau_max,
        ``A`` (amplitude used), ``A_c``, with ``keep_tau`` every member's ``tau``, and for a
        shard a boolean ``computed`` (other cells hold NaN, or -1 for counts); attributes record
        the seed entropy, every field of the numerics and the ``config_fingerprint`` (SHA-256 of
        every input that determines the results).
    """
    grid, numerics, options = _configure("scan", grid, numerics, options, parameters)
    plan = plan_scan(grid, numerics, keep_tau=options.keep_tau)
    return _dataset(_chunked_run.run(_kind(plan), plan, options))


def _configure(function, grid, numerics, options, parameters):
    """(Grid, Numerics, RunOptions) from the objects given and the keyword arguments."""
    made = route_keywords(function, parameters, grid=(Grid, grid), numerics=(Numerics, numerics),
                          options=(RunOptions, options))
    return made["grid"], made["numerics"], made["options"]


scan.__signature__ = keyword_signature(scan, Grid, Numerics, RunOptions, leading=("grid",))


def scan_fingerprint(grid: Grid | None = None, *, numerics: Numerics | None = None, **parameters) -> str:
    """The ``config_fingerprint`` that ``scan(grid, numerics=numerics, **parameters)`` records on
    the arch in use (inputs are validated as by :func:`scan`; no kernel runs).  Equal fingerprints
    give bit-identical results."""
    grid, numerics, options = _configure("scan_fingerprint", grid, numerics, None, parameters)
    plan = plan_scan(grid, numerics, keep_tau=options.keep_tau)
    return _chunked_run.fingerprint_here(plan, ScanPlan.config)


def _dataset(outcome):
    """The labelled result of a scan from its per-cell counts (NaN where a shard left a cell)."""
    plan, arrays = outcome.plan, outcome.arrays
    shape, dims, n_runs = plan.shape, list(plan.dims), plan.n_runs
    done = outcome.computed.reshape(shape)
    n_surv = arrays["n_survived"].reshape(shape)
    p_low, p_high = wilson_interval(np.where(done, n_surv, 0), n_runs)
    nan = lambda a: np.where(done, a, np.nan)  # noqa: E731
    data = {
        "p": (dims, nan(n_surv / n_runs), {"long_name": "survival probability n_survived / n_runs"}),
        "p_low": (dims, nan(p_low), {"long_name": "95% Wilson lower bound of p"}),
        "p_high": (dims, nan(p_high), {"long_name": "95% Wilson upper bound of p"}),
        "n_survived": (dims, n_surv.copy(), {"long_name": "members that never fell"}),
        "mean_tau": (dims, nan(arrays["tau_sum"].reshape(shape) / n_runs / plan.numerics.n_steps),
                     {"long_name": "<tau> / tau_max"}),
        "A": (dims, plan.amp.copy(), {"long_name": "amplitude used", "units": "1/s^2"}),
        "A_c": (dims, plan.a_c.copy(), {"long_name": "perturbative critical amplitude", "units": "1/s^2"}),
    }
    if "tau" in arrays:
        data["tau"] = (dims + ["run"], arrays["tau"].reshape(shape + (n_runs,)),
                       {"long_name": "survival time", "units": "steps"})
    return outcome.dataset(data, title="taichi-pend survival scan")
