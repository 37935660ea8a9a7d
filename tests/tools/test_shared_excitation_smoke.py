"""benchmarks/shared_excitation.py runs end to end at the quick size, against this tree's own
revision as the baseline (no timing asserts: old and new are then the same code)."""

import json
import shutil
import subprocess

import pytest
from helpers import ROOT, load_benchmark


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(), reason="needs the git repository")
def test_shared_excitation_quick(tmp_path, capsys):
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True,
                          check=True).stdout.strip()
    out = tmp_path / "rows.json"
    rows = load_benchmark("shared_excitation").main(["--baseline", head, "--quick", "--only", "fig5a",
                                                     "--json", str(out)])
    assert [(r["experiment"], r["model"]) for r in rows] == [("fig5a", "linear")]
    assert rows[0]["old_s"] > 0 and rows[0]["new_s"] > 0 and rows[0]["member_steps"] > 0
    assert rows[0]["differ"].startswith("0 of "), "one revision against itself must agree member by member"
    assert json.loads(out.read_text()) == rows
    assert "new/old speed" in capsys.readouterr().out
