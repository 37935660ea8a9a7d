"""An ensemble of members as the engine takes it, its validation and its outcome."""

from __future__ import annotations

import dataclasses

import numpy as np

from .._config import PENDULUM_AXES, PENDULUM_COLUMNS
from .._validation import as_finite_array
from . import _policy

__all__ = ["Members", "MemberResult", "excitations", "pendulum_keywords", "prepare_members", "reads_of"]


@dataclasses.dataclass(frozen=True)
class Members:
    """A validated ensemble, C-contiguous and typed for the kernels.

    omega, phi : (M, Nmax) float64;  amp : (M, 1) or (M, Nmax) float64;
    n_sines : (M,) int32, each in [1, Nmax];
    pendulum : dict name -> (M,) float64, the per-pendulum parameters the step reads, one per
    column of :data:`PENDULUM_COLUMNS` in its order (``omega0_sq`` in 1/s^2, ``damping`` gamma >= 0
    in 1/s, ...); a :data:`PENDULUM_AXES` column left out is 0 for every member;
    excitation : (M,) int64 or None: where the maker knows it, the first member with the same
    terms as each (N, omega_i and phi_i; see :func:`excitations`, which finds it otherwise).
    """

    omega: np.ndarray
    phi: np.ndarray
    amp: np.ndarray
    n_sines: np.ndarray
    pendulum: dict
    excitation: np.ndarray | None = None

    def __post_init__(self):
        unknown = sorted(set(self.pendulum) - set(PENDULUM_COLUMNS))
        if unknown or "omega0_sq" not in self.pendulum:
            raise ValueError(f"Members.pendulum has columns {sorted(self.pendulum)}: give omega0_sq and any of "
                             f"{list(PENDULUM_AXES)}")
        M = self.omega.shape[0]
        object.__setattr__(self, "pendulum", {name: np.ascontiguousarray(
            np.broadcast_to(self.pendulum.get(name, 0.0), (M,)), dtype=np.float64) for name in PENDULUM_COLUMNS})

    @property
    def size(self) -> int:
        return self.omega.shape[0]

    def table(self) -> np.ndarray:
        """The per-pendulum parameters as one (M, P) float64 array, a column each of
        :data:`PENDULUM_COLUMNS` in its order (the kernels' ``pendulum`` argument)."""
        return np.ascontiguousarray(np.stack([self.pendulum[name] for name in PENDULUM_COLUMNS], axis=1))

    def kernel_reads(self) -> np.ndarray:
        """Each member's set of :data:`PENDULUM_AXES` that are nonzero for it, shape (M,) int64:
        bit j for the j-th axis (see :func:`reads_of`).  The layouts launch each set apart."""
        bits = np.zeros(self.size, dtype=np.int64)
        for j, name in enumerate(PENDULUM_AXES):
            bits |= (self.pendulum[name] != 0).astype(np.int64) << j
        return bits

    def subset(self, rows, **changes) -> Members:
        """The members ``rows`` (an index array), with ``changes`` to fields (``amp``,
        ``excitation``) given for those rows."""
        fields = dict(omega=self.omega[rows], phi=self.phi[rows], amp=self.amp[rows], n_sines=self.n_sines[rows],
                      pendulum={name: column[rows] for name, column in self.pendulum.items()},
                      excitation=None if self.excitation is None else self.excitation[rows])
        return Members(**{**fields, **changes})

    def max_omega(self) -> float:
        cols = np.arange(self.omega.shape[1])[None, :] < self.n_sines[:, None]
        return float(np.max(np.where(cols, self.omega, 0.0)))

    def max_rate_sq(self) -> float:
        """max over members of |omega0^2| + sum_i |a_i| (1/s^2)."""
        if self.amp.shape[1] == 1:
            s = np.abs(self.amp[:, 0]) * self.n_sines
        else:
            cols = np.arange(self.amp.shape[1])[None, :] < self.n_sines[:, None]
            s = np.sum(np.where(cols, np.abs(self.amp), 0.0), axis=1)
        return float(np.max(np.abs(self.pendulum["omega0_sq"]) + s))

    def check_resolution(self, numerics) -> None:
        """``numerics.check_resolution`` for these members (their fastest term, largest rate and
        damping)."""
        numerics.check_resolution(self.max_omega(), self.max_rate_sq(), float(self.pendulum["damping"].max()))


def reads_of(bits: int) -> tuple:
    """The names of the :data:`PENDULUM_AXES` in a set of :meth:`Members.kernel_reads`."""
    return tuple(name for j, name in enumerate(PENDULUM_AXES) if int(bits) >> j & 1)


@dataclasses.dataclass(frozen=True)
class MemberResult:
    """Per-member outcome.  ``tau``: survival steps (n_steps if it never fell);
    ``fell``: whether cos(theta) < 0 happened; ``theta``, ``dtheta``: final (or fall) state;
    ``tracks``: an exponent run's (bits, crossings, first crossing, latest crossing) per member,
    shape (M, 4) (``_tifuncs.exponent_funcs``; the state is then 2^-bits times the run's), else None."""

    tau: np.ndarray
    fell: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    tracks: np.ndarray | None = None


