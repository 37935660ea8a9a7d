"""How the work of an integration is arranged, in one object (:class:`WorkPolicy`): what a
launch holds, how often the host re-packs, which pendulums share an excitation.  No fall step
depends on it; it changes the work, and some final angles in their last bits.

The package runs with :func:`current`; benchmarks and tests change a field for a block with
:func:`using`, which restores the previous policy on leaving it::

    with using(member_group=1):
        integrate(members, numerics)
"""

from __future__ import annotations

import contextlib
import dataclasses

__all__ = ["LAYOUTS", "WorkPolicy", "current", "using"]

#: The layouts an integration can run in (``_engine._lanes``, ``_engine._member``).
LAYOUTS = ("lanes", "member")


@dataclasses.dataclass(frozen=True)
class WorkPolicy:
    """How integrations arrange their work (see the module's docstring).

    Attributes
    ----------
    share_excitations : bool
        Integrate every pendulum that shares an excitation s(t) (the cells of a scan that
        differ only in amplitude, epsilon or length; a threshold search's amplitudes) from one
        computation of it: the lanes layout in rows under a lane, the member layout in rows of
        ``member_group`` a thread (``_members.excitations``).  Off, every pendulum has an
        excitation of its own.  Fall steps do not depend on it (f = A s either way).
    member_group : int
        Pendulums a thread of the member layout's recurrence steps through one computation of
        their shared excitation (a row; ``_member._run.member_rows``).  A row costs one s and G
        pendulum steps, so the excitation's work falls G-fold while the threads stay many (51
        amplitudes make 13 rows, not one thread).  Final angles move in their last bits with it
        (fast math sums the terms in another order), so a scan and a search fix it per grid.
    member_launches : int
        Launch rounds of the member layout per integration, at most: between two the host reads
        which members fell and re-packs the standing ones, so that a warp does not keep running
        for one standing member among 31 fallen ones.  More rounds re-pack more often but wait
        on the host more (each ends with a device-to-host copy of the fall steps); 16 keep the
        idle part of a warp below about 1/16 of the run for falls spread over the horizon.  On a
        device that ends loops early (llvmpipe) the rounds are shorter
        (``_member._run.member_stride``).
    coarse_amplitudes : int or None
        Amplitudes of a threshold search's coarse pass integrated together, per member, in one
        launch (None: all of them), from the top down; together they share the member's
        excitation.  A member's fate at one amplitude does not depend on what is integrated
        beside it.
    bisection_levels : int
        Bisection steps of a threshold search per launch: the midpoints of the next levels,
        whichever way each goes (2^levels - 1 amplitudes a member), integrated together; each
        step then tests the amplitude plain bisection would.
    layout : {"lanes", "member"} or None
        The layout of every integration that does not name its own (None: the arch's, lanes on
        the CPU and member on a GPU).  Fall steps do not depend on it.
    """

    share_excitations: bool = True
    member_group: int = 4
    member_launches: int = 16
    coarse_amplitudes: int | None = None
    bisection_levels: int = 2
    layout: str | None = None

    def __post_init__(self):
        if self.layout is not None and self.layout not in LAYOUTS:
            raise ValueError(f"layout={self.layout!r} must be 'lanes', 'member' or None (the arch's)")
        if not isinstance(self.share_excitations, bool):
            raise ValueError(f"share_excitations={self.share_excitations!r} must be True or False")
        for name in ("member_group", "member_launches", "bisection_levels"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}={value!r} must be an integer >= 1")
        c = self.coarse_amplitudes
        if c is not None and (isinstance(c, bool) or not isinstance(c, int) or c < 1):
            raise ValueError(f"coarse_amplitudes={c!r} must be an integer >= 1, or None for all of them")


_CURRENT = [WorkPolicy()]


def current() -> WorkPolicy:
    """The policy integrations run with now."""
    return _CURRENT[-1]


@contextlib.contextmanager
def using(**changes):
    """Run the block with the current policy's fields ``changes`` replaced (keywords of
    :class:`WorkPolicy`); the previous policy returns on leaving it."""
    _CURRENT.append(dataclasses.replace(current(), **changes))
    try:
        yield current()
    finally:
        _CURRENT.pop()
