"""Check a GPU (or any arch) against the CPU member by member, and time the paper's Fig. 1 panel.

    python tools/gpu_check.py                   # CUDA, the full check (under 5 minutes on one GPU)
    python tools/gpu_check.py --arch vulkan        # a Vulkan GPU
    python tools/gpu_check.py --arch vulkan --quick   # a software Vulkan device (lavapipe): minutes
    python tools/gpu_check.py --arch cpu --quick   # a dry run of the script on the CPU

1. CPU references first.  One random ensemble (l = g, omega_i ~ U[100, 600] rad/s, ragged N:
   half the members at N = 10 (f summed, K = 0) and half at 100 (f interpolated, K = 5),
   amplitudes 0.6-1.0 A_c so that about 60 % of the members fall, between steps 6e4 and 9e4) is
   integrated on the CPU by the member layout (the GPU's default) and, in float64, by the lanes
   layout (the CPU's default), for both models and precisions.
2. The arch, initialised once for the checks and the panel, integrates the same ensemble in
   its member layout:
   float64 against the CPU member layout (the same algorithm and summation order): every
   member's survival time and fate equal, its final angle and angular velocity within 1e-9
   relative (1e-12 absolute); and, a secondary check, against the CPU lanes layout (it sums f
   in another order: about 1e-9 apart after 1e5 steps): tau and fate equal, theta within 1e-7.
   float32 against the CPU member layout in float32: the survival probability within a 4-sigma
   binomial band, overall and per N, and >= 95 % of the members with the same fate ("tau
   equal" is reported, not checked).
   Every check first asks whether its ensemble can tell anything: a fall fraction in [0.2, 0.9],
   members with K = 0 and K > 0 where the member layout is checked, and falls in at least 2 of
   the member layout's launches (between which the standing members are re-packed); if not,
   the check FAILs as 'uninformative'.
3. Speed.  The Fig. 1 panel, ``tp.scan`` on the arch: 21 x 21 cells omega_min = 100..300,
   omega_max = 400..600 rad/s (step 10), N = 100, l = g, A = A_c, 100 runs per cell (44,100
   members) over 1e5 steps, in float64 and float32 (linear model; ``--panel-model`` adds the
   nonlinear one), in the arch's default layout (``--layout`` picks one).  Kernel time is the
   time spent in the engine's kernel launches (each followed by a ``ti.sync``), after a small
   warm-up scan that compiles them; member-steps/s counts the steps members actually integrate
   (the sum of their tau).
4. ``--lanes`` (the default on the CPU only): the lanes layout on the arch as well, last, against
   the CPU lanes layout.  Off the CPU it is not the default layout (a GPU thread works through a
   batch of 16 members one after another, and float32 resyncs every 50 steps: many launches),
   so it runs 2e4 steps on an ensemble that falls within them (l = 0.05 m, float64 resync every
   2000 steps).

After the first exception on the arch (a sticky CUDA error would fail every later launch and
hide the cause) the remaining arch runs are skipped; its traceback is printed in full.  Prints a
table; the exit status is 1 if a check fails, 2 if the arch is not usable.  ``--quick`` shrinks
everything (256 members over 5000 steps, l = 0.05 m, float64 resync every 1000 steps so that
the member layout launches 5 times; a 3 x 3 panel of 20 runs over 5000 steps: not the Fig. 1
panel, and said so).

Time: the first run compiles about ten kernels (on the CPU a member-layout kernel for N = 10
and 100 takes ~16 s to compile; on CUDA not measured); each stage's time is printed, and a
warning if the whole passes 300 s.  Taichi's offline cache makes a second run faster.
``--models linear``, ``--precisions float64`` and ``--no-panel`` shorten it.
"""

# no ``from __future__ import annotations``: the tests load this file with importlib, outside
# sys.modules, where dataclasses cannot resolve string annotations
import argparse
import contextlib
import dataclasses
import functools
import sys
import time
import traceback

import numpy as np

import taichi_pend as tp
from taichi_pend._engine import _interp, _runtime, integrate, prepare_members
from taichi_pend._engine._lanes import _run as lanes_run
from taichi_pend._engine._member import _run as member_run
from taichi_pend._scan import _chunks

