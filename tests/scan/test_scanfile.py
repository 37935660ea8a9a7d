"""Scan descriptions in TOML, and progress reporting."""

import io

import pytest
from helpers import forbid_kernels

from taichi_pend._scan._progress import Progress
from taichi_pend._scan._scanfile import load_scan_file, parse_bytes

GOOD = """# Fig. 1 at N = 100, larger ensemble
omega_min = {start = 100, stop = 300, step = 50}
omega_max = [400.0, 600]
n_sines = {start = 10, stop = 40, step = 10}
length = 9.8
epsilon = {start = 0, stop = 10, num = 3}
n_runs = 1000
seed = 2026
keep_tau = false
max_memory = "512 MiB"
"""


def write(tmp_path, text):
    path = tmp_path / "scan.toml"
    path.write_text(text)
    return path


def test_good_file_gives_scan_arguments(tmp_path):
    kw = load_scan_file(write(tmp_path, GOOD))
    assert kw["omega_min"] == [100, 150, 200, 250, 300]  # stop included
    assert kw["omega_max"] == [400.0, 600]
    assert kw["n_sines"] == [10, 20, 30, 40] and all(isinstance(n, int) for n in kw["n_sines"])
    assert kw["epsilon"] == [0.0, 5.0, 10.0]
    assert kw["length"] == 9.8 and kw["n_runs"] == 1000 and kw["seed"] == 2026
    assert kw["max_memory"] == 512 * 2**20 and kw["keep_tau"] is False


@pytest.mark.parametrize("text, message", [
    ("omega_min = 100\nn_runs = = 3\n", r"scan.toml: not valid TOML: .*line 2"),
    (GOOD + "omega_mn = 5\n", r"scan.toml, line 11: unknown key 'omega_mn'; did you mean 'omega_min'\?"),
    (GOOD.replace("n_runs = 1000", 'n_runs = "1000"'), r"line 7: n_runs must be an integer, got a string '1000'"),
    (GOOD.replace("n_runs = 1000", "n_runs = 1000.0"), r"line 7: n_runs must be an integer, got a float"),
    (GOOD.replace("length = 9.8", "length = true"), r"line 5: length must be a number.*got a boolean"),
    (GOOD.replace("n_sines = {start = 10, stop = 40, step = 10}", "n_sines = [10, 2.5]"),
     r"line 4: n_sines must be an integer.*2\.5"),
    (GOOD.replace("step = 50}", "stride = 50}"), r"line 2: omega_min = \{...\} needs exactly the keys start, stop"),
    (GOOD.replace("stop = 300", "stop = 50"), r"line 2: omega_min: stop=50 is below start=100"),
    (GOOD.replace('"512 MiB"', '"lots"'), r"line 10: max_memory: 'lots' is not a size"),
    (GOOD + 'checkpoint = "ck"\n', r"line 11: checkpoint belongs on the command line \(--checkpoint DIR\)"),
    # scan and thresholds show progress by default and have --quiet, no --progress
    (GOOD + "progress = true\n", r"line 11: progress belongs on the command line \(shown by default; --quiet turns "
                                  r"it off\)"),
    (GOOD.replace("seed = 2026\n", ""), r"add `seed = <integer>`"),
    (GOOD.replace("n_sines = {start = 10, stop = 40, step = 10}\n", ""), r"the key n_sines is missing"),
])
def test_bad_files_name_the_key_and_line(tmp_path, text, message):
    with pytest.raises(ValueError, match=message):
        load_scan_file(write(tmp_path, text))


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="cannot read the scan file"):
        load_scan_file(tmp_path / "nope.toml")


def test_values_are_checked_by_scan_before_any_kernel(tmp_path, monkeypatch):
    import taichi_pend as tp

    forbid_kernels(monkeypatch, "a kernel ran for invalid input")
    kw = load_scan_file(write(tmp_path, GOOD.replace("omega_max = [400.0, 600]", "omega_max = [250, 600]")))
    with pytest.raises(ValueError, match="omega_min=250 >= omega_max=250 in a grid cell"):
        tp.scan(**kw)


