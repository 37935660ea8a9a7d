"""The benchmarks of taichi-pend, run from the repository's root as ``python -m benchmarks.NAME``:
``benchmark`` (throughput against the Numba peers of ``numba_peers``, and the Fig. 1 panel),
``scaling`` (cost against members, N, steps and early exit) and ``large_scan`` (time and peak
memory as a scan grows, the overhead of checkpoints and of Dask).  BENCHMARKS.md holds their
current figures."""
