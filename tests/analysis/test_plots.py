"""The library plot functions on small hand-built datasets: the data drawn, not pixels.

The datasets carry the variables, dimensions and attributes of a ``tp.scan`` result, with
values chosen so the expected drawing is known without running a scan.
"""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402

import taichi_pend as tp  # noqa: E402
from taichi_pend._paper import _reproduce  # noqa: E402

N_RUNS = 20
WMIN, WMAX = [100.0, 200.0, 300.0], [400.0, 500.0]  # ratios 0.25, 0.2, 0.5, 0.4, 0.75, 0.6: no ties
RATIOS = np.round(np.arange(0.5, 1.5001, 0.1), 4)
FIG5_N = [10, 40, 100]
FIRST_FULL = {10: 5, 40: 8, 100: 11}  # index of the first ratio with p = 1 (11: never on the sweep)


@pytest.fixture
def ax():
    fig, ax = plt.subplots()
    yield ax
    plt.close(fig)


def _attrs():
    return {"n_runs": N_RUNS, "n_steps": 1000, "tau_max": 1000, "g": 9.8, "problem": "pendulum",
            "model": "linear"}


def band_dataset(dim, values):
    """A stability-diagram scan: dims (omega_min, omega_max, dim), p = k/20 all distinct."""
    shape = (len(WMIN), len(WMAX), len(values))
    k = np.arange(np.prod(shape)).reshape(shape) % (N_RUNS + 1)
    low, high = tp.wilson_interval(k, N_RUNS)
    dims = ("omega_min", "omega_max", dim)
    return xr.Dataset(
        {"p": (dims, k / N_RUNS), "p_low": (dims, low), "p_high": (dims, high), "n_survived": (dims, k),
         "mean_tau": (dims, 1.0 - np.arange(k.size).reshape(shape) / (2 * k.size))},
        coords={"n_sines": 100, "length": 9.8, "amplitude_ratio": 1.0, "epsilon": 0.0,
                "omega_min": WMIN, "omega_max": WMAX, dim: values},
        attrs=_attrs())


