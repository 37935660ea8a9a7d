"""The one frame of chunked runs (``_scan._chunked_run``): a scan and a thresholds run carry the
same provenance, and the frame, checkpoints and ``merge_shards`` serve any kind of run alike,
including one they have never seen."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import taichi_pend as tp
from taichi_pend._scan import _chunked_run
from taichi_pend._scan._plan import plan_scan

GRID = dict(omega_min=[300.0, 350.0], omega_max=600.0, n_sines=[4, 6], length=1.0, n_runs=6, seed=2)
NUMERICS = dict(dt=3e-4, n_steps=1500)


def test_a_scan_and_a_thresholds_run_carry_the_same_provenance():
    scan = tp.scan(**GRID, **NUMERICS)
    search = tp.Search(bracket=(0.2, 2.0), rtol=1e-2, coarse=4)
    th = tp.thresholds(**GRID, **NUMERICS, search=search)
    own = {f.name for f in dataclasses.fields(tp.Search)}
    assert set(th.attrs) - set(scan.attrs) == own, "a thresholds result adds exactly the fields of Search"
    assert set(scan.attrs) - set(th.attrs) == set(), "a scan records nothing a thresholds result lacks"
    for name in ("taichi_version", "tau_max", "draws", "seed_entropy", "n_steps", "arch", "amplitude_mode"):
        assert name in th.attrs, name
    differ = {"title", "config_fingerprint", "created", "amplitude_mode"}
    same = {k: (scan.attrs[k], th.attrs[k]) for k in scan.attrs if k not in differ and scan.attrs[k] != th.attrs[k]}
    assert not same, f"provenance that differs between the two kinds of run: {same}"
    assert (scan.attrs["amplitude_mode"], th.attrs["amplitude_mode"]) == ("critical", "searched")
    assert th.attrs["config_fingerprint"] != scan.attrs["config_fingerprint"]
    assert list(th.attrs["bracket"]) == [0.2, 2.0] and th.attrs["rtol"] == 1e-2 and th.attrs["coarse"] == 4


def count_members(task, progress=None) -> dict:
    """A kind of run the package does not have: each cell's members counted, no kernel."""
    if progress is not None:
        progress.add(task.cells.size)
    return {"cells": task.cells, "count": np.full(task.cells.size, task.n_runs, np.int64) + task.cells,
            "rows": np.tile(np.arange(task.n_runs), (task.cells.size, 1)) + 10 * task.cells[:, None]}


COUNT = _chunked_run.ChunkedRun(name="count", identity=lambda plan: {**plan.config(), "kind": "count"},
                                fields={"count": _chunked_run.Field(np.int64, -1),
                                        "rows": _chunked_run.Field(np.int64, -1, per_run=True)},
                                compute=count_members, units=lambda k: k, unit="cell")


def _count(plan, **options):
    outcome = _chunked_run.run(COUNT, plan, tp.RunOptions(progress=False, **options))
    dims = list(plan.dims)
    data = {"count": (dims, outcome.arrays["count"].reshape(plan.shape)),
            "rows": (dims + ["run"], outcome.arrays["rows"].reshape(plan.shape + (plan.n_runs,)))}
    return outcome.dataset(data, title="counted members")


def test_the_frame_checkpoints_shards_and_merges_a_kind_it_has_never_seen(tmp_path):
    plan = plan_scan(tp.Grid(**GRID), tp.Numerics(**NUMERICS))
    whole = _count(plan)
    np.testing.assert_array_equal(whole["count"].values.reshape(-1), 6 + np.arange(plan.n_cells))
    assert whole.attrs["title"] == "counted members" and "taichi_version" in whole.attrs
    parts = [_count(plan, shard=(i, 3), chunk_members=6, checkpoint=tmp_path / f"ck{i}") for i in range(3)]
    assert all(int(p["computed"].sum()) >= 1 for p in parts)
    merged = tp.merge_shards(parts[::-1])
    for name in ("count", "rows"):
        np.testing.assert_array_equal(merged[name].values, whole[name].values, err_msg=name)
    assert merged.attrs["config_fingerprint"] == whole.attrs["config_fingerprint"]
    resumed = _count(plan, shard=(1, 3), checkpoint=tmp_path / "ck1")  # every chunk from the checkpoint
    np.testing.assert_array_equal(resumed["count"].values, parts[1]["count"].values)


def test_merge_refuses_shards_of_another_kind_of_run():
    plan = plan_scan(tp.Grid(**GRID), tp.Numerics(**NUMERICS))
    counted = _count(plan, shard=(0, 2))
    scanned = tp.scan(**GRID, **NUMERICS, shard=(1, 2))
    with pytest.raises(ValueError, match="config fingerprints differ"):
        tp.merge_shards([counted, scanned])
