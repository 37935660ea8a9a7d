"""One source of truth for parameters: the fields of Grid, Numerics and RunOptions drive the
keyword arguments, the scan-file keys, the result attributes and the fingerprint."""

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import taichi_pend as tp
from taichi_pend._config import PENDULUM_AXES

GRID = dict(omega_min=[100.0, 200.0], omega_max=450.0, n_sines=[3, 20], length=0.05, n_runs=12, seed=4)
NUMERICS = dict(n_steps=2000, theta0=0.3, resync_every=600)


def test_objects_and_keywords_give_the_same_scan():
    by_keywords = tp.scan(**GRID, **NUMERICS, keep_tau=True)
    by_objects = tp.scan(tp.Grid(**GRID), numerics=tp.Numerics(**NUMERICS), options=tp.RunOptions(keep_tau=True))
    xr.testing.assert_identical(by_keywords.drop_attrs(), by_objects.drop_attrs())
    assert by_keywords.attrs["config_fingerprint"] == by_objects.attrs["config_fingerprint"]
    # keywords update a given object
    mixed = tp.scan(tp.Grid(**{**GRID, "n_runs": 5}), numerics=tp.Numerics(n_steps=10), n_runs=12,
                    n_steps=2000, theta0=0.3, resync_every=600, keep_tau=True)
    xr.testing.assert_identical(mixed.drop_attrs(), by_keywords.drop_attrs())
    assert 0.05 < float(by_keywords.p.mean()) < 0.95, "uninformative case"


def test_simulate_takes_a_numerics_object():
    rng = np.random.default_rng(1)
    omega, phi = rng.uniform(100, 500, (32, 6)), rng.uniform(-3, 3, (32, 6))
    numerics = tp.Numerics(n_steps=1500, theta0=0.3, model="nonlinear")
    a = tp.simulate(omega, phi, 800.0, 200.0, numerics=numerics)
    b = tp.simulate(omega, phi, 800.0, 200.0, n_steps=1500, theta0=0.3, model="nonlinear")
    np.testing.assert_array_equal(a, b)
    assert 0 < np.mean(a < 1500) < 1, "uninformative case"


def _fields(cls):
    return [f.name for f in dataclasses.fields(cls)]


def test_every_field_is_documented_and_recorded():
    # the keyword arguments, scan-file keys and attributes come from the fields by construction;
    # what can drift is the prose: the docstrings and the README must name every field
    # (scan's docstring leaves the per-pendulum axes beyond damping to Grid's: one home for each)
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    for name in _fields(tp.Grid):
        given = re.search(rf"^    (\w+, )*{name}(, \w+)* :", tp.Grid.__doc__, re.M)
        assert given, f"Grid's docstring does not give {name}"
    for name in _fields(tp.Grid) + _fields(tp.Numerics) + _fields(tp.RunOptions):
        if name not in PENDULUM_AXES or name == "damping":
            assert f"``{name}``" in tp.scan.__doc__, f"scan's docstring does not name {name}"
        assert f"`{name}`" in readme, f"README.md does not name {name}"
    for name in _fields(tp.Numerics):
        assert f"``{name}``" in tp.simulate.__doc__, f"simulate's docstring does not name {name}"
    for name in _fields(tp.Search):
        assert f"{name} :" in tp.thresholds.__doc__, f"thresholds' docstring does not name {name}"
        assert f"`{name}`" in readme, f"README.md does not name {name}"
    ds = tp.scan(**GRID, n_steps=50)
    for name in _fields(tp.Numerics) + ["problem", "g", "n_runs", "seed_entropy", "frequency_law",
                                        "amplitude_exponent"]:
        assert name in ds.attrs, f"the result does not record {name}"
        assert ds.attrs[name] is not None, f"{name} is recorded as None, which NetCDF cannot store"


def test_updating_the_precision_of_a_given_numerics_updates_its_resync_default():
    # Numerics(precision="float32") resynchronises every 50 steps; so must a float64 Numerics
    # updated to float32 by a keyword (dataclasses.replace would keep the float64 default 10000)
    # (the linear model: a float32 nonlinear lanes kernel would take minutes to compile cold)
    ds = tp.scan(**GRID, numerics=tp.Numerics(theta0=0.2), precision="float32", n_steps=50)
    assert ds.attrs["resync_every"] == tp.Numerics(precision="float32").resync_every == 50
    assert ds.attrs["theta0"] == 0.2 and ds.attrs["precision"] == "float32", "the given numerics, updated"
    assert tp.Numerics(resync_every=700).replace(precision="float32").resync_every == 700  # set: kept


@pytest.mark.parametrize("change", [dict(dt=5e-5), dict(n_steps=51), dict(theta0=0.2), dict(dtheta0=1.0),
                                    dict(model="nonlinear"), dict(method="direct"), dict(precision="float32"),
                                    dict(resync_every=7), dict(excitation_tol=1e-11), dict(n_runs=13),
                                    dict(g=9.81), dict(seed=5), dict(keep_tau=True), dict(length=0.06),
                                    dict(damping=0.5), dict(frequency_law="comb"), dict(amplitude_exponent=1.0)])
def test_every_input_that_changes_results_changes_the_fingerprint(change):
    from taichi_pend._scan._survival import scan_fingerprint

    base = dict(**GRID, n_steps=50)
    assert scan_fingerprint(**base) == scan_fingerprint(**base)
    assert scan_fingerprint(**{**base, **change}) != scan_fingerprint(**base), f"{change} left it unchanged"
    # the run options that change nothing leave it alone
    assert scan_fingerprint(**base, max_memory=10**9, chunk_members=7, progress=False) == scan_fingerprint(**base)


def test_the_fields_beyond_the_paper_reach_every_surface(tmp_path):
    # damping, frequency_law and amplitude_exponent: keyword signatures, scan-file keys, the
    # result's coordinates and attributes, and a fingerprint that moves only off the defaults
    import inspect

    from taichi_pend._scan._scanfile import load_scan_file
    from taichi_pend._scan._survival import scan_fingerprint

    new = {"damping": [0.0, 2.0], "frequency_law": "log-uniform", "amplitude_exponent": 1.5}
    for function in (tp.scan, tp.thresholds, tp.Grid):
        assert set(new) <= set(inspect.signature(function).parameters), function
    assert "damping" in inspect.signature(tp.simulate).parameters
    path = tmp_path / "scan.toml"
    path.write_text('omega_min = 300.0\nomega_max = 600.0\nn_sines = 5\nseed = 1\nn_runs = 4\nn_steps = 50\n'
                    'damping = [0.0, 2.0]\nfrequency_law = "log-uniform"\namplitude_exponent = 1.5\n')
    kw = load_scan_file(path)
    assert {k: kw[k] for k in new} == new
    ds = tp.scan(**kw)
    assert list(ds.damping.values) == [0.0, 2.0] and ds.damping.attrs["units"] == "1/s"
    assert ds.attrs["frequency_law"] == "log-uniform" and ds.attrs["amplitude_exponent"] == 1.5
    base = {k: v for k, v in kw.items() if k not in new}
    defaults = dict(damping=0.0, frequency_law="uniform", amplitude_exponent=0.0)
    assert scan_fingerprint(**base, **defaults) == scan_fingerprint(**base)
    for key, value in new.items():
        assert scan_fingerprint(**base, **{key: value}) != scan_fingerprint(**base), key