MODELS = ("linear", "nonlinear")
PRECISIONS = ("float64", "float32")
#: float64 against the same layout on the CPU (same algorithm and summation order)
THETA_RTOL, THETA_ATOL = 1e-9, 1e-12
#: float64 member layout against the CPU lanes layout (f summed in another order)
LANES_THETA_RTOL = 1e-7
#: an ensemble is informative when this fraction of it falls (and falls spread over launches)
FALL_RANGE = (0.2, 0.9)
TIME_BUDGET_S = 300.0


@dataclasses.dataclass(frozen=True)
class Ensemble:
    """Random pendulums of length ``length`` (m), N drawn from ``n_sines`` (ragged), omega_i ~
    U[100, 600] rad/s, A / A_c ~ U[ratio], started at ``theta0`` rad (None: 1 degree), over
    ``steps`` steps; ``resync_every`` overrides the Numerics default per precision."""

    name: str
    members: int
    steps: int
    n_sines: tuple
    length: float
    ratio: tuple
    theta0: float | None = None
    resync_every: tuple = ()  # ((precision, steps), ...)
    seed: int = 12

    def draw(self):
        """(Members, N per member, the distinct N)."""
        rng = np.random.default_rng(self.seed)
        n = np.resize(np.asarray(self.n_sines, dtype=np.int32), self.members)
        rng.shuffle(n)
        n_max = int(n.max())
        omega = rng.uniform(100.0, 600.0, (self.members, n_max))
        phi = rng.uniform(-np.pi, np.pi, (self.members, n_max))
        a_c = tp.critical_amplitude(omega_min=100.0, omega_max=600.0, n_sines=n, length=self.length)
        amp = rng.uniform(*self.ratio, self.members) * a_c
        members = prepare_members(omega, phi, amp, np.full(self.members, 9.8 / self.length), n)
        return members, n, tuple(sorted(set(int(v) for v in n)))

    def numerics(self, model: str, precision: str) -> tp.Numerics:
        kw = {} if self.theta0 is None else {"theta0": self.theta0}
        resync = dict(self.resync_every).get(precision)
        if resync is not None:
            kw["resync_every"] = resync
        return tp.Numerics(n_steps=self.steps, model=model, precision=precision, **kw)

    def describe(self) -> str:
        lo, hi = self.ratio
        resync = "".join(f", {p} resync every {r} steps" for p, r in self.resync_every)
        return (f"{self.members} members x {self.steps} steps, N = {self.n_sines} (ragged), dt = 1e-4 s, "
                f"l = {self.length} m, A = {lo}-{hi} A_c, omega ~ U[100, 600] rad/s, theta0 = "
                f"{'1 degree' if self.theta0 is None else f'{self.theta0} rad'}{resync}")


FULL_MAIN = Ensemble("main", members=2048, steps=100_000, n_sines=(10, 100), length=9.8, ratio=(0.6, 1.0))
#: the lanes layout off the CPU: 2e4 steps, members that fall within them (l = 0.05 m: on the CPU
#: 68 % (linear) and 73 % (nonlinear) fall, between steps 3.9e3 and 2e4; from theta0 = 0.3 rad
#: 87-99 % fell at any A range tried, too many to tell), float64 resynchronised 10 times
FULL_LANES = Ensemble("lanes", members=1024, steps=20_000, n_sines=(10, 100), length=0.05, ratio=(0.9, 1.3),
                      resync_every=(("float64", 2000),))
QUICK_MAIN = Ensemble("main", members=256, steps=5000, n_sines=(10, 40), length=0.05, ratio=(0.9, 1.3), theta0=0.3,
                      resync_every=(("float64", 1000),))
FULL = dict(main=FULL_MAIN, lanes=FULL_LANES, panel_step=10.0, panel_runs=100, panel_steps=100_000)
QUICK = dict(main=QUICK_MAIN, lanes=QUICK_MAIN, panel_step=100.0, panel_runs=20, panel_steps=5000)


def band(p1, p2, n1, n2, k=4.0):
    """k-sigma band of the difference of two binomial proportions (pooled p, floored at 1/n)."""
    pbar = (p1 * n1 + p2 * n2) / (n1 + n2)
    return k * np.sqrt(max(pbar * (1 - pbar), 1.0 / min(n1, n2)) * (1 / n1 + 1 / n2))


def init(arch: str) -> str:
    used = tp.init(arch)
    if used != arch:
        raise RuntimeError(f"asked for {arch}, got {used}")
    return used


