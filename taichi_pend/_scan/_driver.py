"""Grid-level driver: the paper's experiments as labelled xarray Datasets, computed chunk by
chunk in this process or on an executor, optionally checkpointed and sharded."""

from __future__ import annotations

import dataclasses
import datetime
import os
import subprocess

import numpy as np

from .._analysis._stats import wilson_interval
from .._config import UNITS, Grid, Numerics, RunOptions, keyword_signature, route_keywords
from .._engine import GPU_ARCHS, _runtime, fixed_bytes, member_bytes, members_that_fit
from .._version import __version__
from ._checkpoint import Checkpoint
from ._chunks import ChunkTask, add_resume_note, run_chunk, run_on_executor, split_cells
from ._plan import plan_scan
from ._progress import make_progress
from ._shards import shard_cells

__all__ = ["scan", "scan_fingerprint", "default_max_memory"]

#: Default members per chunk on a GPU: large enough to fill it, small enough that memory stays
#: flat however large the scan.  On the CPU a chunk holds what the engine's minimum workspace
#: takes (``_engine.members_that_fit``: about 16,000 members of N <= 128), so a scan never
#: reallocates the workspace or compiles its kernels again after an earlier, smaller call; a
#: chunk (the unit that is checkpointed, sent to a worker and counted by the progress bar) then
#: takes seconds.
GPU_CHUNK_MEMBERS = 1 << 20


def default_chunk_members(plan) -> int:
    """Members per chunk unless ``chunk_members`` says otherwise (see ``GPU_CHUNK_MEMBERS``)."""
    return GPU_CHUNK_MEMBERS if plan.arch in GPU_ARCHS else members_that_fit(len(plan.n_values))


def _free_gpu_memory() -> int | None:
    try:
        out = subprocess.run(["nvidia-smi", "--query-gpu=memory.free", "--format=csv,noheader,nounits"],
                             capture_output=True, text=True, timeout=10, check=True).stdout
        return int(out.split()[0]) << 20
    except (OSError, ValueError, IndexError, subprocess.SubprocessError):
        return None


