"""Record, or compare against a record, the results of a fixed set of calls: a refactor must
keep them bit for bit, and another CPU must keep them within what its rounding can move.

The calls cover every kind of result the package computes: scans of both models, ragged N
(interpolated and summed members in one ensemble), float32, the direct method and the
per-member layout, per-term amplitudes, checkpointed (and resumed) and sharded (and merged)
scans, amplitude-ratio/epsilon grids, the cosmological problem; and with ``--full`` (a few
minutes) friction (damped and undamped pendulums of one excitation, both layouts), every
frequency law and an amplitude exponent, threshold searches (both models, damped; the lanes
layout), and the data of every experiment of ``taichi-pend reproduce --quick`` (the paper's, the
maps and the threshold experiments, those beyond the paper) for both models.  For each scan:
``p``, ``n_survived``, ``mean_tau`` and ``tau``, and for the member-level calls and the float32
scan the final angles ``theta``; for a search and an experiment's data every numeric variable.

    python tools/recorded_results.py record tests/data/recorded_results.npz --full
    python tools/recorded_results.py compare tests/data/recorded_results.npz [--full] [--exact]
    python tools/recorded_results.py spread [--members 40000]    # what the tolerance rests on

Two comparisons (``docs/physics.rst``, "What is and is not bit-reproducible", says why):

* ``--exact``: every array bit for bit.  The check for a refactor, on the machine and
  installation the record was made with (``compare`` prints both machines).
* the default, for any x86-64 CPU (``tests/tools/test_recorded.py``): Taichi's CPU back end compiles
  for the CPU it runs on, so vector widths, and with them the order of float additions, differ
  between machines.  Float64 calls keep every survival time, count, p and <tau> bit for bit;
  final angles agree within :func:`angle_tolerance`.  Float32 calls may see a member fall a
  step earlier or later, but only one whose fall was decided within that tolerance of pi/2
  (:func:`explained_fall`); counts, p and <tau> may move by what those members change.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

#: Small scans: members with intermediate fates (length 0.05 m, theta0 = 0.3) over 3000 steps.
BASE = dict(omega_min=[100.0, 250.0], omega_max=[450.0, 600.0], n_sines=[3, 20], length=0.05,
            n_runs=24, n_steps=3000, theta0=0.3, seed=7, keep_tau=True)
SCANS = {
    "linear_ragged": {},
    "nonlinear_ragged": dict(model="nonlinear"),
    "float32": dict(precision="float32"),
    "direct": dict(method="direct", n_sines=[3, 8]),
    "summed": dict(excitation_tol=0.0, resync_every=700),
    "ratio_epsilon": dict(n_sines=20, amplitude_ratio=[0.8, 1.3], epsilon=[0.0, 2.0]),
    "amplitudes": dict(n_sines=[5, 30], amplitude=[40.0, 90.0], length=[0.05, 0.2]),
    "cosmological": dict(problem="cosmological", length=1.0, n_sines=[3, 20], amplitude_ratio=[0.9, 1.4],
                         theta0=0.3, n_steps=3000),
}
#: Member-level calls (label, numerics fields, layout), each for both models, on _members():
#: a resync period that is no multiple of K and segments shorter than K among them.
MEMBER_CALLS = (("lanes", {}, None), ("lanes_r7", dict(resync_every=7), None),
                ("lanes_r703", dict(resync_every=703), None), ("member", {}, "member"),
                ("direct", dict(method="direct"), None), ("float32", dict(precision="float32"), None),
                ("float32_member", dict(precision="float32"), "member"))
#: Member-level calls of the full record: damped and undamped pendulums in one call
FULL_MEMBER_CALLS = (("damped", {}, None), ("damped_member", {}, "member"))
MEMBER_STEPS = 2500
#: Threshold searches: small grids with members of every status (a few N, two lengths), each
#: for both models.
SEARCH_BASE = dict(omega_min=300.0, omega_max=600.0, n_sines=[4, 12], length=[0.5, 9.8], n_runs=16,
                   n_steps=4000, theta0=0.3, seed=11)
SEARCHES = {
    "default": {},
    "damped": dict(damping=[0.0, 2.0], length=9.8),
}
#: Scans of the full record, beyond the paper's: friction, the other frequency laws, an amplitude
#: exponent.
FULL_SCANS = {
    "damped": dict(damping=[0.0, 1.5, 6.0], n_sines=[3, 20], length=0.05),
    "damped_nonlinear": dict(damping=[0.0, 1.5, 6.0], model="nonlinear"),
    "log_uniform": dict(frequency_law="log-uniform"),
    "normal": dict(frequency_law="normal"),
    "comb": dict(frequency_law="comb", model="nonlinear"),
    "amplitude_exponent": dict(amplitude_exponent=1.0, amplitude=[40.0, 90.0]),
}
#: Case prefixes of the full record (``--full``), beside the default's scans and member calls.
FULL_PREFIXES = (*(f"scan_{name}/" for name in FULL_SCANS),
                 *(f"members_{m}_{label}/" for m in ("linear", "nonlinear") for label, _, _ in FULL_MEMBER_CALLS),
                 "search_", "reproduce_")


def in_full_record(key: str) -> bool:
    """Whether the array ``key`` (``case/variable``) is one of the full record's alone."""
    return key.startswith(FULL_PREFIXES)