@contextlib.contextmanager
def kernel_timer():
    """Time every engine kernel launch (with a ``ti.sync`` after it); yields a one-element list
    holding the seconds spent."""
    ti = _runtime.taichi()
    spent = [0.0]
    names = ((member_run, "get_advance_kernel"), (lanes_run, "get_lanes_kernel"), (lanes_run, "get_resync_kernel"))
    real = {(module, name): getattr(module, name) for module, name in names}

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

    for module, name in names:
        setattr(module, name, wrap(real[module, name]))
    try:
        yield spent
    finally:
        for module, name in names:
            setattr(module, name, real[module, name])


@contextlib.contextmanager
def scan_layout(layout: str | None):
    """Make ``tp.scan`` integrate its chunks in ``layout`` (None: the arch's default)."""
    if layout is None:
        yield
        return
    real = _chunks.integrate
    _chunks.integrate = functools.partial(real, layout=layout)
    try:
        yield
    finally:
        _chunks.integrate = real


class Stages:
    """Wall time of each stage of the script, printed as it ends."""

    def __init__(self):
        self.times = {}

    @contextlib.contextmanager
    def __call__(self, name: str):
        start = time.perf_counter()
        print(f"[{name}]", flush=True)
        try:
            yield
        finally:
            self.times[name] = time.perf_counter() - start
            print(f"[{name}: {self.times[name]:.1f} s]", flush=True)

    def report(self) -> str:
        total = sum(self.times.values())
        lines = ["stages: " + ", ".join(f"{name} {t:.1f} s" for name, t in self.times.items())
                 + f"; {total:.1f} s in all"]
        if total > TIME_BUDGET_S:
            lines.append(f"WARNING: the run took {total:.0f} s, more than the {TIME_BUDGET_S:.0f} s it should "
                         "(compilation? Taichi's offline cache makes a second run faster)")
        return "\n".join(lines)


class Ensembles:
    """The drawn ensembles and their integrations: ``run(where, ens, layout, precision, model)``
    (``where``: "ref" for the CPU references, else the arch) integrates once and keeps the
    result under that key (on the CPU arch the arch's runs are run again, not taken from the
    references)."""

    def __init__(self):
        self.drawn = {}
        self.results = {}

    def draw(self, ens: Ensemble):
        if ens not in self.drawn:
            self.drawn[ens] = ens.draw()
        return self.drawn[ens]

    def run(self, where: str, ens: Ensemble, layout: str, precision: str, model: str):
        key = (where, ens, layout, precision, model)
        if key not in self.results:
            members, _, n_values = self.draw(ens)
            start = time.perf_counter()
            self.results[key] = integrate(members, ens.numerics(model, precision), layout=layout,
                                          n_values=n_values)
            shown = "cpu" if where == "ref" else where
            print(f"  {shown:4s} {layout:6s} {precision} {model:9s} {ens.name:5s} {ens.steps:6d} steps "
                  f"{time.perf_counter() - start:7.1f} s{' (reference)' if where == 'ref' else ''}", flush=True)
        return self.results[key]


def k_histogram(ens: Ensemble, precision: str, runs: Ensembles) -> dict:
    """{N: {K: members}} of the member layout for ``ens`` in ``precision``."""
    members, n, _ = runs.draw(ens)
    k = _interp.member_steps(members.omega, members.n_sines, ens.numerics("linear", precision))
    return {int(v): {int(kk): int(c) for kk, c in zip(*np.unique(k[n == v], return_counts=True), strict=True)}
            for v in np.unique(n)}


