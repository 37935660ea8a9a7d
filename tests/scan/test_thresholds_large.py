"""tp.thresholds like a large scan: checkpoint and resume, shards and merge, an executor, and the
``taichi-pend thresholds`` command resumed after SIGTERM.  The result depends on none of them."""

import multiprocessing
import os
import signal
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
import xarray as xr

import taichi_pend as tp
from taichi_pend._analysis._bracket import NOT_COMPUTED
from taichi_pend._cli import main
from taichi_pend._scan import _chunked_run, _thresholds

# 6 cells x 10 runs; l = 1 m falls unforced within the 1.8 s horizon, so members have thresholds
KW = dict(omega_min=300, omega_max=[550, 600, 650], n_sines=[5, 8], length=1.0, n_runs=10, seed=5, dt=3e-4,
          n_steps=6000, bracket=(0.2, 2.2), rtol=1e-2, coarse=8, progress="off")
N_CELLS = 6
PER_MEMBER = ("A_star", "bracket_status", "verified")
PER_CELL = ("A0", "A_numerical", "A_quantile", "A_c")


@pytest.fixture(scope="module")
def reference():
    ds = tp.thresholds(**KW)
    status = ds.bracket_status.values
    assert (status == 0).sum() >= 30, f"too few members inside the bracket to compare: {status}"
    return ds


def _assert_same(ds, ref):
    for name in PER_MEMBER + PER_CELL:
        np.testing.assert_array_equal(ds[name].values, ref[name].values, err_msg=name)  # NaN where NaN
    assert ds.attrs["config_fingerprint"] == ref.attrs["config_fingerprint"]
    np.testing.assert_equal(tp.verified_fraction(ds), tp.verified_fraction(ref))


@pytest.fixture
def counted(monkeypatch):
    """Cells whose thresholds are searched (chunk by chunk) in this process."""
    seen = []
    search = _thresholds._search_members

    def counting(task, *args):
        seen.extend(int(c) for c in task.cells)
        return search(task, *args)

    monkeypatch.setattr(_thresholds, "_search_members", counting)
    return seen


def test_chunking_does_not_change_the_result(reference, counted):
    _assert_same(tp.thresholds(**KW, chunk_members=10), reference)  # one cell per chunk
    assert sorted(counted) == list(range(N_CELLS))
    _assert_same(tp.thresholds(**KW, chunk_members=40), reference)  # 4 + 2 cells


def test_resume_computes_only_the_missing_chunks(tmp_path, reference, counted):
    ck = tmp_path / "ck"
    _assert_same(tp.thresholds(**KW, chunk_members=10, checkpoint=ck), reference)
    chunks = sorted(ck.glob("chunk-*.npz"))
    assert len(chunks) == N_CELLS, [c.name for c in chunks]
    for path in chunks[::2]:  # cells 0, 2, 4
        path.unlink()
    counted.clear()
    _assert_same(tp.thresholds(**KW, checkpoint=ck), reference)  # another chunk size: cells count
    assert sorted(counted) == [0, 2, 4], counted
    counted.clear()
    _assert_same(tp.thresholds(**KW, checkpoint=ck), reference)
    assert counted == [], "a complete checkpoint should need no search"


def test_a_damaged_chunk_file_is_computed_again(tmp_path, reference, counted):
    ck = tmp_path / "ck"
    tp.thresholds(**KW, chunk_members=20, checkpoint=ck)  # cells (0, 1), (2, 3), (4, 5)
    path = sorted(ck.glob("chunk-*.npz"))[1]
    path.write_bytes(path.read_bytes()[:-40])
    counted.clear()
    with pytest.warns(RuntimeWarning, match="damaged"):
        _assert_same(tp.thresholds(**KW, chunk_members=20, checkpoint=ck), reference)
    assert sorted(counted) == [2, 3]
    assert (ck / (path.name + ".bad")).exists()


def test_a_checkpoint_of_another_run_is_refused(tmp_path, counted):
    ck = tmp_path / "ck"
    tp.thresholds(**{**KW, "omega_max": 550, "n_sines": 5}, checkpoint=ck)
    counted.clear()
    with pytest.raises(ValueError, match=r"different scan[\s\S]*thresholds.rtol: 0.01 in the checkpoint, "
                                         r"0.02 now"):
        tp.thresholds(**{**KW, "omega_max": 550, "n_sines": 5, "rtol": 2e-2}, checkpoint=ck)
    with pytest.raises(ValueError, match=r"different scan[\s\S]*seed_entropy"):
        tp.thresholds(**{**KW, "omega_max": 550, "n_sines": 5, "seed": 6}, checkpoint=ck)
    assert counted == [], "nothing may be computed for a refused checkpoint"