def default_max_memory() -> int:
    """A quarter of the RAM available now (bytes), at least 256 MiB; on a GPU also at most half
    its memory (CUDA: free now; Vulkan: its largest device-local heap)."""
    try:
        avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        avail = 4 << 30
    budget = max(256 << 20, avail // 4)
    arch = _runtime.requested()[0]
    gpu = None
    if arch == "cuda":
        gpu = _free_gpu_memory()
    elif arch == "vulkan":
        gpu = _runtime.runtime_info()["device_memory"]
    if gpu:
        budget = min(budget, max(256 << 20, gpu // 2))
    return budget


def scan(grid: Grid | None = None, *, numerics: Numerics | None = None, options: RunOptions | None = None,
         **parameters):
    r"""Survival statistics over a grid of parameters: the paper's stability diagrams and sweeps.

    For every cell of the Cartesian grid of the sequence-valued parameters, ``n_runs`` members
    draw omega_i ~ U[omega_min, omega_max] and phi_i ~ U[-pi, pi] (i = 1..N) and integrate
    theta'' = (omega0^2 - f(t)) theta, f(t) = A sum_i sin(omega_i t + phi_i) (the paper's
    Eq. (General) with a_i = A; problem II uses the scaling A_i = l A / omega_i^2), all cells
    and runs in one kernel launch per time segment.

    Parameters
    ----------
    grid : Grid, optional
        What to compute (see :class:`Grid`), or give its fields as keywords: ``omega_min``,
        ``omega_max`` (rad/s), ``n_sines``, ``length`` (m), ``amplitude`` (1/s^2 or
        ``"critical"``), ``amplitude_ratio``, ``epsilon`` (1/s^2), ``problem``, ``g`` (m/s^2),
        ``n_runs``, ``seed``.  Every sequence-valued one becomes a dimension.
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
    if grid.seed is None and (options.checkpoint is not None or options.shard is not None):
        raise ValueError("seed=None draws fresh random numbers each call, so a checkpointed or "
                         "sharded scan could not be resumed or merged; pass an integer seed")
    executor = options.executor
    if executor is None:
        arch, threads = _runtime.ensure_init(), None
    else:
        arch, threads = _runtime.requested()
    plan = dataclasses.replace(plan, arch=arch)
    cells_per_chunk = _cells_per_chunk(plan, options)
    out = _Results(plan)
    mine = shard_cells(plan.n_cells, options.shard)
    ckpt = None if options.checkpoint is None else Checkpoint(options.checkpoint, plan)
    if ckpt is not None:
        owned = np.zeros(plan.n_cells, bool)
        owned[mine] = True
        for res in ckpt.load(plan.n_cells):
            out.store(res, only=owned)
    todo = mine[~out.computed[mine]]
    tasks = [ChunkTask.from_plan(plan, cells, arch=arch, threads=threads)
             for cells in split_cells(todo, cells_per_chunk)]
    bar = make_progress(options.progress, mine.size * plan.n_runs, numerics.n_steps,
                        done=(mine.size - todo.size) * plan.n_runs)

    def finished(res):
        out.store(res)
        if ckpt is not None:
            ckpt.write(res)

    try:
        if executor is None:
            for task in tasks:
                finished(run_chunk(task, progress=bar))
        else:
            run_on_executor(executor, [(run_chunk, (task,), task.n_members) for task in tasks], finished, bar)
    except BaseException as exc:
        add_resume_note(exc, int(out.computed[mine].sum()), mine.size, ckpt, "scan")
        raise
    finally:
        bar.close()
    return out.dataset(shard=options.shard, arch=arch if executor is None else f"{arch} (executor workers)")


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
    return dataclasses.replace(plan, arch=_runtime.ensure_init()).fingerprint()


def _cells_per_chunk(plan, options: RunOptions) -> int:
    """Cells per chunk: as many as ``options.max_memory`` and ``options.chunk_members`` allow.

    The budget covers the members in flight and the engine's fixed workspace (held once per
    process whatever the chunk, see ``_engine.fixed_bytes``)."""
    per_cell = plan.n_runs * member_bytes(plan.n_max, 1, plan.numerics.precision)
    fixed = fixed_bytes(plan.numerics.precision, plan.n_max, plan.arch, plan.numerics.method)
    budget = (default_max_memory() if options.max_memory is None else options.max_memory) - fixed
    chunk_members = options.chunk_members or default_chunk_members(plan)
    need = plan.n_cells * per_cell
    if need > budget and not options.allow_chunking:
        raise ValueError(
            f"the scan needs ~{(need + fixed) / 2**20:.0f} MiB for {plan.n_members} members but "
            f"max_memory={(budget + fixed) / 2**20:.0f} MiB; set allow_chunking=True, raise max_memory, "
            "or reduce the grid or n_runs"
        )
    if per_cell > budget:
        raise ValueError(
            f"one cell ({plan.n_runs} runs x N={plan.n_max}) needs ~{per_cell / 2**20:.1f} MiB, and the "
            f"engine's fixed workspace {fixed / 2**20:.1f} MiB: more than max_memory="
            f"{(budget + fixed) / 2**20:.1f} MiB; raise max_memory or lower n_runs"
        )
    cells = max(1, min(plan.n_cells, budget // per_cell))
    return min(cells, max(1, chunk_members // plan.n_runs))


class _Results:
    """Per-cell results as chunks arrive; cells not computed hold -1."""

    def __init__(self, plan):
        self.plan = plan
        n = plan.n_cells
        self.computed = np.zeros(n, bool)
        self.n_survived = np.full(n, -1, np.int64)
        self.tau_sum = np.full(n, -1, np.int64)
        self.tau = np.full((n, plan.n_runs), -1, np.int64) if plan.keep_tau else None

    def store(self, res, only=None) -> None:
        keep = np.ones(res.cells.size, bool) if only is None else only[res.cells]
        cells = res.cells[keep]
        self.n_survived[cells] = res.n_survived[keep]
        self.tau_sum[cells] = res.tau_sum[keep]
        if self.tau is not None:
            self.tau[cells] = res.tau[keep]
        self.computed[cells] = True

    def dataset(self, *, shard=None, arch=None):
        import xarray as xr

        plan, shape, dims = self.plan, self.plan.shape, list(self.plan.dims)
        n_runs, numerics = plan.n_runs, plan.numerics
        if shard is None and not self.computed.all():
            raise RuntimeError("internal error: a scan finished with cells not computed")
        done = self.computed.reshape(shape)
        n_surv = self.n_survived.reshape(shape)
        p_low, p_high = wilson_interval(np.where(done, n_surv, 0), n_runs)
        nan = lambda a: np.where(done, a, np.nan)  # noqa: E731
        coords = {}
        for name, (values, is_dim) in plan.params.items():
            attrs = {"units": UNITS[name]}
            coords[name] = (name, values, attrs) if is_dim else ((), values[0], attrs)
        data = {
            "p": (dims, nan(n_surv / n_runs), {"long_name": "survival probability n_survived / n_runs"}),
            "p_low": (dims, nan(p_low), {"long_name": "95% Wilson lower bound of p"}),
            "p_high": (dims, nan(p_high), {"long_name": "95% Wilson upper bound of p"}),
            "n_survived": (dims, n_surv.copy(), {"long_name": "members that never fell"}),
            "mean_tau": (dims, nan(self.tau_sum.reshape(shape) / n_runs / numerics.n_steps),
                         {"long_name": "<tau> / tau_max"}),
            "A": (dims, plan.amp.copy(), {"long_name": "amplitude used", "units": "1/s^2"}),
            "A_c": (dims, plan.a_c.copy(), {"long_name": "perturbative critical amplitude", "units": "1/s^2"}),
        }
        if self.tau is not None:
            data["tau"] = (dims + ["run"], self.tau.reshape(shape + (n_runs,)),
                           {"long_name": "survival time", "units": "steps"})
        if shard is not None:
            data["computed"] = (dims, done.copy(), {"long_name": f"cell computed by shard {shard[0]}/{shard[1]}"})
        attrs = {
            "title": "taichi-pend survival scan",
            "problem": plan.grid.problem,
            "g": plan.grid.g,
            "n_runs": n_runs,
            "seed_entropy": str(plan.root.entropy),
            "seed_spawn_key": str(tuple(plan.root.spawn_key)),
            "draws": "SeedSequence(entropy, spawn_key + (bits(omega_min), bits(omega_max), N)); "
                     "rng.random((n_runs, 2, N)): [:,0] -> omega, [:,1] -> phi",
        }
        for f in dataclasses.fields(numerics):  # every field of the numerics, tau_max beside n_steps
            attrs[f.name] = getattr(numerics, f.name)
            if f.name == "n_steps":
                attrs["tau_max"] = numerics.n_steps
        attrs.update({
            "amplitude_mode": "critical" if plan.grid.critical else "given",
            "config_fingerprint": plan.fingerprint(),
            "taichi_pend_version": __version__,
            "taichi_version": _runtime.runtime_info()["taichi_version"],
            "arch": arch or "",
            "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        })
        if shard is not None:
            attrs["shard"] = f"{shard[0]}/{shard[1]}"
        return xr.Dataset(data, coords=coords, attrs=attrs)
