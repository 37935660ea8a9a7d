"""How a scan is run (:class:`RunOptions`), and how a threshold search searches each
member's critical amplitude (:class:`Search`)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .._validation import check_positive_int, shown
from ._keywords import keywords_checked, toml_key

__all__ = ["CRITERIA", "MIN_RTOL", "PROGRESS", "RunOptions", "Search", "parse_shard"]

PROGRESS = (True, False, None, "bar", "log", "off")
#: Smallest ``Search.rtol``: a few hundred float64 ulps, where bisection still narrows a bracket.
MIN_RTOL = 1e-12
#: What "stands at A" means to a threshold search (:class:`Search`, ``criterion``).
CRITERIA = ("horizon", "exponent", "rotation", "decay")


@keywords_checked
@dataclasses.dataclass(frozen=True, kw_only=True)
class RunOptions:
    """How a scan is run.  None of these changes a result, except ``keep_tau`` (what it holds).

    Parameters
    ----------
    keep_tau : bool
        Also return every member's survival time as ``tau`` (dims ... x run).
    max_memory : int, optional
        Byte budget for the members in flight in one process (default: a quarter of the
        available RAM, and on a GPU at most half its memory: CUDA's free memory, Vulkan's largest
        device-local heap).
    allow_chunking : bool
        Split the cells into chunks that fit ``max_memory``.  Results are identical either way;
        with False, a scan over budget raises ValueError.
    chunk_members : int, optional
        Upper bound on the members of one chunk (whole cells, at least one).  Default: on the
        CPU what the engine's workspace holds in one launch (about 16,000 members of N <= 128),
        2**20 on a GPU; fewer where ``max_memory`` demands.
    progress : bool, "bar", "log" or None
        A tqdm bar of members done, rate and ETA (True or "bar"), a plain log line on stderr
        every 30 s ("log"), nothing (False); None: a bar on a terminal, else nothing.
    checkpoint : str or path, optional
        Directory where every finished chunk is written atomically.  Calling ``scan`` again
        with the same arguments and directory (after a crash, Ctrl-C or a kill) does only the
        unfinished cells; the result is bit-identical to an uninterrupted run.
    shard : "i/n" or (i, n), optional
        Compute only shard i of n (cells with flat index c % n == i); join the shards with
        :func:`taichi_pend.merge_shards`.
    executor : concurrent.futures.Executor, optional
        Run the chunks on it (a spawn-based ``ProcessPoolExecutor``, Dask's
        ``Client.get_executor()``, an MPI pool).  Results equal the in-process ones bit for bit.
    """

    keep_tau: bool = dataclasses.field(default=False, metadata=toml_key("bool"))
    max_memory: int | None = dataclasses.field(default=None, metadata=toml_key("bytes"))
    allow_chunking: bool = dataclasses.field(default=True, metadata=toml_key("bool"))
    chunk_members: int | None = dataclasses.field(default=None, metadata=toml_key("int"))
    progress: Any = dataclasses.field(default=None,
                                      metadata=toml_key(None, flag="shown by default; --quiet turns it off"))
    checkpoint: Any = dataclasses.field(default=None, metadata=toml_key(None, flag="--checkpoint DIR"))
    shard: Any = dataclasses.field(default=None, metadata=toml_key(None, flag="--shard i/n"))
    executor: Any = dataclasses.field(default=None, metadata=toml_key(None, flag="--workers K"))

    def __post_init__(self):
        if not isinstance(self.keep_tau, bool):
            raise ValueError(f"keep_tau={shown(self.keep_tau)} must be True or False")
        if not isinstance(self.allow_chunking, bool):
            raise ValueError(f"allow_chunking={shown(self.allow_chunking)} must be True or False")
        for name in ("max_memory", "chunk_members"):
            if getattr(self, name) is not None:
                check_positive_int(name, getattr(self, name))
        if not any(self.progress is p for p in PROGRESS) and not (isinstance(self.progress, str)
                                                                    and self.progress in PROGRESS):
            raise ValueError(f"progress={shown(self.progress)}: use True, False, None, 'bar' or 'log'")
        if self.shard is not None:
            object.__setattr__(self, "shard", parse_shard(self.shard))
        if self.executor is not None and not callable(getattr(self.executor, "submit", None)):
            raise ValueError(f"executor={shown(self.executor)} has no submit(); pass a concurrent.futures.Executor")


def parse_shard(spec) -> tuple[int, int]:
    """``"i/n"`` or ``(i, n)`` -> (i, n) with 0 <= i < n."""
    if isinstance(spec, str):
        parts = spec.split("/")
        try:
            i, n = (int(p) for p in parts)
        except ValueError:
            raise ValueError(f"shard={shown(spec)}: write it as i/n, e.g. 0/4 (shards are numbered from 0)") from None
    else:
        try:
            i, n = spec
            i, n = int(i), int(n)
        except (TypeError, ValueError):
            raise ValueError(f"shard={shown(spec)}: give 'i/n' or a pair (i, n)") from None
    if n < 1 or not 0 <= i < n:
        raise ValueError(f"shard={i}/{n}: need n >= 1 and 0 <= i < n (shards are numbered 0..n-1)")
    return i, n


@keywords_checked
@dataclasses.dataclass(frozen=True, kw_only=True)
class Search:
    """How :func:`taichi_pend.thresholds` searches each member's critical amplitude (also the keys
    ``bracket``, ``rtol`` and ``coarse`` of a ``taichi-pend thresholds`` TOML file, and attributes
    of its result).

    Parameters
    ----------
    bracket : (float, float)
        Smallest and largest A / A_c searched, 0 <= low < high (dimensionless; default (0, 3)).
    rtol : float
        Relative width to which each threshold is bisected, 1e-12 <= rtol < 0.1 (default 1e-3).
    coarse : int
        Intervals of the coarse pass, >= 2 (default 16): fall windows narrower than
        (high - low) / coarse above a member's threshold are not seen.
    criterion : {"horizon", "exponent", "rotation", "decay"}
        What "stands at A" means.  "horizon" (default, the paper's): cos(theta) >= 0 up to
        tau_max.  Without a horizon, from an exponent run of n_steps dt of the linearised
        equation (:func:`taichi_pend.lyapunov`; the same for either model, and theta0 only sets
        the start's direction): "exponent", the member's finite-run Lyapunov exponent lies below
        its tolerance; "rotation", its slow part oscillates (theta crosses zero twice or more);
        "decay", with friction only (damping > 0), its state shrinks over the run's second half
        (the late exponent is negative: no tolerance).

    Raises
    ------
    ValueError
        Naming the field, the value and the valid range.
    """

    bracket: tuple = dataclasses.field(default=(0.0, 3.0), metadata=toml_key("pair"))
    rtol: float = dataclasses.field(default=1e-3, metadata=toml_key("number"))
    coarse: int = dataclasses.field(default=16, metadata=toml_key("int"))
    criterion: str = dataclasses.field(default="horizon", metadata=toml_key("str"))

    def __post_init__(self):
        bracket = self.bracket
        try:
            low, high = (float(b) for b in bracket)
        except (TypeError, ValueError):
            low = high = math.nan
        if not (np.isfinite(low) and np.isfinite(high) and 0.0 <= low < high):
            raise ValueError(f"bracket={shown(bracket)}: give (low, high) with 0 <= low < high, in units of A_c")
        object.__setattr__(self, "bracket", (low, high))
        if isinstance(self.rtol, bool) or not isinstance(self.rtol, (int, float, np.floating)) \
                or not MIN_RTOL <= self.rtol < 0.1:
            raise ValueError(f"rtol={shown(self.rtol)} must lie in [{MIN_RTOL:g}, 0.1) (a bisection cannot narrow a "
                             "bracket below float64's rounding); e.g. 1e-3")
        object.__setattr__(self, "rtol", float(self.rtol))
        coarse = self.coarse
        if isinstance(coarse, bool) or not isinstance(coarse, (int, np.integer)) or not 2 <= coarse <= 10_000:
            raise ValueError(f"coarse={shown(coarse)} must be an integer in [2, 10000] (intervals of the coarse pass)")
        object.__setattr__(self, "coarse", int(coarse))
        if not isinstance(self.criterion, str) or self.criterion not in CRITERIA:
            raise ValueError(f"criterion={shown(self.criterion)}: use one of {', '.join(map(repr, CRITERIA))}")

