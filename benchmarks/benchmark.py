"""Throughput of taichi_pend on the CPU against Numba peers, side by side on the same inputs.

Seven implementations of the same float64 RK4 ensemble integration (linear model) run in one
process on one random ensemble per N:

* ``taichi-interpolated``: :func:`taichi_pend.simulate` with its defaults, the shipped fast
  path: the lanes layout on the CPU (16 members per SIMD batch), f(t) summed by the sine
  recurrence every K steps and interpolated in between (``excitation_tol=1e-10``; members with
  few terms are summed at every half step, see ``taichi_pend._engine._interp``);
* ``taichi-recurrence``: the same with ``excitation_tol=0``: f summed at every half step;
* ``taichi-member-recurrence``: that algorithm in the per-member register layout;
* ``taichi-direct``: ``method="direct"`` (a sine per term per half step);
* ``numba-best-interpolated``: :func:`benchmarks.numba_peers.best_interpolated`, the
  interpolated scheme in Numba (the same algorithm as ``taichi-interpolated``);
* ``numba-best-recurrence``: :func:`benchmarks.numba_peers.best_recurrence`;
* ``numba-naive-direct``: :func:`benchmarks.numba_peers.naive_direct`.

The two direct implementations are slow and run on the first ``--direct-members`` members (by
default all of them) for ``--direct-steps`` steps only; rates are per member-step, so they stay
comparable.  Cutting the steps rather than the members matters for Taichi: its CPU backend (1.7.4)
hands each thread a contiguous chunk of at least 512 iterations of a parallel loop, whatever
``ti.loop_config(block_dim=...)`` says, so a loop of n iterations keeps only
min(threads, ceil(n / 512)) threads busy (the lanes kernel works around it; the member and
direct kernels need M > 512 to use two threads).  The ``cores`` column (process CPU time /
wall time) shows what each implementation really used.
With ``--models nonlinear`` or ``both`` the nonlinear model (g = sin theta, the RK4 stages) runs
too, on the same ensembles and interleaved with the linear rows: ``taichi-interpolated`` and
``taichi-recurrence`` as above, and the Numba peers ``numba-best-interpolated`` and
``numba-best-recurrence`` with libm's sine and, as ``...-poly``, with taichi_pend's polynomial
sine (``taichi_pend._engine._sin``); the ratios are the nonlinear model over the linear one and
over the fastest nonlinear Numba peer.  The steal time (/proc/stat) over the run is printed with
the load average.
Work done is counted as member-steps = sum of the survival times tau (a member stops at its
fall).

Each implementation is first called once on the same inputs for a few steps (compilation and
any size-dependent set-up such as taichi_pend's field workspace, reported as warm-up time), then
timed ``--repeat`` times with the implementations interleaved; the best time is reported.
The taichi_pend timings include everything :func:`taichi_pend.simulate` does per call (input
checks, host/runtime copies, one kernel launch per ``resync_every`` steps).

Usage::

    python -m benchmarks.benchmark                     # 4096 members x 20000 steps, N = 1, 10, 100
    python -m benchmarks.benchmark --quick             # smoke test: N = 1, 10, tiny sizes
    python -m benchmarks.benchmark --n-sines 100 --falling --json out.json
    python -m benchmarks.benchmark --models both       # linear and nonlinear rows side by side

(from the repository's root, where ``benchmarks`` is importable).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import taichi_pend

from . import numba_peers

OMEGA_MIN, OMEGA_MAX = 300.0, 600.0  # rad/s
#: the package's defaults (dt = 1e-4 s, theta0 = 1 degree, dtheta0 = 0, ...): every timed
#: implementation integrates with these
DEFAULTS = taichi_pend.Numerics()
DT, THETA0, DTHETA0 = DEFAULTS.dt, DEFAULTS.theta0, DEFAULTS.dtheta0
FALLING_FACTOR = 0.3  # amplitude / A_c with --falling
#: omega0^2 with --falling: g/l for l = 1 m, the pendulum A_c = sqrt(2 g omega_max omega_min / N)
#: refers to.  With omega0^2 = 1 the amplitude 0.3 A_c is still ~0.94 of that system's own
#: critical amplitude: only 10-45 % of the members (by N) have fallen after 1e5 steps.
FALLING_OMEGA0_SQ = 9.8
WARMUP_STEPS = 10
#: Fewest parallel-loop iterations Taichi's CPU backend gives a thread (observed in 1.7.4).
TAICHI_CPU_CHUNK = 512
#: A Taichi row that used fewer cores than this fraction of its threads gets a note.
IDLE_THREADS_FRACTION = 0.75

FULL = dict(members=4096, steps=20000, n_sines=[1, 10, 100], repeat=3)
#: --quick: two N only, since every distinct N is one more Taichi kernel to compile (about 10 s
#: each on 2 cores with a cold offline cache, well under 1 s with a warm one)
QUICK = dict(members=64, steps=2000, n_sines=[1, 10], direct_members=16, direct_steps=500,
             repeat=1)

SHIPPED = "taichi-interpolated"
INTERPOLATED_PAIR = (SHIPPED, "numba-best-interpolated")
RECURRENCE_PAIR = ("taichi-recurrence", "numba-best-recurrence")
DIRECT_PAIR = ("taichi-direct", "numba-naive-direct")


@dataclasses.dataclass(frozen=True)
class Implementation:
    """One benchmarked code path: a name, whether it runs at the reduced size, a runner
    ``run(omega, phi, amp, omega0_sq, n_steps, resync_every) -> tau`` and the model it
    integrates."""

    name: str
    reduced: bool
    run: Callable
    model: str = "linear"

    @property
    def key(self) -> str:
        return f"{self.model}/{self.name}"


def _taichi(method, layout=None, excitation_tol=0.0, model="linear"):
    import taichi as ti

    from taichi_pend._engine import integrate, prepare_members

    def run(omega, phi, amp, w0, n_steps, resync_every):
        if layout is None:
            numerics = dataclasses.replace(DEFAULTS, n_steps=n_steps, method=method, resync_every=resync_every,
                                           excitation_tol=excitation_tol, model=model)
            tau = taichi_pend.simulate(omega, phi, amp, w0, numerics=numerics)
        else:  # the per-member register kernel, kept as an internal peer
            numerics = dataclasses.replace(DEFAULTS, n_steps=n_steps, method=method, resync_every=resync_every,
                                           model=model)
            tau = integrate(prepare_members(omega, phi, amp, w0), numerics, layout=layout).tau
        ti.sync()
        return tau

    return run


def _numba(peer, **model):
    """A Numba peer with the common signature (``model``: the nonlinear peers' model and sine)."""
    def run(omega, phi, amp, w0, n_steps, resync_every):
        return peer(omega, phi, amp, w0, THETA0, DTHETA0, DT, n_steps, resync_every, **model)

    return run


#: the nonlinear model's Numba peers: libm's sine, and taichi_pend's polynomial for fairness
NONLINEAR_NUMBA = ("numba-best-interpolated", "numba-best-recurrence", "numba-best-interpolated-poly",
                   "numba-best-recurrence-poly")


def implementations(models=("linear",)):
    """The implementations, in the order they are run and printed: the linear model's seven,
    then (with "nonlinear" in ``models``) the nonlinear model's shipped and summed Taichi paths
    and its Numba peers (the member and direct paths are left out there: the benchmark is about
    the lanes kernels' sine)."""
    out = []
    if "linear" in models:
        out += [
            Implementation(SHIPPED, False, _taichi("recurrence", excitation_tol=DEFAULTS.excitation_tol)),
            Implementation("taichi-recurrence", False, _taichi("recurrence")),
            Implementation("taichi-member-recurrence", False, _taichi("recurrence", "member")),
            Implementation("taichi-direct", True, _taichi("direct")),
            Implementation("numba-best-interpolated", False, _numba(numba_peers.best_interpolated)),
            Implementation("numba-best-recurrence", False, _numba(numba_peers.best_recurrence)),
            Implementation("numba-naive-direct", True, _numba(numba_peers.naive_direct)),
        ]
    if "nonlinear" in models:
        nl = "nonlinear"
        peers = (numba_peers.best_interpolated, numba_peers.best_recurrence) * 2
        sines = ("libm", "libm", "poly", "poly")
        out += [
            Implementation(SHIPPED, False, _taichi("recurrence", excitation_tol=DEFAULTS.excitation_tol, model=nl),
                           nl),
            Implementation("taichi-recurrence", False, _taichi("recurrence", model=nl), nl),
        ] + [Implementation(name, False, _numba(peer, model=nl, sine=sine), nl)
             for name, peer, sine in zip(NONLINEAR_NUMBA, peers, sines, strict=True)]
    return tuple(out)


def machine_info(numba) -> dict:
    """Platform, CPU model, core counts and the versions of everything timed."""
    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "platform": platform.platform(),
        "cpu_model": cpu,
        "cpu_count": os.cpu_count(),
        "cpus_usable": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "numba_threads": numba.get_num_threads(),
        "numba_threading_layer": numba.threading_layer(),
        "taichi": taichi_pend.runtime_info()["taichi_version"],
        "taichi_arch": taichi_pend.runtime_info()["arch"],
        "taichi_threads": taichi_pend.runtime_info()["threads"] or os.cpu_count(),
        "taichi_pend": taichi_pend.__version__,
    }


