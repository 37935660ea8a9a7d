"""Old against new, side by side: the paper's experiments before and after one excitation is
shared by every pendulum that has it.

The cells of a scan that differ only in amplitude, epsilon or length have the same members'
terms (common random numbers), and so do the amplitudes of a threshold search: the package
integrates their pendulums from one computation of s(t) = sum_i sin(omega_i t + phi_i), f = A s
(``taichi_pend._engine._members.excitations``).  This script times each experiment with two
source trees of the package in turn:

* ``old``: the package at ``--baseline`` (a git revision, exported with ``git archive`` into a
  temporary folder), before the change;
* ``new``: this tree.

Each run is a fresh process that imports the tree, runs the experiment once at its quick size
(compilation, workspace; reported as warm-up) and then times it at full size (or ``--quick``):
``tp.scan(**tp.experiment_config(name), keep_tau=True)`` for fig1, fig3, fig4 and fig5a,
``tp.thresholds(**tp.experiment_config("thresholds"))`` for the search of every member's
threshold.  The runs of a row alternate old, new, old, new, ... (``--repeat`` each; the best time
is reported).  Fig. 1 shares nothing (one amplitude per cell at four N): it shows what the
grouped kernels cost where there is nothing to share.

The table gives, per experiment and model: new/old speed (old time over new time) first, the
two times, the member-steps (the sum of tau; a threshold search has none), and how many
members' results differ between the trees: the kernels now form f = A s where they formed
sum_i A sin, so a member may fall a step earlier or later where it stands on the edge of a
fall (tau, and a cell's p with it; for a search A_star and its status).  The steal time
(/proc/stat) of the run is printed with the load average.

Usage (from the repository's root)::

    python -m benchmarks.shared_excitation --baseline REV                 # full size, linear
    python -m benchmarks.shared_excitation --baseline REV --models both --only fig3,fig4
    python -m benchmarks.shared_excitation --baseline REV --quick         # smoke test
    python -m benchmarks.shared_excitation --baseline REV --layout member --only fig5a,thresholds

``--layout member`` runs the scans and searches through the member layout (one thread per row
of pendulums, a GPU's default) on the CPU.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import numpy as np

from .benchmark import steal_fraction, steal_ticks

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = ("fig1", "fig3", "fig4", "fig5a", "thresholds")

#: What the child process runs: the experiment at its quick size (warm-up), then timed.
CHILD = textwrap.dedent("""
    import functools, json, sys, time
    import numpy as np
    import taichi_pend as tp
    name, model, quick, out, layout = sys.argv[1], sys.argv[2], sys.argv[3] == "1", sys.argv[4], sys.argv[5]
    if layout == "member":  # the GPU's layout on the CPU: scans and searches integrate through it
        from taichi_pend._engine import integrate
        from taichi_pend._scan import _chunks, _thresholds
        member = functools.partial(integrate, layout="member")
        _chunks.integrate = _thresholds.integrate = member
        try:  # where the search's criteria have a module of their own (_criteria)
            from taichi_pend._scan import _criteria
            _criteria.integrate = member
        except ImportError:
            pass

    def run(q):
        cfg = tp.experiment_config(name, quick=q, model=model)
        if name == "thresholds":
            return tp.thresholds(**cfg)
        return tp.scan(**cfg, keep_tau=True)

    t0 = time.perf_counter()
    run(True)
    t1 = time.perf_counter()
    ds = run(quick)
    t2 = time.perf_counter()
    if name == "thresholds":
        np.savez(out, a=ds.A_star.values, b=ds.bracket_status.values)
        steps = None
    else:
        np.savez(out, a=ds.tau.values, b=ds.p.values)
        steps = int(ds.tau.values.sum())
    print(json.dumps({"file": tp.__file__, "warmup": t1 - t0, "seconds": t2 - t1, "member_steps": steps}))
""")


def export(rev: str, into: Path) -> Path:
    """The source tree of revision ``rev`` of this repository, in ``into``."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into


