"""Regenerate the paper's results: compute each experiment's data once per run into a cached
NetCDF, plot it, and write ``report.md`` with our numbers next to the paper's.

Each experiment is an :class:`Experiment` (its scan, its figure, its report section; see
``EXPERIMENTS``), defined in its own module: the paper's stability diagrams in ``_diagrams``,
its Figs. 5 and 6 in ``_fig5``, the thresholds and maps in ``_fig5_thresholds`` and ``_maps``,
the experiments beyond the paper in ``_beyond/``; ``_verdict`` compares the two models.  The
``taichi-pend reproduce`` command calls :func:`reproduce`; the figure scripts in ``scripts/``
take their experiment's keywords from :func:`experiment_config`, as :func:`compute` does, so the
two compute the same data.  Data are cached under ``OUT/data``,
keyed on the scan's config fingerprint (its inputs, numerics, arch and the package version): a
cache made under another fingerprint is recomputed, never reused.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import time
from collections.abc import Callable

from .._config import MODELS
from .._scan import _survival
from .._scan._io import load, save
from .._scan._thresholds import thresholds
from .._validation import shown
from . import _beyond, _diagrams, _fig5, _fig5_thresholds, _figures, _maps, _verdict
from ._diagrams import fig1_config, fig3_config, fig4_config
from ._fig5 import fig5_config

__all__ = ["BEYOND_EXPERIMENTS", "DEFAULT", "EXPERIMENTS", "Experiment", "GROUPS", "THEORY_EXPERIMENTS",
           "THRESHOLD_EXPERIMENTS", "all_experiments", "cache_key", "compute", "experiment_config", "reproduce"]


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One figure (or table) of the paper.

    config(quick, model) -> dict (JSON-serialisable) of ``tp.scan`` keyword arguments, or of
    the experiment's own ``run`` (``tp.thresholds``' for ``thresholds``, ``{"parts": [...]}`` for
    ``maps``); plot(ds, out_dir, model) -> list of written files; report(ds, model) -> markdown text.
    With an ``analyse(ds)``, the experiment's analysis is computed once per model and both plot
    and report take it as ``analysis=``.
    """

    name: str
    title: str
    config: Callable
    plot: Callable
    report: Callable
    data_from: str | None = None  # reuse another experiment's data (e.g. fig2 uses fig1's)
    #: how the data are computed, ``run(**config, progress=...)``, and their cache key,
    #: ``fingerprint(config)``; None: ``tp.scan`` and its config fingerprint
    run: Callable | None = None
    fingerprint: Callable | None = None
    #: (another experiment, ``check(its_ds, ds) -> markdown``): a cross-check added to this
    #: experiment's section when both are run
    check: tuple | None = None
    #: ``analyse(ds) -> analysis``, which plot and report (and a verdict across models) read; None:
    #: they read the data alone
    analyse: Callable | None = None

    @property
    def source(self) -> str:
        """The experiment whose scan gives this one's data."""
        return self.data_from or self.name


EXPERIMENTS = {
    "fig1": Experiment("fig1", "Fig. 1 — stability diagrams at A = A_c for four N",
                       fig1_config, _diagrams.fig1_figure, _diagrams.fig1_report),
    "fig2": Experiment("fig2", "Fig. 2 — p against ω_min/ω_max", fig1_config, _diagrams.fig2_figure,
                       _diagrams.fig2_report, data_from="fig1"),
    "fig3": Experiment("fig3", "Fig. 3 — ⟨τ⟩/τ_max for A = A_c − ε", fig3_config, _diagrams.fig3_figure,
                       _diagrams.fig3_report),
    "fig4": Experiment("fig4", "Fig. 4 — stability diagrams for six lengths", fig4_config,
                       _diagrams.fig4_figure, _diagrams.fig4_report),
    "table1": Experiment("table1", "Table I — maximum survival probability per length",
                         fig4_config, _figures.no_figure, _diagrams.table1_report, data_from="fig4"),
    "fig5a": Experiment("fig5a", "Fig. 5a — p against A with Boltzmann fits", fig5_config,
                        _fig5.fig5a_figure, _fig5.fig5a_report),
    "fig5b": Experiment("fig5b", "Fig. 5b — collapse of p against N^1/2 A", fig5_config,
                        _fig5.fig5b_figure, _fig5.fig5b_report, data_from="fig5a"),
    "fig6": Experiment("fig6", "Fig. 6 — numerical and analytic A_c against N", fig5_config,
                       _fig5.fig6_figure, _fig5.fig6_report, data_from="fig5a"),
}


