"""The pendulums of one launch row of the member layout's recurrence, which share the
excitation s(t) of the row's first one (:func:`row_funcs`): their load, RK4 step (with the fall
test, or an exponent run's crossings and renormalisation) and store.

(No ``from __future__ import annotations`` here: Taichi reads the function annotations.)
"""

from ..._config import PENDULUM_COLUMNS
from .. import _runtime
from .._tifuncs import exponent_funcs, pendulum_funcs, step_funcs

__all__ = ["row_funcs"]


def row_funcs(spec, real):
    """The G = ``spec.group`` pendulums of a launch row, which share the excitation s(t) of the
    row's first one: ``load`` their A (f = A s), per-pendulum parameters (omega0^2, damping,
    ...: ``_tifuncs.pendulum_funcs``, those of ``spec.reads``) and state into register vectors,
    ``step`` them by one RK4 step from their f at its three half steps, ``store`` them.  A
    pendulum's ``fell`` is 0 while it stands, then the 1-based step of the launch at which it
    fell; -1 marks an empty place of the row (or a member that had fallen), never stepped."""
    ti = _runtime.taichi()
    G = spec.group
    exponents = spec.exponents
    rk4, has_fallen = step_funcs(spec.model == "linear", real, libm=spec.libm, reads=spec.reads)
    cross, rescale = exponent_funcs(real)
    Pendulum, read, pick = pendulum_funcs(real, spec.reads, G)

    @ti.func
    def load(row, rows: ti.template(), amp: ti.template(), pendulum: ti.template(), theta: ti.template(),
             dtheta: ti.template(), fallen: ti.template()):
        A = ti.Vector.zero(real, G)
        pend = Pendulum(0)
        th = ti.Vector.zero(real, G)
        p = ti.Vector.zero(real, G)
        fell = ti.Vector([-1] * G, dt=ti.i32)
        standing = 0
        for g in ti.static(range(G)):
            m = rows[row, g]
            if m >= 0:
                if fallen[m] == 0:
                    # A in f = A s: the member's amplitude, or 1 where the amplitudes are per term (in s)
                    if ti.static(not spec.amp_per_term):
                        A[g] = ti.cast(amp[m, 0], real)
                    else:
                        A[g] = ti.cast(1.0, real)
                    for c in ti.static(range(len(PENDULUM_COLUMNS))):
                        if ti.static(read[c]):
                            pend[PENDULUM_COLUMNS[c]][g] = ti.cast(pendulum[m, c], real)
                    th[g] = theta[m]
                    p[g] = dtheta[m]
                    fell[g] = 0
                    standing += 1
        return A, pend, th, p, fell, standing

    @ti.func
    def load_tracks(row, rows: ti.template(), tracks: ti.template()):
        # an exponent run's bits, crossings, first and latest crossing (steps) of each pendulum
        bits = ti.Vector.zero(ti.i32, G)
        count = ti.Vector.zero(ti.i32, G)
        first = ti.Vector.zero(ti.f64, G)  # float64: see _tifuncs.exponent_funcs
        last = ti.Vector.zero(ti.f64, G)
        if ti.static(exponents):
            for g in ti.static(range(G)):
                m = rows[row, g]
                if m >= 0:
                    bits[g] = ti.cast(tracks[m, 0], ti.i32)
                    count[g] = ti.cast(tracks[m, 1], ti.i32)
                    first[g] = tracks[m, 2]
                    last[g] = tracks[m, 3]
        return bits, count, first, last

    @ti.func
    def step(pend, th, p, fell, f0, f1, f2, dtr, j, k0, bits: ti.template(), count: ti.template(),
             first: ti.template(), last: ti.template()):
        # step j (1-based) of the launch for every standing pendulum; f0, f1, f2: each one's
        # f = A s at the step's half steps; an exponent run (from step k0 of the launch's
        # first) counts theta's crossings instead of testing for falls
        standing = 0
        if ti.static(exponents):
            for g in ti.static(range(G)):
                if fell[g] == 0:
                    th_new, p_new = rk4(th[g], p[g], pick(pend, g), f0[g], f1[g], f2[g], dtr)
                    c = count[g]
                    fi = first[g]
                    la = last[g]
                    cross(th[g], th_new, k0 + j - 1, c, fi, la)
                    bi = bits[g]
                    rescale(th_new, p_new, bi)
                    count[g] = c
                    first[g] = fi
                    last[g] = la
                    bits[g] = bi
                    th[g] = th_new
                    p[g] = p_new
                    standing += 1
        elif ti.static(G == 1):  # a row of one runs only while it stands: no test before the step
            th_new, p_new = rk4(th[0], p[0], pick(pend, 0), f0[0], f1[0], f2[0], dtr)
            th[0] = th_new
            p[0] = p_new
            if has_fallen(th_new):
                fell[0] = j
            else:
                standing = 1
        else:
            for g in ti.static(range(G)):
                if fell[g] == 0:
                    th_new, p_new = rk4(th[g], p[g], pick(pend, g), f0[g], f1[g], f2[g], dtr)
                    th[g] = th_new
                    p[g] = p_new
                    if has_fallen(th_new):
                        fell[g] = j
                    else:
                        standing += 1
        return th, p, fell, standing

    @ti.func
    def store(row, rows: ti.template(), th, p, fell, theta: ti.template(), dtheta: ti.template(),
              fallen: ti.template(), k_start, bits, count, first, last, tracks: ti.template()):
        # each pendulum's final (or fall) state; its 1-based fall step if it fell; an exponent
        # run's tracks
        for g in ti.static(range(G)):
            if fell[g] >= 0:
                m = rows[row, g]
                theta[m] = th[g]
                dtheta[m] = p[g]
                if fell[g] > 0:
                    fallen[m] = k_start + fell[g]
                if ti.static(exponents):
                    tracks[m, 0] = ti.cast(bits[g], ti.f64)
                    tracks[m, 1] = ti.cast(count[g], ti.f64)
                    tracks[m, 2] = first[g]
                    tracks[m, 3] = last[g]

    return load, load_tracks, step, store