def sweep_dataset():
    """A Fig. 5 sweep: dims (n_sines, amplitude_ratio), omega in [300, 600], l = g.

    Then A_c = sqrt(2 * 9.8 * 600 * 300 / (9.8 N)) = 600 / sqrt(N) and N^1/2 A = 600 * ratio.
    """
    j = np.arange(RATIOS.size)
    k = np.array([np.minimum(N_RUNS, (N_RUNS * (j + 1)) // (FIRST_FULL[n] + 1)) for n in FIG5_N])
    low, high = tp.wilson_interval(k, N_RUNS)
    a_c = np.array([[600.0 / np.sqrt(n)] * RATIOS.size for n in FIG5_N])
    dims = ("n_sines", "amplitude_ratio")
    return xr.Dataset(
        {"p": (dims, k / N_RUNS), "p_low": (dims, low), "p_high": (dims, high), "n_survived": (dims, k),
         "mean_tau": (dims, 0.5 + k / (2 * N_RUNS)), "A": (dims, a_c * RATIOS), "A_c": (dims, a_c)},
        coords={"omega_min": 300.0, "omega_max": 600.0, "n_sines": FIG5_N, "length": 9.8,
                "amplitude_ratio": RATIOS, "epsilon": 0.0},
        attrs=_attrs())


def test_plot_vs_ratio_draws_every_cell_sorted_by_ratio(ax):
    ds = band_dataset("n_sines", [10, 40])
    lines = tp.plot_vs_ratio(ds, ax)
    assert set(lines) == {10, 40}
    for c, n in enumerate([10, 40]):
        expected = sorted((wmin / wmax, ds.p.values[i, j, c]) for i, wmin in enumerate(WMIN)
                          for j, wmax in enumerate(WMAX))
        np.testing.assert_allclose(lines[n].get_xdata(), [x for x, _ in expected])
        np.testing.assert_allclose(lines[n].get_ydata(), [y for _, y in expected])
        assert lines[n].get_label() == f"N = {n}"
    assert ax.get_xlabel() == r"$\omega_{\min}/\omega_{\max}$" and "survival probability" in ax.get_ylabel()


def test_plot_vs_ratio_mean_tau_per_epsilon(ax):
    ds = band_dataset("epsilon", [0.0, 2.0, 10.0])
    lines = tp.plot_vs_ratio(ds, ax, var="mean_tau")
    # cell (omega_min=300, omega_max=400) has the largest ratio, 0.75: drawn last
    for c, eps in enumerate([0.0, 2.0, 10.0]):
        assert lines[eps].get_xdata()[-1] == pytest.approx(0.75)
        assert lines[eps].get_ydata()[-1] == ds.mean_tau.values[2, 0, c]
        assert "varepsilon" in lines[eps].get_label() and "s$^{-2}$" in lines[eps].get_label()
    assert "tau" in ax.get_ylabel()
    with pytest.raises(ValueError, match="select the others first"):
        tp.plot_vs_ratio(ds.expand_dims(length=[1.0, 2.0]), ax, dim="epsilon")


def test_plot_diagrams_one_panel_per_length():
    ds = band_dataset("length", [0.5, 1.0, 9.8])
    fig, axes = plt.subplots(2, 2)
    drawn = tp.plot_diagrams(ds, axes, dim="length")
    assert len(drawn) == 3
    for c, ((mesh, cbar), ax) in enumerate(zip(drawn, axes.flat, strict=False)):
        # rows omega_max, columns omega_min; the dataset's axes are (omega_min, omega_max, length)
        np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(2, 3), ds.p.values[:, :, c].T)
        assert mesh.get_clim() == (0.0, 1.0)
        assert "survival probability" in cbar.ax.get_ylabel()
        assert "rad/s" in ax.get_xlabel() and "rad/s" in ax.get_ylabel()
    assert [ax.get_title() for ax in axes.flat[:3]] == ["$l = 0.5$ m", "$l = 1$ m", "$l = 9.8$ m"]
    assert not axes.flat[3].get_visible()
    with pytest.raises(ValueError, match="needs 3 axes"):
        tp.plot_diagrams(ds, axes[0], dim="length")
    plt.close(fig)


def test_plot_p_vs_amplitude_error_bars_fits_and_critical_line(ax):
    ds = sweep_dataset()
    fit = tp.BoltzmannFit(p_min=0.02, p_max=1.0, A0=170.0, delta=9.0, stderr=(0.0,) * 4, r_squared=1.0)
    drawn = tp.plot_p_vs_amplitude(ds, ax, fits={10: fit, 40: None})
    assert set(drawn["points"]) == set(FIG5_N) and set(drawn["fits"]) == {10}
    for n in FIG5_N:
        A = 600.0 / np.sqrt(n) * RATIOS
        k = np.minimum(N_RUNS, (N_RUNS * (np.arange(RATIOS.size) + 1)) // (FIRST_FULL[n] + 1))
        data_line, _, (bars,) = drawn["points"][n].lines
        np.testing.assert_allclose(data_line.get_xdata(), A)
        np.testing.assert_allclose(data_line.get_ydata(), k / N_RUNS)
        segments = np.array(bars.get_segments())  # (K, 2 ends, (x, y))
        low, high = ds.p_low.sel(n_sines=n).values, ds.p_high.sel(n_sines=n).values
        np.testing.assert_allclose(segments[:, :, 0], np.stack([A, A], axis=1))
        np.testing.assert_allclose(np.sort(segments[:, :, 1], axis=1), np.stack([low, high], axis=1), atol=1e-12)
        np.testing.assert_allclose(drawn["A_c"][n].get_xdata(), [600.0 / np.sqrt(n)] * 2)
    x, y = drawn["fits"][10].get_data()
    assert x[0] == pytest.approx(300 / np.sqrt(10)) and x[-1] == pytest.approx(900 / np.sqrt(10))
    np.testing.assert_allclose(y, 1.0 + (0.02 - 1.0) / (1.0 + np.exp((x - 170.0) / 9.0)))
    assert ax.get_xlabel() == r"amplitude $A$ (s$^{-2}$)" and "survival probability" in ax.get_ylabel()


def test_plot_collapse_against_sqrt_n_a_with_n_independent_critical_line(ax):
    ds = sweep_dataset()
    drawn = tp.plot_collapse(ds, ax)
    for n in FIG5_N:
        np.testing.assert_allclose(drawn["points"][n].get_xdata(), 600.0 * RATIOS)
        np.testing.assert_allclose(drawn["points"][n].get_ydata(), ds.p.sel(n_sines=n).values)
    np.testing.assert_allclose(drawn["A_c"].get_xdata(), [600.0, 600.0])  # sqrt(2 g w_max w_min / l)
    assert "N^{1/2}" in ax.get_xlabel() and "s$^{-2}$" in ax.get_xlabel()
    mixed = ds.copy()
    mixed["A_c"] = mixed.A_c * xr.DataArray([1.0, 1.0, 2.0], dims="n_sines")
    with pytest.raises(ValueError, match="differs between the N"):
        tp.plot_collapse(mixed, ax)


def test_plot_critical_amplitude_numerical_and_analytic(ax):
    drawn = tp.plot_critical_amplitude(sweep_dataset(), ax)
    np.testing.assert_array_equal(drawn["numerical"].get_xdata(), FIG5_N)
    # first p = 1 at ratio 1.0 (N = 10) and 1.3 (N = 40); never for N = 100
    np.testing.assert_allclose(drawn["numerical"].get_ydata(), [600 / np.sqrt(10), 1.3 * 600 / np.sqrt(40), np.nan])
    analytic = [np.sqrt(2 * 9.8 * 600 * 300 / (n * 9.8)) for n in FIG5_N]  # sqrt(2 g w_max w_min / (N l))
    np.testing.assert_allclose(drawn["analytic"].get_ydata(), analytic)
    assert ax.get_xscale() == ax.get_yscale() == "log"
    assert "s$^{-2}$" in ax.get_ylabel() and "N" in ax.get_xlabel()


def test_new_figure_when_no_axes():
    lines = tp.plot_vs_ratio(band_dataset("n_sines", [10]))
    assert lines[10].axes is not None
    plt.close("all")


@pytest.mark.parametrize("name", ["fig1", "fig2", "fig3", "fig4", "fig5a", "fig5b", "fig6", "table1"])
def test_experiment_plot_wrappers_write_their_files(tmp_path, name):
    ds = {"fig1": band_dataset("n_sines", [10, 25, 50, 100]), "fig2": band_dataset("n_sines", [10, 100]),
          "fig3": band_dataset("epsilon", [0.0, 2.0, 10.0]), "fig4": band_dataset("length", [0.5, 9.8]),
          "table1": band_dataset("length", [0.5, 9.8])}.get(name)
    ds = sweep_dataset() if ds is None else ds
    files = _reproduce.EXPERIMENTS[name].plot(ds, str(tmp_path), "linear")
    expected = [] if name == "table1" else [str(tmp_path / f"{name}-linear.{ext}") for ext in ("png", "pdf")]
    assert files == expected
    assert all((tmp_path / f).stat().st_size > 1000 for f in files)
    assert not plt.get_fignums(), "the wrapper left a figure open"
