"""The restoring term g(theta) of the equation of motion as a Taichi function: theta for the
paper's linearised Eq. (General), sin(theta) for the nonlinear model.

(No ``from __future__ import annotations`` here: Taichi reads the function annotations.)
"""

from . import _runtime

__all__ = ["restoring_func"]


def restoring_func(linear: bool, real=None):
    """``restoring(th)``: g(theta), for scalars or lane vectors of the real type ``real``
    (None: the type of the argument)."""
    ti = _runtime._ti()

    @ti.func
    def restoring(th):
        # sin(theta) for the nonlinear model, theta for the paper's linearised Eq. (General)
        r = th
        if ti.static(not linear):
            r = ti.sin(th)
        return r

    return restoring
