"""The package's own sines as Taichi functions: the restoring term g(theta) of the equation of
motion (theta for the paper's linearised Eq. (General), sin(theta) for the nonlinear model), and
the float64 sine of the excitation's phases off the CPU (:func:`phase_sine`).

The nonlinear model's sine is a branch-free polynomial, not libm's ``sin``: a libm call is a
scalar call per lane (64 calls per RK4 step of a 16-lane batch, in the kernels' LLVM IR), which
no vectoriser can pack.  The polynomial is additions, multiplications, one ``floor`` and
integer bit operations, which LLVM's SLP vectoriser packs across the lanes of a batch
(``_lanes._kernels``); one branch per lane vector, never taken in an RK4 stage, hands a lane
vector beyond the polynomial's range to libm (BENCHMARKS.md, "The nonlinear model's sine").

Accuracy, with k = round(theta / pi) (``restoring_func`` has the formula; tested in
``tests/engine/test_sin.py`` with hypothesis against long-double ``numpy.sin`` and ``math.sin``):

* float64, |theta| <= 2^20 rad:  |g - sin theta| <= 2 ulp(sin theta) + 3e-26 |k|
  (1.9 ulp the largest seen; the second term, the rounding of pi's low part k B, matters only
  within ~1e-10 of a nonzero multiple of pi, where sin theta itself is that small);
* float32, |theta| <= 4096 rad:  |g - sin theta| <= 2 ulp(sin theta) + 1e-10 |k|.

Beyond these ranges g is libm's sine (``ti.sin``) for the whole lane vector (or scalar) on the
CPU, and off the CPU (``libm=False``) :func:`phase_sine`'s reduction in float64.  The RK4 stages
stay far inside the ranges (see ``restoring_func``).

The excitation's sines a_i sin(omega_i t + phi_i) are float64: phases reach MAX_OMEGA_DT
MAX_STEPS ~ 2^27.7 rad.  On the CPU they are libm's; off the CPU (Vulkan's SPIR-V has no 64-bit
sine, and CUDA runs the same code so that what the Vulkan tests check is what a CUDA user runs)
:func:`phase_sine`, with

* |x| <= PHASE_RANGE = 2^28 rad:  |s - sin x| <= 2 ulp(sin x) + 2^-75

(a reduction by the nearest multiple of pi in three parts, exact for |k| < 2^27, and the float64
polynomial above; tested in ``tests/engine/test_sin.py`` on every arch the tests have).

(No ``from __future__ import annotations`` here: Taichi reads the function annotations.)
"""

from . import _runtime

__all__ = ["restoring_func", "phase_sine", "SIN_COEFFICIENTS", "PI_PARTS", "PHASE_PI_PARTS", "PHASE_RANGE",
           "INV_PI"]

