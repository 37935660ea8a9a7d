"""benchmarks/large_scan.py runs at a tiny size and reports what it measured (no timing asserts)."""

import json

from helpers import load_benchmark


def test_large_scan_quick(tmp_path, capsys):
    mod = load_benchmark("large_scan")
    out = tmp_path / "large.json"
    mod.main(["--quick", "--json", str(out)])
    report = json.loads(out.read_text())
    assert [r["members"] for r in report["growth"]] == [160, 640]
    assert all(r["peak_rss_mib"] > 0 and r["wall_s"] > 0 for r in report["growth"])
    times = report["overhead"]["times_s"]
    assert {"in-process", "checkpoint"} <= set(times) and all(len(t) == 1 for t in times.values())
    text = capsys.readouterr().out
    assert text.index("time/in-process") < text.index("peak RSS MiB"), "ratios come first"
