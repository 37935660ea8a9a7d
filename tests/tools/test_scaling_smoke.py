"""benchmarks/scaling.py runs at a tiny size and reports the work it measured (no timing asserts)."""

import json

from helpers import load_benchmark


def test_scaling_quick(tmp_path, capsys):
    mod = load_benchmark("scaling")
    out = tmp_path / "scaling.json"
    mod.main(["--quick", "--json", str(out)])
    report = json.loads(out.read_text())
    sweeps = report["sweeps"]
    assert set(sweeps) == {"members", "n_sines", "steps", "early_exit"}
    for rows in sweeps.values():
        assert all(r["rate"] > 0 and r["wall_s"] > 0 for r in rows)
    work = [r["member_steps"] for r in sweeps["members"]]
    assert work[1] == 2 * work[0] and work[2] == 4 * work[0]  # all survive at A_c, l = g
    early = sweeps["early_exit"]
    assert early[2]["member_steps"] < 0.7 * early[0]["member_steps"], "members at l=0.5, 0.3 A_c should fall early"
    assert "time ratio" in capsys.readouterr().out