def uninformative(ens: Ensemble, precision: str, ref, runs: Ensembles, member_layout: bool):
    """Why the reference ``ref`` of ``ens`` cannot tell a right kernel from a wrong one ([] if
    it can), and a short description of it."""
    why = []
    fell = float(ref.fell.mean())
    if not FALL_RANGE[0] <= fell <= FALL_RANGE[1]:
        why.append(f"fall fraction {fell:.2f} outside [{FALL_RANGE[0]}, {FALL_RANGE[1]}]")
    numerics = ens.numerics("linear", precision)
    stride = member_run.launch_steps(numerics.n_steps, numerics.resync_every)
    launches = -(-numerics.n_steps // stride)
    with_falls = np.unique((ref.tau[ref.fell] - 1) // stride).size
    if with_falls < 2:
        why.append(f"falls in {with_falls} of the member layout's {launches} launches (need >= 2)")
    desc = f"fell {fell:.2f}, falls in {with_falls}/{launches} launches"
    if member_layout:
        hist = k_histogram(ens, precision, runs)
        k0 = sum(c for h in hist.values() for kk, c in h.items() if kk == 0)
        k1 = sum(c for h in hist.values() for kk, c in h.items() if kk > 0)
        if not (k0 and k1):
            why.append(f"K = 0: {k0} members, K > 0: {k1} (need both)")
        desc += f", K=0/K>0 {k0}/{k1}"
    return why, desc


def close(res, ref, attr: str, rtol: float, atol: float = THETA_ATOL):
    """(members within rtol, max relative difference) of ``attr`` ("theta", "dtheta")."""
    a, b = getattr(res, attr), getattr(ref, attr)
    ok = np.abs(a - b) <= atol + rtol * np.abs(b)
    rel = float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300), initial=0.0))
    return ok, rel


def compare_float64(res, ref, rtol: float, with_dtheta: bool):
    same_tau = res.tau == ref.tau
    same_fell = res.fell == ref.fell
    ok = bool(same_tau.all() and same_fell.all())
    parts = [f"tau equal {same_tau.sum()}/{same_tau.size}, fell equal {same_fell.sum()}/{same_fell.size}"]
    for attr in ("theta", "dtheta") if with_dtheta else ("theta",):
        within, rel = close(res, ref, attr, rtol)
        ok &= bool(within.all())
        parts.append(f"{attr} within {rtol:.0e}: {within.sum()}/{within.size} (max rel {rel:.1e})")
    return ok, ", ".join(parts)


def compare_float32(res, ref, n):
    parts, ok = [], True
    for label, rows in [("all", np.ones(n.size, bool))] + [(f"N={v}", n == v) for v in np.unique(n)]:
        m = int(rows.sum())
        p1, p2 = 1 - res.fell[rows].mean(), 1 - ref.fell[rows].mean()
        tol = band(p1, p2, m, m)
        ok &= bool(abs(p1 - p2) <= tol)
        parts.append(f"{label}: p {p1:.3f}/{p2:.3f} +-{tol:.3f}")
    same = float(np.mean(res.fell == ref.fell))
    ok &= same >= 0.95
    parts.append(f"same fate {same:.3f} (>= 0.95), tau equal {np.mean(res.tau == ref.tau):.3f} (reported, not checked)")
    return ok, "; ".join(parts)


@dataclasses.dataclass(frozen=True)
class Check:
    """One row: the arch's ``layout`` on ``ens`` against the CPU's ``ref_layout``."""

    ens: Ensemble
    layout: str
    precision: str
    model: str
    ref_layout: str
    rtol: float = THETA_RTOL
    secondary: bool = False

    def label(self, arch: str) -> str:
        return f"{arch} vs cpu {self.ref_layout}" + (" (2nd)" if self.secondary else "")


def plan_checks(size: dict, models, precisions, lanes: bool):
    """The checks, member layout first (then the panel runs), the lanes layout last."""
    checks = []
    for model in models:
        for precision in precisions:
            checks.append(Check(size["main"], "member", precision, model, "member"))
            if precision == "float64":
                checks.append(Check(size["main"], "member", precision, model, "lanes", LANES_THETA_RTOL, True))
    if lanes:
        checks += [Check(size["lanes"], "lanes", p, m, "lanes") for m in models for p in precisions]
    return checks


def judge(check: Check, res, ref, arch: str, runs: Ensembles):
    """(result, detail) of one check from the arch's result and the CPU's reference."""
    why, desc = uninformative(check.ens, check.precision, ref, runs, check.layout == "member")
    if check.precision == "float64":
        ok, detail = compare_float64(res, ref, check.rtol, with_dtheta=not check.secondary)
    else:
        ok, detail = compare_float32(res, ref, runs.draw(check.ens)[1])
    if why:
        return "FAIL", f"uninformative: {'; '.join(why)} | {detail}"
    return ("PASS" if ok else "FAIL"), f"{detail}; {desc}"


