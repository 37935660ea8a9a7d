"""The direct method's kernel: one thread per member, f(t) = sum_i a_i sin(omega_i t + phi_i)
summed with a sine per term at every half step (no recurrence, no resynchronisation).  It runs
in the member layout's launches (``_member._run``) and stores as its recurrence kernels do.

(No ``from __future__ import annotations`` here: Taichi reads the kernel annotations.)
"""

from ..._config import PENDULUM_COLUMNS
from .. import _runtime
from .._sin import phase_sine
from .._tifuncs import pendulum_funcs, real_type, step_funcs
from ._kernels import store_funcs

__all__ = ["build_direct"]


def _direct_body(spec):
    """``n_run`` steps of one member with f(t) = sum_i a_i sin(omega_i t + phi_i) summed at
    every half step."""
    ti = _runtime.taichi()
    real = real_type(spec.precision)
    pt = 1 if spec.amp_per_term else 0  # amplitude column stride
    rk4, has_fallen = step_funcs(spec.model == "linear", real, libm=spec.libm, reads=spec.reads)
    store = store_funcs()
    sine = phase_sine(spec.libm)

    @ti.func
    def direct_f(m, n, t, omega: ti.template(), phi: ti.template(), amp: ti.template()):
        # in float64 (the phases omega_i t reach ~1e4 rad), rounded to the real type
        s = 0.0
        for i in range(n):
            s += amp[m, i * pt] * sine(omega[m, i] * t + phi[m, i])
        return ti.cast(s, real)

    @ti.func
    def body(m, omega: ti.template(), phi: ti.template(), amp: ti.template(), pend, n,
             theta: ti.template(), dtheta: ti.template(), fallen: ti.template(), k_start, n_run, dt):
        h = dt * 0.5
        th = theta[m]
        p = dtheta[m]
        dtr = ti.cast(dt, real)
        k = 2 * k_start
        f0 = direct_f(m, n, ti.cast(k, ti.f64) * h, omega, phi, amp)
        j = 0
        fell = 0
        while j < n_run and fell == 0:
            f1 = direct_f(m, n, ti.cast(k + 1, ti.f64) * h, omega, phi, amp)
            f2 = direct_f(m, n, ti.cast(k + 2, ti.f64) * h, omega, phi, amp)
            th, p = rk4(th, p, pend, f0, f1, f2, dtr)
            f0 = f2
            k += 2
            j += 1
            fell = has_fallen(th)
        store(m, th, p, fell, j, theta, dtheta, fallen, k_start)

    return body


def build_direct(spec):
    """The direct kernel: f(t) = sum_i a_i sin(omega_i t + phi_i) summed at every half step."""
    ti = _runtime.taichi()
    real = real_type(spec.precision)
    body = _direct_body(spec)
    Pendulum, read, _ = pendulum_funcs(real, spec.reads)
    block_dim = spec.block_dim
    nd_f64_2 = ti.types.ndarray(dtype=ti.f64, ndim=2)
    nd_real_1 = ti.types.ndarray(dtype=real, ndim=1)
    nd_i32_1 = ti.types.ndarray(dtype=ti.i32, ndim=1)

    # The arguments repeat advance_recurrence's (build_recurrence) on purpose: a kernel's
    # parameters are its Python signature, which two kernels cannot share.
    @ti.kernel
    def advance_direct(
        rows: nd_i32_1,  # (>= row0 + n_rows,) the members to advance, in thread order
        row0: ti.i32,  # this launch's first row: thread t advances rows[row0 + t]
        n_rows: ti.i32,  # members in this launch
        omega: nd_f64_2,  # (M, Nmax) angular frequencies omega_i, rad/s
        phi: nd_f64_2,  # (M, Nmax) phases phi_i, rad
        amp: nd_f64_2,  # (M, 1) or (M, Nmax) amplitudes a_i, 1/s^2
        pendulum: nd_f64_2,  # (M, P) omega0^2 (1/s^2), gamma (1/s), ...: PENDULUM_COLUMNS, read as spec.reads
        n_sines: nd_i32_1,  # (M,) N of each member (uses columns [0, N))
        theta: nd_real_1,  # (M,) angle, rad (in/out)
        dtheta: nd_real_1,  # (M,) angular velocity, rad/s (in/out)
        fallen: nd_i32_1,  # (M,) 0 while standing, else the 1-based step of the fall (in/out)
        k_start: ti.i32,  # steps already done
        n_run: ti.i32,  # steps to do in this launch
        dt: ti.f64,  # step, s
    ):
        ti.loop_config(block_dim=block_dim)
        for t in range(n_rows):
            m = rows[row0 + t]
            if fallen[m] == 0:
                pend = Pendulum(0)
                for c in ti.static(range(len(PENDULUM_COLUMNS))):
                    if ti.static(read[c]):
                        pend[PENDULUM_COLUMNS[c]] = ti.cast(pendulum[m, c], real)
                body(m, omega, phi, amp, pend, n_sines[m], theta, dtheta, fallen, k_start, n_run, dt)

    return advance_direct

