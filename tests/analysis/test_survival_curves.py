"""Survival over time (``taichi_pend.survival_curve``): S(t) = P(tau > t) from a scan's fall
steps, on synthetic fall steps with a known answer and against scans run to shorter horizons."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
import xarray as xr

import taichi_pend as tp

SCAN = dict(omega_min=300.0, omega_max=600.0, n_sines=[3, 20], length=[0.05, 0.5], amplitude_ratio=[0.6, 1.0, 1.4],
            n_runs=30, seed=3, theta0=0.3, keep_tau=True)


def _synthetic(tau, n_steps, dt=1e-3, fell_last=()):
    """A scan-like Dataset of one cell dimension from fall steps ``tau`` (cells, runs); members
    in ``fell_last`` (cell, run) fall at the last step (tau = n_steps, not survivors)."""
    tau = np.asarray(tau)
    survived = (tau == n_steps).sum(axis=1)
    for cell, _run in fell_last:
        survived[cell] -= 1
    return xr.Dataset({"tau": (("length", "run"), tau), "n_survived": ("length", survived)},
                      coords={"length": np.arange(1.0, tau.shape[0] + 1)}, attrs={"dt": dt, "n_steps": n_steps})


def test_a_known_set_of_fall_steps():
    # cell 0: falls at steps 1, 2, 2, 5 and one survivor; cell 1: one fall at the last step
    ds = _synthetic([[1, 2, 2, 5, 10], [10, 10, 10, 10, 3]], 10, fell_last=[(1, 0)])
    out = tp.survival_curve(ds, times=np.array([0.0, 1, 1.5, 2, 4.999, 5, 9.99, 10]) * 1e-3)
    np.testing.assert_array_equal(out.step.values, [0, 1, 1, 2, 4, 5, 9, 10])
    np.testing.assert_array_equal(out.n_standing.values[0], [5, 4, 4, 2, 2, 1, 1, 1])
    np.testing.assert_array_equal(out.n_standing.values[1], [5, 5, 5, 5, 4, 4, 4, 3])
    np.testing.assert_allclose(out.S.values, out.n_standing.values / 5)
    low, high = tp.wilson_interval(out.n_standing.values, 5)
    np.testing.assert_allclose(out.S_low.values, low)
    np.testing.assert_allclose(out.S_high.values, high)
    assert np.all(np.diff(out.S.values, axis=1) <= 0), "S(t) must not increase"


@pytest.mark.parametrize("layout", ["lanes", "member"])
def test_the_curve_at_a_shorter_horizon_is_the_scan_run_to_it(monkeypatch, layout):
    # in both layouts: the member layout's launches depend on the horizon, its results must not
    if layout == "member":
        import functools

        from taichi_pend._engine import integrate
        from taichi_pend._scan import _chunks

        monkeypatch.setattr(_chunks, "integrate", functools.partial(integrate, layout="member"))
    long = tp.scan(**SCAN, n_steps=6000)
    fell = long.tau.values < 6000
    assert 0.2 < fell.mean() < 0.9, f"fell fraction {fell.mean()}: uninformative"
    for horizon in (900, 2500):
        short = tp.scan(**SCAN, n_steps=horizon)
        curve = tp.survival_curve(long, times=[horizon * long.attrs["dt"]])
        np.testing.assert_array_equal(curve.n_standing.isel(time=0).values, short.n_survived.values,
                                      err_msg=f"S at {horizon} steps is not the p of a scan run to {horizon} steps")
    end = tp.survival_curve(long, times=[6000 * long.attrs["dt"]])
    np.testing.assert_array_equal(end.S.isel(time=0).values, long.p.values)
    shard = tp.scan(**SCAN, n_steps=300, shard=(0, 2))
    with pytest.raises(ValueError, match="merge_shards"):
        tp.survival_curve(shard)
    default = tp.survival_curve(long)
    assert default.sizes["time"] == 201 and default.time.values[-1] == pytest.approx(0.6)
    assert default.S.dims == ("n_sines", "length", "amplitude_ratio", "time")
    assert float(default.S.isel(time=0).min()) == 1.0


def test_bad_input_names_what_to_give():
    ds = _synthetic([[1, 2, 10]], 10)
    with pytest.raises(ValueError, match=r"times=.*tau_max\] = \[0, 0.01\] s"):
        tp.survival_curve(ds, times=[0.02])
    with pytest.raises(ValueError, match="times="):
        tp.survival_curve(ds, times=[-1e-3])
    with pytest.raises(ValueError, match="keep_tau=True"):
        tp.survival_curve(ds.drop_vars("tau"))
    bare = ds.copy()
    bare.attrs = {}
    with pytest.raises(ValueError, match="attribute 'dt'"):
        tp.survival_curve(bare)
    with pytest.raises(ValueError, match="confidence"):
        tp.survival_curve(ds, confidence=1.5)


def test_an_empty_selection_is_refused_by_name():
    ds = _synthetic([[1, 2, 10], [3, 10, 10]], 10)
    for empty in (ds.isel(run=[]), ds.isel(length=[])):
        with pytest.raises(ValueError, match="survival_curve: ds holds no members"):
            tp.survival_curve(empty)


def test_a_saved_curve_loads_back_and_info_describes_it(tmp_path, capsys):
    from taichi_pend._cli._main import main

    ds = tp.scan(omega_min=300.0, omega_max=600.0, n_sines=3, length=[0.05, 0.5], n_runs=6, seed=0, n_steps=400,
                 theta0=0.3, keep_tau=True)
    curves = tp.survival_curve(ds, times=[0.0, 0.01, 0.04])
    path = tmp_path / "curves.nc"
    tp.save(curves, path)
    back = tp.load(path)
    xr.testing.assert_identical(back, curves)
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "S(t) at 3 times" in out and "length 2" in out, out


def test_plot_draws_a_curve_and_a_band_per_cell():
    ds = _synthetic([[1, 2, 2, 5, 10], [10, 10, 10, 10, 3], [4, 4, 4, 4, 4]], 10)
    lines = tp.plot_survival(tp.survival_curve(ds))
    ax = lines[1.0].axes
    assert list(lines) == [1.0, 2.0, 3.0] and len(ax.lines) == 3 and len(ax.collections) == 3
    np.testing.assert_allclose(lines[3.0].get_ydata()[-1], 0.0)  # cell 3 fell at step 4
    two = xr.concat([ds, ds], dim="epsilon")
    with pytest.raises(ValueError, match="select"):
        tp.plot_survival(two)
