"""Grid scans: labelling, determinism, common random numbers, chunking, NetCDF."""

import numpy as np
import pytest
import xarray as xr
from helpers import forbid_kernels

import taichi_pend as tp
from taichi_pend._scan._sampling import as_seed_sequence, draw_cell

SMALL = dict(n_steps=2000, n_runs=16, length=0.05, theta0=0.3)


def small_scan(**kw):
    args = dict(omega_min=[100, 150], omega_max=[400, 500], n_sines=4, seed=0, **SMALL)
    args.update(kw)
    return tp.scan(**args)


def test_dataset_layout_and_provenance():
    ds = small_scan(n_sines=[2, 4], keep_tau=True)
    assert ds.p.dims == ("omega_min", "omega_max", "n_sines")
    for name in ("p", "p_low", "p_high", "n_survived", "mean_tau", "A", "A_c", "tau"):
        assert name in ds
    assert ds.tau.dims == ("omega_min", "omega_max", "n_sines", "run")
    assert np.all(ds.p_low <= ds.p) and np.all(ds.p <= ds.p_high)
    expected = tp.critical_amplitude(omega_min=150, omega_max=500, n_sines=4, length=0.05)
    assert float(ds.A_c.sel(omega_min=150, omega_max=500, n_sines=4)) == pytest.approx(expected)
    np.testing.assert_allclose(ds.A, ds.A_c)  # amplitude="critical", ratio 1, epsilon 0
    assert float(ds.length) == 0.05 and ds.attrs["n_steps"] == 2000
    assert ds.attrs["seed_entropy"] == "0" and ds.attrs["arch"] == "cpu"
    assert ds.attrs["model"] == "linear" and ds.attrs["problem"] == "pendulum"
    # mean_tau from tau, n_survived from tau (tau == tau_max for survivors)
    np.testing.assert_allclose(ds.mean_tau, ds.tau.mean("run") / 2000)
    assert np.all((ds.tau == 2000).sum("run") >= ds.n_survived)


def test_same_seed_same_dataset_different_seed_differs():
    a, b, c = (small_scan(keep_tau=True, seed=s) for s in (0, 0, 1))
    xr.testing.assert_identical(a.drop_attrs(), b.drop_attrs())
    assert 0.05 < float(a.p.mean()) < 0.95, f"uninformative case: p={a.p.values}"
    assert not np.array_equal(a.tau.values, c.tau.values), "seeds 0 and 1 gave identical scans"


def test_cell_alone_equals_cell_in_larger_scan():
    big = small_scan(omega_min=[100, 150, 200], omega_max=[400, 450, 500], n_sines=[2, 4],
                     amplitude="critical", epsilon=[0.0, 5.0], keep_tau=True)
    alone = tp.scan(omega_min=150, omega_max=500, n_sines=4, seed=0, epsilon=5.0, keep_tau=True,
                    **SMALL)
    cell = big.sel(omega_min=150, omega_max=500, n_sines=4, epsilon=5.0)
    np.testing.assert_array_equal(alone.tau.values, cell.tau.values)
    assert float(alone.p) == float(cell.p)


def test_draws_depend_only_on_cell_and_run():
    root = as_seed_sequence(5)
    om10, ph10 = draw_cell(root, 100.0, 400.0, 7, 10)
    om3, ph3 = draw_cell(root, 100, 400, 7, 3)
    np.testing.assert_array_equal(om10[:3], om3)  # run r does not depend on n_runs
    np.testing.assert_array_equal(ph10[:3], ph3)
    om_other, _ = draw_cell(root, 100.0, 401.0, 7, 3)
    assert not np.array_equal(om_other, om3)
    assert om10.min() >= 100 and om10.max() <= 400 and np.abs(ph10).max() <= np.pi


