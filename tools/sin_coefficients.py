"""The coefficients of the polynomial sine of ``taichi_pend._engine._sin``, by the Remez exchange.

sin(r) ~ r (1 + y q(y)), y = r^2, on |r| <= pi/2 (the range left by the reduction by the nearest
multiple of pi), with q of degree ``--degree`` chosen to minimise the largest relative error
max |r (1 + y q(y)) - sin r| / |sin r|.  Leading coefficient 1 is kept exact, so that small r
come out as r (1 + tiny) to the last bit.  The arithmetic is NumPy's long double (80-bit on
x86-64, 64-bit mantissa: the coefficients come out good to ~1e-19 relative, far below a float64
ulp); the target t(y) = (sin r / r - 1) / y is its Taylor series, which converges fast on
[0, (pi/2)^2].

Usage::

    python tools/sin_coefficients.py --degree 7     # float64: 8 coefficients, sin to degree 17
    python tools/sin_coefficients.py --degree 4     # float32: degree 11
"""

from __future__ import annotations

import argparse

import numpy as np

LD = np.longdouble
PI = LD("3.14159265358979323846264338327950288")
#: the reduced argument is within pi/2 up to the rounding of the reduction; a small margin
HALF_RANGE = PI / 2 * LD("1.000001")


def target(y):
    """t(y) = (sin(r)/r - 1)/y = sum_k (-1)^(k+1) y^k / (2k+3)!, y = r^2 (long double)."""
    y = np.asarray(y, dtype=LD)
    term = np.full_like(y, LD(-1) / LD(6))
    total = term.copy()
    for k in range(1, 40):
        term = -term * y / (LD(2 * k + 2) * LD(2 * k + 3))
        total = total + term
    return total


def sin_over_r(y):
    return 1 + y * target(y)


def weight(y):
    """Relative error of sin: r y (q - t) / sin r = (q - t) y / (sin r / r)."""
    return y / sin_over_r(y)


def _solve(a, b):
    """Gaussian elimination with partial pivoting in long double (np.linalg has none)."""
    a = a.astype(LD).copy()
    b = b.astype(LD).copy()
    n = len(b)
    for i in range(n):
        piv = i + int(np.argmax(np.abs(a[i:, i])))
        a[[i, piv]] = a[[piv, i]]
        b[[i, piv]] = b[[piv, i]]
        for j in range(i + 1, n):
            f = a[j, i] / a[i, i]
            a[j, i:] -= f * a[i, i:]
            b[j] -= f * b[i]
    x = np.zeros(n, dtype=LD)
    for i in range(n - 1, -1, -1):
        x[i] = (b[i] - np.dot(a[i, i + 1:], x[i + 1:])) / a[i, i]
    return x


def remez(degree: int, iterations: int = 30, grid: int = 200001):
    """Coefficients c_0 .. c_degree of q (q(y) = sum c_k y^k) and the largest relative error."""
    Y = HALF_RANGE**2
    n = degree + 2  # reference points
    k = np.arange(n, dtype=LD)
    ref = Y / 2 * (1 - np.cos(PI * k / (n - 1)))  # Chebyshev extrema on [0, Y]
    ref[0] = Y * LD("1e-6")
    ys = np.linspace(LD(0), Y, grid, dtype=LD)[1:]
    for _ in range(iterations):
        # q(ref_j) - t(ref_j) = (-1)^j E / w(ref_j)
        a = np.empty((n, n), dtype=LD)
        for j in range(degree + 1):
            a[:, j] = ref**j
        a[:, -1] = -((-1.0) ** np.arange(n)).astype(LD) / weight(ref)
        sol = _solve(a, target(ref))
        c = sol[:-1]
        err = (np.polyval(c[::-1], ys) - target(ys)) * weight(ys)
        # new reference: the extremum of each sign run of the error
        sign = np.sign(err)
        runs = np.flatnonzero(np.diff(sign) != 0) + 1
        bounds = np.concatenate(([0], runs, [len(ys)]))
        ext = [lo + int(np.argmax(np.abs(err[lo:hi]))) for lo, hi in zip(bounds[:-1], bounds[1:], strict=True)]
        if len(ext) >= n:
            ext = sorted(sorted(ext, key=lambda i: -abs(err[i]))[:n])
            ref = ys[ext]
    return c, float(np.max(np.abs(err)))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--degree", type=int, default=7, help="degree of q in y = r^2 (default 7)")
    args = p.parse_args(argv)
    c, e = remez(args.degree)
    print(f"q of degree {args.degree} in r^2 (sin to degree {2 * args.degree + 3}): "
          f"max relative error {e:.3e} (exact arithmetic)")
    for ck in c:
        print(f"    {float(ck)!r},")


if __name__ == "__main__":
    main()
