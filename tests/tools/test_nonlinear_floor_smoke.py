"""benchmarks/nonlinear_floor.py runs end to end, and its ``stages`` kernel is the floor it claims:
the nonlinear kernel with g(theta) = theta, which integrates the linear model's equation."""

from __future__ import annotations

import json

from helpers import load_benchmark


def test_the_floor_integrates_the_linear_equation(tmp_path):
    # short pendulums (omega0^2 = 1000 1/s^2) fall within the run: the stages kernel's survival
    # times are the linear model's (the same equation, RK4 in stage form against the propagator),
    # not the nonlinear one's
    floor = load_benchmark("nonlinear_floor")
    out = tmp_path / "floor.json"
    floor.main(["--quick", "--workloads", "10,sweep", "--steps", "4000", "--length", "0.0098", "--json", str(out)])
    rows = json.loads(out.read_text())
    assert [r["work"] for r in rows] == ["ensemble N = 10", "sweep, N = 40"]
    for row in rows:
        steps = row["member_steps"]
        assert steps["linear"] < 0.95 * row["members"] * 4000, f"{row['work']}: too few falls to tell the kernels apart"
        assert abs(steps["stages"] - steps["linear"]) <= 0.002 * steps["linear"], (
            f"{row['work']}: stages {steps['stages']} member-steps, linear {steps['linear']}: not g = theta")
        assert steps["nonlinear"] != steps["stages"], f"{row['work']}: the floor integrated sin(theta)"
        assert all(rate > 0 for rate in row["rates"].values())
