"""Large scans: checkpoint/resume (also across real kills), shards and merge, executors."""

import multiprocessing
import os
import signal
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
from helpers import same_data

import taichi_pend as tp
from taichi_pend._cli._main import main
from taichi_pend._scan import _chunks
from taichi_pend._scan._scanfile import load_scan_file

SMALL = dict(omega_min=[100, 150, 200], omega_max=[400, 500], n_sines=[3, 5], seed=3, n_runs=20,
             n_steps=3000, length=0.05, theta0=0.3, keep_tau=True)


@pytest.fixture(scope="module")
def reference():
    ds = tp.scan(**SMALL)
    assert 0.1 < float(ds.p.mean()) < 0.9, "uninformative test case"
    return ds


def count_cells(monkeypatch):
    done = []
    real = _chunks.run_chunk

    def counting(task, progress=None):
        done.extend(task.cells.tolist())
        return real(task, progress)

    monkeypatch.setattr("taichi_pend._scan._survival.run_chunk", counting)
    return done


def test_resume_computes_only_the_missing_cells(tmp_path, reference, monkeypatch):
    ck = tmp_path / "ck"
    first = tp.scan(**SMALL, checkpoint=ck, chunk_members=40)  # 6 chunks of 2 cells
    same_data(first, reference)
    files = sorted(ck.glob("chunk-*.npz"))
    assert len(files) == 6
    for f in files[::2]:
        f.unlink()  # as if the run had died after half of its chunks
    done = count_cells(monkeypatch)
    resumed = tp.scan(**SMALL, checkpoint=ck, chunk_members=60)  # chunking may differ on resume
    same_data(resumed, reference)
    assert sorted(done) == [0, 1, 4, 5, 8, 9], f"resume recomputed cells {sorted(done)}"
    done.clear()
    same_data(tp.scan(**SMALL, checkpoint=ck), reference)
    assert done == [], "a complete checkpoint still ran a kernel"


