"""Command line: ``taichi-pend diagram|reproduce|scan|thresholds|info|plot|merge|slurm-template``
(also ``python -m taichi_pend``)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np

from .._analysis._plotting import plot_diagram
from .._analysis._stats import DIAGRAM_ORDER, best_cell
from .._config import MODELS, Grid, Numerics
from .._paper._reproduce import reproduce
from .._scan import _survival
from .._scan._io import check_folder, check_writable, save
from .._scan._progress import command_line_mode
from .._validation import check_positive, check_positive_int
from .._version import __version__
from ._options import ArchUnavailable, add_runtime_options, start_runtime
from ._scan_commands import add_result_commands, add_scan_command
from ._slurm import add_slurm_command
from ._thresholds_command import add_thresholds_command

__all__ = ["main"]

#: The package's defaults, which the command line offers as its own
_GRID = {f.name: f.default for f in dataclasses.fields(Grid)}
_NUMERICS = Numerics()


def _diagram(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    step = (50 if args.quick else 20) if args.step is None else args.step
    n_runs = (20 if args.quick else _GRID["n_runs"]) if args.n_runs is None else args.n_runs
    for option, value in (("--step", step), ("--n-runs", n_runs), ("--n-sines", args.n_sines),
                          ("--n-steps", args.n_steps)):
        check_positive_int(option, value)
    (lo_min, hi_min), (lo_max, hi_max) = _span("--omega-min", args.omega_min), _span("--omega-max", args.omega_max)
    spans = [hi - lo for lo, hi in ((lo_min, hi_min), (lo_max, hi_max)) if hi > lo]
    if spans and step > min(spans):
        raise ValueError(f"--step {step}: the grid spans {hi_min - lo_min:g} rad/s (omega_min {args.omega_min}) "
                         f"and {hi_max - lo_max:g} rad/s (omega_max {args.omega_max}); use a smaller --step")
    check_positive("--length", args.length)
    check_positive("--amplitude-ratio", args.amplitude_ratio)
    if not args.damping >= 0:
        raise ValueError(f"--damping {args.damping}: the friction rate gamma (1/s) must be >= 0")
    check_writable(args.out, "--out", netcdf=False)
    if args.data:
        check_writable(args.data, "--data")
    arch = start_runtime(args)
    omega_min = np.arange(lo_min, hi_min + 1e-9, step)
    omega_max = np.arange(lo_max, hi_max + 1e-9, step)
    amplitude = "A=A_c" if args.amplitude_ratio == 1 else f"A={args.amplitude_ratio:g} A_c"
    print(f"taichi-pend {__version__} on {arch}: {omega_min.size}x{omega_max.size} cells, N={args.n_sines}, "
          f"N_run={n_runs}, l={args.length} m, {amplitude}, tau_max={args.n_steps}", flush=True)
    t0 = time.perf_counter()
    ds = _survival.scan(omega_min=omega_min, omega_max=omega_max, n_sines=args.n_sines, length=args.length,
                        amplitude_ratio=args.amplitude_ratio, damping=args.damping, n_runs=n_runs, seed=args.seed,
                        n_steps=args.n_steps, model=args.model, progress=command_line_mode())
    elapsed = time.perf_counter() - t0
    fig, ax = plt.subplots(figsize=(5.5, 4.5), constrained_layout=True)
    plot_diagram(ds, ax=ax)
    ratio = "" if args.amplitude_ratio == 1 else f"{args.amplitude_ratio:g}\\,"
    ax.set_title(rf"$N={args.n_sines}$, $l={args.length:g}$ m, $A={ratio}A_c$, $N_{{run}}={n_runs}$")
    fig.savefig(args.out, dpi=120)
    if args.data:
        save(ds, args.data)
    best = best_cell(ds.p, order=DIAGRAM_ORDER)
    print(f"done in {elapsed:.1f} s; p in [{float(ds.p.min()):.2f}, {float(ds.p.max()):.2f}], "
          f"p_max at omega_min={best['omega_min']:g}, omega_max={best['omega_max']:g}; "
          f"wrote {args.out}")
    return 0


def _span(option: str, text: str) -> tuple[float, float]:
    """``"100:300"`` -> (100.0, 300.0), the first at most the second (``"300"``: one value)."""
    parts = text.split(":")
    try:
        lo, hi = float(parts[0]), float(parts[-1])
    except ValueError:
        lo = hi = float("nan")  # refused below, as every comparison with NaN fails
    if len(parts) > 2 or not 0 < lo <= hi < float("inf"):
        raise ValueError(f"{option} {text!r}: give START:STOP in rad/s, 0 < START <= STOP (e.g. 100:300), or one value")
    return lo, hi


def _reproduce(args) -> int:
    import matplotlib

    matplotlib.use("Agg")

    only = None if args.only is None else [s.strip() for s in args.only.split(",")]
    if only is not None and "" in only:
        raise ValueError(f"--only {args.only!r} has an empty name; give comma-separated experiments, e.g. "
                         "--only fig1,fig2, or a group: paper, members, beyond, theory")
    check_folder(args.out, "--out")
    arch = start_runtime(args)
    print(f"taichi-pend {__version__} on {arch}: reproducing "
          f"{', '.join(only) if only else 'the paper and the members'} ({'quick' if args.quick else 'full'} size) "
          f"into {args.out}/", flush=True)
    t0 = time.perf_counter()
    report = reproduce(only=only, out_dir=args.out, quick=args.quick, model=args.model,
                       recompute=args.recompute, progress=command_line_mode())
    print(f"done in {time.perf_counter() - t0:.1f} s; wrote {report}")
    return 0


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line, as every other error of the command line
    (``taichi-pend: error: ...``, exit status 2); ``--help`` shows the usage."""

    def error(self, message):
        command = self.prog.removeprefix("taichi-pend").strip()
        self.exit(2, f"taichi-pend: error: {command + ': ' if command else ''}{message} (see {self.prog} --help)\n")


