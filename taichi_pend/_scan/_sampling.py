"""Host-side random draws: one SeedSequence at the API boundary, one child per cell.

The draws for run r of a cell depend only on (seed, omega_min, omega_max, N, r): the child
sequence is ``SeedSequence(root.entropy, spawn_key=root.spawn_key + (bits(omega_min),
bits(omega_max), N))`` (``bits`` = the IEEE-754 bit pattern of the float64), and its generator
draws a (n_runs, 2, N) block of uniforms row by row, so row r does not depend on n_runs either.
Hence a cell computed alone equals the same cell inside any larger scan, bit for bit, and cells
that differ only in amplitude, epsilon or length share their frequencies and phases (common
random numbers).
"""

from __future__ import annotations

import numpy as np

from .._spectra import frequencies
from .._validation import as_seed_sequence

__all__ = ["DRAWS", "as_seed_sequence", "cell_seed", "draw_cell", "draw_cells"]

#: How a cell's members are drawn, in the words of the ``draws`` attribute of every result.
DRAWS = ("SeedSequence(entropy, spawn_key + (bits(omega_min), bits(omega_max), N)); "
         "rng.random((n_runs, 2, N)): [:,0] -> omega, [:,1] -> phi")


def _bits(x: float) -> int:
    return int(np.float64(x).view(np.uint64))


def cell_seed(root: np.random.SeedSequence, omega_min, omega_max, n_sines) -> np.random.SeedSequence:
    """The child sequence of one (omega_min, omega_max, N) cell."""
    key = tuple(root.spawn_key) + (_bits(omega_min), _bits(omega_max), int(n_sines))
    return np.random.SeedSequence(root.entropy, spawn_key=key)


def draw_cell(root, omega_min, omega_max, n_sines, n_runs, frequency_law="uniform"):
    """Frequencies omega ~ U[omega_min, omega_max] (or the ``frequency_law`` of
    :mod:`taichi_pend._spectra`, from the same uniform numbers) and phases phi ~ U[-pi, pi].

    Returns
    -------
    omega, phi : ndarray, shape (n_runs, n_sines)
    """
    rng = np.random.default_rng(cell_seed(root, omega_min, omega_max, n_sines))
    u = rng.random((int(n_runs), 2, int(n_sines)))
    omega = frequencies(frequency_law, omega_min, omega_max, u[:, 0, :])
    phi = np.pi * (2.0 * u[:, 1, :] - 1.0)
    return omega, phi


def draw_cells(root, omega_min, omega_max, n_sines, n_runs, frequency_law="uniform"):
    """Yield, for each of k cells (``omega_min``, ``omega_max``, ``n_sines``: shape (k,)),
    ``(first, draws)``: ``first`` the index of the first cell with the same (omega_min,
    omega_max, N), which has the same members (common random numbers: the cells that differ only
    in amplitude, epsilon, length or a per-pendulum axis such as damping), and ``draws``
    :func:`draw_cell`'s (omega, phi) of that first cell when this is it, None for the others.
    Each distinct cell is drawn once, and nothing is kept: a caller keeps what it needs of the
    draws."""
    firsts = {}
    for j in range(len(n_sines)):
        key = (float(omega_min[j]), float(omega_max[j]), int(n_sines[j]))
        if key in firsts:
            yield firsts[key], None
        else:
            firsts[key] = j
            yield j, draw_cell(root, key[0], key[1], key[2], n_runs, frequency_law)