def make_inputs(rng, members, n, amplitude_factor, omega0_sq):
    """One ensemble: omega ~ U[300, 600], phi ~ U[-pi, pi], amplitude = factor * A_c(N)."""
    a_c = taichi_pend.critical_amplitude(omega_min=OMEGA_MIN, omega_max=OMEGA_MAX, n_sines=n,
                                         length=1.0, g=9.8)
    omega = rng.uniform(OMEGA_MIN, OMEGA_MAX, (members, n))
    phi = rng.uniform(-math.pi, math.pi, (members, n))
    amp = np.full(members, amplitude_factor * a_c)
    w0 = np.full(members, omega0_sq)
    return omega, phi, amp, w0


def _timed(impl, inputs, n_steps, resync_every):
    """Run once; return tau, the wall time and the cores used (process CPU time / wall time)."""
    cpu0, t0 = time.process_time(), time.perf_counter()
    tau = impl.run(*inputs, n_steps, resync_every)
    wall = time.perf_counter() - t0
    return tau, wall, (time.process_time() - cpu0) / wall


def bench_n(n, cfg, rng, impls):
    """Warm up, then time every implementation on one ensemble of N terms.

    Returns
    -------
    results : list of dict
        One entry per implementation (sizes, times, rates, fraction fallen).
    agreement : dict
        Fraction of members with equal tau for each compared pair.
    """
    amp_factor = FALLING_FACTOR if cfg["falling"] else 1.0
    full = make_inputs(rng, cfg["members"], n, amp_factor, cfg["omega0_sq"])
    reduced = tuple(x[: cfg["direct_members"]] for x in full)
    size = {False: (full, cfg["steps"]), True: (reduced, cfg["direct_steps"])}
    R = cfg["resync_every"]
    warmup = {}
    for impl in impls:
        inputs, steps = size[impl.reduced]
        _, warmup[impl.key], _ = _timed(impl, inputs, min(steps, WARMUP_STEPS), R)
    times = {impl.key: [] for impl in impls}
    cores = {impl.key: [] for impl in impls}
    taus = {}
    for _ in range(cfg["repeat"]):  # interleaved, so slow drifts of the machine hit all alike
        for impl in impls:
            inputs, steps = size[impl.reduced]
            tau, seconds, used = _timed(impl, inputs, steps, R)
            if impl.key in taus and not np.array_equal(tau, taus[impl.key]):
                raise RuntimeError(f"{impl.key} gave different tau on a repeated run")
            taus[impl.key] = tau
            times[impl.key].append(seconds)
            cores[impl.key].append(used)
    results = []
    for impl in impls:
        inputs, steps = size[impl.reduced]
        tau = taus[impl.key]
        best_run = int(np.argmin(times[impl.key]))
        best = times[impl.key][best_run]
        member_steps = int(tau.sum())
        rate = member_steps / best
        results.append({
            "n_sines": n,
            "model": impl.model,
            "implementation": impl.name,
            "reduced_size": impl.reduced,
            "members": int(tau.size),
            "steps": steps,
            "member_steps": member_steps,
            "warmup_s": warmup[impl.key],
            "times_s": times[impl.key],
            "best_s": best,
            "cores_used": cores[impl.key][best_run],
            "member_steps_per_s": rate,
            "term_halfsteps_per_s": 2 * n * rate,
            "fell_fraction": float(np.mean(tau < steps)),
        })
    agreement = {}
    if "linear/" + SHIPPED in taus:
        lin = {k.split("/", 1)[1]: v for k, v in taus.items() if k.startswith("linear/")}
        agreement.update({
            " vs ".join(pair): _agree(lin[pair[0]], lin[pair[1]])
            for pair in (INTERPOLATED_PAIR, RECURRENCE_PAIR, DIRECT_PAIR, (SHIPPED, "taichi-recurrence"))
        })
        clipped = np.minimum(lin[SHIPPED][: cfg["direct_members"]], cfg["direct_steps"])
        agreement[f"{SHIPPED} (clipped) vs taichi-direct"] = _agree(clipped, lin["taichi-direct"])
    if "nonlinear/" + SHIPPED in taus:
        nl = {k.split("/", 1)[1]: v for k, v in taus.items() if k.startswith("nonlinear/")}
        for a, b in (INTERPOLATED_PAIR, RECURRENCE_PAIR, (SHIPPED, "numba-best-interpolated-poly"),
                     ("taichi-recurrence", "numba-best-recurrence-poly")):
            agreement[f"nonlinear {a} vs {b}"] = _agree(nl[a], nl[b])
    return results, agreement


