"""Scaling of the fast path: cost against members, N and steps, and what early exit saves.

Prints one table per sweep (wall time, member-steps actually integrated, the rate, and the
ratio of time to the sweep's first row next to the ratio of work, counted in term-steps = N x
member-steps) and writes JSON.  The N sweep shows the affine cost a + b N per member-step: the
RK4 step, the interpolation and the survival test are paid once per step, the terms N times.

    python -m benchmarks.scaling [--quick] [--json scaling.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np


def _inputs(tp, rng, M, N, factor, length):
    omega = rng.uniform(300.0, 600.0, (M, N))
    phi = rng.uniform(-np.pi, np.pi, (M, N))
    a_c = tp.critical_amplitude(omega_min=300.0, omega_max=600.0, n_sines=N, length=length)
    return omega, phi, factor * a_c


def _run(tp, M, N, steps, factor=1.0, length=9.8, seed=0):
    import taichi as ti

    omega, phi, amp = _inputs(tp, np.random.default_rng(seed), M, N, factor, length)
    w0 = 9.8 / length
    tp.simulate(omega, phi, amp, w0, n_steps=10)  # compile / warm up this shape
    t = time.perf_counter()
    tau = tp.simulate(omega, phi, amp, w0, n_steps=steps)
    ti.sync()
    wall = time.perf_counter() - t
    return {"members": M, "n_sines": N, "steps": steps, "amplitude_factor": factor,
            "length": length,
            "wall_s": wall, "member_steps": int(tau.sum()), "rate": float(tau.sum() / wall),
            "mean_tau_fraction": float(tau.mean() / steps)}


def sweeps(quick: bool):
    M, N, S = (1024, 32, 5000) if quick else (4096, 100, 20000)
    return {
        "members": [dict(M=m, N=N, steps=S) for m in (M, 2 * M, 4 * M)],
        "n_sines": [dict(M=M, N=n, steps=S) for n in ((8, 16, 32) if quick else (25, 50, 100, 200, 400))],
        "steps": [dict(M=M, N=N, steps=s) for s in (S, 2 * S, 4 * S)],
        # at 0.3 A_c all members fall (about 5.5 s at l = g, 1.2 s at l = 0.5 m): the cost
        # must follow the work actually done
        "early_exit": [dict(M=M, N=N, steps=5 * S, factor=f, length=ell)
                       for f, ell in ((1.0, 9.8), (0.3, 9.8), (0.3, 0.5))],
    }


def format_table(name, rows) -> str:
    first = rows[0]
    lines = [f"## {name}",
             f"{'members':>8} {'N':>4} {'steps':>7} {'A/A_c':>5} {'l':>4} {'wall s':>8} {'member-steps':>13} "
             f"{'rate /s':>10} {'time ratio':>10} {'work ratio':>10}"]
    work0 = first["member_steps"] * first["n_sines"]
    for r in rows:
        lines.append(
            f"{r['members']:>8} {r['n_sines']:>4} {r['steps']:>7} {r['amplitude_factor']:>5.2f} {r['length']:>4g} "
            f"{r['wall_s']:>8.3f} {r['member_steps']:>13.3e} {r['rate']:>10.3e} "
            f"{r['wall_s'] / first['wall_s']:>10.2f} {r['member_steps'] * r['n_sines'] / work0:>10.2f}")
    return "\n".join(lines)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="tiny sizes (a smoke test)")
    parser.add_argument("--json", default="scaling.json")
    args = parser.parse_args(argv)
    import taichi_pend as tp

    arch = tp.init("cpu")
    report = {"machine": {"platform": platform.platform(), "processor": _cpu_model(),
                          "arch": arch, "taichi_pend": tp.__version__},
              "sweeps": {}}
    for name, cfgs in sweeps(args.quick).items():
        rows = [_run(tp, c["M"], c["N"], c["steps"], c.get("factor", 1.0), c.get("length", 9.8))
                for c in cfgs]
        report["sweeps"][name] = rows
        print(format_table(name, rows), flush=True)
    with open(args.json, "w") as fh:
        json.dump(report, fh, indent=2)
    return report


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


if __name__ == "__main__":
    main()