THETA0 = 0.3  # of every scan and member-level call
#: The record's own description of where it was made (not compared).
MACHINE_KEY = "record/machine"


def _scan_arrays(ds) -> dict:
    out = {name: ds[name].values for name in ("p", "n_survived", "mean_tau")}
    if "tau" in ds:
        out["tau"] = ds["tau"].values
    return out


def _numeric_arrays(ds) -> dict:
    """Every numeric data variable of ``ds`` (a search, an experiment's data), by name, but the
    averaged dynamics' predictions (``*_predicted``): host NumPy, whose sines and exponentials
    differ in their last bits between CPUs, and tested on their own (``tests/scan/test_predicted.py``)."""
    return {name: np.asarray(v.values) for name, v in ds.data_vars.items()
            if v.dtype.kind in "biuf" and not name.endswith("_predicted")}


def _members(seed=3, M=40, N=24):
    rng = np.random.default_rng(seed)
    omega = rng.uniform(100.0, 600.0, (M, N))
    phi = rng.uniform(-np.pi, np.pi, (M, N))
    n_sines = rng.choice(np.array([1, 6, 24]), size=M).astype(np.int32)
    w0 = rng.uniform(100.0, 400.0, M)
    amp = rng.uniform(0.0, 1.5, (M, N)) * np.sqrt(2 * w0 * 100.0 * 600.0 / n_sines)[:, None]
    return omega, phi, amp, w0, n_sines


def _member_damping(M: int) -> np.ndarray:
    """gamma (1/s) of the damped member-level calls: every third member undamped, the others
    up to 30 1/s (damped and undamped pendulums in one call)."""
    gamma = np.random.default_rng(5).uniform(0.0, 30.0, M)
    gamma[::3] = 0.0
    return gamma


def _scan_angles(ds, kw) -> np.ndarray:
    """The final angles of a pendulum scan's members (shape of ``ds.tau``): a scan returns
    survival times only, so its members are drawn again from the same seed, cell by cell
    (``tp.simulate``), and checked to fall at the scan's steps."""
    import taichi_pend as tp
    from taichi_pend._scan._sampling import as_seed_sequence, draw_cell

    root = as_seed_sequence(kw["seed"])
    theta = np.empty(ds.tau.shape)
    numerics = {k: kw[k] for k in ("n_steps", "theta0", "precision") if k in kw}
    for index in np.ndindex(ds.p.shape):
        cell = ds.isel(dict(zip(ds.p.dims, index, strict=True)))
        omega, phi = draw_cell(root, float(cell.omega_min), float(cell.omega_max), int(cell.n_sines), kw["n_runs"])
        w0 = float(ds.attrs["g"]) / float(cell.length)
        r = tp.simulate(omega, phi, float(cell.A), w0, return_state=True, **numerics)
        if not np.array_equal(r.tau, cell.tau.values):
            raise RuntimeError(f"the scan's members drawn again fall at other steps in cell {index}")
        theta[index] = r.theta
    return theta