def _agree(a, b):
    return float(np.mean(a == b))


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--members", type=int, help=f"ensemble size M (default {FULL['members']})")
    p.add_argument("--n-sines", type=lambda s: [int(x) for x in s.split(",")],
                   help="comma-separated list of N (default 1,10,100; 1,10 with --quick)")
    p.add_argument("--steps", type=int, help=f"RK4 steps per member (default {FULL['steps']})")
    p.add_argument("--direct-members", type=int,
                   help="members for the two direct implementations (default all)")
    p.add_argument("--direct-steps", type=int,
                   help="steps for the two direct implementations (default steps // 20)")
    p.add_argument("--repeat", type=int,
                   help=f"timed runs per implementation (default {FULL['repeat']})")
    p.add_argument("--resync-every", type=int, default=DEFAULTS.resync_every,
                   help="recurrence resync period in steps (default: taichi_pend's, %(default)s)")
    p.add_argument("--falling", action="store_true",
                   help=f"amplitude {FALLING_FACTOR} A_c and omega0^2 = {FALLING_OMEGA0_SQ}: "
                        "members fall (default: amplitude A_c, omega0^2 = 1, all survive)")
    p.add_argument("--omega0-sq", type=float, help="override omega0^2 (1/s^2)")
    p.add_argument("--models", choices=("linear", "nonlinear", "both"), default="linear",
                   help="the linear model's rows (default), the nonlinear model's (sin theta: "
                        "taichi-interpolated, taichi-recurrence and the Numba peers with libm's and "
                        "taichi_pend's sine), or both side by side in one run, interleaved")
    p.add_argument("--threads", type=int, help="CPU threads for Taichi and Numba (default all)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quick", action="store_true", help="tiny sizes: a smoke test")
    p.add_argument("--fig1", action="store_true",
                   help="also time the paper's full Fig. 1 diagram through taichi_pend.scan in a "
                        "fresh process with Taichi's offline cache off (compilation included)")
    p.add_argument("--json", default="benchmark.json", help="output file (default benchmark.json)")
    return p.parse_args(argv)


