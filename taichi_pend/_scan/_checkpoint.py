"""Checkpoint directory of a chunked run: finished chunks on disk, written atomically, verified
on read.

Layout of ``DIR``::

    manifest.json                     the run's config and fingerprint (see ScanPlan.config)
    chunk-<first cell>-<hash>.npz     cells, the chunk's named arrays, fingerprint, digest

The named arrays are those of the run's kind (a scan: ``n_survived``, ``tau_sum`` and with
``keep_tau`` ``tau``; a thresholds run: ``ratio``, ``status``, ``verified``).  A chunk file is
written to a temporary name, flushed to disk and renamed, so a crash leaves either the whole file
or none.  On reading, a file that is truncated, does not parse, belongs to another run, lacks an
array or fails its SHA-256 digest is reported, set aside as ``*.bad`` and its cells are computed
again.  A directory whose manifest describes another run is refused.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
import warnings

import numpy as np

from ._plan import config_fingerprint

__all__ = ["Checkpoint"]


def _digest(fingerprint: str, arrays: dict) -> str:
    h = hashlib.sha256(fingerprint.encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _fsync_dir(path: str) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _differences(old: dict, new: dict, prefix: str = "") -> list[str]:
    out = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key, "<absent>"), new.get(key, "<absent>")
        if isinstance(a, dict) and isinstance(b, dict):
            out += _differences(a, b, prefix + key + ".")
        elif a != b:
            show = lambda v: (str(v) if len(str(v)) <= 40 else str(v)[:37] + "...")  # noqa: E731
            out.append(f"{prefix}{key}: {show(a)} in the checkpoint, {show(b)} now")
    return out


class Checkpoint:
    """Open (or create) the checkpoint directory ``path`` of the run whose identity is ``config``
    (plain JSON types: the manifest and every chunk carry its SHA-256) over cells of ``n_runs``
    members."""

    def __init__(self, path, config: dict, n_runs: int):
        self.path = os.fspath(path)
        self.fingerprint = config_fingerprint(config)
        self.n_runs = n_runs
        if os.path.exists(self.path) and not os.path.isdir(self.path):
            raise ValueError(f"checkpoint={self.path!r} is a file; give a directory (it is created if absent)")
        os.makedirs(self.path, exist_ok=True)
        manifest = os.path.join(self.path, "manifest.json")
        if os.path.exists(manifest):
            try:
                with open(manifest) as fh:
                    old = json.load(fh)
            except (OSError, ValueError) as exc:
                raise ValueError(f"checkpoint {self.path!r}: manifest.json is unreadable ({exc}); "
                                 "delete the directory or use another one") from exc
            if old.get("fingerprint") != self.fingerprint:
                diff = _differences(old.get("config", {}), config) or ["(fingerprint only)"]
                raise ValueError(
                    f"checkpoint {self.path!r} belongs to a different scan and is never mixed in:\n  "
                    + "\n  ".join(diff[:8])
                    + "\nuse another checkpoint directory for this scan, or delete that one to start afresh"
                )
        else:
            text = json.dumps({"fingerprint": self.fingerprint, "config": config}, indent=1, sort_keys=True)
            self._write_atomically(manifest, lambda fh: fh.write(text.encode()))

    def _write_atomically(self, target: str, write) -> None:
        """``write(fh)`` into a temporary file, flush it to disk, rename it to ``target``."""
        tmp = f"{target}.tmp-{os.getpid()}"
        with open(tmp, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
        _fsync_dir(self.path)

    def write(self, arrays: dict) -> str:
        """Store a finished chunk's named arrays atomically (``cells``: (k,) int64 global cell
        indices, the others per cell, first dimension k); return its path."""
        cells = arrays["cells"]
        tag = hashlib.sha256(cells.tobytes()).hexdigest()[:10]
        target = os.path.join(self.path, f"chunk-{int(cells[0]):010d}-{tag}.npz")
        digest = _digest(self.fingerprint, arrays)
        self._write_atomically(target, lambda fh: np.savez(fh, fingerprint=np.array(self.fingerprint),
                                                           digest=np.array(digest), **arrays))
        return target

    def _arrays(self, path: str, fields) -> dict:
        """The arrays of a chunk file, checked for ``fields``, the fingerprint and the digest."""
        with np.load(path, allow_pickle=False) as z:
            data = {name: z[name] for name in z.files}
        for name in tuple(fields) + ("fingerprint", "digest"):
            if name not in data:
                raise ValueError(f"no {name!r} entry")
        if str(data["fingerprint"]) != self.fingerprint:
            raise ValueError("written for another scan")
        arrays = {k: v for k, v in data.items() if k not in ("fingerprint", "digest")}
        if str(data["digest"]) != _digest(self.fingerprint, arrays):
            raise ValueError("its digest does not match its contents")
        return arrays

    def _read(self, path: str, fields: dict) -> dict:
        """The chunk at ``path``: ``cells`` and each of ``fields`` (name -> an object with
        ``dtype`` and ``per_run``), checked for shape (k,) or (k, n_runs) and dtype."""
        arrays = self._arrays(path, ("cells",) + tuple(fields))
        k = arrays["cells"].size
        if k == 0 or arrays["cells"].shape != (k,) or arrays["cells"].dtype != np.int64:
            raise ValueError("inconsistent cells")
        for name, field in fields.items():
            shape, dtype = ((k, self.n_runs) if field.per_run else (k,)), np.dtype(field.dtype)
            if arrays[name].shape != shape or arrays[name].dtype != dtype:
                raise ValueError(f"{name!r} has shape {arrays[name].shape} and dtype {arrays[name].dtype}, "
                                 f"not {shape} and {dtype}")
        return arrays

    def load(self, n_cells: int, fields: dict) -> list[dict]:
        """Every valid finished chunk as a dict of arrays (``cells`` and each of ``fields``);
        damaged ones are reported, renamed ``*.bad`` and skipped."""
        results = []
        for name in sorted(os.listdir(self.path)):
            path = os.path.join(self.path, name)
            if ".tmp-" in name:  # a write in progress elsewhere, or one a crash interrupted
                if time.time() - os.path.getmtime(path) > 3600:
                    os.remove(path)  # never trusted; stale ones are cleaned up
                continue
            if not (name.startswith("chunk-") and name.endswith(".npz")):
                continue
            try:
                res = self._read(path, fields)
                cells = res["cells"]
                if cells.min() < 0 or cells.max() >= n_cells:
                    raise ValueError("cell indices outside the grid")
            except Exception as exc:  # any damage: zip errors, bad pickles refused, ValueError
                warnings.warn(f"checkpoint chunk {path} is damaged ({exc}); its cells are computed again",
                              RuntimeWarning, stacklevel=4)
                os.replace(path, path + ".bad")
                continue
            results.append(res)
        return results
