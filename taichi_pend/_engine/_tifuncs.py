"""Taichi functions every layout's kernels share: the real type, the RK4 step and its
propagator, and the fall test.  Built per configuration inside the kernel builders
(``_lanes._kernels``, ``_member._kernels``), never at import; the lanes layout's lane-vector
pieces are in ``_lanes._funcs``.

(No ``from __future__ import annotations`` here: Taichi reads the function annotations.)
"""

import math

import numpy as np

from .._config import PENDULUM_AXES, PENDULUM_COLUMNS
from . import _runtime
from ._sin import restoring_func

__all__ = ["HALF_PI", "GRID_THREADS", "RESCALE_BITS", "real_type", "numpy_real", "arith_type", "fall_threshold",
           "propagator", "pendulum_funcs", "step_funcs", "exponent_funcs"]

HALF_PI = math.pi / 2
#: Threads of a Vulkan launch of a parallel loop with a run-time bound (Taichi's SPIR-V code
#: generator, kMaxNumThreadsGridStrideLoop): each thread takes every GRID_THREADS-th iteration.
GRID_THREADS = 1 << 17
#: The largest float32 below pi/2: for a float32 theta, |theta| > this exactly when |theta| > pi/2
#: in float64 (float32(pi/2) lies above pi/2), so the fall pre-test can stay in float32.
_HALF_PI_BELOW_F32 = float(np.nextafter(np.float32(HALF_PI), np.float32(0.0)))


def real_type(precision: str):
    """The Taichi real type of ``precision`` ("float64" or "float32")."""
    ti = _runtime.taichi()
    return ti.f64 if precision == "float64" else ti.f32


def numpy_real(precision: str) -> type:
    """The NumPy type of ``precision``, for the host arrays the kernels read and write."""
    return np.float64 if precision == "float64" else np.float32


def arith_type(real, x=None):
    """``(type, fall bound)`` for ``ti.static`` in a Taichi function: the real type its
    arithmetic is done in (``real``, or when None the type of the argument ``x``, a scalar or
    lane vector) and :func:`fall_threshold` of it.

    A Python float literal in Taichi code is a constant of the runtime's ``default_fp``, float64
    here (see ``_runtime``), and a float32 value times it is float64: float32 kernels that write
    ``0.5 * x`` compute in float64 and round at every assignment (slow on GPUs with weak
    float64).  The functions below therefore write every literal as ``ti.cast(c, type)``; for
    float64 that is the very same constant, so float64 results are unchanged bit for bit.
    """
    ti = _runtime.taichi()
    rt = real if real is not None else x.element_type()
    rt = ti.f32 if rt == ti.f32 else ti.f64
    return rt, fall_threshold(rt)


def fall_threshold(real) -> float:
    """The fall test's bound on |theta| in the real type ``real``.

    A member falls at the first step after which cos(theta) < 0.  theta moves continuously and
    by far less than pi a step (the first step by at most pi/4, ``_config.MAX_THETA_STEP``; the
    resolution checks keep dt small against the motion), from |theta0| < pi/2, so that first
    step lands in (pi/2, 3pi/2), where cos(theta) < 0 is exactly |theta| > pi/2.  That test is
    made without a cosine, in the real type: float64's pi/2 (fl(pi/2) lies below pi/2, with no
    float64 between them, so |theta| > fl(pi/2) is |theta| > pi/2), and in float32 the largest
    float32 below pi/2 (float32(pi/2) lies above pi/2), for which the same holds.  It decides as
    the sign of libm's cos(theta) does, for every theta of either type in [0, 3pi/2)
    (``tests/engine/test_archs.py``).  No cosine: Vulkan has no 64-bit one and its 32-bit one is
    accurate to 2^-11 only."""
    ti = _runtime.taichi()
    return _HALF_PI_BELOW_F32 if real == ti.f32 else HALF_PI


