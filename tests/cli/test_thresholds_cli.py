"""``taichi-pend thresholds FILE.toml``: the file's keys, the result against tp.thresholds, progress."""

import signal

import numpy as np
import pytest
import xarray as xr
from helpers import forbid_kernels

import taichi_pend as tp
from taichi_pend._cli import main
from taichi_pend._scan._scanfile import load_scan_file

# l = 1 m falls unforced after ~1.7 s, within the 1.8 s horizon; tiny, to keep the suite light
FILE = """\
omega_min = 300
omega_max = [550, 600]
n_sines = 5
length = 1.0
n_runs = 12
seed = 5
dt = 3e-4
n_steps = 6000
bracket = [0.2, 2.2]
rtol = 1e-2
coarse = 8
"""
KW = dict(omega_min=300, omega_max=[550, 600], n_sines=5, length=1.0, n_runs=12, seed=5, dt=3e-4, n_steps=6000,
          bracket=(0.2, 2.2), rtol=1e-2, coarse=8)


def _run(tmp_path, text, *extra):
    path = tmp_path / "th.toml"
    path.write_text(text)
    return main(["thresholds", str(path), "--out", str(tmp_path / "th.nc"), "--arch", "cpu", *extra])


def test_the_command_writes_what_tp_thresholds_returns_and_logs_launches(tmp_path, capsys):
    assert _run(tmp_path, FILE) == 0
    out, err = capsys.readouterr()
    written = xr.load_dataset(tmp_path / "th.nc")
    direct = tp.thresholds(**KW)
    np.testing.assert_array_equal(written.A_star.values, direct.A_star.values)  # NaN where outside
    np.testing.assert_array_equal(written.bracket_status.values, direct.bracket_status.values)
    assert (direct.bracket_status.values == 0).sum() >= 12, "too few members inside the bracket to compare"
    np.testing.assert_array_equal(written.bracket, [0.2, 2.2])
    assert written.rtol == 1e-2 and written.coarse == 8
    # one summary line per group of cells (a single group: no sequence but omega_max)
    summary = [line for line in out.splitlines() if line.startswith("all cells: ")]
    assert len(summary) == 1 and "2 cells x 12 runs; A0/A_c " in summary[0], out
    assert "A_numerical/A_c" in summary[0] and "verified" in summary[0]
    # progress in launches (not members): 2 cells in one chunk of 9 + 5 + 2 launches (coarse
    # pass, bisection estimate ceil(log2(2 / 8 / 0.01)), verification), the
    # final line at 100 %
    log = [line for line in err.splitlines() if line.startswith("[thresholds] ")]
    assert log and log[-1].startswith("[thresholds] 16/16 launches (100.0%)"), err
    assert "launches/s" in log[-1] and "member" not in err


def test_info_describes_a_thresholds_result(tmp_path, capsys):
    assert _run(tmp_path, FILE, "--quiet") == 0
    capsys.readouterr()
    assert main(["info", str(tmp_path / "th.nc")]) == 0
    out = capsys.readouterr().out
    assert "critical amplitudes member by member" in out and "omega_max 2 {550, 600}" in out, out
    assert "members: 2 cells x 12 runs = 24" in out and "amplitude searched" in out, out
    ds = tp.load(tmp_path / "th.nc")
    ratio = (ds.A0 / ds.A_c).values
    assert f"A0/A_c: min {ratio.min():.3f}" in out and f"verified: {tp.verified_fraction(ds):.1%}" in out, out


def test_groups_of_cells_get_a_line_each(tmp_path, capsys):
    text = FILE.replace("omega_max = [550, 600]", "omega_max = 600").replace("n_sines = 5", "n_sines = [4, 5]")
    assert _run(tmp_path, text, "--quiet") == 0
    out, err = capsys.readouterr()
    assert "n_sines=4: 1 cell x 12 runs" in out and "n_sines=5: 1 cell x 12 runs" in out, out
    assert "[thresholds]" not in err, "--quiet shows no progress"