def run_script(tree: Path, script: str, args: list, what: str, env: dict | None = None) -> dict:
    """Run ``script`` (Python source) with ``args`` in a fresh process that imports the package
    from ``tree`` (and ``env`` added to the environment); its last line of output, JSON with the
    ``file`` of the package it imported (checked to lie in ``tree``)."""
    env = {**os.environ, "PYTHONPATH": str(tree), **(env or {})}
    proc = subprocess.run([sys.executable, "-c", script, *args], env=env, capture_output=True, text=True, cwd=tree)
    if proc.returncode:
        raise RuntimeError(f"{what} in {tree} failed:\n{proc.stderr[-3000:]}")
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    if not result["file"].startswith(str(tree)):
        raise RuntimeError(f"the child imported {result['file']}, not the tree {tree}")
    return result


def run_child(tree: Path, name: str, model: str, quick: bool, out: Path, layout: str = "lanes") -> dict:
    return run_script(tree, CHILD, [name, model, "1" if quick else "0", str(out), layout], f"{name} ({model})")


def differences(old: Path, new: Path, name: str) -> str:
    a, b = np.load(old), np.load(new)
    if name == "thresholds":
        moved = ~((a["a"] == b["a"]) | (np.isnan(a["a"]) & np.isnan(b["a"])))
        status = int(np.count_nonzero(a["b"] != b["b"]))
        return f"{int(moved.sum())} of {moved.size} A*; {status} statuses"
    tau = int(np.count_nonzero(a["a"] != b["a"]))
    cells = int(np.count_nonzero(a["b"] != b["b"]))
    return f"{tau} of {a['a'].size} tau; p in {cells} of {a['b'].size} cells"


def main(argv=None) -> list:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--baseline", required=True, help="git revision of the package before the change")
    p.add_argument("--models", choices=("linear", "nonlinear", "both"), default="linear")
    p.add_argument("--only", default=",".join(EXPERIMENTS), help=f"experiments, of {', '.join(EXPERIMENTS)}")
    p.add_argument("--repeat", type=int, default=1, help="timed runs of each tree per row (best reported)")
    p.add_argument("--quick", action="store_true", help="the experiments' quick sizes: a smoke test")
    p.add_argument("--layout", choices=("lanes", "member"), default="lanes",
                   help="the kernels' layout: lanes (the CPU's default) or member (a GPU's, here on the CPU)")
    p.add_argument("--json", help="write the rows to this file")
    args = p.parse_args(argv)
    names = [n for n in args.only.split(",") if n]
    unknown = sorted(set(names) - set(EXPERIMENTS))
    if unknown:
        p.error(f"--only: unknown experiments {unknown}; choose from {', '.join(EXPERIMENTS)}")
    if args.repeat < 1:
        p.error("--repeat must be >= 1")
    models = ("linear", "nonlinear") if args.models == "both" else (args.models,)
    rows = []
    before = steal_ticks()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "old").mkdir()
        trees = {"old": export(args.baseline, tmp / "old"), "new": ROOT}
        for name in names:
            for model in models:
                best, files = {}, {}
                for k in range(args.repeat):
                    for label, tree in trees.items():
                        files[label] = tmp / f"{label}-{name}-{model}.npz"
                        res = run_child(tree, name, model, args.quick, files[label], args.layout)
                        if label not in best or res["seconds"] < best[label]["seconds"]:
                            best[label] = res
                        print(f"  {name} {model} {label} run {k + 1}: {res['seconds']:.1f} s "
                              f"(warm-up {res['warmup']:.1f} s)", flush=True)
                row = {"experiment": name, "model": model, "speedup": best["old"]["seconds"] / best["new"]["seconds"],
                       "old_s": best["old"]["seconds"], "new_s": best["new"]["seconds"],
                       "member_steps": best["new"]["member_steps"],
                       "differ": differences(files["old"], files["new"], name)}
                rows.append(row)
    steal = steal_fraction(before, steal_ticks())
    print(f"\nbaseline {args.baseline}; {args.layout} layout; {'quick' if args.quick else 'full'} size; "
          f"best of {args.repeat}; "
          f"steal {'not measured' if steal is None else f'{100 * steal:.2f} %'}, load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print("| experiment | model | new/old speed | old | new | member-steps | results that differ |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        steps = f"{r['member_steps']:.3g}" if r["member_steps"] else "—"
        print(f"| {r['experiment']} | {r['model']} | {r['speedup']:.2f}× | {r['old_s']:.1f} s | {r['new_s']:.1f} s | "
              f"{steps} | {r['differ']} |")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return rows


if __name__ == "__main__":
    main()
