"""A validated scan: the grid, the per-cell physics and a fingerprint of everything that
determines its results.  Nothing here runs a kernel.  A single parameter is checked by its
dataclass (:class:`Grid`, :class:`Numerics`, :class:`RunOptions`); :func:`plan_scan` checks what
involves the grid and the numerics together (omega_min < omega_max, A >= 0, the resolution of
dt); :func:`taichi_pend.scan` the rest (a seed for checkpoints and shards, the memory budget)."""

from __future__ import annotations

import dataclasses
import hashlib
import json

import numpy as np

from .._config import GRID_AXES, PENDULUM_AXES, Grid, Numerics
from .._physics import critical_amplitude, omega0_squared
from .._validation import check_band
from .._version import __version__
from ._sampling import as_seed_sequence

__all__ = ["ScanPlan", "config_fingerprint", "plain", "plan_scan"]


def plain(value):
    """A configuration value as plain JSON types that keep it exactly: floats by their repr,
    tuples as lists; ints, strings, booleans and None as they are."""
    if isinstance(value, tuple):
        return [plain(v) for v in value]
    return repr(value) if isinstance(value, float) else value


def config_fingerprint(config: dict) -> str:
    """SHA-256 of a run's configuration (plain JSON types): equal fingerprints give
    bit-identical results."""
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()


@dataclasses.dataclass(frozen=True, kw_only=True)
class ScanPlan:
    """Everything a scan computes, cell by cell, in C order over ``shape``.

    params : dict name -> (values (k,), is_dimension);  dims, shape : the result's grid;
    cells : dict of flat (n_cells,) arrays ``omega_min, omega_max, n_sines, amp`` (rad/s, rad/s,
    1, 1/s^2) and the per-pendulum parameters ``PENDULUM_COLUMNS`` (``omega0_sq`` 1/s^2,
    ``damping`` 1/s, ...);  a_c, amp : (shape) perturbative A_c and the amplitude used (1/s^2).
    """

    grid: Grid
    numerics: Numerics
    root: np.random.SeedSequence
    keep_tau: bool
    params: dict
    dims: tuple
    shape: tuple
    cells: dict
    a_c: np.ndarray
    amp: np.ndarray
    #: where the kernels run ("cpu", "cuda", "vulkan"; "auto" when executor workers decide): part of the
    #: fingerprint, since CPU and GPU agree only statistically, not bit for bit
    arch: str = "auto"

    @property
    def n_runs(self) -> int:
        return self.grid.n_runs

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))

    @property
    def n_members(self) -> int:
        return self.n_cells * self.n_runs

    @property
    def n_max(self) -> int:
        return int(self.cells["n_sines"].max())

    @property
    def shares_excitations(self) -> bool:
        """Whether cells share their members' excitations (cells that differ only in amplitude,
        epsilon, length or a per-pendulum axis such as damping: the same draws of (omega_min,
        omega_max, N)); never with amplitudes per term (``amplitude_exponent`` != 0: each
        pendulum its own excitation)."""
        if self.grid.amplitude_exponent != 0.0:
            return False
        keys = np.stack([self.cells["omega_min"], self.cells["omega_max"], self.cells["n_sines"].astype(float)],
                        axis=1)
        return bool(np.unique(keys, axis=0).shape[0] < self.n_cells)

    @property
    def n_values(self) -> tuple:
        return tuple(sorted(set(int(n) for n in np.unique(self.cells["n_sines"]))))

    def config(self) -> dict:
        """The scan's inputs as plain JSON types (floats by repr, so exact)."""
        grid = {name: [repr(float(v)) if name != "n_sines" else int(v) for v in values]
                if is_dim else (repr(float(values[0])) if name != "n_sines" else int(values[0]))
                for name, (values, is_dim) in self.params.items()}
        for name in PENDULUM_AXES:
            if not self.params[name][1] and self.params[name][0][0] == 0.0:
                # at 0 (no friction, ...): the configuration of the paper's pendulum as it has
                # always been written, so that its fingerprints (and checkpoints) stay valid
                del grid[name]
        spectrum = {}
        if self.grid.frequency_law != "uniform" or self.grid.amplitude_exponent != 0.0:  # likewise
            spectrum = {"spectrum": {"frequency_law": self.grid.frequency_law,
                                     "amplitude_exponent": repr(self.grid.amplitude_exponent)}}
        numerics = {f.name: plain(getattr(self.numerics, f.name)) for f in dataclasses.fields(self.numerics)}
        return {
            "grid": grid,
            "amplitude_mode": "critical" if self.grid.critical else "given",
            "problem": self.grid.problem,
            "g": repr(self.grid.g),
            "n_runs": self.n_runs,
            "seed_entropy": str(self.root.entropy),
            "seed_spawn_key": [int(k) for k in self.root.spawn_key],
            "numerics": numerics,
            "keep_tau": self.keep_tau,
            "arch": self.arch,
            "taichi_pend_version": __version__,
            **spectrum,
        }

    def fingerprint(self) -> str:
        """SHA-256 of :meth:`config`: equal fingerprints give bit-identical results."""
        return config_fingerprint(self.config())