def propagator(real=None):
    """``propagator(omega0_sq, f0, f1, f2, dt)``: the linear model's RK4 step as a 2x2 matrix, in the
    real type ``real`` (None: the type of ``dt``; see :func:`arith_type`)."""
    ti = _runtime.taichi()

    @ti.func
    def propagator(omega0_sq, f0, f1, f2, dt):
        # For g(theta) = theta the RK4 step is exactly y_{n+1} = P y_n with a 2x2 matrix P
        # built from a_j = omega0^2 - f_j alone (expand the four stages; see _reference).
        # (benchmarks/numba_peers.py keeps a Numba copy on purpose: the same algorithm as peer.)
        rt, _ = ti.static(arith_type(real, dt))
        one = ti.cast(1.0, rt)
        two = ti.cast(2.0, rt)
        quarter = ti.cast(0.25, rt)
        six = ti.cast(6.0, rt)
        a0 = omega0_sq - f0
        a1 = omega0_sq - f1
        a2 = omega0_sq - f2
        d2 = dt * dt
        q = d2 / six
        p11 = one + q * (a0 + two * a1 + quarter * d2 * a0 * a1)
        p12 = dt * (one + q * a1)
        p21 = dt / six * (a0 + ti.cast(4.0, rt) * a1 + a2 + ti.cast(0.5, rt) * d2 * a1 * (a0 + a2))
        p22 = one + q * (two * a1 + a2 + quarter * d2 * a1 * a2)
        return p11, p12, p21, p22

    return propagator


def pendulum_funcs(real, reads=(), width=None):
    """The per-pendulum parameters as a Taichi struct with a field per column of
    ``PENDULUM_COLUMNS`` (``pend.omega0_sq``, ``pend.damping``, ...; real scalars, or vectors of
    ``width`` pendulums), for the layouts' loads and the RK4 step:

    ``(Pendulum, read, pick)``: the struct type (``Pendulum(0)``: every field 0); ``read``, per
    column in table order, whether a kernel that ``reads`` those ``PENDULUM_AXES`` loads it
    (omega0_sq always; one not read stays 0, and the step leaves its term out); ``pick(pend,
    g)``: pendulum g of a struct of vectors, as a struct of scalars (``g`` a compile-time int).
    """
    ti = _runtime.taichi()
    Scalar = ti.types.struct(**{name: real for name in PENDULUM_COLUMNS})
    Pendulum = Scalar if width is None else ti.types.struct(
        **{name: ti.types.vector(width, real) for name in PENDULUM_COLUMNS})
    read = tuple(name not in PENDULUM_AXES or name in reads for name in PENDULUM_COLUMNS)

    @ti.func
    def pick(pend, g: ti.template()):
        out = Scalar(0)
        for c in ti.static(range(len(PENDULUM_COLUMNS))):
            out[PENDULUM_COLUMNS[c]] = pend[PENDULUM_COLUMNS[c]][g]
        return out

    return Pendulum, read, pick


def step_funcs(linear: bool, real=None, *, libm: bool = True, reads=()):
    """The RK4 step and the survival test as Taichi functions (scalars or lane vectors), their
    arithmetic in the real type ``real`` (None: the type of the arguments, ``dt`` of the step
    and ``th`` of the test; see :func:`arith_type`); ``libm`` as in ``_sin.restoring_func``.

    ``rk4(th, p, pend, f0, f1, f2, dt)`` steps theta'' = (omega0^2 - f(t)) g(theta) plus the
    terms of the per-pendulum parameters of ``reads`` (a :func:`pendulum_funcs` struct
    ``pend``): -gamma theta' for ``damping``.  A parameter not in ``reads`` is not read, and
    the step is the one without it, operation for operation; with none, the linear model's
    step is its propagator."""
    ti = _runtime.taichi()
    prop = propagator(real)

    restoring = restoring_func(linear, real, libm=libm)
    term = {name: name in reads for name in PENDULUM_AXES}  # whether the step has the parameter's term
    propagated = linear and not reads

    @ti.func
    def accel(pend, f, th, pt):
        # theta'' at a stage of (theta, theta') = (th, pt), f the stage's excitation
        a = (pend.omega0_sq - f) * restoring(th)
        if ti.static(term["damping"]):
            a = a - pend.damping * pt
        return a

    @ti.func
    def rk4(th, p, pend, f0, f1, f2, dt):
        # classic RK4 for theta' = p, p' = accel(f(t), theta, p); f at t, t+dt/2, t+dt
        th_new = th
        p_new = p
        if ti.static(propagated):
            # P (see propagator) does not depend on the state, so the loop-carried chain is
            # one mul + one FMA instead of the ~8 dependent operations of the stage form.
            p11, p12, p21, p22 = prop(pend.omega0_sq, f0, f1, f2, dt)
            th_new = p11 * th + p12 * p
            p_new = p21 * th + p22 * p
        else:
            # the same stages, in the same order, as the float64 NumPy step of _reference (kept
            # twice on purpose: one is the Taichi kernel, the other the reference it is tested on);
            # each stage's k_t is theta' at its point
            rt, _ = ti.static(arith_type(real, dt))
            two = ti.cast(2.0, rt)
            hh = dt * ti.cast(0.5, rt)
            k1t = p
            k1p = accel(pend, f0, th, k1t)
            k2t = p + hh * k1p
            k2p = accel(pend, f1, th + hh * k1t, k2t)
            k3t = p + hh * k2p
            k3p = accel(pend, f1, th + hh * k2t, k3t)
            k4t = p + dt * k3p
            k4p = accel(pend, f2, th + dt * k3t, k4t)
            sixth = dt / ti.cast(6.0, rt)
            th_new = th + sixth * (k1t + two * k2t + two * k3t + k4t)
            p_new = p + sixth * (k1p + two * k2p + two * k3p + k4p)
        return th_new, p_new

    @ti.func
    def has_fallen(th) -> ti.i32:
        # cos(theta) < 0 at the first step past pi/2: |theta| > pi/2 (see fall_threshold)
        rt, bound = ti.static(arith_type(real, th))
        out = 0
        if ti.abs(th) > ti.cast(bound, rt):
            out = 1
        return out

    return rk4, has_fallen


