"""Compile time of the kernels, each specialisation from an empty Taichi cache, and what a first
run costs: old against new, side by side.

Two measurements, each in fresh processes with ``TI_OFFLINE_CACHE_FILE_PATH`` pointing at an
empty folder, so that nothing is served from Taichi's offline cache:

* ``kernels``: one small call per row of :data:`CALLS` (a few members, a few steps: the launch
  itself takes milliseconds), each compiling the kernels of one configuration.  The child times
  the first call of every kernel it builds (compilation and one tiny launch) and reports its
  specialisation; the LLVM bitcode the offline cache holds after the call is the size of the
  call's kernels.  Rows alternate the trees (``--baseline REV`` exported with ``git archive``,
  and this one).
* ``diagram``: ``taichi-pend diagram --quick`` from an empty cache and again with the cache
  that run left (warm), one after the other, ``--repeat`` times (median), per model: what a new
  user's first command costs.

Usage (from the repository's root)::

    python -m benchmarks.compile_time --baseline REV            # both tables
    python -m benchmarks.compile_time --only kernels            # this tree alone
    python -m benchmarks.compile_time --only diagram --repeat 3 --baseline REV
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

from .shared_excitation import export, run_script

ROOT = Path(__file__).resolve().parents[1]

#: (label, model, precision, layout, scheme, damped, own sine): the calls of the ``kernels``
#: table.  scheme: "summed" (N = 1: f summed at every half step), "interpolated" (N = 20) or
#: "direct"; own sine: the package's float64 sines as off the CPU (``libm=False``).
CALLS = (
    ("lanes", "linear", "float64", "lanes", "interpolated", False, False),
    ("lanes summed", "linear", "float64", "lanes", "summed", False, False),
    ("lanes", "nonlinear", "float64", "lanes", "interpolated", False, False),
    ("lanes summed", "nonlinear", "float64", "lanes", "summed", False, False),
    ("lanes", "nonlinear", "float32", "lanes", "interpolated", False, False),
    ("lanes damped", "linear", "float64", "lanes", "interpolated", True, False),
    ("lanes damped", "nonlinear", "float64", "lanes", "interpolated", True, False),
    ("lanes own sine", "nonlinear", "float64", "lanes", "interpolated", False, True),
    ("member", "linear", "float64", "member", "interpolated", False, False),
    ("member", "nonlinear", "float64", "member", "interpolated", False, False),
    ("member own sine", "nonlinear", "float32", "member", "interpolated", False, True),
    ("direct", "nonlinear", "float64", "member", "direct", False, False),
)

#: What the child of the ``kernels`` table runs: one call, every kernel's first call timed.
CHILD = textwrap.dedent("""
    import json, sys, time
    import numpy as np
    import taichi_pend as tp
    from taichi_pend._engine import integrate, prepare_members
    try:  # the layouts' subpackages
        from taichi_pend._engine import _layout as sines
        from taichi_pend._engine._lanes import _kernels as lanes
        from taichi_pend._engine._member import _run as member
    except ImportError:  # a baseline from before them
        from taichi_pend._engine import _driver as sines, _lanes_kernels as lanes, _member_kernels as member
    model, precision, layout, scheme, damped, own = sys.argv[1:7]
    damped, own = damped == "1", own == "1"
    timings = []

    def friction(spec):  # whether the kernel has the friction term (KernelSpec.reads; before it, .damped)
        return "damping" in getattr(spec, "reads", ()) or getattr(spec, "damped", False)

    def timed(build, kind):
        def wrapped(*args, **kwargs):
            kernel = build(*args, **kwargs)
            spec = args[0] if kind != "resync" else None
            label = kind if spec is None else (
                f"{kind} {spec.model} {spec.precision} points={spec.points} damped={friction(spec)} "
                f"libm={spec.libm}" + (f" N={spec.n_sines} group={spec.group}" if spec.n_sines else ""))
            first = [True]

            def call(*a):
                t0 = time.perf_counter()
                out = kernel(*a)
                if first[0]:
                    first[0] = False
                    timings.append({"kernel": label, "seconds": time.perf_counter() - t0})
                return out
            return call
        return wrapped

    lanes.build_advance = timed(lanes.build_advance, "lanes")
    lanes.build_resync = timed(lanes.build_resync, "resync")
    member.build_recurrence = timed(member.build_recurrence, "member")
    member.build_direct = timed(member.build_direct, "direct")
    if own:
        sines.libm_sines = lambda arch: False
    tp.init("cpu")
    n = 1 if scheme == "summed" else 20
    rng = np.random.default_rng(0)
    M = 32
    omega, phi = rng.uniform(300.0, 600.0, (M, n)), rng.uniform(-np.pi, np.pi, (M, n))
    members = prepare_members(omega, phi, np.full(M, 150.0), 1.0, damping=0.5 if damped else 0.0)
    numerics = tp.Numerics(n_steps=200, model=model, precision=precision,
                           method="direct" if scheme == "direct" else "recurrence")
    t0 = time.perf_counter()
    integrate(members, numerics, layout=layout)
    total = time.perf_counter() - t0
    print(json.dumps({"file": tp.__file__, "kernels": timings, "seconds": total}))