def machine() -> str:
    """This machine as the record describes it: CPU model and vector extensions, platform,
    NumPy and Taichi versions."""
    import taichi_pend as tp
    from taichi_pend._engine._devices import cpu_device, cpu_features

    flags = cpu_features()
    vector = [f for f in ("sse4_2", "avx", "avx2", "fma", "avx512f") if f in flags]
    info = tp.runtime_info()
    return (f"{cpu_device().name} ({' '.join(vector) or 'vector extensions unknown'}), {platform.machine()} "
            f"{platform.system()}, {os.cpu_count()} CPUs; NumPy {np.__version__}, Taichi {info['taichi_version']}")


def results(full: bool = False) -> dict:
    """Every recorded array, keyed ``case/variable``; ``full``: those of the full record too."""
    import taichi_pend as tp
    from taichi_pend._engine import integrate, prepare_members

    tp.init("cpu")
    out = {}
    for name, extra in {**SCANS, **(FULL_SCANS if full else {})}.items():
        kw = {**BASE, **extra}
        ds = tp.scan(**kw)
        for key, value in _scan_arrays(ds).items():
            out[f"scan_{name}/{key}"] = value
        if kw.get("precision") == "float32":
            out[f"scan_{name}/theta"] = _scan_angles(ds, kw)
    with tempfile.TemporaryDirectory() as tmp:
        ck = Path(tmp) / "ck"
        tp.scan(**BASE, checkpoint=ck, chunk_members=48)
        for f in sorted(ck.glob("chunk-*.npz"))[::2]:
            f.unlink()  # resume half of it
        for key, value in _scan_arrays(tp.scan(**BASE, checkpoint=ck, chunk_members=72)).items():
            out[f"scan_checkpointed/{key}"] = value
    merged = tp.merge_shards([tp.scan(**BASE, shard=f"{i}/3") for i in range(3)])
    for key, value in _scan_arrays(merged).items():
        out[f"scan_sharded/{key}"] = value
    # member level: per-term amplitudes, ragged N, through every layout and method
    omega, phi, amp, w0, n_sines = _members()
    members = prepare_members(omega, phi, amp, w0, n_sines)
    damped = prepare_members(omega, phi, amp, w0, n_sines, damping=_member_damping(len(w0)))
    for model in ("linear", "nonlinear"):
        for label, kw, layout in MEMBER_CALLS + (FULL_MEMBER_CALLS if full else ()):
            numerics = tp.Numerics(n_steps=MEMBER_STEPS, theta0=THETA0, model=model, **kw)
            res = integrate(damped if label.startswith("damped") else members, numerics, layout=layout)
            out[f"members_{model}_{label}/tau"] = res.tau
            out[f"members_{model}_{label}/theta"] = res.theta
    if not full:
        return out
    for model in ("linear", "nonlinear"):
        for name, extra in SEARCHES.items():
            ds = tp.thresholds(**{**SEARCH_BASE, **extra}, model=model)
            for key, value in _numeric_arrays(ds).items():
                out[f"search_{model}_{name}/{key}"] = value
    from taichi_pend._paper._reproduce import all_experiments, compute

    every = all_experiments()
    with tempfile.TemporaryDirectory() as tmp:
        for model in ("linear", "nonlinear"):
            for name, exp in every.items():
                if exp.data_from:
                    continue
                ds = compute(name, quick=True, model=model, out_dir=tmp, progress=False)
                arrays = _scan_arrays(ds) if "n_survived" in ds else _numeric_arrays(ds)
                # the paper's linear scans keep their names of before the record covered both models
                label = name if model == "linear" else f"{name}_{model}"
                for key, value in arrays.items():
                    out[f"reproduce_{label}/{key}"] = value
    return out


#: Relative tolerance across CPUs of a search's or an experiment's float variables other than
#: the scans' (see ``_compare_across_cpus``).
STATISTIC_RTOL = 1e-9

#: C in :func:`angle_tolerance`.
ANGLE_C = 10.0


