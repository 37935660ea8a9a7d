"""The command line: thread counts taken from the job, the SLURM template passing them on, a
"best cell" that is a maximal cell, and no Taichi banner unless ``--verbose``."""

import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402

import taichi_pend as tp  # noqa: E402
from taichi_pend._cli._main import main  # noqa: E402

SCAN_FILE = "omega_min = [100, 200]\nomega_max = 500\nn_sines = 3\nn_runs = 2\nn_steps = 200\nseed = 1\n"


@pytest.fixture
def scan_file(tmp_path):
    path = tmp_path / "scan.toml"
    path.write_text(SCAN_FILE)
    return path


@pytest.fixture
def restore_runtime():
    """Give the tests that follow back the thread setting they had."""
    before = tp.runtime_info()["threads"]
    yield
    if tp.runtime_info()["threads"] != before:
        tp.init("cpu", threads=before)


def _scan(scan_file, tmp_path, *extra):
    return main(["scan", str(scan_file), "--out", str(tmp_path / "s.nc"), "--arch", "cpu", "--quiet", *extra])


def test_scan_threads_option_reaches_taichi(scan_file, tmp_path, monkeypatch, restore_runtime):
    monkeypatch.delenv("SLURM_CPUS_PER_TASK", raising=False)
    assert _scan(scan_file, tmp_path, "--threads", "1") == 0
    assert tp.runtime_info()["threads"] == 1


def test_scan_threads_default_from_slurm(scan_file, tmp_path, monkeypatch, restore_runtime):
    monkeypatch.setenv("SLURM_CPUS_PER_TASK", "1")
    assert _scan(scan_file, tmp_path) == 0
    assert tp.runtime_info()["threads"] == 1


def test_scan_threads_default_from_cpu_affinity(scan_file, tmp_path, monkeypatch, restore_runtime):
    monkeypatch.delenv("SLURM_CPUS_PER_TASK", raising=False)
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {3}, raising=False)
    assert _scan(scan_file, tmp_path) == 0
    assert tp.runtime_info()["threads"] == 1


def test_bad_thread_counts_are_refused(scan_file, tmp_path, monkeypatch, capsys):
    assert _scan(scan_file, tmp_path, "--threads", "0") == 2
    assert "--threads 0" in capsys.readouterr().err
    monkeypatch.setenv("SLURM_CPUS_PER_TASK", "many")
    assert _scan(scan_file, tmp_path) == 2
    assert "SLURM_CPUS_PER_TASK='many'" in capsys.readouterr().err


def test_slurm_template_passes_the_threads_on(scan_file, capsys):
    assert main(["slurm-template", str(scan_file), "--cpus", "8"]) == 0
    script = capsys.readouterr().out
    assert "#SBATCH --cpus-per-task=8" in script
    exec_line = script[script.index("exec "):]
    assert exec_line.startswith(f"exec {sys.executable} -m taichi_pend scan {scan_file} ")
    # two cells: two array tasks (one shard each), not the default ten with eight empty
    assert '--threads "${SLURM_CPUS_PER_TASK}"' in exec_line and '--shard "${SLURM_ARRAY_TASK_ID}/2"' in exec_line
    assert "#SBATCH --array=0-1" in script