#: Experiments computed with ``tp.thresholds`` (every member's critical amplitude), kept apart
#: from ``EXPERIMENTS`` (the scans whose data ``tools/recorded_results.py`` records).
THRESHOLD_EXPERIMENTS = {
    "thresholds": Experiment("thresholds", "Figs. 5a, 5b, 6 from every member's critical amplitude",
                             _fig5_thresholds.thresholds_config, _fig5_thresholds.fig5_thresholds,
                             _fig5_thresholds.report, run=thresholds, fingerprint=_fig5_thresholds.fingerprint,
                             analyse=_fig5_thresholds.analyse),
    "maps": Experiment("maps", "Beyond the paper — A0 / A_c and A_numerical / A_c over the Fig. 1 plane",
                       _maps.maps_config, _maps.figure, _maps.report, run=_maps.run,
                       fingerprint=_maps.fingerprint, check=("fig1", _maps.agreement)),
}


#: What the paper leaves out: friction, each member's own threshold, survival over time, other
#: spectra (``_beyond``).  Not in the default run.
BEYOND_EXPERIMENTS = {
    "damping": Experiment("damping", "Beyond the paper — friction: A0 and p(A_c) against the damping γ",
                          _beyond.damping_config, _beyond.damping_figure, _beyond.damping_report,
                          run=_beyond.damping_run, fingerprint=_beyond.damping_fingerprint,
                          analyse=_beyond.damping_analysis),
    "own_thresholds": Experiment("own_thresholds", "Beyond the paper — each member's threshold against its own A_c,r",
                                 _beyond.own_config, _beyond.own_figure, _beyond.own_report, run=thresholds,
                                 fingerprint=_beyond.fingerprint, analyse=_beyond.own_analysis),
    "survival": Experiment("survival", "Beyond the paper — survival over time, S(t), of the Fig. 5a cells",
                           _beyond.survival_config, _beyond.survival_figure, _beyond.survival_report,
                           analyse=_beyond.survival_analysis),
    "spectra": Experiment("spectra", "Beyond the paper — other frequency spectra against the general A_c",
                          _beyond.spectra_config, _beyond.spectra_figure, _beyond.spectra_report,
                          run=_beyond.spectra_run, fingerprint=_beyond.spectra_fingerprint,
                          analyse=_beyond.spectra_analysis),
}
#: What a threshold measures: the measured A0 beside the averaged dynamics' prediction over the
#: horizon, theta0, gamma and N (``_beyond._horizon``).  Not in the default run, nor in ``beyond``.
THEORY_EXPERIMENTS = {
    "horizon": Experiment("horizon", "What a threshold measures — A0 beside the averaged dynamics' prediction "
                          "over the horizon", _beyond.horizon_config, _beyond.horizon_figure, _beyond.horizon_report,
                          run=_beyond.horizon_run, fingerprint=_beyond.horizon_fingerprint,
                          analyse=_beyond.horizon_analysis),
    "exponents": Experiment("exponents", "Stability without a horizon — each member's Lyapunov exponent and "
                            "rotation number, and the thresholds they give over the run's length",
                            _beyond.exponents_config, _beyond.exponents_figure, _beyond.exponents_report,
                            run=_beyond.exponents_run, fingerprint=_beyond.exponents_fingerprint,
                            analyse=_beyond.exponents_analysis),
}


def all_experiments() -> dict:
    """Every experiment by name, from the groups' maps as they are now."""
    return {**EXPERIMENTS, **THRESHOLD_EXPERIMENTS, **BEYOND_EXPERIMENTS, **THEORY_EXPERIMENTS}


#: Names ``only`` also takes for several experiments: the paper's figures and Table I (the scans
#: of ``EXPERIMENTS``), the experiments built on every member's critical amplitude, and those
#: beyond the paper.
GROUPS = {"paper": tuple(EXPERIMENTS), "members": tuple(THRESHOLD_EXPERIMENTS), "beyond": tuple(BEYOND_EXPERIMENTS),
          "theory": tuple(THEORY_EXPERIMENTS)}
#: What ``reproduce`` runs without ``only``: the paper and the member-by-member thresholds.
DEFAULT = GROUPS["paper"] + GROUPS["members"]


