"""Plotting (the data drawn, not pixels) and the command line."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import taichi_pend as tp  # noqa: E402
from taichi_pend._cli._main import main  # noqa: E402


def test_plot_diagram_draws_p():
    ds = tp.scan(omega_min=[100, 150, 200], omega_max=[400, 500], n_sines=4, n_runs=8, seed=0,
                 n_steps=2000, length=0.05, theta0=0.3)
    fig, ax = plt.subplots()
    mesh, cbar = tp.plot_diagram(ds, ax=ax)
    drawn = np.asarray(mesh.get_array()).reshape(2, 3)  # rows omega_max, columns omega_min
    np.testing.assert_array_equal(drawn, ds.p.transpose("omega_max", "omega_min").values)
    assert mesh.get_clim() == (0.0, 1.0)
    assert "survival probability" in cbar.ax.get_ylabel()
    assert "omega_{\\min}" in ax.get_xlabel()
    plt.close(fig)
    with pytest.raises(ValueError, match="select the other dimensions"):
        tp.plot_diagram(ds.expand_dims(n_sines=[4]))


def test_cli_diagram_writes_png_and_data(tmp_path, capsys):
    png, nc = tmp_path / "d.png", tmp_path / "d.nc"
    rc = main(["diagram", "--quick", "--n-sines", "4", "--n-steps", "500", "--arch", "cpu",
               "--out", str(png), "--data", str(nc)])
    assert rc == 0
    assert png.stat().st_size > 1000
    ds = tp.load(nc)
    assert ds.p.shape == (5, 5) and ds.attrs["n_steps"] == 500
    assert "p_max at" in capsys.readouterr().out


def test_cli_reports_bad_input(capsys):
    rc = main(["diagram", "--quick", "--n-sines", "0", "--n-steps", "10", "--out", "x.png"])
    assert rc == 2
    assert "--n-sines=0 must be an integer >= 1" in capsys.readouterr().err


def test_plot_sel_takes_a_value_on_the_grid_and_refuses_one_off_it(tmp_path, capsys):
    ds = tp.scan(omega_min=[100, 200], omega_max=500, n_sines=[3, 10], n_runs=2, seed=0, n_steps=200)
    path = tmp_path / "s.nc"
    tp.save(ds, path)
    assert main(["plot", str(path), "--sel", "n_sines=10", "--out", str(tmp_path / "ok.png")]) == 0
    capsys.readouterr()
    from taichi_pend._analysis._overview import plot_scan

    fig, _ = plot_scan(ds.sel(n_sines=10))  # the figure names the N and l its panels share
    assert "N = 10" in fig._suptitle.get_text() and "l = 9.8" in fig._suptitle.get_text(), fig._suptitle.get_text()
    plt.close(fig)
    # N = 7 is not on the grid: refused with the values there, not drawn as its nearest, N = 10
    assert main(["plot", str(path), "--sel", "n_sines=7", "--out", str(tmp_path / "no.png")]) == 2
    err = capsys.readouterr().err
    assert "n_sines = 7 is not on the grid" in err and "3, 10" in err, err
    assert not (tmp_path / "no.png").exists()


def test_plot_draws_a_thresholds_result_as_its_threshold_map(tmp_path, capsys):
    ds = tp.thresholds(omega_min=[100, 200], omega_max=[400, 500], n_sines=3, length=0.05, n_runs=4, seed=0,
                       n_steps=300)
    path = tmp_path / "t.nc"
    tp.save(ds, path)
    out = tmp_path / "t.png"
    assert main(["plot", str(path), "--out", str(out)]) == 0, capsys.readouterr().err
    assert out.stat().st_size > 1000
    from taichi_pend._analysis._overview import plot_scan

    fig, (mesh,) = plot_scan(ds)
    drawn = np.ma.filled(np.asarray(mesh.get_array(), dtype=float).reshape(2, 2), np.nan)
    expected = (ds.A0 / ds.A_c).transpose("omega_max", "omega_min").values
    np.testing.assert_allclose(drawn, expected, equal_nan=True, err_msg="the map is not A0 / A_c")
    plt.close(fig)