@pytest.mark.parametrize("line, message", [
    ("amplitude = 100.0", "line 12: amplitude cannot be set in a thresholds file: the search sets the amplitude"),
    ("amplitude_ratio = [1.0, 2.0]", "line 12: amplitude_ratio cannot be set in a thresholds file"),
    ("epsilon = 0.1", "line 12: epsilon cannot be set"),
    ("braket = [0.5, 1.5]", "line 12: unknown key 'braket'; did you mean 'bracket'?"),
])
def test_bad_keys_exit_2_naming_the_file_and_line(tmp_path, capsys, monkeypatch, line, message):
    forbid_kernels(monkeypatch)
    assert _run(tmp_path, FILE + line + "\n") == 2
    err = capsys.readouterr().err
    assert f"th.toml, {message}" in err, err


@pytest.mark.parametrize("old, new, message", [
    ("bracket = [0.2, 2.2]", "bracket = [2.2, 0.2]", "line 9: bracket=(2.2, 0.2): give (low, high) with 0 <= low"),
    ("bracket = [0.2, 2.2]", "bracket = [0.2]", "line 9: bracket must be a list of two numbers"),
    ("rtol = 1e-2", "rtol = 0.5", "line 10: rtol=0.5 must lie in [1e-12, 0.1)"),
    ("coarse = 8", "coarse = 1", "line 11: coarse=1 must be an integer in [2, 10000]"),
])
def test_bad_search_values_name_the_file_and_line(tmp_path, old, new, message):
    path = tmp_path / "th.toml"
    path.write_text(FILE.replace(old, new))
    with pytest.raises(ValueError) as info:
        load_scan_file(path, search=True)
    assert str(info.value).startswith(f"{path}, {message}"), str(info.value)


def test_a_scan_file_refuses_the_search_keys(tmp_path):
    path = tmp_path / "scan.toml"
    path.write_text(FILE)
    with pytest.raises(ValueError, match=r"line 9: bracket is a key of `taichi-pend thresholds` files"):
        load_scan_file(path)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_an_interrupt_exits_128_plus_the_signal_and_says_how_to_resume(tmp_path, capsys, monkeypatch, signum):
    from taichi_pend._cli import _jobs, _thresholds_command

    def killed(**kwargs):
        if signum == signal.SIGTERM:  # what the SIGTERM handler the command installs raises
            signal.getsignal(signal.SIGTERM)(signum, None)
        raise KeyboardInterrupt

    monkeypatch.setattr(_thresholds_command, "thresholds", killed)
    assert _run(tmp_path, FILE) == 128 + signum
    err = capsys.readouterr().err
    assert f"interrupted by {signal.Signals(signum).name}; run the same command to resume" in err, err
    assert not (tmp_path / "th.nc").exists()
    assert signal.getsignal(signal.SIGTERM) is not _jobs._raise_terminated, "handler left installed"


def test_a_search_object_is_the_keywords(monkeypatch):
    search = tp.Search(bracket=[0.5, 1.5], rtol=0.01, coarse=4)
    assert search.bracket == (0.5, 1.5) and tp.Search() == tp.Search(bracket=(0.0, 3.0), rtol=1e-3, coarse=16)
    grid = {k: v for k, v in KW.items() if k not in ("bracket", "rtol", "coarse")}
    a = tp.thresholds(**{**grid, "omega_max": 600, "n_runs": 6}, search=search)
    b = tp.thresholds(**{**grid, "omega_max": 600, "n_runs": 6}, bracket=(0.5, 1.5), rtol=0.01, coarse=4)
    np.testing.assert_array_equal(a.A_star.values, b.A_star.values)
    assert a.attrs["coarse"] == 4 and a.attrs["rtol"] == 0.01
    forbid_kernels(monkeypatch)
    with pytest.raises(ValueError, match="rtol=0.5 must lie in"):  # keywords update a given search
        tp.thresholds(**grid, search=search, rtol=0.5)