def test_common_random_numbers_across_amplitude():
    ds = tp.scan(omega_min=100, omega_max=400, n_sines=4, amplitude=[50.0, 80.0, 400.0],
                 keep_tau=True, seed=3, **SMALL)
    tau = ds.tau.values  # (amplitude, run)
    assert tau.shape == (3, 16)
    # the same draws at every amplitude: the run at 80 alone is the run at 80 of the three
    alone = tp.scan(omega_min=100, omega_max=400, n_sines=4, amplitude=80.0, keep_tau=True,
                    seed=3, **SMALL)
    np.testing.assert_array_equal(alone.tau.values, tau[1])


def test_chunked_equals_unchunked():
    # N = 30 members interpolate f, N = 3 ones sum it at every half step
    kw = dict(omega_min=[100, 150, 200], omega_max=[400, 500], n_sines=[3, 30], keep_tau=True)
    whole = small_scan(**kw)
    per_cell = 16 * tp._engine.member_bytes(30, 1, "float64")
    fixed = tp._engine.fixed_bytes("float64", 30)  # the lanes workspace, once per process
    chunked = small_scan(max_memory=fixed + int(2.5 * per_cell), **kw)  # two cells per chunk
    xr.testing.assert_identical(whole.drop_attrs(), chunked.drop_attrs())


def test_over_budget_without_chunking_is_refused_before_any_kernel(monkeypatch):
    forbid_kernels(monkeypatch)
    with pytest.raises(ValueError, match="max_memory.*allow_chunking=True"):
        small_scan(max_memory=1000, allow_chunking=False)


def test_netcdf_round_trip(tmp_path):
    ds = small_scan(n_sines=[2, 4], keep_tau=True)
    path = tmp_path / "scan.nc"
    ds.to_netcdf(path)
    back = tp.load(path)
    xr.testing.assert_equal(ds, back)
    assert back.attrs["seed_entropy"] == "0"
    tp.save(ds, tmp_path / "again.nc")
    xr.testing.assert_equal(tp.load(tmp_path / "again.nc"), ds)


def test_save_writes_netcdf4_whatever_engine_xarray_would_pick(tmp_path, monkeypatch):
    # a fresh install without netCDF4 made xarray fall back to scipy's NetCDF3 writer (no
    # int64): tp.save names its engine, so what xarray would pick by default does not matter
    ds = small_scan(n_sines=[2, 4], keep_tau=True)
    real = xr.Dataset.to_netcdf

    def scipy_by_default(self, *args, engine=None, **kwargs):
        return real(self, *args, engine=engine or "scipy", **kwargs)

    monkeypatch.setattr(xr.Dataset, "to_netcdf", scipy_by_default)
    tp.save(ds, tmp_path / "s.nc")
    assert (tmp_path / "s.nc").read_bytes()[:8] == b"\x89HDF\r\n\x1a\n", "tp.save did not write NetCDF4 (HDF5)"
    with xr.open_dataset(tmp_path / "s.nc") as raw:  # without tp.load's int64 fix
        for name in ("n_survived", "tau"):
            assert raw[name].dtype == np.int64, f"{name} stored as {raw[name].dtype}"
    xr.testing.assert_identical(tp.load(tmp_path / "s.nc"), ds)


def test_cosmological_problem_uses_unit_omega0():
    ds = tp.scan(omega_min=100, omega_max=400, n_sines=4, problem="cosmological", seed=0, **SMALL)
    expected = np.sqrt(2 * 1.0 * 100 * 400 / 4)
    assert float(ds.A_c) == pytest.approx(expected)
    assert ds.attrs["problem"] == "cosmological"


def test_amplitude_ratio_and_epsilon_dimensions():
    ds = small_scan(amplitude_ratio=[1.0, 2.0], epsilon=[0.0, 2.0])
    assert ds.p.dims == ("omega_min", "omega_max", "amplitude_ratio", "epsilon")
    expected = (ds.amplitude_ratio * ds.A_c - ds.epsilon).transpose(*ds.A.dims)
    np.testing.assert_allclose(ds.A.values, expected.values)
