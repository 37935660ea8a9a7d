"""A chunk of cells: the unit of work that is integrated in one go, checkpointed, sent to an
executor's worker or assigned to a shard.

A :class:`ChunkTask` holds only per-cell parameters and the root seed (bytes, not members); the
worker draws the members itself (:mod:`._sampling`), so a chunk's result depends only on its
cells, never on which process ran it or what else ran beside it.  What a chunk yields is a dict
of named arrays: ``cells`` and the per-cell arrays of its kind of run (see ``_chunked_run``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import _spectra
from .._config import PENDULUM_COLUMNS, Numerics
from .._engine import Members, _runtime, integrate
from ._sampling import draw_cells

__all__ = ["ChunkTask", "members_of", "run_chunk", "split_cells"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class ChunkTask:
    """Cells to integrate.  ``cells``: (k,) global cell indices; ``omega_min, omega_max, n_sines,
    amp, a_c``: (k,) their omega_min, omega_max (rad/s), N, A and perturbative A_c (1/s^2);
    ``pendulum``: name -> (k,) their per-pendulum parameters (``PENDULUM_COLUMNS``: omega0^2,
    damping, ...)."""

    cells: np.ndarray
    omega_min: np.ndarray
    omega_max: np.ndarray
    n_sines: np.ndarray
    amp: np.ndarray
    a_c: np.ndarray
    pendulum: dict
    root: np.random.SeedSequence
    numerics: Numerics
    n_runs: int
    n_max: int
    n_values: tuple
    keep_tau: bool
    shared: bool = True
    frequency_law: str = "uniform"
    amplitude_exponent: float = 0.0
    arch: str = "auto"
    threads: int | None = None

    @classmethod
    def from_plan(cls, plan, cells: np.ndarray, *, arch: str = "auto", threads: int | None = None):
        cells = np.asarray(cells, dtype=np.int64)
        per_cell = {k: plan.cells[k][cells] for k in ("omega_min", "omega_max", "n_sines", "amp")}
        return cls(cells=cells, a_c=plan.a_c.reshape(-1)[cells], root=plan.root, numerics=plan.numerics,
                   pendulum={k: plan.cells[k][cells] for k in PENDULUM_COLUMNS},
                   n_runs=plan.n_runs, n_max=plan.n_max, n_values=plan.n_values, keep_tau=plan.keep_tau,
                   shared=plan.shares_excitations, frequency_law=plan.grid.frequency_law,
                   amplitude_exponent=plan.grid.amplitude_exponent,
                   arch=arch, threads=threads, **per_cell)

    @property
    def n_members(self) -> int:
        return self.cells.size * self.n_runs


def members_of(task: ChunkTask) -> Members:
    """The task's members, cell-major, padded to ``n_max`` columns (padding is never read), with
    the excitation each shares (``Members.excitation``)."""
    k, n_runs = task.cells.size, task.n_runs
    omega = np.ones((k * n_runs, task.n_max))
    phi = np.zeros((k * n_runs, task.n_max))
    first, kept = np.empty(k, dtype=np.int64), {}  # first: the first cell with the cell's draws
    draws = draw_cells(task.root, task.omega_min, task.omega_max, task.n_sines, n_runs, task.frequency_law)
    for j, (first[j], drawn) in enumerate(draws):
        om, ph = kept.setdefault(int(first[j]), drawn)
        rows, n = slice(j * n_runs, (j + 1) * n_runs), int(task.n_sines[j])
        omega[rows, :n] = om
        phi[rows, :n] = ph
    rep = lambda a, dtype=np.float64: np.repeat(a, n_runs).astype(dtype)  # noqa: E731
    # run r of every cell with the same draws has the same terms (common random numbers)
    excitation = (first[:, None] * n_runs + np.arange(n_runs)[None, :]).reshape(-1)
    weights = term_weights(task, omega)
    amp = rep(task.amp)[:, None] if weights is None else rep(task.amp)[:, None] * weights
    return Members(omega=omega, phi=phi, amp=amp, n_sines=rep(task.n_sines, np.int32), excitation=excitation,
                   pendulum={name: rep(values) for name, values in task.pendulum.items()})


def term_weights(task: ChunkTask, omega: np.ndarray):
    """a_i / A = (omega_i / omega_ref)^alpha of the task's members (``omega``: members_of's,
    cell-major, padding columns included), or None where alpha = 0 (every a_i = A)."""
    if task.amplitude_exponent == 0.0:
        return None
    omega_min = np.repeat(task.omega_min, task.n_runs)[:, None]
    omega_max = np.repeat(task.omega_max, task.n_runs)[:, None]
    return _spectra.term_weights(omega, omega_min, omega_max, task.amplitude_exponent)


def run_chunk(task: ChunkTask, progress=None) -> dict:
    """Integrate a chunk at its amplitudes (initialising Taichi in this process first if nobody
    has): ``cells`` and, per cell, ``n_survived`` and ``tau_sum`` ((k,) int64, tau in steps),
    with ``keep_tau`` also ``tau`` ((k, n_runs) int64).

    ``progress`` receives ``update(member_steps)`` after every kernel segment.  Safe to call
    from any thread (see :func:`._runtime.on_taichi_thread`).
    """
    return _runtime.on_taichi_thread(_run_chunk, task, progress)


def _run_chunk(task: ChunkTask, progress) -> dict:
    _runtime.ensure_init(task.arch, threads=task.threads)
    res = integrate(members_of(task), task.numerics, n_values=task.n_values, progress=progress, shared=task.shared)
    k = task.cells.size
    tau = res.tau.astype(np.int64).reshape(k, task.n_runs)
    out = {"cells": task.cells, "n_survived": (~res.fell).reshape(k, task.n_runs).sum(axis=1).astype(np.int64),
           "tau_sum": tau.sum(axis=1)}
    if task.keep_tau:
        out["tau"] = tau
    return out


def split_cells(cells: np.ndarray, max_cells: int) -> list[np.ndarray]:
    """Split a sorted cell list into near-equal consecutive chunks of at most ``max_cells``."""
    cells = np.asarray(cells, dtype=np.int64)
    if cells.size == 0:
        return []
    n_chunks = -(-cells.size // max(1, int(max_cells)))
    return [c for c in np.array_split(cells, n_chunks) if c.size]
