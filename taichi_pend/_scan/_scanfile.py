"""Scan descriptions in TOML: every :func:`taichi_pend.scan` parameter as a top-level key.

Example (the paper's Fig. 1 at N = 100, ten times its ensemble)::

    omega_min = {start = 100, stop = 300, step = 10}   # stop is included when on the grid
    omega_max = {start = 400, stop = 600, step = 10}
    n_sines = 100
    length = 9.8            # m
    amplitude = "critical"  # or a number, a list, a range
    n_runs = 1000
    seed = 2026             # required: resumed and sharded runs must draw the same numbers

Sequences are lists or ``{start, stop, step}`` / ``{start, stop, num}`` tables.  Where the run
happens (checkpoint, shard, executor, progress) is the command line's business, not the file's.

A ``taichi-pend thresholds`` file (``load_scan_file(path, search=True)``) holds the same keys
but no amplitude (``amplitude``, ``amplitude_ratio`` and ``epsilon`` are refused: the search sets
A), and the search's own keys, the fields of :class:`~taichi_pend.Search`::

    bracket = [0.2, 2.2]    # A / A_c searched
    rtol = 1e-3             # relative width of each threshold
    coarse = 16             # intervals of the coarse pass
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import numbers
import os
import re

import numpy as np

from .._config import Grid, Numerics, RunOptions, Search

__all__ = ["load_scan_file", "parse_bytes"]

#: Every key a scan file may hold -> its kind (``toml`` in the metadata of the fields of Grid,
#: Numerics and RunOptions; a RunOptions field with ``toml: None`` belongs on the command line:
#: ``_RUNTIME``).
_FIELDS = [f for cls in (Grid, Numerics, RunOptions) for f in dataclasses.fields(cls)]
_KINDS = {f.name: f.metadata["toml"] for f in _FIELDS if f.metadata["toml"]}
_RUNTIME = {f.name: f.metadata["flag"] for f in _FIELDS if not f.metadata["toml"]}
#: The keys of a thresholds file only (the fields of Search), and those it refuses
_SEARCH = {f.name: f.metadata["toml"] for f in dataclasses.fields(Search)}
_NO_SEARCH = ("amplitude", "amplitude_ratio", "epsilon")
_KINDS_ALL = {**_KINDS, **_SEARCH}
_UNITS = {"": 1, "b": 1, "k": 1e3, "kb": 1e3, "kib": 2**10, "m": 1e6, "mb": 1e6, "mib": 2**20,
          "g": 1e9, "gb": 1e9, "gib": 2**30, "t": 1e12, "tb": 1e12, "tib": 2**40}


def parse_bytes(value) -> int:
    """``4096``, ``"512 MiB"``, ``"4G"`` -> bytes."""
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        return int(value)
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*([a-zA-Z]*)\s*", str(value))
    if not m or m.group(2).lower() not in _UNITS:
        raise ValueError(f"{value!r} is not a size; write e.g. 4096, \"512 MiB\" or \"4 GiB\"")
    return int(float(m.group(1)) * _UNITS[m.group(2).lower()])


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _type_name(v) -> str:
    return {str: "a string", bool: "a boolean", int: "an integer", float: "a float", list: "a list",
            dict: "a table"}.get(type(v), type(v).__name__)


class _Where:
    """Line numbers of top-level keys, for error messages."""

    def __init__(self, path: str, text: str):
        self.path, self.lines = path, text.splitlines()

    def line(self, key: str) -> int | None:
        """The line of ``key = ...`` or of a table header ``[key]``."""
        name = rf'["\']?{re.escape(key)}["\']?'
        pat = re.compile(rf'^\s*(?:{name}\s*=|\[\[?\s*{name}\s*\]\]?)')
        for n, line in enumerate(self.lines, 1):
            if pat.match(line):
                return n
        return None

    def error(self, key: str, message: str) -> ValueError:
        n = self.line(key)
        at = f", line {n}" if n else ""
        return ValueError(f"{self.path}{at}: {message}")


def _range(key: str, table: dict, where: _Where, integer: bool):
    if set(table) not in ({"start", "stop", "step"}, {"start", "stop", "num"}):
        raise where.error(key, f"{key} = {{...}} needs exactly the keys start, stop and step (or num), "
                               f"got {', '.join(sorted(table)) or 'none'}")
    for k, v in table.items():
        if not _is_number(v):
            raise where.error(key, f"{key}.{k} must be a number, got {_type_name(v)} {v!r}")
    start, stop = table["start"], table["stop"]
    if stop < start:
        raise where.error(key, f"{key}: stop={stop} is below start={start}")
    if "num" in table:
        num = table["num"]
        if not isinstance(num, int) or num < 1:
            raise where.error(key, f"{key}.num must be an integer >= 1, got {num!r}")
        values = np.linspace(start, stop, num)
        if integer:
            if not np.all(values == np.round(values)):
                raise where.error(key, f"{key} = {table} does not give integers")
            return [int(v) for v in values]
        return values.tolist()
    step = table["step"]
    if step <= 0:
        raise where.error(key, f"{key}.step must be > 0, got {step}")
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    if integer and not all(isinstance(v, int) for v in (start, stop, step)):
        raise where.error(key, f"{key}: start, stop and step must be integers for {key}")
    return [start + i * step for i in range(count)]


def _grid(key: str, value, where: _Where, integer: bool):
    ok = (lambda v: isinstance(v, int) and not isinstance(v, bool)) if integer else _is_number
    what = "an integer" if integer else "a number"
    if isinstance(value, dict):
        return _range(key, value, where, integer)
    if isinstance(value, list):
        bad = [v for v in value if not ok(v)]
        if bad or not value:
            raise where.error(key, f"{key} must be {what}, a list of them or a {{start, stop, step}} table; "
                                   f"the list holds {_type_name(bad[0]) + ' ' + repr(bad[0]) if bad else 'nothing'}")
        return value
    if not ok(value):
        raise where.error(key, f"{key} must be {what}, a list of them or a {{start, stop, step}} table, "
                               f"got {_type_name(value)} {value!r}")
    return value


def _convert(key: str, value, where: _Where):
    kind = _KINDS_ALL[key]
    if kind == "pair":
        if not (isinstance(value, list) and len(value) == 2 and all(_is_number(v) for v in value)):
            raise where.error(key, f"{key} must be a list of two numbers, [low, high], got "
                                   f"{_type_name(value)} {value!r}")
        return tuple(float(v) for v in value)
    if kind == "grid":
        return _grid(key, value, where, integer=False)
    if kind == "int_grid":
        return _grid(key, value, where, integer=True)
    if kind == "amplitude":
        return value if value == "critical" else _grid(key, value, where, integer=False)
    if kind == "str":
        if not isinstance(value, str):
            raise where.error(key, f"{key} must be a string, got {_type_name(value)} {value!r}")
        return value
    if kind == "number":
        if not _is_number(value):
            raise where.error(key, f"{key} must be a number, got {_type_name(value)} {value!r}")
        return float(value)
    if kind == "int":
        if not isinstance(value, int) or isinstance(value, bool):
            raise where.error(key, f"{key} must be an integer, got {_type_name(value)} {value!r}")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise where.error(key, f"{key} must be true or false, got {_type_name(value)} {value!r}")
        return value
    try:
        return parse_bytes(value)
    except ValueError as exc:
        raise where.error(key, f"{key}: {exc}") from None


def load_scan_file(path, *, require_seed: bool = True, search: bool = False) -> dict:
    """Read a scan description; return keyword arguments for :func:`taichi_pend.scan`.

    With ``search=True``, a ``taichi-pend thresholds`` file: keyword arguments for
    :func:`taichi_pend.thresholds`, with the keys of Search (``bracket``, ``rtol``, ``coarse``)
    and without an amplitude.

    Raises
    ------
    ValueError
        Naming the file and line: malformed TOML, unknown keys (with the closest valid name),
        wrong types or values of the search's keys, an amplitude in a thresholds file (or a
        search key in a scan file), a missing ``seed`` or missing grid keys.
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise ValueError(f"cannot read the scan file {path!r}: {exc.strerror}") from None
    text = raw.decode("utf-8", errors="replace")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    where = _Where(path, text)
    valid = [k for k in _KINDS_ALL if k not in _NO_SEARCH] if search else list(_KINDS)
    kwargs = {}
    for key, value in doc.items():
        if key in _RUNTIME:
            raise where.error(key, f"{key} belongs on the command line ({_RUNTIME[key]}), not in the scan file")
        if search and key in _NO_SEARCH:
            raise where.error(key, f"{key} cannot be set in a thresholds file: the search sets the amplitude; "
                                   "remove it and give the range searched as bracket = [low, high] (x A_c)")
        if not search and key in _SEARCH:
            raise where.error(key, f"{key} is a key of `taichi-pend thresholds` files, not of a scan; remove it")
        if key not in valid and isinstance(value, (dict, list)) and re.search(
                rf"^\s*\[\[?\s*[\"']?{re.escape(key)}", text, re.MULTILINE):
            raise where.error(key, f"[{key}] is a table; a scan file has no tables: write its keys at the top "
                                   f"level, before any [header] (e.g. omega_min = ... on a line of its own)")
        if key not in valid:
            close = difflib.get_close_matches(key, valid, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else f"; valid keys: {', '.join(sorted(valid))}"
            raise where.error(key, f"unknown key {key!r}{hint}")
        kwargs[key] = _convert(key, value, where)
        if key in _SEARCH:
            try:
                Search(**{key: kwargs[key]})
            except ValueError as exc:
                raise where.error(key, str(exc)) from None
    required = [f.name for f in dataclasses.fields(Grid) if f.default is dataclasses.MISSING]
    for key in required:
        if key not in kwargs:
            raise ValueError(f"{path}: the key {key} is missing; a scan needs {', '.join(required)}")
    if require_seed and "seed" not in kwargs:
        raise ValueError(f"{path}: add `seed = <integer>`: resumed, sharded and merged runs must all "
                         "draw the same random numbers")
    return kwargs
