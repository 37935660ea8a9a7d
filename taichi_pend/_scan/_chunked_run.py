"""One frame for every chunked run over the cells of a grid: :func:`taichi_pend.scan` and
:func:`taichi_pend.thresholds`.

A run of either kind takes the same steps, all of them here:

1. refuse ``seed=None`` with a checkpoint or a shard (neither could be resumed or merged);
2. start Taichi in this process, or leave the arch and threads to the executor's workers;
3. cut the shard's cells (:func:`._shards.shard_cells`) into chunks that fit ``max_memory`` and
   ``chunk_members`` (:func:`cells_per_chunk`);
4. restore the chunks a checkpoint already holds (it is keyed on the run's identity);
5. compute the others in this process or on an executor, each written to the checkpoint as it
   finishes, counted by one progress bar; on an interrupt, note how much is saved and how to
   resume;
6. label the result: the per-cell ``computed`` of a shard, and the provenance attributes every
   result carries (:func:`provenance`).

A kind of run is a :class:`ChunkedRun`: its identity, the arrays a chunk yields and the function
that computes them.  Its result depends only on the cells and that identity, never on the
chunking, the threads, the shard or the executor.
"""

from __future__ import annotations

import dataclasses
import datetime
import os
import subprocess
from collections.abc import Callable
from concurrent.futures import as_completed

import numpy as np

from .._config import UNITS, RunOptions
from .._engine import GPU_ARCHS, _runtime, fixed_bytes, member_bytes, members_that_fit
from .._version import __version__
from ._checkpoint import Checkpoint
from ._chunks import ChunkTask, split_cells
from ._plan import ScanPlan, config_fingerprint
from ._progress import make_progress
from ._sampling import DRAWS
from ._shards import shard_cells

__all__ = ["ChunkedRun", "Field", "Outcome", "cells_per_chunk", "default_max_memory", "fingerprint_here",
           "provenance", "run"]

#: Default members per chunk on a GPU: large enough to fill it, small enough that memory stays
#: flat however large the run.  On the CPU a chunk holds what the engine's workspace takes in
#: one launch (``_engine.members_that_fit``: about 16,000 members of N <= 128); a chunk (the
#: unit that is checkpointed, sent to a worker and counted by the progress bar) then takes
#: seconds.
GPU_CHUNK_MEMBERS = 1 << 20


@dataclasses.dataclass(frozen=True)
class Field:
    """A per-cell array that every chunk of a run yields: its dtype, the value of the cells not
    computed (another shard's), and whether it holds a value per run, shape (cells, n_runs),
    or one per cell, shape (cells,)."""

    dtype: type
    fill: object
    per_run: bool = False


@dataclasses.dataclass(frozen=True, kw_only=True)
class ChunkedRun:
    """One kind of chunked run, as the frame sees it.

    Parameters
    ----------
    name : str
        The public function (``"scan"``, ``"thresholds"``), as messages name it.
    identity : callable
        ``identity(plan) -> dict`` (plain JSON types) of the plan with its arch: what determines
        the results.  Its SHA-256 is the ``config_fingerprint`` and keys the checkpoint.
    fields : dict
        name -> :class:`Field`: the arrays every chunk yields besides ``cells``, exactly what
        the checkpoint stores.
    compute : callable
        ``compute(task, progress) -> dict`` of ``cells`` and the ``fields`` of one
        :class:`ChunkTask`, in any process or thread (picklable, for an executor); ``progress``
        receives ``update(member_steps)`` or ``add(units)`` as the chunk advances, or is None.
    units : callable
        ``units(k)``: the progress units of a chunk of ``k`` cells.
    unit : str
        What the progress counts (``"member"``, ``"launch"``).
    """

    name: str
    identity: Callable
    fields: dict
    compute: Callable
    units: Callable
    unit: str = "member"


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