def test_a_scan_checkpoint_is_not_a_thresholds_checkpoint(tmp_path):
    ck = tmp_path / "ck"
    tp.scan(**{k: v for k, v in KW.items() if k not in ("bracket", "rtol", "coarse")}, checkpoint=ck)
    with pytest.raises(ValueError, match="different scan"):
        tp.thresholds(**KW, checkpoint=ck)


def test_shards_merge_to_the_unsharded_result(reference, counted):
    parts = [tp.thresholds(**KW, chunk_members=10, shard=(i, 4)) for i in range(4)]
    for i, part in enumerate(parts):
        assert part.attrs["shard"] == f"{i}/4"
        np.testing.assert_array_equal(part.computed.values.reshape(-1), np.arange(N_CELLS) % 4 == i)
        assert np.all(part.bracket_status.values[~part.computed.values] == NOT_COMPUTED)
    assert sorted(counted) == list(range(N_CELLS)), "each cell in exactly one shard"
    merged = tp.merge_shards(parts[::-1])
    assert "computed" not in merged and "shard" not in merged.attrs
    _assert_same(merged, reference)


def test_a_spawned_process_pool_equals_in_process(reference):
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        ds = tp.thresholds(**KW, chunk_members=20, executor=ex)
    _assert_same(ds, reference)


def test_seed_none_is_refused_with_checkpoint_or_shard(tmp_path):
    for extra in ({"checkpoint": tmp_path / "ck"}, {"shard": (0, 2)}):
        with pytest.raises(ValueError, match="seed=None"):
            tp.thresholds(**{**KW, "seed": None}, **extra)


# the same run as a `taichi-pend thresholds` file (TOML: lists in brackets)
FILE = "".join(f"{key} = {list(value) if isinstance(value, tuple) else value}\n"
               for key, value in KW.items() if key != "progress")


def test_the_command_resumes_after_sigterm(tmp_path, capsys, monkeypatch, reference):
    config, out = tmp_path / "th.toml", tmp_path / "th.nc"
    config.write_text(FILE)
    command = ["thresholds", str(config), "--out", str(out), "--arch", "cpu", "--quiet"]
    search, cells = _thresholds._search_members, []

    def killed_at_the_third_chunk(task, *args):
        if len(cells) == 2:
            os.kill(os.getpid(), signal.SIGTERM)  # a real signal: the command's handler raises
        cells.append(int(task.cells[0]))
        return search(task, *args)

    monkeypatch.setattr(_thresholds, "_search_members", killed_at_the_third_chunk)
    monkeypatch.setattr(_chunked_run, "cells_per_chunk", lambda plan, options: 1)
    assert main(command) == 128 + signal.SIGTERM
    err = capsys.readouterr().err
    assert "interrupted by SIGTERM; run the same command to resume" in err, err
    assert "2 of 6 cells are saved in" in err, err
    assert not out.exists() and len(list(tmp_path.glob("th.nc.checkpoint/chunk-*.npz"))) == 2

    monkeypatch.setattr(_thresholds, "_search_members", search)
    counted = []
    monkeypatch.setattr(_thresholds, "_search_members", lambda task, *a: counted.append(task.cells.size)
                        or search(task, *a))
    assert main(command) == 0
    assert sum(counted) == 4, counted
    assert not (tmp_path / "th.nc.checkpoint").exists(), "the default checkpoint is removed after success"
    written = xr.load_dataset(out)
    for name in PER_MEMBER + PER_CELL:
        np.testing.assert_array_equal(written[name].values, reference[name].values, err_msg=name)


def test_the_command_writes_a_shard(tmp_path, capsys):
    config = tmp_path / "th.toml"
    config.write_text(FILE)
    outs = [tmp_path / f"shard-{i}.nc" for i in range(2)]
    for i, out in enumerate(outs):
        assert main(["thresholds", str(config), "--out", str(out), "--arch", "cpu", "--quiet",
                     "--shard", f"{i}/2"]) == 0
        assert "done in" in capsys.readouterr().out
    merged = tp.merge_shards(outs)
    direct = tp.thresholds(**KW)
    for name in PER_MEMBER + PER_CELL:
        np.testing.assert_array_equal(merged[name].values, direct[name].values, err_msg=name)
