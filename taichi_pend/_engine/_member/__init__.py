"""The member layout, a GPU's and the direct method's: a thread per row of pendulums that share
an excitation, or per member (``_run``); the recurrence's kernels (``_kernels``) and the direct
method's (``_direct``)."""

from ._run import make_run

__all__ = ["make_run"]
