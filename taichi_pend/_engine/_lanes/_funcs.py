"""The lanes kernels' Taichi functions on lane vectors: the terms' recurrence summed in the
workspace (:func:`term_sums`), and a row of pendulums' load, fall check, step and store
(:func:`lane_funcs`), and an exponent run's tracks of a row (:func:`track_funcs`).  Built per
configuration inside the kernel builders, never at import.

(No ``from __future__ import annotations`` here: Taichi reads the function annotations.)
"""

from ..._config import PENDULUM_COLUMNS
from .. import _runtime
from .._tifuncs import fall_threshold, pendulum_funcs

__all__ = ["term_sums", "lane_funcs", "track_funcs"]


def term_sums(ws, real):
    """``two_sums(b, n)``: every term of batch b of ``ws`` two recurrence steps on, and the sums
    of the terms at both (lane vectors of the real type ``real``)."""
    ti = _runtime.taichi()
    U, V, C = ws.u, ws.v, ws.c2
    vec = ti.types.vector(ws.lanes, real)

    @ti.func
    def term(b, i, s1: ti.template(), s2: ti.template()):
        # term i of every lane of batch b through two recurrence steps (half steps, or coarse
        # points), added to the partial sums; U holds the latest value, V the one before
        u = U[b, i]
        v = V[b, i]
        c = C[b, i]
        v = c * u - v  # step k+1
        u = c * v - u  # step k+2
        s1 += v
        s2 += u
        U[b, i] = u
        V[b, i] = v

    @ti.func
    def two_sums(b, n):
        # every term of batch b two recurrence steps on; the sums of the terms at both.  Two terms per
        # iteration with their own accumulators: four independent add chains, so consecutive
        # terms do not wait on each other (four terms per iteration: see the performance page).
        a1 = vec(0.0)
        a2 = vec(0.0)
        b1 = vec(0.0)
        b2 = vec(0.0)
        c1 = vec(0.0)
        c2 = vec(0.0)
        for block in range(n // 2):
            i = 2 * block
            term(b, i, a1, a2)
            term(b, i + 1, b1, b2)
        for i in range(2 * (n // 2), n):
            term(b, i, c1, c2)
        return (a1 + b1) + c1, (a2 + b2) + c2

    return two_sums


def lane_funcs(lanes: int, real, reads=()):
    """Taichi functions on the ``lanes`` lanes of one row of pendulums, shared by the lanes
    kernels: ``load`` (the per-pendulum parameters a kernel of ``reads`` reads, see
    ``_tifuncs.pendulum_funcs``), ``advance`` (keep the new state of the standing lanes, then
    test for falls) and ``store``."""
    ti = _runtime.taichi()
    L = lanes
    vec = ti.types.vector(L, real)
    half_pi = fall_threshold(real)
    Pendulum, read, _ = pendulum_funcs(real, reads, L)

    @ti.func
    def load(r, amplitude: ti.template(), pendulum: ti.template(), theta: ti.template(), dtheta: ti.template(),
             state: ti.template()):
        # the lanes of pendulum row r: the amplitude A, the per-pendulum parameters (omega0^2,
        # damping, ...: the columns of ``pendulum``), theta, theta', and 1 where a pendulum stands
        A = vec(0.0)
        pend = Pendulum(0)
        th = vec(0.0)
        p = vec(0.0)
        alive = ti.Vector.zero(ti.i32, L)
        for lane in ti.static(range(L)):
            A[lane] = ti.cast(amplitude[r, lane], real)
            for c in ti.static(range(len(PENDULUM_COLUMNS))):
                if ti.static(read[c]):
                    pend[PENDULUM_COLUMNS[c]][lane] = ti.cast(pendulum[r, lane, c], real)
            th[lane] = theta[r, lane]
            p[lane] = dtheta[r, lane]
            alive[lane] = 1 if state[r, lane] == 0 else 0
        return A, pend, th, p, alive

    @ti.func
    def check_falls(th, alive: ti.template(), fell_at: ti.template(), n_alive: ti.template(), step):
        # standing lanes past pi/2 (cos(theta) < 0: see fall_threshold) fall at ``step``;
        # n_alive counts those still standing
        bound = ti.cast(half_pi, real)
        if ((ti.abs(th) > bound) & (alive != 0)).any():
            for lane in ti.static(range(L)):
                if alive[lane] != 0 and ti.abs(th[lane]) > bound:
                    alive[lane] = 0
                    fell_at[lane] = step
                    n_alive -= 1

    @ti.func
    def advance(th: ti.template(), p: ti.template(), th_new, p_new, alive: ti.template(),
                fell_at: ti.template(), n_alive: ti.template(), step):
        # the standing lanes take the new state (a fallen lane keeps the state of its fall),
        # then those that fell at ``step`` are marked
        th = ti.select(alive != 0, th_new, th)
        p = ti.select(alive != 0, p_new, p)
        check_falls(th, alive, fell_at, n_alive, step)

    @ti.func
    def store(r, th, p, fell_at, theta: ti.template(), dtheta: ti.template(), state: ti.template()):
        for lane in ti.static(range(L)):
            theta[r, lane] = th[lane]
            dtheta[r, lane] = p[lane]
            if fell_at[lane] > 0:
                state[r, lane] = fell_at[lane]

    return load, advance, store



def track_funcs(lanes: int):
    """``load_tracks`` and ``store_tracks``: an exponent run's bits, crossings, first and latest
    crossing (steps) of the ``lanes`` lanes of one row of pendulums (``tracks``: (R, L, 4) float64)."""
    ti = _runtime.taichi()
    L = lanes
    dvec = ti.types.vector(L, ti.f64)
    ivec = ti.types.vector(L, ti.i32)

    @ti.func
    def load_tracks(r, tracks: ti.template()):
        bits = ivec(0)
        count = ivec(0)
        first = dvec(0.0)
        last = dvec(0.0)
        for lane in ti.static(range(L)):
            bits[lane] = ti.cast(tracks[r, lane, 0], ti.i32)
            count[lane] = ti.cast(tracks[r, lane, 1], ti.i32)
            first[lane] = tracks[r, lane, 2]
            last[lane] = tracks[r, lane, 3]
        return bits, count, first, last

    @ti.func
    def store_tracks(r, bits, count, first, last, tracks: ti.template()):
        for lane in ti.static(range(L)):
            tracks[r, lane, 0] = ti.cast(bits[lane], ti.f64)
            tracks[r, lane, 1] = ti.cast(count[lane], ti.f64)
            tracks[r, lane, 2] = first[lane]
            tracks[r, lane, 3] = last[lane]

    return load_tracks, store_tracks