#: What ``taichi-pend --help`` says before the commands
DESCRIPTION = ("The stochastic stability of an inverted pendulum whose pivot is driven by a sum of N sines "
               "with random frequencies: stability diagrams, scans, every member's threshold, the paper's "
               "figures. 'taichi-pend COMMAND --help' shows a command's options.")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="taichi-pend", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"taichi-pend {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    d = sub.add_parser("diagram", help="a stability diagram p(omega_min, omega_max) at A = A_c, to PNG")
    d.add_argument("--out", default="diagram.png", help="PNG to write (default diagram.png)")
    d.add_argument("--data", default=None, help="also save the scan as NetCDF here")
    d.add_argument("--quick", action="store_true", help="coarse grid, 20 runs per cell")
    d.add_argument("--n-sines", type=int, default=100, help="N, the sines of the drive (default %(default)s)")
    d.add_argument("--length", type=float, default=_GRID["length"], help="m (default %(default)s)")
    d.add_argument("--n-runs", type=int, default=None,
                   help=f"runs per cell (default {_GRID['n_runs']}, 20 with --quick)")
    d.add_argument("--n-steps", type=int, default=_NUMERICS.n_steps, help="tau_max (default %(default)s)")
    d.add_argument("--step", type=int, default=None, help="grid step in rad/s (default 20, 50 with --quick)")
    d.add_argument("--omega-min", default="100:300", metavar="START:STOP",
                   help="the omega_min axis, rad/s, every --step (default %(default)s)")
    d.add_argument("--omega-max", default="400:600", metavar="START:STOP",
                   help="the omega_max axis, rad/s, every --step (default %(default)s)")
    d.add_argument("--amplitude-ratio", type=float, default=1.0,
                   help="the amplitude A in units of each cell's A_c (default %(default)s)")
    d.add_argument("--damping", type=float, default=0.0, help="the friction rate gamma, 1/s (default %(default)s)")
    d.add_argument("--seed", type=int, default=0, help="the seed of every draw (default %(default)s)")
    d.add_argument("--model", choices=MODELS, default=_NUMERICS.model,
                   help="linear, or nonlinear with sin(theta) (default %(default)s)")
    add_runtime_options(d)
    d.set_defaults(func=_diagram)
    r = sub.add_parser("reproduce", help="the paper's figures, their data and report.md")
    r.add_argument("--quick", action="store_true", help="the same pipeline at a small size")
    r.add_argument("--only", default=None, help="comma-separated experiments, e.g. fig1,fig2, or the groups paper "
                   "(the figures and Table I), members (thresholds, maps), beyond (damping, own_thresholds, "
                   "survival, spectra) and theory (horizon, exponents); the last two not run without --only")
    r.add_argument("--out", default="results", help="output folder (default results/)")
    r.add_argument("--model", choices=(*MODELS, "both"), default=_NUMERICS.model)
    r.add_argument("--recompute", action="store_true", help="ignore cached data")
    add_runtime_options(r)
    r.set_defaults(func=_reproduce)
    add_scan_command(sub)
    add_thresholds_command(sub)
    add_result_commands(sub)
    add_slurm_command(sub)
    return parser


#: What a user's input can make a command raise (an arch that cannot start included): said
#: without a traceback (exit status 2), the traceback only under ``--verbose``
INPUT_ERRORS = (ValueError, TypeError, FileNotFoundError, IsADirectoryError, NotADirectoryError,
                PermissionError, ArchUnavailable)


def error_text(exc: BaseException) -> str:
    """What the command line prints for ``exc``: ``taichi-pend: error: `` and its first line
    (what is wrong), then every later line of it as it is (what differs, how to fix it)."""
    first, *rest = (str(exc) or type(exc).__name__).splitlines()
    return "\n".join([f"taichi-pend: error: {first}", *rest])


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except INPUT_ERRORS as exc:
        if getattr(args, "verbose", False):
            raise
        print(error_text(exc), file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