""")


def _cache_bytes(folder: Path) -> int:
    """Bytes of the kernels in a Taichi offline cache folder (its .tic files: LLVM bitcode and metadata)."""
    return sum(f.stat().st_size for f in folder.rglob("*.tic"))


def kernel_call(tree: Path, call: tuple) -> dict:
    """One row of :data:`CALLS` in a fresh process on ``tree`` with an empty cache."""
    _, model, precision, layout, scheme, damped, own = call
    with tempfile.TemporaryDirectory() as cache:
        args = [model, precision, layout, scheme, "1" if damped else "0", "1" if own else "0"]
        result = run_script(tree, CHILD, args, str(call), env={"TI_OFFLINE_CACHE_FILE_PATH": cache})
        result["bitcode"] = _cache_bytes(Path(cache))
    return result


def diagram_times(tree: Path, model: str, repeat: int) -> tuple[list, list]:
    """``taichi-pend diagram --quick`` cold (empty cache) and warm (the cache of that run), in
    turn, ``repeat`` times: (cold seconds, warm seconds)."""
    cold, warm = [], []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            env = {**os.environ, "PYTHONPATH": str(tree), "TI_OFFLINE_CACHE_FILE_PATH": str(Path(tmp) / "cache")}
            cmd = [sys.executable, "-m", "taichi_pend", "diagram", "--quick", "--model", model, "--out",
                   str(Path(tmp) / "d.png")]
            for times in (cold, warm):
                t0 = time.perf_counter()
                subprocess.run(cmd, env=env, check=True, capture_output=True, cwd=tmp)
                times.append(time.perf_counter() - t0)
    return cold, warm


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--baseline", help="git revision to compare with (default: this tree alone)")
    p.add_argument("--only", choices=("kernels", "diagram", "both"), default="both")
    p.add_argument("--repeat", type=int, default=3, help="diagram: cold/warm pairs per tree (median; default 3)")
    p.add_argument("--calls", help="kernels: comma-separated row numbers of CALLS (default all)")
    p.add_argument("--models", choices=("linear", "nonlinear", "both"), default="both", help="diagram: the models")
    p.add_argument("--json", help="write the results to this file")
    args = p.parse_args(argv)
    if args.repeat < 1:
        p.error("--repeat must be >= 1")
    calls = list(CALLS) if not args.calls else [CALLS[int(i)] for i in args.calls.split(",")]
    out = {"kernels": [], "diagram": []}
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"new": ROOT}
        if args.baseline:
            (Path(tmp) / "old").mkdir()
            trees = {"old": export(args.baseline, Path(tmp) / "old"), "new": ROOT}
        if args.only in ("kernels", "both"):
            for call in calls:
                res = {label: kernel_call(tree, call) for label, tree in trees.items()}
                out["kernels"].append({"call": call, **res})
                times = ", ".join(f"{k} {v['seconds']:.1f} s" for k, v in res.items())
                print(f"  {call[0]} {call[1]} {call[2]}: {times}", flush=True)
        if args.only in ("diagram", "both"):
            for model in (("linear", "nonlinear") if args.models == "both" else (args.models,)):
                res = {label: diagram_times(tree, model, args.repeat) for label, tree in trees.items()}
                out["diagram"].append({"model": model, **res})
                print(f"  diagram --quick {model}: " + ", ".join(
                    f"{k} cold {statistics.median(c):.1f} s warm {statistics.median(w):.1f} s"
                    for k, (c, w) in res.items()), flush=True)
    labels = list(trees)
    print(f"\nbaseline {args.baseline or '(none)'}; load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if out["kernels"]:
        print("\nFirst call of each configuration in a fresh process, Taichi's cache empty (the compilation, the "
              "runtime's start and the workspace; the launch takes milliseconds)")
        head = " | ".join(f"{k} s | {k} bitcode" for k in labels)
        print(f"| call | model | precision | {'new/old time | ' if len(labels) == 2 else ''}{head} |")
        print("|---|---|---|" + ("---|" if len(labels) == 2 else "") + "---|---|" * len(labels))
        for row in out["kernels"]:
            label, model, precision = row["call"][:3]
            ratio = f"{row['new']['seconds'] / row['old']['seconds']:.2f} | " if len(labels) == 2 else ""
            cells = " | ".join(f"{row[k]['seconds']:.1f} | {row[k]['bitcode'] / 1024:.0f} KiB" for k in labels)
            print(f"| {label} | {model} | {precision} | {ratio}{cells} |")
        print("\nEach kernel's first call (this tree)")
        print("| kernel | seconds |\n|---|---|")
        for row in out["kernels"]:
            for k in row["new"]["kernels"]:
                print(f"| {k['kernel']} | {k['seconds']:.2f} |")
    if out["diagram"]:
        print(f"\n`taichi-pend diagram --quick`, median of {args.repeat} (cold: empty cache; warm: its cache)")
        print("| model | " + " | ".join(f"{k} cold − warm | {k} cold | {k} warm" for k in labels) + " |")
        print("|---|" + "---|---|---|" * len(labels))
        for row in out["diagram"]:
            cells = []
            for k in labels:
                c, w = statistics.median(row[k][0]), statistics.median(row[k][1])
                cells.append(f"{c - w:.1f} s | {c:.1f} s | {w:.1f} s")
            print(f"| {row['model']} | " + " | ".join(cells) + " |")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, default=str))
    return out


if __name__ == "__main__":
    main()
