"""Frozen configuration objects, the single source of every parameter.

* :class:`Numerics`: how one ensemble is integrated (dt, steps, initial state, model, method,
  precision, resynchronisation, excitation tolerance).
* :class:`Grid`: what a scan computes: the grid of frequency bands, N, lengths and amplitudes,
  the problem, g, the ensemble size and the seed.
* :class:`RunOptions`: how a scan is run (memory, chunking, checkpoint, shard, executor,
  progress) and whether it keeps every member's survival time.
* :class:`Search`: how :func:`taichi_pend.thresholds` searches each member's critical amplitude
  (bracket, rtol, coarse); the codes of ``bracket_status`` in its result are
  ``_analysis._bracket``'s.

Their fields drive everything else: the keyword arguments of :func:`taichi_pend.scan`,
:func:`taichi_pend.thresholds` and :func:`taichi_pend.simulate` (:func:`route_keywords`,
:func:`keyword_signature`), the keys of a TOML scan file (``toml`` in a field's metadata), the
attributes of a result and its config fingerprint.  A new option is one field.  One module
each: ``_numerics``, ``_grid``, ``_runs`` (RunOptions and
Search), ``_keywords``.
"""

from ._grid import GRID_AXES, PENDULUM_AXES, PENDULUM_COLUMNS, UNITS, Grid
from ._keywords import keyword_signature, route_keywords, unknown_keyword
from ._numerics import (
    DEFAULT_RESYNC,
    MAX_EXCITATION_TOL,
    MAX_OMEGA_DT,
    MAX_STEPS,
    MAX_STIFFNESS_DT,
    MAX_THETA_STEP,
    METHODS,
    MODELS,
    PRECISIONS,
    Numerics,
)
from ._runs import PROGRESS, RunOptions, Search, parse_shard

__all__ = ["Grid", "Numerics", "RunOptions", "Search", "MODELS",
           "METHODS", "PRECISIONS", "MAX_OMEGA_DT", "MAX_STIFFNESS_DT", "MAX_EXCITATION_TOL", "MAX_STEPS",
           "MAX_THETA_STEP", "GRID_AXES", "PENDULUM_AXES", "PENDULUM_COLUMNS", "UNITS", "keyword_signature",
           "parse_shard", "route_keywords",
           "unknown_keyword", "DEFAULT_RESYNC", "PROGRESS"]