@pytest.mark.parametrize("text, expected", [(4096, 4096), ("2k", 2000), ("1.5 GiB", 3 * 2**29), ("7B", 7)])
def test_parse_bytes(text, expected):
    assert parse_bytes(text) == expected


def test_progress_log_lines_count_members_rate_and_eta():
    stream = io.StringIO()
    prog = Progress(1000, 100, mode="log", done=200, interval=0.0, stream=stream)
    prog.update(100 * 300)  # 300 members' worth of member-steps
    prog.close()
    lines = stream.getvalue().splitlines()
    assert lines[0] == "[scan] resuming with 200 of 1,000 members already done"
    assert lines[1].startswith("[scan] 500/1,000 members (50.0%)") and "members/s" in lines[1]
    assert "ETA" in lines[1] and len(lines) == 3


def test_progress_says_it_compiles_and_leaves_the_compile_out_of_the_rate():
    stream = io.StringIO()
    prog = Progress(1000, 100, mode="log", interval=0.0, stream=stream)
    prog.compiling("nonlinear lanes kernel (float64)")
    prog.compiling("resync kernel")  # one notice for the kernels of one launch
    prog.t0 -= 3600.0  # as if the compile took an hour
    prog.rate_t0 -= 3600.0
    prog.kernels_ready(3600.0)
    prog.update(100 * 500)  # the segment that compiled: counted, not in the rate
    prog.update(100 * 300)
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("[scan] compiling kernels") and "offline cache" in lines[0], lines
    assert lines[0].endswith("nonlinear lanes kernel (float64)") and lines[1] == "[scan] kernels ready in 3600.0 s"
    assert len(lines) == 3 and lines[2].startswith("[scan] 800/1,000 members (80.0%)"), lines
    rate = float(lines[2].split(" members/s")[0].split(", ")[-1].replace(",", ""))
    assert rate > 300 / 60, f"the rate {rate} members/s counts the compile time: {lines[2]}"
    assert "elapsed 1:00:00" in lines[2], "elapsed is wall time, the compile included"


def test_a_progress_bar_leaves_the_compile_out_of_its_rate():
    prog = Progress(1000, 100, mode="bar")
    prog.compiling("a kernel")
    prog.kernels_ready(2.0)
    prog.update(100 * 500)
    assert prog.bar.n == 500 and prog.bar.last_print_n == 500 and prog.done == 500
    prog.update(100 * 100)
    assert prog.bar.n == 600
    prog.close()


def test_a_progress_bar_counts_members_not_kilomembers():
    prog = Progress(200_000, 10, mode="bar")
    prog.add(50_000)
    text = str(prog.bar)
    prog.close()
    assert "members/s" in text and "kmember" not in text, text
    assert "50.0k/200k" in text, text


def test_the_engine_announces_the_launches_that_build_kernels():
    # the segment loop tells its progress which segments build kernels, and how long they took
    from taichi_pend import Numerics
    from taichi_pend._engine import _driver, _kernels

    calls = []

    class Recorder:
        def compiling(self, description):
            calls.append(("compiling", description))

        def kernels_ready(self, seconds):
            calls.append(("ready", seconds >= 0))

        def update(self, member_steps):
            calls.append(("update", member_steps))

    class Run:
        stride = 10

        def __init__(self, build=False):
            if build:  # the member layout builds its kernels with the run
                _kernels.built("a kernel of the run")

        def segment(self, k_start, n_seg):
            if k_start == 10:
                _kernels.built("a kernel")
            return 1

    run = _driver._run_segments(Run, 2, Numerics(n_steps=30), Recorder())
    assert isinstance(run, Run)
    assert calls == [("update", 20), ("compiling", "a kernel"), ("ready", True), ("update", 20), ("update", 20)]
    calls.clear()
    _driver._run_segments(lambda: Run(build=True), 2, Numerics(n_steps=20), Recorder())
    assert calls == [("compiling", "a kernel of the run"), ("ready", True), ("update", 20),
                     ("compiling", "a kernel"), ("ready", True), ("update", 20)]
    _driver._run_segments(Run, 2, Numerics(n_steps=30), None)  # no progress: nothing to tell