def angle_tolerance(precision: str, n_steps: int) -> float:
    """How far (relative to max(|theta|, theta0)) two CPUs' final angles may lie apart after
    ``n_steps`` steps in ``precision``: C u n_steps, u = eps/2 of the precision, C = 10.

    Why: two CPUs run the same operations, but their compiled code may add the same numbers in
    another order (Taichi's CPU back end vectorises for the host's SIMD width, with fast math),
    which moves each step's result by a few units of roundoff u of the state.  In the linear
    model a step is y_{k+1} = P_k y_k, so such a difference made at step k is carried to the end
    by the same propagators as the solution, and the n_steps differences add up to a few u per
    step relative to the state's scale (max(|theta|, theta0): a final angle near 0 is no scale).
    Measured between the lanes and member layouts (two addition orders) on 40,000 ragged
    members over 2500 steps (``docs/physics.rst``): at most 1.6 u n (linear) and 4.6 u n
    (nonlinear) in float64, 0.14 and 0.31 u n in float32, and 0.12 u n or less for the recorded
    members; C = 10 keeps a factor two above the largest.  For the recorded calls: 2.8e-12
    (float64, 2500 steps) and 1.8e-3 (float32, 3000 steps).
    """
    return ANGLE_C * float(np.finfo(precision).eps) / 2 * n_steps


def case_numerics(case: str) -> tuple[str, int]:
    """(precision, n_steps) of a recorded case (``scan_float32``, ``members_linear_lanes``, ...)."""
    kind, _, name = case.partition("_")
    if kind == "scan":
        kw = {**BASE, **SCANS.get(name, FULL_SCANS.get(name, {}))}
        return kw.get("precision", "float64"), kw["n_steps"]
    if kind == "members":
        label = name.split("_", 1)[1]
        kw = {lab: fields for lab, fields, _ in MEMBER_CALLS + FULL_MEMBER_CALLS}[label]
        return kw.get("precision", "float64"), MEMBER_STEPS
    if kind == "search":
        return "float64", SEARCH_BASE["n_steps"]
    return "float64", 100_000  # the reproduce data: default numerics, no angles recorded


def explained_fall(tau_a, theta_a, tau_b, theta_b, rtol: float, n_steps: int) -> np.ndarray:
    """Whether each member's two runs end alike (the same survival time and fate), or differ the
    way rounding can make them differ: the run that fell first fell with |theta| within ``rtol``
    max(|theta|, theta0) of pi/2, so the other run, within that distance of it up to that step,
    may have stood.  A fall at the last step has tau = n_steps too: the fate is told by the
    angle (past pi/2).  Arrays of one shape."""
    tau_a, tau_b, theta_a, theta_b = (np.asarray(x) for x in (tau_a, tau_b, theta_a, theta_b))
    fell_a, fell_b = (fell_of(t, th, n_steps) for t, th in ((tau_a, theta_a), (tau_b, theta_b)))
    a_first = (tau_a < tau_b) | ((tau_a == tau_b) & fell_a)
    first = np.where(a_first, theta_a, theta_b)
    margin = np.abs(first) - np.pi / 2
    alike = (tau_a == tau_b) & (fell_a == fell_b)
    return alike | ((margin >= 0) & (margin <= rtol * np.maximum(np.abs(first), THETA0)))


def fell_of(tau, theta, n_steps: int) -> np.ndarray:
    """Whether each member fell: before the last step (tau < n_steps), or at it (|theta| past
    pi/2: a standing member ends within pi/2)."""
    return (np.asarray(tau) < n_steps) | (np.abs(np.asarray(theta)) > np.pi / 2)


def _angles_agree(a, b, rtol):
    return np.abs(a - b) <= rtol * np.maximum(np.abs(a), THETA0)


def compare(recorded: dict, now: dict, *, exact: bool = False) -> list[str]:
    """Lines naming every array that differs from the record more than the comparison allows
    (see the module docstring); ``exact``: every array bit for bit."""
    recorded = {k: v for k, v in recorded.items() if k != MACHINE_KEY}
    now = {k: v for k, v in now.items() if k != MACHINE_KEY}
    problems = []
    for key in sorted(set(recorded) ^ set(now)):
        where = "recorded but not computed now" if key in recorded else "computed now but not recorded"
        problems.append(f"{key}: {where}")
    for case in sorted({k.split("/")[0] for k in set(recorded) & set(now)}):
        rec = {k.split("/")[1]: np.asarray(v) for k, v in recorded.items() if k.split("/")[0] == case}
        cur = {k.split("/")[1]: np.asarray(v) for k, v in now.items() if k.split("/")[0] == case}
        common = sorted(set(rec) & set(cur))
        shapes = [f"{case}/{v}: shapes {rec[v].shape} recorded, {cur[v].shape} now"
                  for v in common if rec[v].shape != cur[v].shape]
        if shapes:
            problems += shapes
            continue
        if exact:
            problems += [f"{case}/{v}: differs ({_count_unequal(rec[v], cur[v])} elements)" for v in common
                         if not np.array_equal(rec[v], cur[v], equal_nan=rec[v].dtype.kind == "f")]
            continue
        problems += _compare_across_cpus(case, {v: rec[v] for v in common}, {v: cur[v] for v in common})
    return problems