def test_damaged_chunks_are_recomputed_not_trusted(tmp_path, reference, monkeypatch):
    ck = tmp_path / "ck"
    tp.scan(**SMALL, checkpoint=ck, chunk_members=40)
    files = sorted(ck.glob("chunk-*.npz"))
    data = files[0].read_bytes()
    files[0].write_bytes(data[: len(data) // 2])  # truncated
    with np.load(files[1]) as z:  # valid zip, tampered values, stale digest
        arrays = dict(z)
    arrays["n_survived"] = arrays["n_survived"] + 1
    np.savez(files[1], **arrays)
    (ck / "chunk-0000000099-junk.npz.tmp-1").write_bytes(b"partial")  # an interrupted write
    done = count_cells(monkeypatch)
    with pytest.warns(RuntimeWarning, match="damaged"):
        resumed = tp.scan(**SMALL, checkpoint=ck, chunk_members=40)
    same_data(resumed, reference)
    assert sorted(done) == [0, 1, 2, 3]
    assert len(list(ck.glob("*.bad"))) == 2


def test_checkpoint_of_another_scan_is_refused(tmp_path):
    ck = tmp_path / "ck"
    tp.scan(**SMALL, checkpoint=ck, chunk_members=40)
    with pytest.raises(ValueError, match=r"different scan(.|\n)*n_runs: 20 in the checkpoint, 21 now"):
        tp.scan(**{**SMALL, "n_runs": 21}, checkpoint=ck)
    with pytest.raises(ValueError, match="seed_entropy"):
        tp.scan(**{**SMALL, "seed": 4}, checkpoint=ck)
    with pytest.raises(ValueError, match="pass an integer seed"):
        tp.scan(**{**SMALL, "seed": None}, checkpoint=tmp_path / "other")


def test_shards_merge_to_the_unsharded_scan(reference):
    parts = [tp.scan(**SMALL, shard=f"{i}/3", chunk_members=20) for i in range(3)]
    for i, part in enumerate(parts):
        assert part.attrs["shard"] == f"{i}/3"
        assert int(part.computed.sum()) == 4 and np.isnan(part.p.values[~part.computed.values]).all()
    same_data(tp.merge_shards(parts[::-1]), reference)  # any order
    with pytest.raises(ValueError, match="missing shard"):
        tp.merge_shards(parts[:2])
    with pytest.raises(ValueError, match="given twice"):
        tp.merge_shards(parts + parts[:1])
    other = tp.scan(**{**SMALL, "seed": 4}, shard="2/3")
    with pytest.raises(ValueError, match="different scans"):
        tp.merge_shards(parts[:2] + [other])
    with pytest.raises(ValueError, match="not a shard"):
        tp.merge_shards([reference])
    partial = parts[1].copy(deep=True)
    partial["computed"].values[np.unravel_index(np.argmax(partial.computed.values), partial.computed.shape)] = False
    with pytest.raises(ValueError, match=r"shard 1/3\) is incomplete"):
        tp.merge_shards([parts[0], partial, parts[2]])
    with pytest.raises(ValueError, match="split the scan the same way"):
        tp.merge_shards(parts[:2] + [tp.scan(**SMALL, shard="1/2")])
    with pytest.raises(ValueError, match="0 <= i < n"):
        tp.scan(**SMALL, shard="3/3")


def test_spawned_process_pool_equals_in_process(reference):
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        ds = tp.scan(**SMALL, executor=ex, chunk_members=40)
    same_data(ds, reference)


def test_dask_local_cluster_equals_in_process(reference):
    distributed = pytest.importorskip("dask.distributed")
    # two task threads per worker: Taichi must still be driven from one thread per process
    with distributed.LocalCluster(n_workers=2, threads_per_worker=2, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        ds = tp.scan(**SMALL, executor=client.get_executor(), chunk_members=40)
        pids = client.run(os.getpid)
        epochs = client.run(lambda: tp._engine._runtime.runtime_info()["epoch"])
    assert len(set(pids.values())) == 2 and os.getpid() not in pids.values()
    assert set(epochs.values()) == {1}, f"each worker must initialise Taichi exactly once: {epochs}"
    same_data(ds, reference)


# --- the command line, in real subprocesses ---------------------------------------------------

KILL_TOML = """
omega_min = {start = 100, stop = 240, step = 20}
omega_max = {start = 400, stop = 600, step = 40}
n_sines = 10
length = 9.8
n_runs = 50
seed = 11
chunk_members = 100
"""


def cli(*args, **kw):
    env = {**os.environ, "TI_LOG_LEVEL": "error"}
    env.pop("SLURM_ARRAY_TASK_ID", None)
    return subprocess.Popen([sys.executable, "-m", "taichi_pend", *map(str, args)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


@pytest.fixture(scope="module")
def kill_case(tmp_path_factory):
    path = tmp_path_factory.mktemp("kill") / "scan.toml"
    path.write_text(KILL_TOML)
    return path, tp.scan(**load_scan_file(path))


#: The chunk after whose checkpoint the killed scan signals itself (of 24)
KILLED_AFTER = 3
#: ``python -c`` of the killed scan: ``taichi-pend ARGS`` whose process sends itself the signal
#: argv[1] right after the checkpoint of its KILLED_AFTER-th chunk is on disk (a kill at a known
#: point of the run, not on a timer)
KILLED_SCAN = f"""
import os, sys
from taichi_pend._cli import main
from taichi_pend._scan import _checkpoint
written, write = [], _checkpoint.Checkpoint.write
def write_then_signal(self, arrays):
    path = write(self, arrays)
    written.append(path)
    if len(written) == {KILLED_AFTER}:
        os.kill(os.getpid(), int(sys.argv[1]))
    return path
_checkpoint.Checkpoint.write = write_then_signal
sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_killed_cli_scan_resumes_bit_identical(tmp_path, kill_case, sig):
    config, expected = kill_case
    out, ck = tmp_path / "scan.nc", tmp_path / "ck"
    env = {**os.environ, "TI_LOG_LEVEL": "error"}
    env.pop("SLURM_ARRAY_TASK_ID", None)
    proc = subprocess.Popen([sys.executable, "-c", KILLED_SCAN, str(int(sig)), "scan", str(config), "--out",
                             str(out), "--checkpoint", str(ck), "--arch", "cpu"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    _, err = proc.communicate(timeout=300)
    n_before = len(list(ck.glob("chunk-*.npz")))
    assert not out.exists() and n_before == KILLED_AFTER, f"killed after {n_before} of 24 chunks, not {KILLED_AFTER}"
    if sig == signal.SIGTERM:
        assert proc.returncode == 128 + signal.SIGTERM and "resume" in err, err
    resumed = cli("scan", config, "--out", out, "--checkpoint", ck, "--arch", "cpu")
    stdout, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    assert f"resuming with {n_before * 100:,} of 2,400 members" in err
    same_data(tp.load(out), expected)


def test_cli_shards_merge_and_slurm_template(tmp_path, capsys, monkeypatch):
    config = tmp_path / "scan.toml"
    config.write_text(KILL_TOML.replace("n_runs = 50", "n_runs = 10").replace("chunk_members = 100", ""))
    monkeypatch.setenv("SLURM_ARRAY_TASK_COUNT", "3")
    monkeypatch.setenv("SLURM_ARRAY_TASK_MIN", "1")  # an array numbered 1..3
    for task in (1, 2, 3):
        monkeypatch.setenv("SLURM_ARRAY_TASK_ID", str(task))
        assert main(["scan", str(config), "--out", str(tmp_path / f"shard-{task}.nc"), "--quiet"]) == 0
        assert f"shard {task - 1}/3" in capsys.readouterr().out
        assert not (tmp_path / f"shard-{task}.nc.checkpoint").exists(), "default checkpoint not cleaned up"
    shards = [str(tmp_path / f"shard-{t}.nc") for t in (1, 2, 3)]
    assert main(["merge", *shards, "--out", str(tmp_path / "m.nc")]) == 0
    same_data(tp.load(tmp_path / "m.nc"), tp.scan(**load_scan_file(config)))
    assert main(["merge", *shards[:2], "--out", str(tmp_path / "bad.nc")]) == 2
    assert "missing shard(s) 2/3" in capsys.readouterr().err and not (tmp_path / "bad.nc").exists()

    assert main(["info", str(tmp_path / "m.nc"), shards[0]]) == 0
    text = capsys.readouterr().out
    assert "omega_min 8 [100 … 240] step 20 rad/s" in text and "n_runs" not in text.split("members:")[0]
    assert "shard 0/3: 16 of 48 cells computed" in text and "p: min" in text

    bad = tmp_path / "bad.toml"
    bad.write_text("omega_min = 100\nomega_max = 400\nn_sines = 10\nseed = 1\nn_rns = 5\n")
    assert main(["scan", str(bad), "--out", str(tmp_path / "x.nc")]) == 2
    assert "bad.toml, line 5: unknown key 'n_rns'; did you mean 'n_runs'?" in capsys.readouterr().err
    assert main(["slurm-template", str(config), "--shards", "16", "--partition", "gpu"]) == 0
    script = capsys.readouterr().out
    assert "#SBATCH --array=0-15" in script and "#SBATCH --partition=gpu" in script
    assert f"-m taichi_pend scan {config}" in script and '--shard "${SLURM_ARRAY_TASK_ID}/16"' in script
    check = subprocess.run(["bash", "-n"], input=script, text=True, capture_output=True)
    assert check.returncode == 0, check.stderr


def test_cli_plot_draws_each_diagram(tmp_path, capsys):
    import matplotlib

    matplotlib.use("Agg")
    from taichi_pend._analysis._overview import plot_scan

    ds = tp.scan(**SMALL)
    fig, meshes = plot_scan(ds)
    assert len(meshes) == 2  # one diagram per N
    for n, mesh in zip(ds.n_sines.values, meshes, strict=True):
        drawn = np.asarray(mesh.get_array()).reshape(2, 3)  # omega_max x omega_min
        np.testing.assert_array_equal(drawn, ds.p.sel(n_sines=n).transpose("omega_max", "omega_min").values)
        assert mesh.get_clim() == (0.0, 1.0)
    fig, lines = plot_scan(ds.sel(omega_max=400, n_sines=3))  # one dimension left: curve
    np.testing.assert_array_equal(lines[0].get_ydata(), ds.p.sel(omega_max=400, n_sines=3).values)
    tp.save(ds, tmp_path / "s.nc")
    assert main(["plot", str(tmp_path / "s.nc"), "--sel", "n_sines=5", "--out", str(tmp_path / "s.png")]) == 0
    assert (tmp_path / "s.png").stat().st_size > 1000 and "1 panel" in capsys.readouterr().out


def test_scans_from_other_threads_run_on_one_taichi_thread(reference):
    # Taichi's runtime belongs to the thread that initialised it; calls from task threads (a Dask
    # worker's, a thread pool's) are handed to one Taichi thread, here with a bigger scan than
    # any before so that new fields must be allocated there.
    from concurrent.futures import ThreadPoolExecutor

    big = {**SMALL, "n_runs": 300}
    with ThreadPoolExecutor(2) as pool:
        a, b = pool.submit(tp.scan, **big), pool.submit(tp.scan, **SMALL)
        a, b = a.result(), b.result()
    same_data(b, reference)
    same_data(a, tp.scan(**big))  # back on the main thread (initialised again there)


def test_netcdf3_round_trip_keeps_int64(tmp_path):
    # without netCDF4/h5netcdf xarray writes NetCDF3 (scipy), which has no int64
    ds = tp.scan(**SMALL, shard="1/2")
    ds.to_netcdf(tmp_path / "s.nc", engine="scipy")
    same_data(tp.load(tmp_path / "s.nc"), ds)
