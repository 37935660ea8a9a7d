"""The nonlinear step against its floor, side by side: the same RK4 stages with g(theta) = theta.

Three kernels integrate the same members (the lanes layout, float64, one fresh process each):

* ``linear``: the linear model, the 2x2 propagator of its step (``_tifuncs.propagator``);
* ``nonlinear``: the nonlinear model, the RK4 stages with g(theta) = sin(theta), the package's
  polynomial sine (``_sin.restoring_func``);
* ``stages``: the nonlinear model's kernel with the restoring term replaced by g(theta) = theta
  (the child swaps ``_tifuncs.restoring_func`` before any kernel is built): the floor of the
  stage form, the cost of the nonlinear step with a free sine.

Two workloads, as in the cold-start issue's targets:

* ``ensemble N``: ``--members`` members of their own excitation (nothing shared) at 0.9 A_c;
* ``sweep``: a Fig. 5a-like sweep, ``--amplitudes`` amplitudes from 0.5 to 1.5 A_c sharing each
  member's excitation (N = 40, ``--runs`` members), the members that fall below their
  threshold counted until their fall.

Pendulums of length ``--length`` (default l = g: omega0^2 = 1); a short one falls within a short run.
Rates are member-steps (the sum of tau) per second of the timed call, after one warm-up call at a
small size (compilation); each kernel runs ``--repeat`` times in turn and the best is kept.  The
table gives first nonlinear / stages (the sine's cost over the floor: 1 is a free sine), then
nonlinear / linear and stages / linear in member-steps/s.

Usage (from the repository's root)::

    python -m benchmarks.nonlinear_floor               # N = 10, 100 and the sweep
    python -m benchmarks.nonlinear_floor --quick       # smoke test
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

from .benchmark import steal_fraction, steal_ticks

ROOT = Path(__file__).resolve().parents[1]
KERNELS = ("linear", "nonlinear", "stages")

#: What a child runs: the workload once small (warm-up), then timed; its rate as JSON.
CHILD = textwrap.dedent("""
    import json, sys, time
    import numpy as np
    import taichi_pend as tp
    kernel, work, size, steps = sys.argv[1], sys.argv[2], json.loads(sys.argv[3]), int(sys.argv[4])
    if kernel == "stages":  # the nonlinear kernel with g(theta) = theta: its floor
        from taichi_pend._engine import _tifuncs
        restoring = _tifuncs.restoring_func
        _tifuncs.restoring_func = lambda linear, real=None, *, libm=True: restoring(True, real, libm=libm)
    model = "linear" if kernel == "linear" else "nonlinear"

    def run(n_steps, small):
        if work == "sweep":
            ratios = np.linspace(0.5, 1.5, size["amplitudes"])
            return tp.scan(omega_min=300.0, omega_max=600.0, n_sines=40, amplitude="critical",
                           amplitude_ratio=list(ratios[:2] if small else ratios),
                           n_runs=16 if small else size["runs"], seed=5, n_steps=n_steps, model=model,
                           length=size["length"],
                           keep_tau=True, progress=False)
        return tp.scan(omega_min=100.0, omega_max=450.0, n_sines=int(work), amplitude="critical",
                       amplitude_ratio=0.9, n_runs=16 if small else size["members"], seed=5, length=size["length"],
                       n_steps=n_steps, model=model, keep_tau=True, progress=False)

    run(100, True)
    t0 = time.perf_counter()
    ds = run(steps, False)
    seconds = time.perf_counter() - t0
    print(json.dumps({"seconds": seconds, "member_steps": int(ds.tau.values.sum())}))
""")


def run_child(kernel: str, work: str, size: dict, steps: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", CHILD, kernel, work, json.dumps(size), str(steps)],
                          env=env, capture_output=True, text=True, cwd=ROOT)
    if proc.returncode:
        raise RuntimeError(f"{kernel} on {work} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def format_table(rows: list) -> str:
    lines = ["| workload | nonlinear / stages (cost) | nonlinear / linear (speed) | stages / linear (speed) "
             "| linear | nonlinear | stages (member-steps/s) |",
             "|---|---|---|---|---|---|---|"]
    for row in rows:
        rate = row["rates"]
        lines.append(f"| {row['work']} | {rate['stages'] / rate['nonlinear']:.2f}× | "
                     f"{rate['nonlinear'] / rate['linear']:.2f} | {rate['stages'] / rate['linear']:.2f} | "
                     + " | ".join(f"{rate[k]:.3g}" for k in KERNELS) + " |")
    return "\n".join(lines)


def main(argv=None) -> list:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--members", type=int, default=4096, help="members of an ensemble (default 4096)")
    p.add_argument("--runs", type=int, default=256, help="members of the sweep (default 256)")
    p.add_argument("--amplitudes", type=int, default=26, help="amplitudes of the sweep (default 26)")
    p.add_argument("--steps", type=int, help="RK4 steps (default 20000; --quick 500)")
    p.add_argument("--length", type=float, default=9.8, help="pendulum length l, m (default 9.8: omega0^2 = 1)")
    p.add_argument("--repeat", type=int, default=2, help="timed runs of each kernel (best kept; default 2)")
    p.add_argument("--workloads", default="10,100,sweep",
                   help="of 10, 100 (an ensemble of that N) and sweep (default all three)")
    p.add_argument("--quick", action="store_true", help="tiny sizes: a smoke test")
    p.add_argument("--json", help="write the rows to this file")
    args = p.parse_args(argv)
    if args.quick:
        args.members, args.runs, args.amplitudes, args.repeat = 64, 16, 4, 1
    if args.steps is None:
        args.steps = 500 if args.quick else 20000
    size = {"members": args.members, "runs": args.runs, "amplitudes": args.amplitudes, "length": args.length}
    before = steal_ticks()
    rows = []
    for work in args.workloads.split(","):
        if work not in ("10", "100", "sweep"):
            p.error(f"--workloads: {work!r} is none of 10, 100, sweep")
        best, steps = {k: 0.0 for k in KERNELS}, {}
        for _ in range(args.repeat):
            for kernel in KERNELS:
                r = run_child(kernel, work, size, args.steps)
                best[kernel] = max(best[kernel], r["member_steps"] / r["seconds"])
                steps[kernel] = r["member_steps"]
                print(f"  {work} {kernel}: {r['seconds']:.2f} s, {r['member_steps']:.4g} member-steps", flush=True)
        rows.append({"work": f"ensemble N = {work}" if work != "sweep" else "sweep, N = 40", "rates": best,
                     "member_steps": steps, "members": size["members"] if work != "sweep" else
                     size["runs"] * size["amplitudes"]})
    steal = steal_fraction(before, steal_ticks())
    print(f"\n{args.steps} steps; ensembles of {args.members}; sweep of {args.amplitudes} amplitudes x "
          f"{args.runs} members; best of {args.repeat}; steal {100 * steal:.2f} %, "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(format_table(rows))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return rows


if __name__ == "__main__":
    main()