def plan_scan(grid: Grid, numerics: Numerics, *, keep_tau: bool = False) -> ScanPlan:
    """Lay out the cells of ``grid`` and check what involves several parameters: omega_min <
    omega_max in every cell, A >= 0, and that ``numerics.dt`` resolves the drive."""
    params = grid.axes()
    dims = tuple(name for name in GRID_AXES if name in params and params[name][1])
    shape = tuple(params[name][0].size for name in dims)

    def axis(name):
        values, is_dim = params[name]
        if not is_dim:
            return np.full(shape, values[0])
        view = [1] * len(dims)
        view[dims.index(name)] = values.size
        return np.broadcast_to(values.reshape(view), shape)

    omega_min, omega_max, n_sines, ell = (axis(n) for n in ("omega_min", "omega_max", "n_sines", "length"))
    check_band(omega_min, omega_max, " in a grid cell")
    problem, g = grid.problem, grid.g
    omega0_sq = np.broadcast_to(omega0_squared(problem, length=ell, g=g), shape)
    a_c = np.broadcast_to(critical_amplitude(omega_min=omega_min, omega_max=omega_max, n_sines=n_sines, length=ell, g=g,
                                             problem=problem, frequency_law=grid.frequency_law,
                                             amplitude_exponent=grid.amplitude_exponent), shape)
    amp = axis("amplitude_ratio") * a_c - axis("epsilon") if grid.critical else axis("amplitude")
    if np.any(amp < 0):
        i = tuple(int(x) for x in np.argwhere(amp < 0)[0])
        raise ValueError(
            f"the amplitude A={amp[i]:g} is negative in a grid cell (A_c={a_c[i]:g}); "
            "use amplitude >= 0, or epsilon <= amplitude_ratio * A_c"
        )
    pendulum = dict(omega0_sq=omega0_sq, **{name: axis(name) for name in PENDULUM_AXES})
    # sum_i |a_i| <= N A max_i c_i, c_i = (omega_i / omega_ref)^alpha largest at a band's edge
    centre = np.sqrt(omega_min * omega_max)
    c_max = np.maximum(omega_max / centre, omega_min / centre) ** abs(grid.amplitude_exponent)
    numerics.check_resolution(float(omega_max.max()), float(np.max(np.abs(omega0_sq) + n_sines * amp * c_max)),
                              float(pendulum["damping"].max()))
    cells = {k: np.ascontiguousarray(v).reshape(-1) for k, v in
             dict(omega_min=omega_min, omega_max=omega_max, n_sines=n_sines, amp=amp, **pendulum).items()}
    return ScanPlan(grid=grid, numerics=numerics, root=as_seed_sequence(grid.seed), keep_tau=keep_tau,
                    params=params, dims=dims, shape=shape, cells=cells, a_c=np.array(a_c, dtype=float),
                    amp=np.array(amp, dtype=float))