def cells_per_chunk(plan: ScanPlan, options: RunOptions) -> int:
    """Cells per chunk: as many as ``options.max_memory`` and ``options.chunk_members`` allow
    (by default, on a GPU ``GPU_CHUNK_MEMBERS``, on the CPU what the engine's workspace
    holds in one launch).

    The budget covers the members in flight and the engine's fixed workspace (held once per
    process whatever the chunk, see ``_engine.fixed_bytes``)."""
    per_cell = plan.n_runs * member_bytes(plan.n_max, 1, plan.numerics.precision)
    fixed = fixed_bytes(plan.numerics.precision, plan.n_max, plan.arch, plan.numerics.method)
    budget = (default_max_memory() if options.max_memory is None else options.max_memory) - fixed
    default_members = GPU_CHUNK_MEMBERS if plan.arch in GPU_ARCHS else members_that_fit(len(plan.n_values))
    chunk_members = options.chunk_members or default_members
    need = plan.n_cells * per_cell
    if need > budget and not options.allow_chunking:
        raise ValueError(
            f"the run needs ~{(need + fixed) / 2**20:.0f} MiB for {plan.n_members} members but "
            f"max_memory={(budget + fixed) / 2**20:.0f} MiB; set allow_chunking=True, raise max_memory, "
            "or reduce the grid or n_runs"
        )
    if per_cell > budget:
        raise ValueError(
            f"one cell ({plan.n_runs} runs x n_sines={plan.n_max}) needs ~{per_cell / 2**20:.1f} MiB, and the "
            f"engine's fixed workspace {fixed / 2**20:.1f} MiB: more than max_memory="
            f"{(budget + fixed) / 2**20:.1f} MiB; raise max_memory or lower n_runs"
        )
    cells = max(1, min(plan.n_cells, budget // per_cell))
    return min(cells, max(1, chunk_members // plan.n_runs))


def fingerprint_here(plan: ScanPlan, identity: Callable) -> str:
    """The ``config_fingerprint`` a run of ``plan`` records when it runs in this process (on
    the arch in use, starting Taichi if nobody has); no kernel runs."""
    return config_fingerprint(identity(dataclasses.replace(plan, arch=_runtime.ensure_init())))


class _Collected:
    """The arrays of every cell as chunks arrive; cells not computed hold their field's fill."""

    def __init__(self, fields: dict, n_cells: int, n_runs: int):
        self.fields = fields
        self.computed = np.zeros(n_cells, bool)
        self.arrays = {name: np.full((n_cells, n_runs) if f.per_run else n_cells, f.fill, f.dtype)
                       for name, f in fields.items()}

    def store(self, chunk: dict, only=None) -> None:
        cells = chunk["cells"]
        keep = np.ones(cells.size, bool) if only is None else only[cells]
        for name in self.fields:
            self.arrays[name][cells[keep]] = chunk[name][keep]
        self.computed[cells[keep]] = True


@dataclasses.dataclass(frozen=True, kw_only=True)
class Outcome:
    """A finished (or, for a shard, partly computed) run: its plan (with the arch the chunks ran
    on), the arrays of every cell (``arrays``: name -> (n_cells,) or (n_cells, n_runs)), which
    cells were computed, and what the result records about the run."""

    plan: ScanPlan
    arrays: dict
    computed: np.ndarray
    fingerprint: str
    arch: str
    shard: tuple | None

    def dataset(self, data: dict, *, title: str, attrs: dict | None = None, coords: dict | None = None,
                skip: tuple = ()):
        """The result as an ``xarray.Dataset``: the variables ``data`` (name -> (dims, values,
        attrs)), the grid's coordinates (but ``skip``) after ``coords``, a shard's ``computed``,
        and the :func:`provenance` attributes with the kind's own ``attrs``."""
        import xarray as xr

        plan = self.plan
        coords = dict(coords or {})
        for name, (values, is_dim) in plan.params.items():
            if name not in skip:
                units = {"units": UNITS[name]}
                coords[name] = (name, values, units) if is_dim else ((), values[0], units)
        data = dict(data)
        if self.shard is not None:
            data["computed"] = (list(plan.dims), self.computed.reshape(plan.shape).copy(),
                                {"long_name": f"cell computed by shard {self.shard[0]}/{self.shard[1]}"})
        return xr.Dataset(data, coords=coords, attrs=provenance(plan, title=title, fingerprint=self.fingerprint,
                                                               arch=self.arch, shard=self.shard, extra=attrs))


def provenance(plan: ScanPlan, *, title: str, fingerprint: str, arch: str, shard=None, extra=None) -> dict:
    """The attributes of every result of a chunked run: what it is, the problem, the ensemble and
    its seed and draws, every field of the numerics (``tau_max`` beside ``n_steps``), the
    amplitude mode, the kind's own configuration (``extra``), the config fingerprint, the
    versions, the arch, the time it was made and, for a shard, which one."""
    grid, numerics = plan.grid, plan.numerics
    attrs = {
        "title": title,
        "problem": grid.problem,
        "g": grid.g,
        "frequency_law": grid.frequency_law,
        "amplitude_exponent": grid.amplitude_exponent,
        "n_runs": plan.n_runs,
        "seed_entropy": str(plan.root.entropy),
        "seed_spawn_key": str(tuple(plan.root.spawn_key)),
        "draws": DRAWS,
    }
    for f in dataclasses.fields(numerics):
        attrs[f.name] = getattr(numerics, f.name)
        if f.name == "n_steps":
            attrs["tau_max"] = numerics.n_steps
    attrs["amplitude_mode"] = "critical" if grid.critical else "given"
    attrs.update(extra or {})
    attrs.update({
        "config_fingerprint": fingerprint,
        "taichi_pend_version": __version__,
        "taichi_version": _runtime.runtime_info()["taichi_version"],
        "arch": arch,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    })
    if shard is not None:
        attrs["shard"] = f"{shard[0]}/{shard[1]}"
    return attrs


def _on_executor(executor, calls, finished, bar) -> None:
    """Submit ``fn(*args)`` for every ``(fn, args, units)`` of ``calls`` to ``executor`` and
    collect the results as they complete, in any order (results go by cell): ``finished(result)``,
    then ``bar.add(units)``.  On any error or interrupt the chunks not yet started are cancelled."""
    futures = {executor.submit(fn, *args): units for fn, args, units in calls}
    try:
        for fut in as_completed(futures):
            finished(fut.result())
            bar.add(futures[fut])
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise


def _resume_note(exc: BaseException, saved: int, total: int, checkpoint, name: str) -> None:
    """Tell the user of an interrupted run how much is saved and how to resume (Python >= 3.11
    shows notes with the traceback)."""
    if not hasattr(exc, "add_note"):
        return
    if checkpoint is not None:
        exc.add_note(f"taichi-pend: {saved} of {total} cells are saved in {checkpoint.path}; call {name} again "
                     "with the same checkpoint to resume")
    else:
        exc.add_note(f"taichi-pend: pass checkpoint=DIR to keep the finished chunks of a long {name}")


def run(kind: ChunkedRun, plan: ScanPlan, options: RunOptions) -> Outcome:
    """Compute every cell of ``plan`` that the shard of ``options`` owns, chunk by chunk, as
    ``kind`` says (see the module documentation for the steps)."""
    if plan.grid.seed is None and (options.checkpoint is not None or options.shard is not None):
        raise ValueError(f"seed=None draws fresh random numbers each call, so a checkpointed or sharded "
                         f"{kind.name} run could not be resumed or merged; pass an integer seed")
    executor = options.executor
    if executor is None:
        arch, threads = _runtime.ensure_init(), None
    else:
        arch, threads = _runtime.requested()
    plan = dataclasses.replace(plan, arch=arch)
    config = kind.identity(plan)
    per_chunk = cells_per_chunk(plan, options)
    out = _Collected(kind.fields, plan.n_cells, plan.n_runs)
    mine = shard_cells(plan.n_cells, options.shard)
    ckpt = None if options.checkpoint is None else Checkpoint(options.checkpoint, config, plan.n_runs)
    if ckpt is not None:
        owned = np.zeros(plan.n_cells, bool)
        owned[mine] = True
        for chunk in ckpt.load(plan.n_cells, kind.fields):
            out.store(chunk, only=owned)
    todo = mine[~out.computed[mine]]
    tasks = [ChunkTask.from_plan(plan, cells, arch=arch, threads=threads) for cells in split_cells(todo, per_chunk)]
    total = sum(kind.units(cells.size) for cells in split_cells(mine, per_chunk))
    bar = make_progress(options.progress, total, plan.numerics.n_steps,
                        done=total - sum(kind.units(task.cells.size) for task in tasks), unit=kind.unit,
                        desc=kind.name)

    def finished(chunk):
        out.store(chunk)
        if ckpt is not None:
            ckpt.write(chunk)

    try:
        if executor is None:
            for task in tasks:
                before = bar.done
                finished(kind.compute(task, bar))
                bar.add(max(0.0, before + kind.units(task.cells.size) - bar.done))  # what an estimate left
        else:
            _on_executor(executor, [(kind.compute, (task,), kind.units(task.cells.size)) for task in tasks],
                         finished, bar)
    except BaseException as exc:
        _resume_note(exc, int(out.computed[mine].sum()), mine.size, ckpt, kind.name)
        raise
    finally:
        bar.close()
    if options.shard is None and not out.computed.all():
        raise RuntimeError(f"internal error: {kind.name} finished with cells not computed")
    return Outcome(plan=plan, arrays=out.arrays, computed=out.computed, fingerprint=config_fingerprint(config),
                   arch=arch if executor is None else f"{arch} (executor workers)", shard=options.shard)