#: q(y) = sum_k c_k y^k of sin(r) ~ r (1 + y q(y)), y = r^2, |r| <= pi/2: the minimax
#: coefficients of the relative error (``tools/sin_coefficients.py --degree 7`` and ``3``).
#: float64: degree 17 in r, largest relative error 8.3e-19 in exact arithmetic;
#: float32: degree 9, 6.1e-9.
SIN_COEFFICIENTS = {
    "float64": (
        -0.16666666666666666,
        0.008333333333333203,
        -0.00019841269841205965,
        2.7557319209866954e-06,
        -2.505210671205292e-08,
        1.605893006861422e-10,
        -7.642712224989672e-13,
        2.7180250523065897e-15,
    ),
    "float32": (
        -0.16666659550369348,
        0.008333066244451744,
        -0.00019809602774155296,
        2.605780338990567e-06,
    ),
}
#: pi = A + B (Cody and Waite): A with 32 (float64) or 12 (float32) significant bits, so that
#: k A is exact for |k| < 2^21 (float64) or 2^12 (float32), B = pi - A rounded (error 7e-27,
#: float32 5e-12)
PI_PARTS = {
    "float64": (3.1415926534682512, 1.2154201013012384e-10),
    "float32": (3.140625, 0.0009676535846665502),
}
INV_PI = 0.3183098861837907
#: pi = C1 + C2 + C3 for phase_sine: C1 and C2 with 25 and 24 significant bits (pi and the rest
#: rounded towards zero), so that k C1 and k C2 are exact for |k| < 2^27 (|x| < 2^28 rad); C3
#: the rest rounded (C1 + C2 + C3 - pi = 3e-33)
PHASE_PI_PARTS = (3.1415926218032837, 3.1786509424591713e-08, 1.2246467991473532e-16)
#: |x| up to which phase_sine's bound holds: above every phase omega t + phi a kernel forms
#: (MAX_OMEGA_DT (MAX_STEPS + the interpolation's look-back) + pi < 2.2e8 rad; see _config)
PHASE_RANGE = 2.0**28
#: low mantissa bits of k in phase_sine that are zero for an integer |k| < 2^27 (the low 25 of
#: its at least 26 zero bits)
_PHASE_ZERO_BITS = (1 << 25) - 1
#: Below this |theta| the nearest multiple of pi is k = 0 in either precision (theta / pi + 1/2
#: < 0.98), so the reduction leaves theta unchanged and is skipped when every lane is below it.
NO_REDUCTION = 1.5


#: (low-bit mask of k's copy, 1.5 2^(mantissa bits), shift of the last mantissa bit to the sign
#: bit) per precision (see ``restoring_func``)
_BITS = {
    "float64": (-(1 << 32), 1.5 * 2.0**52, 63),
    "float32": (-(1 << 8), 1.5 * 2.0**23, 31),
}


#: |theta| up to which the polynomial's bound holds (float64, float32); libm's sine beyond
_RANGE = (2.0**20, 4096.0)


def _range_of(ti, real, th):
    """The real type (as in ``_constants``) and the |theta| up to which the bound holds."""
    rt = _constants(ti, real, th)[0]
    return rt, _RANGE[1 if rt == ti.f32 else 0]


def _constants(ti, real, th):
    """The real type (``real``, or when None that of the argument ``th``), the integer type of
    its width, and the polynomial coefficients, parts of pi and bit constants for it."""
    dtype = real if real is not None else th.element_type()
    key = "float32" if dtype == ti.f32 else "float64"
    rt, it = (ti.f32, ti.i32) if key == "float32" else (ti.f64, ti.i64)
    return rt, it, SIN_COEFFICIENTS[key], PI_PARTS[key], _BITS[key]


def _sin_core(ti, real):
    """``sin_core(r)``: the polynomial on the reduced argument r, |r| <= pi/2, in the real type
    ``real`` (None: that of the argument)."""

    @ti.func
    def sin_core(r):
        rt, it, cs, parts, masks = ti.static(_constants(ti, real, r))
        y = r * r
        top = ti.static(len(cs) - 1)
        q = ti.cast(cs[top], rt) * y + ti.cast(cs[top - 1], rt)  # Horner
        for j in ti.static(range(top - 2, -1, -1)):
            q = q * y + ti.cast(cs[j], rt)
        return r + (r * y) * q

    return sin_core


def _flip_by_parity(ti):
    """``flip(s, k)``: (-1)^k s for an integer-valued float64 k, |k| < 2^51, without a branch:
    the last mantissa bit of k + 1.5 2^52 is the parity of k; moved to the sign bit it flips s."""

    @ti.func
    def flip(s, k):
        parity = ti.bit_cast(k + ti.cast(1.5 * 2.0**52, ti.f64), ti.i64) << 63
        return ti.bit_cast(ti.bit_cast(s, ti.i64) ^ parity, ti.f64)

    return flip


