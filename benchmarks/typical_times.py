"""The typical times a user meets, each command in a fresh process: the table of the README and
of the performance page (``<!-- typical -->`` in BENCHMARKS.md).

``python -m benchmarks.typical_times [--skip-full]`` from the repository's root:

* ``pip install .`` into a fresh virtual environment (pip's own cache as it is);
* ``taichi-pend reproduce --quick`` (every default experiment, one model) with Taichi's offline
  cache empty, then warm, and ``--only maps --quick`` warm;
* the paper's Fig. 1 panel (``tp.scan`` of ``experiment_config("fig1")``) in a fresh process,
  cache empty;
* ``reproduce --only paper --model both`` with the cache empty, ``--only beyond --model both``
  with it warm, and (without ``--skip-full``) ``reproduce --model both`` with it empty.

Each runs in a temporary folder with its own Taichi cache, nothing else running, with the
package as the environment running the script has it (``pip install .`` alone is timed into a
fresh virtual environment); the table prints the wall times, and JSON of them with the machine
goes to ``--json``.  The table's row of a kernel's first call is the compile-time benchmark's.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

FIG1 = "import taichi_pend as tp; tp.scan(**{**tp.experiment_config('fig1'), 'progress': False})"


def _timed(argv, cwd, cache, env=None) -> float:
    """Wall seconds of ``argv`` run in ``cwd`` with the Taichi offline cache folder ``cache``."""
    env = {**os.environ, "TI_OFFLINE_CACHE_FILE_PATH": str(cache), **(env or {})}
    t0 = time.perf_counter()
    subprocess.run(argv, cwd=cwd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--skip-full", action="store_true", help="leave out reproduce --model both (16 min here)")
    parser.add_argument("--json", type=Path, default=None, help="write the times there as JSON")
    args = parser.parse_args(argv)
    exe = Path(sys.executable)
    times = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        venv = tmp / "venv"
        subprocess.run([str(exe), "-m", "venv", str(venv)], check=True)
        times["pip install ."] = _timed([str(venv / "bin" / "pip"), "install", "-q", str(ROOT)], tmp, tmp / "c0")
        cli = str(exe.parent / "taichi-pend")
        times["reproduce --quick, cache empty"] = _timed([cli, "reproduce", "--quick", "--out", "q1"], tmp, tmp / "c1")
        times["reproduce --quick, cache warm"] = _timed([cli, "reproduce", "--quick", "--out", "q2"], tmp, tmp / "c1")
        times["reproduce --only maps --quick, cache warm"] = _timed(
            [cli, "reproduce", "--only", "maps", "--quick", "--out", "q3"], tmp, tmp / "c1")
        times["Fig. 1 panel, fresh process, cache empty"] = _timed([str(exe), "-c", FIG1], tmp, tmp / "c2")
        times["reproduce --only paper --model both, cache empty"] = _timed(
            [cli, "reproduce", "--only", "paper", "--model", "both", "--out", "p"], tmp, tmp / "c3")
        times["reproduce --only beyond --model both, cache warm"] = _timed(
            [cli, "reproduce", "--only", "beyond", "--model", "both", "--out", "b"], tmp, tmp / "c3")
        if not args.skip_full:
            times["reproduce --model both, cache empty"] = _timed(
                [cli, "reproduce", "--model", "both", "--out", "f"], tmp, tmp / "c4")
    machine = f"{_cpu()}, {os.cpu_count()} CPUs, Python {platform.python_version()}"
    print(f"\n{machine}\n\n| what | time |\n|---|---|")
    for what, seconds in times.items():
        shown = f"{seconds:.1f} s" if seconds < 120 else f"{int(seconds // 60)} min {seconds % 60:.0f} s"
        print(f"| {what} | {shown} |")
    out = {"machine": machine, "seconds": times}
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