#: The exponent runs' renormalisation: a state (theta, theta') whose larger component passes
#: 2^RESCALE_BITS is multiplied by 2^-RESCALE_BITS (and one below 2^-RESCALE_BITS, not zero, by
#: 2^RESCALE_BITS), and the bits are counted.  A power of two times a float is exact (far from
#: float32's 2^-126 and 2^128), and the linear RK4 step is homogeneous, so a renormalised run
#: gives the bits of the run without it times 2^bits, wherever and however often it is done.
RESCALE_BITS = 40


def exponent_funcs(real=None):
    """Taichi functions of the exponent runs (scalars or lane vectors, arithmetic in the real
    type ``real``, None: the arguments'):

    ``cross(th, th_new, step, count, first, last)``: where theta changes sign in the step from
    ``step`` to ``step`` + 1 (theta' is then nonzero, so the crossing is transversal), count it
    and date it by linear interpolation, ``step + th / (th - th_new)`` in steps, in float64
    (``first`` and ``last``, the first and the latest crossing, are float64 scalars or vectors:
    a float32 date would lose the fraction of a step beyond 2^24 steps).

    ``rescale(th, p, bits)``: the renormalisation of :data:`RESCALE_BITS`, the exponent of 2
    taken out of the state added to ``bits``.
    """
    ti = _runtime.taichi()

    @ti.func
    def cross(th, th_new, step, count: ti.template(), first: ti.template(), last: ti.template()):
        rt, _ = ti.static(arith_type(real, th))
        zero = ti.cast(0.0, rt)
        crossed = (th < zero) != (th_new < zero)
        when = ti.cast(step, ti.f64) + ti.cast(th / (th - th_new), ti.f64)  # read where crossed (else 0/0)
        first = ti.select(crossed & (count == 0), when, first)
        last = ti.select(crossed, when, last)
        count += ti.select(crossed, 1, 0)

    @ti.func
    def rescale(th: ti.template(), p: ti.template(), bits: ti.template()):
        rt, _ = ti.static(arith_type(real, th))
        high = ti.cast(2.0 ** RESCALE_BITS, rt)
        low = ti.cast(2.0 ** -RESCALE_BITS, rt)
        size = ti.max(ti.abs(th), ti.abs(p))
        up = size > high
        down = (size < low) & (size > ti.cast(0.0, rt))
        factor = ti.select(up, low, ti.select(down, high, ti.cast(1.0, rt)))
        th = th * factor
        p = p * factor
        bits += ti.select(up, RESCALE_BITS, ti.select(down, -RESCALE_BITS, 0))

    return cross, rescale
