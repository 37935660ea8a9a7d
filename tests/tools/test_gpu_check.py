"""tools/gpu_check.py's logic with a stand-in for the engine (no kernel runs), and one slow dry
run of its scan -> member-layout path on the CPU.

The stand-in ``integrate`` makes the fall of each member depend on its amplitude alone and the
final angle depend on the layout a little (as the member and lanes layouts sum f in different
orders), so that what the script compares with what can be seen in its verdicts.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import load_script

import taichi_pend as tp
from taichi_pend._engine import MemberResult

#: relative difference of the final angle between the two layouts in the stand-in: beyond the
#: 1e-9 of a same-layout comparison, within the 1e-7 of the member-vs-lanes one
LAYOUT_SPREAD = 5e-9


@pytest.fixture()
def gpu_check():
    return load_script("gpu_check")


def fake_engine(calls, fall_fraction=0.5, raise_on=None):
    """An ``integrate`` that records (layout, precision, model, n_steps) and returns members
    whose upper ``fall_fraction`` of amplitudes fall, spread evenly over the horizon."""

    def integrate(members, numerics, *, layout=None, n_values=None, progress=None):
        key = (layout, numerics.precision, numerics.model, numerics.n_steps)
        calls.append(key)
        if raise_on is not None and len(calls) == raise_on:
            raise RuntimeError("stand-in CUDA error")
        ratio = members.amp[:, 0] / np.max(members.amp[:, 0])
        order = np.argsort(np.argsort(-ratio))  # 0 for the largest amplitude
        fell = order < fall_fraction * members.size
        tau = np.where(fell, 1 + (order * (numerics.n_steps - 1)) // max(1, members.size - 1), numerics.n_steps)
        theta = 0.5 + ratio * (1.0 + (LAYOUT_SPREAD if layout == "lanes" else 0.0))
        return MemberResult(tau=tau.astype(np.int64), fell=fell, theta=theta, dtheta=-theta)

    return integrate


def run(gpu_check, monkeypatch, capsys, argv, **fake):
    calls = []
    monkeypatch.setattr(gpu_check, "integrate", fake_engine(calls, **fake))
    monkeypatch.setattr(gpu_check, "init", lambda arch: arch)  # no runtime: the stand-in needs none
    status = gpu_check.main(["--no-panel", *argv])
    return status, capsys.readouterr().out, calls


def rows(out):
    return [line for line in out.splitlines() if " vs cpu " in line and ("PASS" in line or "FAIL" in line
                                                                          or "SKIP" in line or "n/a" in line)]


def test_float64_member_layout_is_checked_against_the_cpu_member_layout(gpu_check, monkeypatch, capsys):
    # the two layouts differ by 5e-9 (summation order): the same-layout check passes at 1e-9 and
    # the member-vs-lanes one at 1e-7 (before: member against lanes at 1e-9, a FAIL)
    status, out, calls = run(gpu_check, monkeypatch, capsys,
                             ["--arch", "cuda", "--quick", "--models", "linear", "--precisions", "float64"])
    assert status == 0, out
    table = rows(out)
    assert any("cuda vs cpu member" in r and "PASS" in r and "dtheta within" in r for r in table), out
    assert any("cuda vs cpu lanes (2nd)" in r and "PASS" in r and "theta within 1e-07" in r for r in table), out
    assert ("member", "float64", "linear", 5000) in calls[:2], calls  # the CPU reference of the same layout


def test_an_ensemble_that_never_falls_is_uninformative(gpu_check, monkeypatch, capsys):
    status, out, _ = run(gpu_check, monkeypatch, capsys,
                         ["--arch", "cpu", "--quick", "--models", "linear", "--skip-lanes"], fall_fraction=0.0)
    assert status == 1, out
    table = rows(out)
    assert table and all("FAIL" in r and "uninformative: fall fraction 0.00" in r for r in table), out


def test_falls_in_one_launch_are_uninformative(gpu_check, monkeypatch, capsys):
    # float64 at 5000 steps with the default resync (1e4 steps) is one member-layout launch
    status, out, _ = run(gpu_check, monkeypatch, capsys,
                         ["--arch", "cpu", "--quick", "--models", "linear", "--precisions", "float64",
                          "--skip-lanes", "--steps", "900"])
    assert status == 1, out
    assert "falls in 1 of the member layout's 1 launches" in out, out


def test_the_checks_print_the_k_histogram_and_need_both_schemes(gpu_check, monkeypatch, capsys):
    status, out, _ = run(gpu_check, monkeypatch, capsys, ["--arch", "cpu", "--quick", "--models", "linear"])
    assert status == 0, out
    assert "K histogram (float64) {N: {K: members}}: {10: {0: 128}, 40: {" in out, out
    assert all("K=0/K>0 128/128" in r for r in rows(out) if " member " in r), out


def test_the_first_exception_stops_the_arch_runs_and_prints_its_traceback(gpu_check, monkeypatch, capsys):
    # --quick, both models, float64: 2 member references + 2 lanes references on the CPU, then the
    # arch's linear member run raises (call 5): the nonlinear arch run must not be launched
    status, out, calls = run(gpu_check, monkeypatch, capsys,
                             ["--arch", "cuda", "--quick", "--precisions", "float64"], raise_on=5)
    assert status == 1, out
    assert len(calls) == 5, calls
    assert "Traceback (most recent call last)" in out and "RuntimeError: stand-in CUDA error" in out, out
    assert sum("SKIP" in r for r in rows(out)) == 3, out  # linear vs lanes, nonlinear vs member and lanes


def test_lanes_layout_is_off_by_default_on_cuda_and_falls_within_its_steps(gpu_check, monkeypatch, capsys):
    status, out, calls = run(gpu_check, monkeypatch, capsys, ["--arch", "cuda", "--models", "linear"])
    assert status == 0, out
    assert "not checked (--lanes checks it)" in out and not any(" lanes  " in r for r in rows(out)), out
    status, out, calls = run(gpu_check, monkeypatch, capsys, ["--arch", "cuda", "--models", "linear", "--lanes"])
    lanes = gpu_check.FULL["lanes"]
    assert lanes.steps < gpu_check.FULL["main"].steps and lanes.length == 0.05
    assert ("lanes", "float32", "linear", lanes.steps) in calls, calls


def test_a_panel_without_timed_launches_gives_nan_not_zero_division(gpu_check, monkeypatch):
    import xarray as xr

    def scan(**kw):
        return xr.Dataset({"tau": ("m", np.full(4, 10)), "p": ("c", np.ones(1))})

    monkeypatch.setattr(tp, "scan", scan)
    rows = gpu_check.panel_rows("cpu", gpu_check.QUICK, ("linear",), None)
    assert all(np.isnan(r[7]) for r in rows), rows


@pytest.mark.slow
def test_dry_run_of_the_member_layout_panel_on_the_cpu(gpu_check, capsys):
    # the scan -> member-layout path of the panel (--layout member) on the CPU arch, at the quick size
    try:
        status = gpu_check.main(["--arch", "cpu", "--quick", "--models", "linear", "--precisions", "float64",
                                 "--skip-lanes", "--layout", "member"])
    finally:
        tp.init("cpu")
    out = capsys.readouterr().out
    assert status == 0, out
    assert "linear    float64   member" in out and "linear    float32   member" in out, out