def panel_rows(arch: str, size: dict, models, layout: str | None):
    """The Fig. 1 panel rows: (model, precision, layout, kernel s, wall s, members, member-steps,
    rate, mean p)."""
    step = size["panel_step"]
    grid = dict(omega_min=np.arange(100.0, 300.0 + step / 2, step).tolist(),
                omega_max=np.arange(400.0, 600.0 + step / 2, step).tolist(),
                n_sines=100, length=9.8, amplitude="critical", n_runs=size["panel_runs"], seed=1)
    shown = layout or ("lanes" if arch == "cpu" else "member")
    rows = []
    with scan_layout(layout):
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
                rate = steps / spent[0] if spent[0] > 0 else float("nan")  # no launch timed: nan, not a crash
                rows.append((model, precision, shown, spent[0], wall, int(ds.tau.size), steps, rate,
                             float(ds.p.mean())))
                print(f"  panel {model} {precision} {shown}: {spent[0]:.2f} s kernel, {wall:.2f} s wall", flush=True)
    return rows


def device_name() -> str:
    """The device the runtime runs on, as the engine describes it."""
    device = _runtime.current_device()
    return device.describe() if device is not None else f"{_runtime.runtime_info()['arch']}: device not named"


def parse(argv):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arch", choices=("cuda", "vulkan", "cpu"), default="cuda",
                        help="arch to check (default cuda)")
    parser.add_argument("--quick", action="store_true", help="small sizes, for a dry run (not the Fig. 1 panel)")
    parser.add_argument("--members", type=int, help="members of the main correctness ensemble (default 2048; "
                        "quick 256)")
    parser.add_argument("--steps", type=int, help="steps of the main correctness runs (default 1e5; quick 5000)")
    lanes = parser.add_mutually_exclusive_group()
    lanes.add_argument("--lanes", dest="lanes", action="store_true", default=None,
                       help="also check the lanes layout on the arch (the default on the CPU only: off the CPU "
                       "it is not the default layout, a GPU thread works through 16 members one after "
                       "another, and in float32 it makes many launches, one per 50-step segment)")
    lanes.add_argument("--skip-lanes", dest="lanes", action="store_false",
                       help="do not check the lanes layout on the arch (the default on CUDA)")
    parser.add_argument("--models", choices=("linear", "nonlinear", "both"), default="both",
                        help="models of the correctness checks (default both)")
    parser.add_argument("--precisions", choices=("float64", "float32", "both"), default="both",
                        help="precisions of the correctness checks (default both; the panel runs both)")
    parser.add_argument("--panel-model", choices=("linear", "nonlinear", "both"), default="linear")
    parser.add_argument("--layout", choices=("member", "lanes"),
                        help="layout of the Fig. 1 panel (default: the arch's, lanes on the CPU, member on a GPU)")
    parser.add_argument("--no-panel", action="store_true", help="correctness checks only")
    parser.set_defaults(lanes=None)  # None: the arch decides (below)
    args = parser.parse_args(argv)
    for name in ("members", "steps"):
        value = getattr(args, name)
        if value is not None and value < 1:
            parser.error(f"--{name}={value}: give a positive integer")
    if args.lanes is None:
        args.lanes = args.arch == "cpu"
    return args


def both(choice: str, values: tuple) -> tuple:
    return values if choice == "both" else (choice,)