def _count_unequal(a, b) -> int:
    """Elements that differ, NaN equal to NaN."""
    same = a == b
    if a.dtype.kind == "f":
        same |= np.isnan(a) & np.isnan(b)
    return int(np.sum(~same))


def _compare_across_cpus(case: str, rec: dict, cur: dict) -> list[str]:
    precision, n_steps = case_numerics(case)
    rtol = angle_tolerance(precision, n_steps)
    problems = []
    same = None  # members whose survival times (and, where the angles tell it, fates) are equal
    if "tau" in rec:
        same = rec["tau"] == cur["tau"]
        if precision == "float32" and "theta" in rec:
            same &= fell_of(rec["tau"], rec["theta"], n_steps) == fell_of(cur["tau"], cur["theta"], n_steps)
            ok = explained_fall(rec["tau"], rec["theta"], cur["tau"], cur["theta"], rtol, n_steps)
            if not ok.all():
                problems.append(f"{case}/tau: {int(np.sum(~ok))} members fall at other steps without a fall "
                                f"decided within {rtol:.1e} of pi/2 (float32, {n_steps} steps)")
        elif not same.all():
            problems.append(f"{case}/tau: differs ({int(np.sum(~same))} elements; {precision} survival times "
                            "are the same on every CPU)")
    if "theta" in rec:
        # the angles of members that end otherwise are of other steps: not compared
        near = _angles_agree(rec["theta"], cur["theta"], rtol) | (False if same is None else ~same)
        if not near.all():
            worst = float(np.max(np.abs(rec["theta"] - cur["theta"]) / np.maximum(np.abs(rec["theta"]), THETA0)))
            problems.append(f"{case}/theta: {int(np.sum(~near))} final angles differ by up to {worst:.2e} "
                            f"relative (tolerance {rtol:.1e}: {precision}, {n_steps} steps)")
    for name in sorted(set(rec) - {"tau", "theta", "n_survived", "p", "mean_tau"}):
        # a search's and an experiment's other variables (float64 only): counts and statuses
        # exactly; floats (thresholds, and statistics that NumPy computes with SIMD paths that
        # differ between CPUs) to STATISTIC_RTOL
        a, b = rec[name], cur[name]
        near = a == b if a.dtype.kind in "biu" else np.isclose(a, b, rtol=STATISTIC_RTOL, atol=0.0, equal_nan=True)
        if not np.all(near):
            problems.append(f"{case}/{name}: differs ({int(np.sum(~near))} elements)")
    for name in ("n_survived", "p", "mean_tau"):
        if name not in rec:
            continue
        a, b = rec[name], cur[name]
        if precision != "float32" or same is None:
            if not np.array_equal(a, b):
                problems.append(f"{case}/{name}: differs ({int(np.sum(a != b))} elements)")
            continue
        # float32: a cell's count moves by at most its members that end otherwise, p with it,
        # and <tau> (a fraction of n_steps) by what their times move
        n_runs = same.shape[-1]
        moved = np.sum(~same, axis=-1)
        if name == "mean_tau":
            off = np.abs(a - b) > np.sum(np.abs(rec["tau"] - cur["tau"]), axis=-1) / (n_runs * n_steps) + 1e-12
        else:
            scale = n_runs if name == "p" else 1
            off = np.abs(np.rint(a * scale) - np.rint(b * scale)) > moved
        if np.any(off):
            problems.append(f"{case}/{name}: moves more than the members that end otherwise explain")
    return problems


