"""Large scans measured: wall time and peak memory as the scan grows (each size in a fresh
process, so its peak RSS is its own), and on one scan the overhead of checkpointing and of the
Dask path against the plain in-process path (ratios first).

    python -m benchmarks.large_scan [--quick] [--sizes 1e5,1e6,3e6] [--json large_scan.json]

The scan: omega_min in {100, ..., 290}, omega_max in {400, ..., 590} (400 cells), N = 10,
l = g = 9.8 m, A = A_c, dt = 1e-4 s, tau_max = 1e4 steps (--n-steps); n_runs sets the size.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

CELLS = 400


def config(members: int, quick: bool, n_steps: int | None = None) -> dict:
    cells = 16 if quick else CELLS
    side = int(round(cells ** 0.5))
    return dict(omega_min=list(range(100, 100 + 10 * side, 10)), omega_max=list(range(400, 400 + 10 * side, 10)),
                n_sines=10, length=9.8, n_runs=max(1, members // cells), seed=7,
                n_steps=n_steps or (2000 if quick else 10_000))


CHILD = r"""
import json, resource, sys, time
import taichi_pend as tp
cfg = json.loads(sys.argv[1])
tp.init("cpu")
tp.scan(**{**cfg, "omega_min": cfg["omega_min"][:1], "omega_max": cfg["omega_max"][:1], "n_runs": 1})  # compile
t = time.perf_counter()
ds = tp.scan(**cfg, progress=False)
wall = time.perf_counter() - t
print(json.dumps({"wall_s": wall, "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "members": int(ds.p.size * ds.attrs["n_runs"]), "p_mean": float(ds.p.mean())}))
"""


def growth(sizes, quick, n_steps):
    rows = []
    for m in sizes:
        cfg = config(m, quick, n_steps)
        out = subprocess.run([sys.executable, "-c", CHILD, json.dumps(cfg)], capture_output=True, text=True,
                             check=True, env={**os.environ, "TI_LOG_LEVEL": "error"})
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    return rows


def _warm(cfg):
    import taichi_pend as tp

    tp.scan(**{**cfg, "n_runs": 1}, progress=False)


def overhead(members, quick, repeats, n_steps):
    """Plain, checkpointed and Dask (2 worker processes x 1 thread) on the same scan, ABC ABC..."""
    import xarray as xr

    import taichi_pend as tp

    cfg = config(members, quick, n_steps)
    tp.init("cpu")
    tp.scan(**{**cfg, "n_runs": 1})  # compile
    times = {"in-process": [], "checkpoint": [], "dask": []}
    ref = None
    client = cluster = None
    dask_start = None
    try:
        from dask.distributed import Client, LocalCluster

        t = time.perf_counter()
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
        for addr in client.scheduler_info()["workers"]:  # each worker initialises Taichi and compiles
            client.submit(_warm, cfg, workers=[addr], pure=False).result()
        dask_start = time.perf_counter() - t
    except ImportError:
        times.pop("dask")
    tmp = tempfile.mkdtemp()
    try:
        for _ in range(repeats):
            for name in list(times):
                kw = {}
                if name == "checkpoint":
                    shutil.rmtree(os.path.join(tmp, "ck"), ignore_errors=True)
                    kw["checkpoint"] = os.path.join(tmp, "ck")
                elif name == "dask":
                    kw["executor"] = client.get_executor()
                t = time.perf_counter()
                ds = tp.scan(**cfg, progress=False, **kw)
                times[name].append(time.perf_counter() - t)
                if ref is None:
                    ref = ds
                xr.testing.assert_equal(ds.drop_attrs(), ref.drop_attrs())  # same result every path
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        if client is not None:
            client.close()
            cluster.close()
    return {"members": int(ref.p.size * ref.attrs["n_runs"]), "times_s": times,
            "dask_cluster_start_s": dask_start}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes (a smoke run)")
    ap.add_argument("--sizes", default=None, help="members per scan, e.g. 1e5,1e6,3e6")
    ap.add_argument("--overhead-members", type=float, default=None)
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--n-steps", type=int, default=None, help="tau_max in steps (default 1e4)")
    ap.add_argument("--json", default="large_scan.json")
    args = ap.parse_args(argv)
    sizes = [int(float(s)) for s in args.sizes.split(",")] if args.sizes else (
        [160, 640] if args.quick else [100_000, 1_000_000, 3_000_000])
    ov_members = int(args.overhead_members or (640 if args.quick else 1_000_000))
    repeats = args.repeats or (1 if args.quick else 2)

    rows = growth(sizes, args.quick, args.n_steps)
    ov = overhead(ov_members, args.quick, repeats, args.n_steps)
    base = min(ov["times_s"]["in-process"])
    print(f"## overhead on one scan of {ov['members']:,} members (best of {repeats}, ratios first)")
    print(f"{'path':<12} {'time/in-process':>16} {'best s':>8}  all s")
    for name, ts in ov["times_s"].items():
        print(f"{name:<12} {min(ts) / base:>16.3f} {min(ts):>8.2f}  {', '.join(f'{t:.2f}' for t in ts)}")
    if ov["dask_cluster_start_s"] is not None:
        print(f"(Dask LocalCluster start, 2 workers initialising Taichi and compiling: "
              f"{ov['dask_cluster_start_s']:.1f} s, not in the times above)")
    print("\n## growth: each size in a fresh process")
    print(f"{'members':>10} {'wall s':>8} {'members/s':>11} {'peak RSS MiB':>13} {'mean p':>7}")
    for r in rows:
        print(f"{r['members']:>10,} {r['wall_s']:>8.2f} {r['members'] / r['wall_s']:>11,.0f} "
              f"{r['peak_rss_mib']:>13.0f} {r['p_mean']:>7.3f}")
    report = {"machine": {"platform": platform.platform(), "processor": platform.processor(),
                          "cpus": os.cpu_count(), "python": platform.python_version()},
              "config": config(ov_members, args.quick, args.n_steps), "growth": rows, "overhead": ov}
    with open(args.json, "w") as fh:
        json.dump(report, fh, indent=1)
    print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