def _expand(only) -> list:
    """Experiment names in order, each once, with the names of ``GROUPS`` replaced by theirs
    (a single name may be given as a string)."""
    names = []
    only = [only] if isinstance(only, str) else only
    for name in only:
        for n in GROUPS.get(name, (name,)):
            if n not in names:
                names.append(n)
    return names


def _experiment(name: str) -> Experiment:
    if not isinstance(name, str):
        raise TypeError(f"name={shown(name)}: an experiment is named by a string, e.g. 'fig1'")
    every = all_experiments()
    if name in every:
        return every[name]
    known = ", ".join(every)
    raise ValueError(f"name={shown(name)}: unknown experiment; choose from {known}")


def _check_model(model: str, allowed=MODELS) -> None:
    if not isinstance(model, str) or model not in allowed:
        raise ValueError(f"model={shown(model)}: use {', '.join(repr(m) for m in allowed)}")


def experiment_config(name: str, *, quick: bool = False, model: str = "linear") -> dict:
    """The keyword arguments whose result ``taichi-pend reproduce --only NAME`` draws.

    Parameters
    ----------
    name : str
        An experiment: ``fig1`` … ``fig6``, ``fig5a``, ``fig5b``, ``table1`` (keywords of
        :func:`taichi_pend.scan`; ``fig2`` is drawn from ``fig1``'s scan, ``table1`` from
        ``fig4``'s, ``fig5b`` and ``fig6`` from ``fig5a``'s), ``thresholds`` (keywords of
        :func:`taichi_pend.thresholds`) or ``maps`` (``{"parts": [...]}``, the keywords of one
        :func:`taichi_pend.thresholds` per N).
    quick : bool
        The small size of ``reproduce --quick`` (coarser grids, 20 runs per cell).
    model : {"linear", "nonlinear"}
        The equation integrated.

    Returns
    -------
    dict
        Plain JSON types (lists, numbers, strings): ``tp.scan(**experiment_config("fig1"))``
        computes the data of Fig. 1, with the same ``config_fingerprint`` as the reproduction's.

    Raises
    ------
    ValueError
        For an unknown experiment or model, naming the valid ones.
    """
    _check_model(model)
    if not isinstance(quick, bool):
        raise TypeError(f"quick={shown(quick)} must be True or False")
    return _experiment(_experiment(name).source).config(quick, model)


def cache_key(name: str, *, quick: bool, model: str) -> str:
    """The ``config_fingerprint`` the data of experiment ``name`` record when they are computed in
    this process, which keys their cache: ``tp.scan``'s (or the experiment's own ``fingerprint``)
    of :func:`experiment_config`; no kernel runs."""
    exp = _experiment(_experiment(name).source)
    cfg = experiment_config(name, quick=quick, model=model)
    return _survival.scan_fingerprint(**cfg) if exp.run is None else exp.fingerprint(cfg)


def _cached(path: str, fingerprint: str):
    """The dataset at ``path`` if its scan recorded ``fingerprint`` as its ``config_fingerprint``,
    else None."""
    if not os.path.exists(path):
        return None
    try:
        ds = load(path)
    except (OSError, ValueError):
        return None  # unreadable cache: recompute
    return ds if ds.attrs.get("config_fingerprint") == fingerprint else None


def compute(name: str, *, quick: bool, model: str, out_dir: str, recompute: bool = False,
            progress: bool | None = None, log=None):
    """The dataset of experiment ``name``.

    Loaded from ``out_dir/data`` if a cache computed under the same fingerprint
    (:func:`cache_key`: the arch in use now is part of it, so a cache computed on another arch
    is recomputed) is there and ``recompute`` is False, which ``log`` (a callable, optional) is
    told; else computed, checkpointed while it runs, and saved.  Experiments that share data
    (``data_from``) share the cache file.
    """
    source = _experiment(name).source
    exp = _experiment(source)
    cfg = experiment_config(source, quick=quick, model=model)
    fingerprint = cache_key(source, quick=quick, model=model)
    path = os.path.join(out_dir, "data", f"{source}-{model}-{'quick' if quick else 'full'}.nc")
    if not recompute:
        ds = _cached(path, fingerprint)
        if ds is not None:
            if log is not None:
                log(f"{source} ({model}): the data of an earlier run, {path} (--recompute computes them again)")
            return ds
    os.makedirs(os.path.dirname(path), exist_ok=True)
    if exp.run is not None:  # not a scan: no checkpoint; it records its fingerprint as a scan does
        ds = exp.run(**cfg, progress=progress)
        ds.attrs["config"] = json.dumps(cfg, sort_keys=True)
        save(ds, path)
        return ds
    # finished chunks survive a crash or Ctrl-C; the next run resumes from them
    parts = f"{path}.checkpoint-{fingerprint[:16]}"
    if recompute:
        shutil.rmtree(parts, ignore_errors=True)
    ds = _survival.scan(**cfg, progress=progress, checkpoint=parts)
    ds.attrs["config"] = json.dumps(cfg, sort_keys=True)
    save(ds, path)
    shutil.rmtree(parts, ignore_errors=True)
    return ds