def main(argv=None) -> int:
    args = parse(argv)
    size = dict(QUICK if args.quick else FULL)
    changes = {k: v for k, v in (("members", args.members), ("steps", args.steps)) if v is not None}
    if changes:
        same = size["lanes"] is size["main"]
        size["main"] = dataclasses.replace(size["main"], **changes)
        if same:
            size["lanes"] = size["main"]
    models, precisions = both(args.models, MODELS), both(args.precisions, PRECISIONS)
    try:
        init(args.arch)  # is the arch there at all?  (before minutes of CPU references)
    except RuntimeError as exc:
        print(f"gpu_check: arch {args.arch!r} is not usable here: {exc}")
        return 2
    info = _runtime.runtime_info()
    print(f"gpu_check: arch={args.arch} ({device_name()}), taichi {info['taichi_version']}, "
          f"taichi-pend {tp.__version__}{', QUICK sizes' if args.quick else ''}")
    checks = plan_checks(size, models, precisions, args.lanes)
    runs, stages = Ensembles(), Stages()
    for ens in dict.fromkeys(c.ens for c in checks):
        print(f"ensemble {ens.name!r}: {ens.describe()}")
        for precision in precisions:
            print(f"  K histogram ({precision}) {{N: {{K: members}}}}: {k_histogram(ens, precision, runs)}")
    if not args.lanes:
        print("lanes layout on the arch: not checked (--lanes checks it)")

    with stages("cpu references"):
        if args.arch != "cpu":
            init("cpu")
        refs = {c: runs.run("ref", c.ens, c.ref_layout, c.precision, c.model) for c in checks}
    with stages(f"{args.arch} init"):
        if args.arch != "cpu":
            init(args.arch)
    broken = None  # the first exception on the arch stops every later arch run
    rows = []

    def run_checks(layout):
        nonlocal broken
        for c in (c for c in checks if c.layout == layout):
            label = (c.label(args.arch), c.layout, c.precision, c.model)
            if broken:
                rows.append((*label, "SKIP", f"not run: an earlier run on {args.arch} raised {broken}"))
                continue
            try:
                res = runs.run(args.arch, c.ens, c.layout, c.precision, c.model)
            except Exception as exc:
                broken = type(exc).__name__
                print(f"  {args.arch} {c.layout} {c.precision} {c.model} raised:\n{traceback.format_exc()}", flush=True)
                optional = c.layout == "lanes" and args.arch != "cpu"
                rows.append((*label, "n/a" if optional else "FAIL",
                             f"did not run: {type(exc).__name__} (traceback above); later arch runs skipped"))
                continue
            rows.append((*label, *judge(c, res, refs[c], args.arch, runs)))

    with stages(f"{args.arch} member-layout checks"):
        run_checks("member")
    prows, panel_note = [], None
    if not args.no_panel:
        with stages(f"{args.arch} Fig. 1 panel"):
            if broken:
                panel_note = f"Fig. 1 panel not run: an earlier run on {args.arch} raised {broken}"
            else:
                try:
                    prows = panel_rows(args.arch, size, both(args.panel_model, MODELS), args.layout)
                except Exception as exc:
                    broken = type(exc).__name__
                    print(f"  panel raised:\n{traceback.format_exc()}", flush=True)
                    panel_note = f"Fig. 1 panel FAILED: {broken} (traceback above)"
    if args.lanes:
        with stages(f"{args.arch} lanes-layout checks"):
            run_checks("lanes")

    print()
    print(f"{'check':24s} {'layout':6s} {'precision':9s} {'model':9s} {'result':6s} detail")
    for check, layout, precision, model, result, detail in rows:
        print(f"{check:24s} {layout:6s} {precision:9s} {model:9s} {result:6s} {detail}")
    if prows:
        cells = "21 x 21" if not args.quick else "3 x 3 (QUICK: not the Fig. 1 panel)"
        print()
        print(f"Fig. 1 panel on {args.arch}: {cells} cells x {size['panel_runs']} runs, N = 100, l = g, A = A_c, "
              f"{size['panel_steps']} steps (kernel s: time in the engine's launches, warm; wall s: tp.scan)")
        print(f"{'model':9s} {'precision':9s} {'layout':6s} {'kernel s':>9s} {'wall s':>8s} {'members':>8s} "
              f"{'member-steps':>13s} {'member-steps/s':>15s} {'mean p':>7s}")
        for model, precision, layout, kernel_s, wall, m, steps, rate, p in prows:
            print(f"{model:9s} {precision:9s} {layout:6s} {kernel_s:9.3f} {wall:8.2f} {m:8d} {steps:13.4g} "
                  f"{rate:15.3g} {p:7.3f}")
        if not args.quick and args.arch == "cuda":
            f64 = [r for r in prows if r[0] == "linear" and r[1] == "float64"]
            if f64:
                print(f"goal: the float64 panel in <= 1 s of kernel time on one H100: {f64[0][3]:.2f} s")
    if panel_note:
        print(f"\n{panel_note}")
    failed = [r for r in rows if r[4] in ("FAIL", "SKIP") and not (r[1] == "lanes" and args.arch != "cpu")]
    print(f"\n{len(rows) - len(failed)} of {len(rows)} checks passed or n/a, {len(failed)} failed or skipped"
          + ("; the panel did not run" if panel_note else ""))
    print(stages.report())
    return 1 if failed or panel_note else 0


if __name__ == "__main__":
    sys.exit(main())