def test_slurm_template_refuses_what_the_job_would_refuse(scan_file, tmp_path, capsys):
    # a value the scan refuses (every array task would fail on it), and more shards than cells
    bad = tmp_path / "bad.toml"
    bad.write_text(SCAN_FILE.replace("omega_max = 500", "omega_max = 50"))
    assert main(["slurm-template", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: taichi-pend scan would refuse it" in err and "omega" in err, err
    assert main(["slurm-template", str(scan_file), "--shards", "5"]) == 2
    assert "the job has 2 cells, so 3 tasks would compute nothing; use --shards 2 or fewer" in capsys.readouterr().err


def test_slurm_template_fits_the_partition(scan_file, capsys, monkeypatch):
    from taichi_pend._cli import _slurm

    monkeypatch.setattr(_slurm, "partition_cpus", lambda partition=None: 4)
    assert main(["slurm-template", str(scan_file), "--cpus", "16", "--partition", "short"]) == 2
    assert ("--cpus 16: the nodes of partition 'short' have at most 4 CPUs (sinfo), so the tasks would wait "
            "forever; use --cpus 4 or fewer") in capsys.readouterr().err
    assert main(["slurm-template", str(scan_file)]) == 0
    assert "#SBATCH --cpus-per-task=4\n" in capsys.readouterr().out


def test_slurm_template_for_a_thresholds_job(tmp_path, capsys, monkeypatch):
    from taichi_pend._cli import _slurm

    monkeypatch.setattr(_slurm, "partition_cpus", lambda partition=None: None)
    config = tmp_path / "th.toml"
    config.write_text("omega_min = 300\nomega_max = 600\nn_sines = [10, 40]\nn_runs = 50\nseed = 1\n"
                      "bracket = [0.2, 2.2]\n")
    assert main(["slurm-template", str(config), "--command", "thresholds", "--shards", "2",
                 "--python", "/opt/py/bin/python"]) == 0
    script = capsys.readouterr().out
    assert f"exec /opt/py/bin/python -m taichi_pend thresholds {config} --out" in script
    assert "#SBATCH --cpus-per-task=16" in script and "sinfo did not say" in script
    assert "/opt/py/bin/python -m taichi_pend merge shards/shard-*.nc --out th.nc" in script


def _tied_diagram():
    """p over (omega_min, omega_max) with two maximal cells on a diagonal: the first omega_min
    and the first omega_max of the maxima, taken apart, name the cell (100, 400) with p = 0.5."""
    p = np.array([[0.5, 1.0], [1.0, 0.5]])
    return xr.Dataset({"p": (("omega_min", "omega_max"), p)},
                      coords={"omega_min": [100.0, 150.0], "omega_max": [400.0, 500.0]},
                      attrs={"n_runs": 2, "n_steps": 10})


def test_diagram_summary_names_a_maximal_cell(tmp_path, monkeypatch, capsys):
    fake = lambda **kwargs: _tied_diagram()  # noqa: E731
    monkeypatch.setattr("taichi_pend._scan._survival.scan", fake)  # what the diagram command calls
    assert main(["diagram", "--quick", "--n-sines", "2", "--arch", "cpu", "--out", str(tmp_path / "d.png")]) == 0
    out = capsys.readouterr().out
    assert "p_max at omega_min=100, omega_max=500" in out, out


def test_diagram_sets_the_axes_the_amplitude_and_the_friction(tmp_path, monkeypatch, capsys):
    given = {}

    def fake(**kwargs):
        given.update(kwargs)
        return _tied_diagram()

    monkeypatch.setattr("taichi_pend._scan._survival.scan", fake)  # what the diagram command calls
    assert main(["diagram", "--omega-min", "100:200", "--omega-max", "500", "--step", "50", "--amplitude-ratio",
                 "1.2", "--damping", "0.5", "--n-sines", "2", "--arch", "cpu", "--out", str(tmp_path / "d.png")]) == 0
    assert list(given["omega_min"]) == [100, 150, 200] and list(given["omega_max"]) == [500], given
    assert given["amplitude_ratio"] == 1.2 and given["damping"] == 0.5, given
    assert "A=1.2 A_c" in capsys.readouterr().out
    for bad, option in ((["--omega-min", "300:100"], "--omega-min '300:100'"), (["--damping", "-1"], "--damping -1"),
                        (["--omega-max", "400:450", "--step", "100"], "--step 100")):
        assert main(["diagram", *bad, "--arch", "cpu", "--out", str(tmp_path / "x.png")]) == 2
        assert option in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()


def _run(tmp_path, *args):
    """stdout and stderr of ``python -m taichi_pend ARGS`` with Taichi's logging left as it is."""
    env = {k: v for k, v in os.environ.items() if k not in ("TI_LOG_LEVEL", "ENABLE_TAICHI_HEADER_PRINT")}
    proc = subprocess.run([sys.executable, "-m", "taichi_pend", *args], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout + proc.stderr


def _run_cli(tmp_path, *extra):
    return _run(tmp_path, "diagram", "--quick", "--n-sines", "2", "--n-steps", "200", "--arch", "cpu",
                "--out", str(tmp_path / "x.png"), *extra)


def test_command_line_prints_no_taichi_banner_unless_verbose(tmp_path):
    quiet = _run_cli(tmp_path)
    assert "[Taichi]" not in quiet, quiet
    assert "p_max at" in quiet
    loud = _run_cli(tmp_path, "--verbose")
    assert "[Taichi] version" in loud and "[Taichi] Starting on arch" in loud, loud


def test_verbose_reaches_the_worker_processes(scan_file, tmp_path):
    out = _run(tmp_path, "scan", str(scan_file), "--out", str(tmp_path / "s.nc"), "--arch", "cpu", "--quiet",
               "--workers", "1", "--threads", "1", "--verbose")
    # one "Starting on arch" line from this process, one from the worker
    assert out.count("[Taichi] Starting on arch") == 2, out


def test_an_error_prints_every_line_of_its_message(scan_file, tmp_path, capsys):
    # a changed scan resumed into its old checkpoint: the first line says what is wrong, the
    # later ones what differs and how to fix it; none of them may be dropped
    checkpoint = tmp_path / "ck"
    assert _scan(scan_file, tmp_path, "--checkpoint", str(checkpoint), "--keep-checkpoint") == 0
    capsys.readouterr()
    scan_file.write_text(SCAN_FILE.replace("n_runs = 2", "n_runs = 3"))
    assert _scan(scan_file, tmp_path, "--checkpoint", str(checkpoint), "--overwrite") == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert lines[0].startswith("taichi-pend: error: ") and "belongs to a different scan" in lines[0], err
    assert any("n_runs" in line for line in lines[1:]), f"what differs is not printed:\n{err}"
    assert "use another checkpoint directory" in err, f"the fix is not printed:\n{err}"
    assert "Traceback" not in err


@pytest.mark.parametrize("command", ["diagram", "scan", "reproduce"])
def test_an_arch_that_cannot_start_is_one_error_not_a_traceback(command, scan_file, tmp_path, capsys):
    args = {"diagram": ["diagram", "--quick", "--n-sines", "3", "--out", str(tmp_path / "d.png")],
            "scan": ["scan", str(scan_file), "--out", str(tmp_path / "s.nc"), "--quiet"],
            "reproduce": ["reproduce", "--quick", "--only", "fig5a", "--out", str(tmp_path / "r")]}[command]
    try:
        rc = main([*args, "--arch", "cuda"])
    finally:
        tp.init("cpu")
    if rc == 0:
        pytest.skip("a CUDA GPU is usable here")
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("taichi-pend: error: --arch cuda: "), err
    assert "use arch='cpu'" in err and "Traceback" not in err, err


def test_reproduce_refuses_an_empty_only(tmp_path, capsys):
    for only in ("", "fig1,", " , "):
        assert main(["reproduce", "--quick", "--only", only, "--out", str(tmp_path / "r"), "--arch", "cpu"]) == 2
        err = capsys.readouterr().err
        assert "--only" in err and "empty name" in err, err
    assert not (tmp_path / "r").exists(), "a refused --only started the run"
    from taichi_pend._paper._reproduce import reproduce

    with pytest.raises(ValueError, match="names no experiment"):
        reproduce(only=[], out_dir=str(tmp_path / "r"))


def test_the_help_shows_each_options_default_and_no_markup(capsys):
    for argv in (["--help"], ["diagram", "--help"], ["scan", "--help"]):
        with pytest.raises(SystemExit):
            main(argv)
        out = capsys.readouterr().out
        assert "``" not in out, f"reST markup in taichi-pend {' '.join(argv)}:\n{out}"
        assert "taichi_pend._" not in out, f"a private module named in taichi-pend {' '.join(argv)}:\n{out}"
        if argv[0] == "diagram":
            for option in ("--n-sines", "--seed", "--model", "--step", "--arch"):
                text = out[out.index(f"\n  {option}"):].split("\n  -")[1]
                assert "default" in text, f"diagram {option} does not show its default:\n{text}"


def test_a_scan_never_replaces_a_finished_result_unasked(scan_file, tmp_path, capsys):
    assert _scan(scan_file, tmp_path) == 0
    out = tmp_path / "s.nc"
    before = out.stat().st_mtime_ns
    capsys.readouterr()
    assert _scan(scan_file, tmp_path) == 2
    err = capsys.readouterr().err
    assert f"--out {out} exists" in err and "--overwrite" in err, err
    assert out.stat().st_mtime_ns == before, "the refused scan touched the finished result"
    assert _scan(scan_file, tmp_path, "--overwrite") == 0