def config(args) -> dict:
    """Resolve defaults (``--quick`` or full sizes; explicit options win)."""
    base = QUICK if args.quick else FULL
    cfg = {k: getattr(args, k) if getattr(args, k) is not None else base.get(k)
           for k in ("members", "steps", "n_sines", "direct_members", "direct_steps", "repeat")}
    if cfg["direct_members"] is None:
        cfg["direct_members"] = cfg["members"]
    if cfg["direct_steps"] is None:
        cfg["direct_steps"] = max(1, cfg["steps"] // 20)
    cfg["direct_members"] = min(cfg["direct_members"], cfg["members"])
    for key in ("members", "steps", "direct_members", "direct_steps", "repeat"):
        if cfg[key] < 1:
            raise SystemExit(f"--{key.replace('_', '-')} must be >= 1")
    if not cfg["n_sines"] or min(cfg["n_sines"]) < 1:
        raise SystemExit("--n-sines must list numbers of terms >= 1")
    if args.omega0_sq is not None:
        w0 = args.omega0_sq
    else:
        w0 = FALLING_OMEGA0_SQ if args.falling else 1.0
    cfg.update(resync_every=args.resync_every, falling=args.falling,
               amplitude_over_a_c=FALLING_FACTOR if args.falling else 1.0, omega0_sq=w0,
               dt=DT, theta0=THETA0, dtheta0=DTHETA0, omega_min=OMEGA_MIN, omega_max=OMEGA_MAX,
               models=("linear", "nonlinear") if args.models == "both" else (args.models,),
               precision="float64", threads=args.threads, seed=args.seed,
               quick=args.quick)
    return cfg


#: (key, numerator, denominator, column title) of the printed ratios of the linear model
RATIOS = (
    ("shipped_over_numba_same_algorithm", SHIPPED, "numba-best-interpolated", "interp / numba-interp"),
    ("shipped_over_numba_best_recurrence", SHIPPED, "numba-best-recurrence", "interp / numba-recur"),
    ("shipped_over_numba_naive", SHIPPED, "numba-naive-direct", "interp / numba-naive"),
    ("recurrence_over_numba_best_recurrence", "taichi-recurrence", "numba-best-recurrence",
     "recur / numba-recur"),
)
#: ... and of the nonlinear model: (key, numerator, denominators (the fastest of them counts),
#: column title), each a (model, implementation)
NL_RATIOS = (
    ("nonlinear_over_linear", ("nonlinear", SHIPPED), (("linear", SHIPPED),), "nl / linear (interp)"),
    ("nonlinear_over_linear_recurrence", ("nonlinear", "taichi-recurrence"), (("linear", "taichi-recurrence"),),
     "nl / linear (recur)"),
    ("nonlinear_over_best_numba", ("nonlinear", SHIPPED), tuple(("nonlinear", x) for x in NONLINEAR_NUMBA),
     "nl / best numba-nl"),
    ("nonlinear_over_best_numba_libm", ("nonlinear", SHIPPED),
     tuple(("nonlinear", x) for x in NONLINEAR_NUMBA if not x.endswith("-poly")), "nl / best numba-nl libm"),
)


def ratios(results) -> list:
    """Rates of the Taichi paths over their Numba peers and of the nonlinear model over the
    linear one, per N (see ``RATIOS`` and ``NL_RATIOS``; those whose rows did not run are left
    out)."""
    out = []
    for n in sorted({r["n_sines"] for r in results}):
        rate = {(r["model"], r["implementation"]): r["member_steps_per_s"] for r in results if r["n_sines"] == n}
        row = {"n_sines": n}
        if ("linear", SHIPPED) in rate:
            row.update({key: rate["linear", a] / rate["linear", b] for key, a, b, _ in RATIOS})
        for key, a, bs, _ in NL_RATIOS:
            if a in rate and all(b in rate for b in bs):
                row[key] = rate[a] / max(rate[b] for b in bs)
        out.append(row)
    return out


def steal_ticks():
    """(steal, total) CPU ticks of /proc/stat's "cpu" line (None where there is none)."""
    try:
        with open("/proc/stat") as fh:
            fields = [int(x) for x in fh.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


def steal_fraction(before, after):
    """The share of CPU time the hypervisor took from this machine between two ``steal_ticks``."""
    if before is None or after is None or after[1] <= before[1]:
        return None
    return (after[0] - before[0]) / (after[1] - before[1])


def _loads(values):
    return "/".join(f"{v:.2f}" for v in values)


def format_report(report) -> str:
    """The printed summary: ratios first, then the throughput table and the tau agreement."""
    m, c = report["machine"], report["config"]
    lines = [
        f"taichi_pend CPU benchmark: {m['cpu_model']}, {m['cpus_usable']} usable cores, "
        f"taichi {m['taichi']} ({m['taichi_threads']} threads), numba {m['numba']} "
        f"({m['numba_threads']} threads, {m['numba_threading_layer']})",
        f"{' and '.join(c['models'])} model{'s' if len(c['models']) > 1 else ''}, float64, "
        f"dt={c['dt']:g} s, resync every {c['resync_every']} steps, "
        f"amplitude {c['amplitude_over_a_c']:g} A_c, omega0^2={c['omega0_sq']:g}, "
        f"best of {c['repeat']}; load average (1, 5, 15 min) before "
        f"{_loads(m['loadavg_before'])}, after {_loads(m['loadavg_after'])}; steal "
        + (f"{100 * m['steal_fraction']:.1f} %" if m.get("steal_fraction") is not None else "unknown")
        + " (/proc/stat, over the run)",
    ]
    for title, table in (("linear model", RATIOS), ("nonlinear model (nl)", NL_RATIOS)):
        keys = [(key, head) for key, *_, head in table if all(key in r for r in report["ratios"])]
        if not keys:
            continue
        lines += [
            "",
            f"Ratios of member-steps/s, {title} (> 1: taichi_pend faster; interp = "
            "taichi-interpolated, the shipped default)",
            f"{'N':>5}  " + "  ".join(f"{head:>24}" for _, head in keys),
        ]
        for r in report["ratios"]:
            lines.append(f"{r['n_sines']:>5}  " + "  ".join(f"{r[key]:>24.2f}" for key, _ in keys))
    lines += [
        "",
        f"{'N':>5}  {'model':<9} {'implementation':<28} {'members':>8} {'steps':>7} {'member-steps/s':>15} "
        f"{'term-halfsteps/s':>17} {'warm-up s':>10} {'best s':>8} {'cores':>6} {'fell':>6}",
    ]
    for r in sorted(report["results"], key=lambda r: r["n_sines"]):
        name = r["implementation"] + ("*" if r["reduced_size"] else "")
        lines.append(
            f"{r['n_sines']:>5}  {r['model']:<9} {name:<28} {r['members']:>8} {r['steps']:>7} "
            f"{r['member_steps_per_s']:>15.3e} {r['term_halfsteps_per_s']:>17.3e} "
            f"{r['warmup_s']:>10.2f} {r['best_s']:>8.3f} {r['cores_used']:>6.2f} "
            f"{r['fell_fraction']:>6.3f}")
    lines += [
        f"* direct implementations run on {c['direct_members']} members x "
        f"{c['direct_steps']} steps (rates are per member-step, so comparable)",
        "cores: process CPU time / wall time of the best run; below the thread count when other "
        "processes compete for the CPU",
    ]
    idle = [f"{r['model']} {r['implementation']} (N={r['n_sines']}): {r['cores_used']:.2f}"
            for r in report["results"] if r["implementation"].startswith("taichi")
            and r["cores_used"] < IDLE_THREADS_FRACTION * m["taichi_threads"]]
    if idle:
        lines.append(
            f"note: cores used of {m['taichi_threads']} Taichi threads: {', '.join(idle)}; "
            f"Taichi's CPU backend gives a thread >= {TAICHI_CPU_CHUNK} consecutive iterations "
            "of a parallel loop, so small loops leave threads idle")
    lines += [
        "",
        "Agreement of tau (fraction of members equal)",
    ]
    for a in report["agreement"]:
        pairs = ", ".join(f"{k}: {v:.4f}" for k, v in a.items() if k != "n_sines")
        lines.append(f"{a['n_sines']:>5}  {pairs}")
    return "\n".join(lines)


FIG1_SCRIPT = """
import json, sys, time
t0 = time.perf_counter()
import numpy as np
import taichi_pend as tp
tp.init("cpu", offline_cache=False)
ds = tp.scan(omega_min=np.arange(100, 301, 10), omega_max=np.arange(400, 601, 10), n_sines=100,
             length=9.8, amplitude="critical", n_runs=100, seed=0, keep_tau=True, progress=False)
wall = time.perf_counter() - t0
print(json.dumps({"wall_s": wall, "member_steps": int(ds.tau.sum()), "cells": int(ds.p.size),
                  "members": int(ds.tau.size), "p_mean": float(ds.p.mean())}))
"""


def dgemm_probe(n: int = 2000) -> float:
    """Machine-speed probe: float64 matmul GFLOP/s right now (BLAS with its default threads).

    Shared machines drift by tens of percent over minutes; this number lets timings taken at
    different moments be compared."""
    rng = np.random.default_rng(0)
    a, b = rng.random((n, n)), rng.random((n, n))
    a @ b
    t = time.perf_counter()
    a @ b
    return 2 * n**3 / (time.perf_counter() - t) / 1e9


def fig1() -> dict:
    """The Fig. 1 diagram (441 cells x 100 runs, N = 100, tau_max = 1e5) in a fresh process."""
    out = subprocess.run([sys.executable, "-c", FIG1_SCRIPT], check=True, capture_output=True,
                         text=True)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["rate"] = result["member_steps"] / result["wall_s"]
    return result


def main(argv=None) -> dict:
    """Run the benchmark, print the summary, write the JSON report and return it as a dict.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``); see ``--help``.

    Returns
    -------
    dict
        ``machine``, ``config``, ``ratios``, ``results`` and ``agreement``, as in the JSON.
    """
    args = parse_args(argv)
    cfg = config(args)
    numba = numba_peers.require_numba()
    taichi_pend.init("cpu", threads=cfg["threads"])
    if cfg["threads"] is not None:
        numba.set_num_threads(cfg["threads"])
    impls = implementations(cfg["models"])
    load_before = os.getloadavg()
    steal_before = steal_ticks()
    rng = np.random.default_rng(cfg["seed"])
    results, agreement = [], []
    for n in cfg["n_sines"]:
        res, agree = bench_n(n, cfg, rng, impls)
        results += res
        agreement.append({"n_sines": n, **agree})
    machine = machine_info(numba)
    # other processes on the machine skew the timings; the load average says whether there were
    machine.update(loadavg_before=load_before, loadavg_after=os.getloadavg(),
                   steal_fraction=steal_fraction(steal_before, steal_ticks()), dgemm_gflops=dgemm_probe())
    report = {"machine": machine, "config": cfg, "ratios": ratios(results),
              "results": results, "agreement": agreement}
    print(format_report(report))
    print(f"machine-speed probe: float64 matmul {machine['dgemm_gflops']:.1f} GFLOP/s")
    if args.fig1:
        report["fig1"] = fig1()
        f = report["fig1"]
        print(f"\nFig. 1 diagram through taichi_pend.scan ({f['cells']} cells x 100 runs, N = 100, "
              f"tau_max = 1e5, compilation included): {f['wall_s']:.1f} s wall, "
              f"{f['member_steps']:.3e} member-steps, {f['rate']:.3e} member-steps/s")
    Path(args.json).write_text(json.dumps(report, indent=2))
    print(f"\nwrote {args.json}")
    return report


if __name__ == "__main__":
    main()
