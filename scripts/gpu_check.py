"""Check a GPU (or any arch) against the CPU lanes layout, and time the paper's Fig. 1 panel.

    python scripts/gpu_check.py                   # CUDA, the full check (under 5 minutes on one GPU)
    python scripts/gpu_check.py --arch cpu --quick   # a dry run of the script on the CPU (a minute)

1. Correctness, member by member.  One random ensemble (l = g, omega_i ~ U[100, 600] rad/s,
   ragged N: half the members at N = 10 and half at 100, amplitudes 0.6-1.0 A_c so that about
   60 % of the members fall, between steps 6e4 and 9e4) is integrated on the chosen arch by the member layout (the GPU's
   default) and, where that arch runs it, the lanes layout, for both models and precisions, and
   on the CPU by the lanes layout (the CPU's default, tested against the NumPy reference).  The
   lanes layout off the CPU runs 2e4 steps only (a GPU thread per batch of 16 members goes
   through them one after another), against a CPU run of as many steps.
   float64: every member's survival time equal and its final angle within 1e-9 relative
   (1e-12 absolute).  float32: the survival probability within a 4-sigma binomial band of the
   CPU's float32 one, overall and per N, and >= 95 % of the members with the same fate.
2. Speed.  The Fig. 1 panel, ``tp.scan`` on the arch: 21 x 21 cells omega_min = 100..300,
   omega_max = 400..600 rad/s (step 10), N = 100, l = g, A = A_c, 100 runs per cell (44,100
   members) over 1e5 steps, in float64 and float32 (linear model; ``--panel-model`` adds the
   nonlinear one).  Kernel time is the time spent in the engine's kernel launches (each followed
   by a ``ti.sync``), after a small warm-up scan that compiles them; member-steps/s counts the
   steps members actually integrate (the sum of their tau).

Prints a table; the exit status is 1 if a check fails, 2 if the arch is not usable.  ``--quick``
shrinks everything (a 3 x 3 panel of 20 runs over 5000 steps: not the Fig. 1 panel, and said so).

Time: the first run compiles about ten kernels (on the CPU here a member-layout kernel for
N = 10 and 100 takes ~16 s to compile; CUDA was never tried), the progress lines say how long
each stage takes; Taichi's offline cache makes a second run faster.  ``--skip-lanes`` and
``--models linear`` shorten it.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time

import numpy as np

import taichi_pend as tp
from taichi_pend._engine import _driver, _runtime, integrate, prepare_members

#: length l (m), amplitude range (A / A_c) and theta0 (rad) of the correctness ensemble: chosen so
#: that about 60 % of the members fall, spread over the horizon (l = g: between 6e4 and 9e4 steps)
#: ``lanes_steps``: steps of the lanes layout off the CPU (a GPU thread per batch of 16 members
#: works through them one after another: too slow for the full horizon within the time budget)
FULL = dict(members=2048, steps=100_000, lanes_steps=20_000, n_sines=(10, 100), length=9.8, ratio=(0.6, 1.0),
            theta0=None, panel_step=10.0, panel_runs=100, panel_steps=100_000)
QUICK = dict(members=256, steps=5000, lanes_steps=5000, n_sines=(10, 40), length=0.05, ratio=(0.9, 1.3),
             theta0=0.3, panel_step=100.0, panel_runs=20, panel_steps=5000)
THETA_RTOL, THETA_ATOL = 1e-9, 1e-12
MODELS = ("linear", "nonlinear")
PRECISIONS = ("float64", "float32")


def band(p1, p2, n1, n2, k=4.0):
    """k-sigma band of the difference of two binomial proportions (pooled p, floored at 1/n)."""
    pbar = (p1 * n1 + p2 * n2) / (n1 + n2)
    return k * np.sqrt(max(pbar * (1 - pbar), 1.0 / min(n1, n2)) * (1 / n1 + 1 / n2))


def ensemble(members: int, n_sines, length: float, ratio, seed: int = 12):
    """Random pendulums of length ``length`` (m) with A / A_c ~ U[ratio]: (omega, phi,
    amplitude, omega0_sq, n_sines)."""
    rng = np.random.default_rng(seed)
    n = np.resize(np.asarray(n_sines, dtype=np.int32), members)
    rng.shuffle(n)
    n_max = int(n.max())
    omega = rng.uniform(100.0, 600.0, (members, n_max))
    phi = rng.uniform(-np.pi, np.pi, (members, n_max))
    a_c = tp.critical_amplitude(omega_min=100.0, omega_max=600.0, n_sines=n, length=length)
    return omega, phi, rng.uniform(*ratio, members) * a_c, np.full(members, 9.8 / length), n


def init(arch: str) -> str:
    used = tp.init(arch)
    if used != arch:
        raise RuntimeError(f"asked for {arch}, got {used}")
    return used


@contextlib.contextmanager
def kernel_timer():
    """Time every engine kernel launch (with a ``ti.sync`` after it); yields a one-element list
    holding the seconds spent."""
    ti = _runtime._ti()
    spent = [0.0]
    names = ("get_advance_kernel", "get_lanes_kernel", "get_resync_kernel")
    real = {name: getattr(_driver, name) for name in names}

    def wrap(get):
        def timed_get(*args):
            kernel = get(*args)

            def timed(*kargs):
                start = time.perf_counter()
                out = kernel(*kargs)
                ti.sync()
                spent[0] += time.perf_counter() - start
                return out

            return timed

        return timed_get

    for name in names:
        setattr(_driver, name, wrap(real[name]))
    try:
        yield spent
    finally:
        for name in names:
            setattr(_driver, name, real[name])


def run_checks(arch: str, size: dict, skip_lanes: bool, models=MODELS):
    """The correctness rows: (check, layout, precision, model, ok, detail)."""
    omega, phi, amp, w0, n = ensemble(size["members"], size["n_sines"], size["length"], size["ratio"])
    start_angle = {} if size["theta0"] is None else {"theta0": size["theta0"]}
    members = prepare_members(omega, phi, amp, w0, n)
    n_values = tuple(sorted(set(int(v) for v in n)))
    results = {}
    init(arch)
    layouts = ("member",) if skip_lanes else ("member", "lanes")
    steps = {"member": size["steps"], "lanes": size["steps"] if arch == "cpu" else size["lanes_steps"]}
    for model in models:
        for precision in PRECISIONS:
            for layout in layouts:
                numerics = tp.Numerics(n_steps=steps[layout], model=model, precision=precision, **start_angle)
                start = time.perf_counter()
                try:
                    results[arch, layout, precision, model] = integrate(members, numerics, layout=layout,
                                                                        n_values=n_values)
                except Exception as exc:  # a layout the arch cannot run: reported, not fatal
                    results[arch, layout, precision, model] = exc
                print(f"  {arch} {layout:6s} {precision} {model:9s} {steps[layout]:6d} steps "
                      f"{time.perf_counter() - start:7.1f} s", flush=True)
    init("cpu")
    for model in models:
        for precision in PRECISIONS:
            for n_steps in sorted({steps[layout] for layout in layouts}):
                numerics = tp.Numerics(n_steps=n_steps, model=model, precision=precision, **start_angle)
                start = time.perf_counter()
                results["ref", precision, model, n_steps] = integrate(members, numerics, layout="lanes")
                print(f"  cpu  lanes  {precision} {model:9s} {n_steps:6d} steps {time.perf_counter() - start:7.1f} s "
                      "(reference)", flush=True)
    rows = []
    for model in models:
        for precision in PRECISIONS:
            for layout in layouts:
                ref = results["ref", precision, model, steps[layout]]
                res = results[arch, layout, precision, model]
                label = f"{arch} vs cpu lanes"
                if isinstance(res, Exception):
                    ok = layout == "lanes" and arch != "cpu"  # the lanes layout is optional off the CPU
                    rows.append((label, layout, precision, model, "n/a" if ok else "FAIL",
                                 f"did not run: {type(res).__name__}: {str(res).splitlines()[0][:60]}"))
                    continue
                if precision == "float64":
                    rows.append((label, layout, precision, model, *compare_float64(res, ref)))
                else:
                    rows.append((label, layout, precision, model, *compare_float32(res, ref, n)))
    return rows


def compare_float64(res, ref):
    same_tau = res.tau == ref.tau
    close = np.abs(res.theta - ref.theta) <= THETA_ATOL + THETA_RTOL * np.abs(ref.theta)
    rel = np.max(np.abs(res.theta - ref.theta) / np.maximum(np.abs(ref.theta), 1e-300))
    ok = bool(same_tau.all() and close.all())
    detail = (f"tau equal {same_tau.sum()}/{same_tau.size}, theta within 1e-9: {close.sum()}/{close.size} "
              f"(max rel {rel:.1e}), fell {ref.fell.mean():.2f}")
    return ("PASS" if ok else "FAIL"), detail


def compare_float32(res, ref, n):
    parts, ok = [], True
    for label, rows in [("all", np.ones(n.size, bool))] + [(f"N={v}", n == v) for v in np.unique(n)]:
        m = int(rows.sum())
        p1, p2 = 1 - res.fell[rows].mean(), 1 - ref.fell[rows].mean()
        tol = band(p1, p2, m, m)
        ok &= abs(p1 - p2) <= tol
        parts.append(f"{label}: p {p1:.3f}/{p2:.3f} +-{tol:.3f}")
    same = float(np.mean(res.fell == ref.fell))
    ok &= same >= 0.95
    parts.append(f"same fate {same:.3f}, tau equal {np.mean(res.tau == ref.tau):.3f}")
    return ("PASS" if ok else "FAIL"), "; ".join(parts)


def panel(arch: str, size: dict, models):
    """The Fig. 1 panel rows: (model, precision, layout, kernel s, wall s, member-steps, rate)."""
    init(arch)
    step = size["panel_step"]
    grid = dict(omega_min=np.arange(100.0, 300.0 + step / 2, step).tolist(),
                omega_max=np.arange(400.0, 600.0 + step / 2, step).tolist(),
                n_sines=100, length=9.8, amplitude="critical", n_runs=size["panel_runs"], seed=1)
    layout = "lanes" if arch == "cpu" else "member"
    rows = []
    for model in models:
        for precision in PRECISIONS:
            kw = dict(model=model, precision=precision, keep_tau=True, progress=False)
            tp.scan(**{**grid, "omega_min": grid["omega_min"][:1], "omega_max": grid["omega_max"][:1],
                       "n_runs": 8}, n_steps=1000, **kw)  # compiles the kernels
            with kernel_timer() as spent:
                start = time.perf_counter()
                ds = tp.scan(**grid, n_steps=size["panel_steps"], **kw)
                wall = time.perf_counter() - start
            steps = int(ds.tau.values.sum())
            rows.append((model, precision, layout, spent[0], wall, int(ds.tau.size), steps, steps / spent[0],
                         float(ds.p.mean())))
            print(f"  panel {model} {precision}: {spent[0]:.2f} s kernel, {wall:.2f} s wall", flush=True)
    return rows


def device_name(arch: str) -> str:
    if arch != "cuda":
        import platform

        return f"CPU ({platform.processor() or platform.machine()})"
    import subprocess

    try:
        return subprocess.run(["nvidia-smi", "--query-gpu=name", "--format=csv,noheader"], capture_output=True,
                              text=True, timeout=10, check=True).stdout.strip().splitlines()[0]
    except (OSError, IndexError, subprocess.SubprocessError):
        return "CUDA GPU (nvidia-smi not available)"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arch", choices=("cuda", "cpu"), default="cuda", help="arch to check (default cuda)")
    parser.add_argument("--quick", action="store_true", help="small sizes, for a dry run (not the Fig. 1 panel)")
    parser.add_argument("--members", type=int, help="members of the correctness ensemble")
    parser.add_argument("--steps", type=int, help="steps of the correctness runs")
    parser.add_argument("--skip-lanes", action="store_true", help="do not check the lanes layout on the arch")
    parser.add_argument("--models", choices=("linear", "nonlinear", "both"), default="both",
                        help="models of the correctness checks (default both)")
    parser.add_argument("--panel-model", choices=("linear", "nonlinear", "both"), default="linear")
    parser.add_argument("--no-panel", action="store_true", help="correctness checks only")
    args = parser.parse_args(argv)
    size = dict(QUICK if args.quick else FULL)
    if args.members:
        size["members"] = args.members
    if args.steps:
        size["steps"] = args.steps
    try:
        init(args.arch)
    except RuntimeError as exc:
        print(f"gpu_check: arch {args.arch!r} is not usable here: {exc}")
        return 2
    info = _runtime.runtime_info()
    began = time.perf_counter()
    print(f"gpu_check: arch={args.arch} ({device_name(args.arch)}), taichi {info['taichi_version']}, "
          f"taichi-pend {tp.__version__}{', QUICK sizes' if args.quick else ''}")
    lo, hi = size["ratio"]
    print(f"correctness: {size['members']} members x {size['steps']} steps (lanes layout off the CPU: "
          f"{size['lanes_steps']}), N = {size['n_sines']} (ragged), "
          f"dt = 1e-4 s, l = {size['length']} m, A = {lo}-{hi} A_c, omega ~ U[100, 600] rad/s, theta0 = "
          f"{'1 degree' if size['theta0'] is None else size['theta0']}")
    rows = run_checks(args.arch, size, args.skip_lanes, MODELS if args.models == "both" else (args.models,))
    panel_rows = [] if args.no_panel else panel(
        args.arch, size, MODELS if args.panel_model == "both" else (args.panel_model,))
    print()
    print(f"{'check':22s} {'layout':6s} {'precision':9s} {'model':9s} {'result':6s} detail")
    for check, layout, precision, model, result, detail in rows:
        print(f"{check:22s} {layout:6s} {precision:9s} {model:9s} {result:6s} {detail}")
    if panel_rows:
        cells = "21 x 21" if not args.quick else "3 x 3 (QUICK: not the Fig. 1 panel)"
        print()
        print(f"Fig. 1 panel on {args.arch}: {cells} cells x {size['panel_runs']} runs, N = 100, l = g, A = A_c, "
              f"{size['panel_steps']} steps (kernel s: time in the engine's launches, warm; wall s: tp.scan)")
        print(f"{'model':9s} {'precision':9s} {'layout':6s} {'kernel s':>9s} {'wall s':>8s} {'members':>8s} "
              f"{'member-steps':>13s} {'member-steps/s':>15s} {'mean p':>7s}")
        for model, precision, layout, kernel_s, wall, m, steps, rate, p in panel_rows:
            print(f"{model:9s} {precision:9s} {layout:6s} {kernel_s:9.3f} {wall:8.2f} {m:8d} {steps:13.4g} "
                  f"{rate:15.3g} {p:7.3f}")
        if not args.quick and args.arch == "cuda":
            f64 = [r for r in panel_rows if r[0] == "linear" and r[1] == "float64"]
            if f64:
                print(f"goal: the float64 panel in <= 1 s of kernel time on one H100: {f64[0][3]:.2f} s")
    failed = [r for r in rows if r[4] == "FAIL"]
    print(f"\n{len(rows) - len(failed)} of {len(rows)} checks passed or n/a, {len(failed)} failed; "
          f"{time.perf_counter() - began:.0f} s in all")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