def reproduce(*, only=None, out_dir="results", quick=False, model="linear", recompute=False,
              progress=None, log=print) -> str:
    """Run the experiments, write figures and ``report.md`` under ``out_dir``; return its path.

    Each data source (an experiment's scan, shared by those with ``data_from``) is computed, or
    loaded from the cache, once per run and model.

    Parameters
    ----------
    only : iterable of str, optional
        Experiment names (default :data:`DEFAULT`: the paper and the members' thresholds): see
        ``EXPERIMENTS``, ``THRESHOLD_EXPERIMENTS`` and ``BEYOND_EXPERIMENTS``; the group names
        of ``GROUPS`` stand for theirs (``"paper"``: the figures and Table I, ``"members"``:
        ``thresholds`` and ``maps``, ``"beyond"``: ``damping``, ``own_thresholds``, ``survival``
        and ``spectra``, ``"theory"``: ``horizon``).
    out_dir : str
        Folder of the figures and ``report.md``; the data go to ``out_dir/data``.
    quick : bool
        The same pipeline at a small size (coarser grids, 20 runs per cell).
    model : {"linear", "nonlinear", "both"}
    recompute : bool
        Ignore cached data (each source is still computed only once in this run).
    progress : bool or str, optional
        Passed to ``tp.scan``.
    log : callable
        Called with one line per experiment and model (time and files written).
    """
    known = all_experiments()
    names = list(DEFAULT) if only is None else _expand(only)
    if not names or "" in names:
        raise ValueError(f"only={only!r} names no experiment; leave it out for the default run (the paper and "
                         f"the members) or name experiments of {', '.join(known)} or the groups {', '.join(GROUPS)}")
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"unknown experiment(s) {unknown}; choose from {', '.join(known)} or the groups "
                         f"{', '.join(GROUPS)}")
    _check_model(model, (*MODELS, "both"))
    models = ["linear", "nonlinear"] if model == "both" else [model]
    os.makedirs(out_dir, exist_ok=True)
    datasets = {}

    def data(name, m):
        key = (_experiment(name).source, m)
        if key not in datasets:
            datasets[key] = compute(key[0], quick=quick, model=m, out_dir=out_dir, recompute=recompute,
                                    progress=progress, log=log)
        return datasets[key]

    analyses = {}

    def analysis(name, m):  # each experiment's analysis once per model, whoever reads it
        if (name, m) not in analyses:
            analyses[name, m] = known[name].analyse(data(name, m))
        return analyses[name, m]

    sections = [f"# Reproduction report ({'quick' if quick else 'full'} size)\n"]
    for name in names:
        exp = known[name]
        for m in models:
            t0 = time.perf_counter()
            ds = data(name, m)
            extra = {} if exp.analyse is None else {"analysis": analysis(name, m)}
            files = exp.plot(ds, out_dir, m, **extra)
            log(f"{name} ({m}): {time.perf_counter() - t0:.1f} s -> {', '.join(files) or 'report.md only'}")
            image = f"![{name}]({os.path.basename(files[0])})\n\n" if files else ""
            sections.append(f"## {exp.title} ({m} model)\n\n{image}{exp.report(ds, m, **extra)}\n")
            if exp.check is not None and exp.check[0] in names:
                sections.append(exp.check[1](data(exp.check[0], m), ds) + "\n")
    if len(models) == 2 and ({"table1", "fig5a"} & set(names)):
        sections.append(_verdict.which_model(names, data))
    if len(models) == 2 and "thresholds" in names:
        sections.append(_fig5_thresholds.which_model(lambda m: analysis("thresholds", m)))
    path = os.path.join(out_dir, "report.md")
    with open(path, "w") as fh:
        fh.write("\n".join(sections))
    return path