def phase_sine(libm: bool = True):
    """``sine(x)``: sin x of a float64 phase x = omega t + phi, scalar.

    ``libm``: libm's sine (``ti.sin``), the CPU's.  Otherwise the package's own, for every arch
    off the CPU (Vulkan's SPIR-V has no 64-bit sine; CUDA runs the same code)::

        sin x = (-1)^k sin(r),  k = floor(x / pi + 1/2),  r = ((x - k C1) - k C2) - k C3,

    with pi = C1 + C2 + C3 (``PHASE_PI_PARTS``; k C1 and k C2 exact for |k| < 2^27) and sin(r)
    the float64 polynomial of ``SIN_COEFFICIENTS``.  Bound for |x| <= ``PHASE_RANGE`` (2^28 rad,
    above every phase a kernel forms): |sine(x) - sin x| <= 2 ulp(sin x) + 2^-75.  Beyond it the
    reduction loses bits; no kernel goes there.
    """
    ti = _runtime.taichi()
    if libm:
        @ti.func
        def libm_sine(x):
            return ti.sin(x)

        return libm_sine
    sin_core = _sin_core(ti, ti.f64)
    flip = _flip_by_parity(ti)
    c1, c2, c3 = PHASE_PI_PARTS

    @ti.func
    def own_sine(x):
        k = ti.floor(x * ti.cast(INV_PI, ti.f64) + 0.5)
        # Fast math (CUDA's and the CPU's LLVM pipelines reassociate) could regroup the chain
        # x - k C1 - k C2 - k C3 into x - (k C1 + k C2 + k C3), which loses the reduction (seen
        # on the CPU once inlined in a lane vector).  So each partial difference is passed on
        # OR-ed with bits of k that are zero for every integer |k| < 2^27 but that no compiler
        # can prove zero: the same value, outside the chain.  x - k C1 and t - k C2 are exact
        # (k C1, k C2 exact, and each difference lies on the grid of its operands, within
        # range), the last difference rounds once (or is fused: better).
        zero = ti.bit_cast(k, ti.i64) & ti.i64(_PHASE_ZERO_BITS)
        t = ti.bit_cast(ti.bit_cast(x - k * c1, ti.i64) | zero, ti.f64)
        t = ti.bit_cast(ti.bit_cast(t - k * c2, ti.i64) | zero, ti.f64)
        return flip(sin_core(t - k * c3), k)

    return own_sine