def prepare_members(omega, phi, amplitude, omega0_sq, n_sines=None, **pendulum) -> Members:
    """Check shapes and values of a member-level ensemble; see :func:`simulate` (``pendulum``:
    the :data:`PENDULUM_AXES` by name, each a float or shape (M,))."""
    omega = as_finite_array("omega", omega, ndim=(2,))
    phi = as_finite_array("phi", phi, ndim=(2,))
    M, N = omega.shape
    if M < 1 or N < 1:
        raise ValueError(f"omega has shape {omega.shape}; need at least one member and one term")
    if phi.shape != omega.shape:
        raise ValueError(f"phi has shape {phi.shape} but omega has {omega.shape}; they must match")
    if np.any(omega <= 0):
        raise ValueError("omega must be > 0 (angular frequencies in rad/s)")
    amp = as_finite_array("amplitude", amplitude, ndim=(0, 1, 2))
    if amp.ndim == 0:
        amp = np.full((M, 1), float(amp))
    elif amp.ndim == 1:
        if amp.shape != (M,):
            raise ValueError(f"amplitude has shape {amp.shape}; use (M,)=({M},) or (M, N)={omega.shape}")
        amp = amp[:, None]
    elif amp.shape != omega.shape:
        raise ValueError(f"amplitude has shape {amp.shape}; use (M,)=({M},) or (M, N)={omega.shape}")
    unknown = sorted(set(pendulum) - set(PENDULUM_AXES))
    if unknown:
        raise TypeError(f"prepare_members: unknown keyword {unknown[0]!r}; the per-pendulum parameters are "
                        f"{list(PENDULUM_AXES)}")
    columns = {}
    for name, value in {"omega0_sq": omega0_sq, **pendulum}.items():
        value = as_finite_array(name, value, ndim=(0, 1))
        value = np.broadcast_to(value, (M,)) if value.ndim == 0 else value
        if value.shape != (M,):
            raise ValueError(f"{name} has shape {value.shape}; use a float or shape (M,)=({M},)")
        if name in PENDULUM_AXES:
            PENDULUM_AXES[name].check(value)
        columns[name] = value
    if n_sines is None:
        ns = np.full(M, N, dtype=np.int32)
    else:
        raw = np.asarray(n_sines)
        if raw.shape != (M,) or raw.dtype.kind not in "iu":
            raise ValueError(f"n_sines must be an integer array of shape (M,)=({M},), got {raw.dtype} {raw.shape}")
        if np.any(raw < 1) or np.any(raw > N):
            raise ValueError(f"n_sines must lie in [1, {N}] (the number of columns of omega)")
        ns = raw.astype(np.int32)
    return Members(omega=np.ascontiguousarray(omega), phi=np.ascontiguousarray(phi), amp=np.ascontiguousarray(amp),
                   n_sines=ns, pendulum=columns)


def pendulum_keywords(kwargs: dict) -> tuple[dict, dict]:
    """``kwargs`` split into the :data:`PENDULUM_AXES` among them and the rest."""
    return ({k: v for k, v in kwargs.items() if k in PENDULUM_AXES},
            {k: v for k, v in kwargs.items() if k not in PENDULUM_AXES})


def _row_hashes(key: np.ndarray) -> np.ndarray:
    """A 64-bit hash of each row of the uint64 array ``key`` (a weighted sum modulo 2^64)."""
    weights = np.random.default_rng(0).integers(1, 2**63, key.shape[1], dtype=np.uint64) | np.uint64(1)
    with np.errstate(over="ignore"):
        return (key * weights).sum(axis=1, dtype=np.uint64)


def excitations(members: Members) -> np.ndarray:
    """The excitation of each member, shape (M,) int64: the index of the first member with the
    same terms, so that members with equal excitations s(t) = sum_i sin(omega_i t + phi_i) share
    one (the same N, and the same omega_i and phi_i in their first N columns; bit for bit).
    Their f = A s differ in A only, and their omega0^2 may differ too: the cells of a scan that
    differ only in amplitude, epsilon or length, and the amplitudes of a threshold search.  With
    amplitudes per term (f = sum_i a_i sin) every member is its own.  ``members.excitation``,
    where its maker gives it (a scan's chunk: run r of every cell with the same draws), is
    taken as it is."""
    M = members.size
    if members.amp.shape[1] > 1 or not _policy.current().share_excitations or M == 1:
        return np.arange(M, dtype=np.int64)
    if members.excitation is not None:
        return members.excitation
    cols = np.arange(members.omega.shape[1])[None, :] < members.n_sines[:, None]
    key = np.ascontiguousarray(np.concatenate([members.n_sines[:, None].astype(np.float64),
                                               np.where(cols, members.omega, 0.0),
                                               np.where(cols, members.phi, 0.0)], axis=1)).view(np.uint64)
    # rows with equal hashes, checked equal bit for bit (a collision falls back to sorting the rows)
    _, first, inverse = np.unique(_row_hashes(key), return_index=True, return_inverse=True)
    shared = first[inverse.ravel()]
    if not np.array_equal(key, key[shared]):
        rows = key.view(np.dtype((np.void, key.itemsize * key.shape[1]))).ravel()
        _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
        shared = first[inverse.ravel()]
    return shared.astype(np.int64)