def spread(members: int = 40_000, n_steps: int = MEMBER_STEPS, seed: int = 11) -> list[dict]:
    """How far two addition orders move results: the lanes and member layouts (which sum the
    excitation's terms in other orders, as two CPUs' vector widths do) on ``members`` random
    ragged members like the recorded ones, per model and precision.  Per row: the quantiles of
    the final-angle spread in units of u n_steps (relative to max(|theta|, theta0)), the falls,
    the members that fall at other steps, and how many would be expected from the spread (each
    fall's chance: its spread over the angle it moves in its last step)."""
    import taichi_pend as tp
    from taichi_pend._engine import integrate, prepare_members

    tp.init("cpu")
    rng = np.random.default_rng(seed)
    n_max = 24
    omega = rng.uniform(100.0, 600.0, (members, n_max))
    phi = rng.uniform(-np.pi, np.pi, (members, n_max))
    n_sines = rng.choice(np.array([1, 6, 24]), size=members).astype(np.int32)
    w0 = rng.uniform(100.0, 400.0, members)
    amp = rng.uniform(0.0, 1.5, (members, n_max)) * np.sqrt(2 * w0 * 100.0 * 600.0 / n_sines)[:, None]
    ensemble = prepare_members(omega, phi, amp, w0, n_sines)
    rows = []
    for model in ("linear", "nonlinear"):
        for precision in ("float64", "float32"):
            numerics = tp.Numerics(n_steps=n_steps, theta0=THETA0, model=model, precision=precision)
            a = integrate(ensemble, numerics, layout="lanes")
            b = integrate(ensemble, numerics, layout="member")
            same = a.tau == b.tau
            u = float(np.finfo(precision).eps) / 2
            rel = np.abs(a.theta - b.theta) / np.maximum(np.abs(a.theta), THETA0) / (u * n_steps)
            falls = a.fell & same
            last_step = np.abs(a.dtheta[falls]) * numerics.dt
            expected = float(np.sum(np.minimum(1.0, np.abs(a.theta - b.theta)[falls] / last_step)))
            q = np.quantile(rel[same], [0.5, 0.99, 0.999, 1.0])
            rows.append(dict(model=model, precision=precision, median=q[0], q99=q[1], q999=q[2], max=q[3],
                             falls=int(a.fell.sum()), moved=int(np.sum(~same)), expected=expected))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("action", choices=("record", "compare", "spread"),
                    help="spread: how far two addition orders move results (the tolerance's measurement)")
    ap.add_argument("file", nargs="?", default=str(ROOT / "tests" / "data" / "recorded_results.npz"),
                    help="the .npz record (default tests/data/recorded_results.npz)")
    ap.add_argument("--members", type=int, default=40_000, help="spread: members (default 40000)")
    ap.add_argument("--full", action="store_true",
                    help="also the cases beyond the paper's and the data of every reproduce --quick experiment, "
                         "both models (a few minutes; record always makes the full record)")
    ap.add_argument("--exact", action="store_true",
                    help="every array bit for bit (a refactor, on the machine and installation of the record)")
    args = ap.parse_args(argv)
    if args.action == "spread":
        print(f"lanes against member layout, {args.members} members x {MEMBER_STEPS} steps; final-angle spread "
              f"in u n_steps (tolerance: {ANGLE_C:g})")
        print(f"{'model':10s} {'precision':9s} {'median':>8s} {'99 %':>8s} {'99.9 %':>8s} {'max':>8s} "
              f"{'falls':>7s} {'moved':>6s} {'expected':>8s}")
        for r in spread(args.members):
            print(f"{r['model']:10s} {r['precision']:9s} {r['median']:8.2g} {r['q99']:8.2g} {r['q999']:8.2g} "
                  f"{r['max']:8.2g} {r['falls']:7d} {r['moved']:6d} {r['expected']:8.2g}")
        return 0
    now = results(full=args.full or args.action == "record")
    if args.action == "record":
        Path(args.file).parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(args.file, **now, **{MACHINE_KEY: np.array(machine())})
        print(f"recorded {len(now)} arrays in {args.file}")
        return 0
    with np.load(args.file) as z:
        recorded = {k: z[k] for k in z.files}
    if not args.full:
        recorded = {k: v for k, v in recorded.items() if not in_full_record(k)}
    print(f"recorded on: {recorded.get(MACHINE_KEY, np.array('(not said)'))}\nthis machine: {machine()}")
    problems = compare(recorded, now, exact=args.exact)
    for line in problems:
        print(line)
    kind = "bit for bit" if args.exact else "within what another CPU may change"
    print(f"{len(now) - len(problems)} of {len(now)} arrays agree {kind} with {args.file}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