def restoring_func(linear: bool, real=None, *, libm: bool = True):
    """``restoring(th)``: g(theta), for scalars or lane vectors of the real type ``real``
    (None: the type of the argument).  ``libm``: beyond the polynomial's range, libm's sine
    (the CPU); else :func:`phase_sine`'s own (off the CPU, where it is never reached either).

    g(theta) = theta for the linear model (returned as it is: its results do not change), and
    for the nonlinear model

        sin(theta) = (-1)^k sin(r),  k = floor(theta / pi + 1/2),  r = theta - k pi in
        [-pi/2, pi/2],  sin(r) ~ r (1 + r^2 q(r^2)),

    with the reduction r = (theta - k A) - k B in two parts of pi (``PI_PARTS``; k A exact) and
    q the minimax polynomial of ``SIN_COEFFICIENTS``.  No branch per lane: the sign (-1)^k is the
    last mantissa bit of k + 1.5 2^52 (float32: 2^23) moved to the sign bit; one test per lane
    vector sends it to libm's sine when a lane lies beyond 2^20 rad (float32: 4096 rad).  Error
    bound: see the module docstring (2 ulp, plus a term that matters only at the zeros of sin).  The arithmetic
    is in the real type of the argument (constants cast to it), so float32 stays float32.

    Range the RK4 stages reach: a standing member has |theta| <= pi/2 at the start of a step
    (cos(theta) < 0 is tested after every step, and theta is continuous); with T = |theta|,
    P = |theta'| and A the largest |omega0^2 - f| of the step, the four stage points of
    ``_tifuncs.step_funcs`` lie within (T + dt P)(1 + dt^2 A / 2) of 0 (by |sin x| <= |x|).  A
    member that fell keeps the state of its fall (its lanes are masked).  Even the member
    spinning at 3000 rad/s of tests/engine/test_kernel_vs_reference.py stays within a few tenths of a
    radian of pi/2, and the user's theta0 is the only other way to start far out (libm's sine
    takes over beyond the polynomial's range).
    """
    ti = _runtime.taichi()

    if linear:
        @ti.func
        def identity(th):
            # the paper's linearised Eq. (General): g(theta) = theta
            return th

        return identity

    # the polynomial on the reduced argument (sin_scalar's after its reduction; alone for
    # |theta| < NO_REDUCTION, where the reduction leaves theta as it is)
    sin_core = _sin_core(ti, real)
    far_sine = phase_sine(libm)

    @ti.func
    def far(th):
        # beyond the polynomial's range: libm's sine on the CPU, else the phase sine in float64
        out = th
        if ti.static(libm):
            out = ti.sin(th)
        else:
            rt, _ = ti.static(_range_of(ti, real, th))
            if ti.static(th.ptr.is_tensor()):
                for q in ti.static(range(th.get_shape()[0])):
                    out[q] = ti.cast(far_sine(ti.cast(th[q], ti.f64)), rt)
            else:
                out = ti.cast(far_sine(ti.cast(th, ti.f64)), rt)
        return out

    @ti.func
    def sin_scalar(th):
        rt, it, cs, parts, masks = ti.static(_constants(ti, real, th))
        pa, pb = ti.static(parts)
        high, magic, sign_shift = ti.static(masks)
        k = ti.floor(th * ti.cast(INV_PI, rt) + ti.cast(0.5, rt))  # the nearest multiple of pi
        # Taichi's fast math lets LLVM reassociate: with one k it folds (th - k A) - k B into
        # th - k fl(A + B), which loses the reduction (sin(pi) came out 0).  So k B takes a
        # copy of k that LLVM cannot prove equal: k with its low mantissa bits (zero for
        # an integer |k| < 2^20, float32 2^12) cleared.
        k2 = ti.bit_cast(ti.bit_cast(k, it) & it(high), rt)
        r = (th - k * ti.cast(pa, rt)) - k2 * ti.cast(pb, rt)
        s = sin_core(r)
        # (-1)^k: the last mantissa bit of k + 1.5 2^52 (float32 2^23) is the parity of k;
        # moved to the sign bit, it flips the sign of s
        parity = ti.bit_cast(k + ti.cast(magic, rt), it) << sign_shift
        return ti.bit_cast(ti.bit_cast(s, it) ^ parity, rt)

    @ti.func
    def poly_sin(th):
        # the polynomial alone when every lane lies below NO_REDUCTION (a standing member's
        # usual case; the same bits as with the reduction), else the reduced polynomial lane by
        # lane, and libm's sine for the whole vector when a lane lies beyond the reduction's
        # range (never in an RK4 stage: see above).  The branch is not
        # for accuracy alone: its join gives LLVM's SLP vectoriser one root per sine, which it
        # packs across the lanes; without it the unrolled stages of a 16-lane step form one
        # tree too deep to vectorise, and stays scalar (BENCHMARKS.md, "The nonlinear model's sine").
        rt, limit = ti.static(_range_of(ti, real, th))
        out = th
        if ti.static(th.ptr.is_tensor()):
            if (ti.abs(th) < ti.cast(NO_REDUCTION, rt)).all():
                for q in ti.static(range(th.get_shape()[0])):
                    out[q] = sin_core(th[q])
            else:
                for q in ti.static(range(th.get_shape()[0])):
                    out[q] = sin_scalar(th[q])
                if (ti.abs(th) > ti.cast(limit, rt)).any():
                    out = far(th)
        else:
            out = sin_scalar(th)
            if ti.abs(th) > ti.cast(limit, rt):
                out = far(th)
        return out

    return poly_sin
