"""Splitting a chunked run's cells across machines and joining the parts again.

Shard ``i`` of ``n`` owns the cells whose flat (C-order) index c satisfies ``c % n == i``:
interleaved, so cheap and expensive regions of a diagram spread evenly over the shards.  A
shard's result is a Dataset over the whole grid with a boolean ``computed`` variable and the
attribute ``shard = "i/n"``; :func:`merge_shards` checks that the parts belong to one run, that
none is missing, repeated or incomplete, and that they do not overlap, then joins them into the
Dataset an unsharded run gives (the same values, bit for bit).  It works on any result of the
chunked-run frame (:func:`taichi_pend.scan`, :func:`taichi_pend.thresholds`) alike: every
variable over the grid's cells is taken from the shard that computed the cell, and since a
result's attributes describe the run, never its data, the first shard's serve (less ``shard``).
"""

from __future__ import annotations

import os

import numpy as np

from .._config import parse_shard
from ._io import load

__all__ = ["merge_shards", "parse_shard", "shard_cells", "shard_from_env"]


def shard_from_env(environ=None) -> tuple[int, int] | None:
    """The shard of a SLURM job-array task (SLURM_ARRAY_TASK_ID minus SLURM_ARRAY_TASK_MIN, of
    SLURM_ARRAY_TASK_COUNT), or None outside a job array."""
    env = os.environ if environ is None else environ
    if "SLURM_ARRAY_TASK_ID" not in env or "SLURM_ARRAY_TASK_COUNT" not in env:
        return None
    try:
        task = int(env["SLURM_ARRAY_TASK_ID"]) - int(env.get("SLURM_ARRAY_TASK_MIN", 0))
        count = int(env["SLURM_ARRAY_TASK_COUNT"])
    except ValueError:
        raise ValueError("SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT are not integers; "
                         "pass --shard i/n explicitly") from None
    return parse_shard((task, count))


def shard_cells(n_cells: int, shard) -> np.ndarray:
    """Flat indices of the cells shard ``(i, n)`` owns (all cells for None)."""
    if shard is None:
        return np.arange(n_cells, dtype=np.int64)
    i, n = shard
    return np.arange(i, n_cells, n, dtype=np.int64)


def _load_part(k: int, path):
    """Shard file ``k`` of a merge, its load errors naming the part."""
    try:
        return load(path)
    except (ValueError, FileNotFoundError) as exc:
        raise type(exc)(f"merge_shards: part {k}: {exc}") from None


def merge_shards(parts):
    """Join shard results (Datasets or NetCDF paths) of one scan or thresholds run into the
    unsharded run's Dataset.

    Raises
    ------
    ValueError
        If a part is not a shard, the parts come from different scans or shard counts, a shard is
        missing or given twice, a shard is incomplete, or two shards computed the same cell.
    """
    import xarray as xr

    if isinstance(parts, (str, os.PathLike, xr.Dataset, dict)) or not hasattr(parts, "__iter__"):
        raise TypeError(f"merge_shards(parts): give a list of shard results or paths, not a {type(parts).__name__}")
    parts = list(parts)
    if not parts:
        raise ValueError("merge needs at least one shard file")
    named = []
    for k, part in enumerate(parts):
        is_path = isinstance(part, (str, os.PathLike))
        if not is_path and not isinstance(part, xr.Dataset):
            raise TypeError(f"merge_shards: part {k} is a {type(part).__name__}; give shard Datasets or NetCDF paths")
        named.append((os.fspath(part) if is_path else f"part {k}", _load_part(k, part) if is_path else part))
    shards = {}
    for name, ds in named:
        if "shard" not in ds.attrs or "computed" not in ds:
            raise ValueError(f"{name} is not a shard (no 'shard' attribute); merge joins outputs of --shard i/n")
        i, n = parse_shard(ds.attrs["shard"])
        shards.setdefault(i, []).append((name, ds, n))
    first_name, first, n = named[0][0], named[0][1], parse_shard(named[0][1].attrs["shard"])[1]
    for name, ds in named:
        if ds.attrs.get("config_fingerprint") != first.attrs.get("config_fingerprint"):
            raise ValueError(f"{name} and {first_name} come from different scans (config fingerprints differ); "
                             "merge only shards of one scan")
        if parse_shard(ds.attrs["shard"])[1] != n:
            raise ValueError(f"{name} is shard {ds.attrs['shard']} but {first_name} is one of {n}; "
                             "all shards must split the scan the same way")
    repeated = {i: [nm for nm, _, _ in v] for i, v in shards.items() if len(v) > 1}
    if repeated:
        i, names = next(iter(repeated.items()))
        raise ValueError(f"shard {i}/{n} is given twice ({', '.join(map(str, names))}); give each shard once")
    missing = sorted(set(range(n)) - set(shards))
    if missing:
        raise ValueError(f"missing shard(s) {', '.join(f'{i}/{n}' for i in missing)}: merge needs all {n} "
                         "shards; run the missing ones first")
    shape = first["computed"].shape
    n_cells = int(np.prod(shape, dtype=np.int64))
    owner = np.full(n_cells, -1)
    for i, [(name, ds, _)] in sorted(shards.items()):
        done = ds["computed"].values.reshape(-1)
        want = np.zeros(n_cells, bool)
        want[shard_cells(n_cells, (i, n))] = True
        if np.any(done & (owner >= 0)):
            raise ValueError(f"{name} overlaps shard {owner[np.argmax(done & (owner >= 0))]}/{n}: "
                             "two shards computed the same cells")
        if not np.array_equal(done, want):
            raise ValueError(f"{name} (shard {i}/{n}) is incomplete or foreign: {int((done & want).sum())} of "
                             f"{int(want.sum())} of its cells computed; rerun it to completion")
        owner[done] = i
    merged = first.drop_vars("computed").copy(deep=True)
    for var in merged.data_vars:
        values = merged[var].values
        dims = merged[var].dims
        if dims[: len(first["computed"].dims)] != first["computed"].dims:
            continue  # not per cell
        flat = values.reshape((n_cells,) + values.shape[len(shape):])
        for i, [(_, ds, _)] in shards.items():
            mask = owner == i
            flat[mask] = ds[var].values.reshape(flat.shape)[mask]
        merged[var].values = flat.reshape(values.shape)
    merged.attrs.pop("shard", None)
    merged.attrs["merged_from"] = f"{n} shards"
    return merged
