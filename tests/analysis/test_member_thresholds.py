"""Each member's own perturbative threshold A_c,r (``A_c_member`` of ``tp.thresholds``) and
the analysis of how much of the spread of A*_r it explains, on synthetic members with a known
answer."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
import xarray as xr

import taichi_pend as tp
from taichi_pend._scan._sampling import draw_cell

#: members of a known law: log A_c,r ~ N(0, S1^2), log A* = B log A_c,r + noise of sd S2
S1, S2, B, M = 0.13, 0.08, 0.7, 4000


def _synthetic(slope=B, noise=S2, n_runs=M, outside=0, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.normal(0.0, S1, (2, n_runs))
    y = 0.2 + slope * x + rng.normal(0.0, noise, (2, n_runs))
    status = np.zeros((2, n_runs), np.int8)
    status[:, :outside] = -1  # below the bracket: A_star NaN, not counted
    a_star = np.where(status == 0, 100 * np.exp(y), np.nan)
    return xr.Dataset({"A_star": (("n_sines", "run"), a_star), "bracket_status": (("n_sines", "run"), status),
                       "A_c_member": (("n_sines", "run"), 100 * np.exp(x)), "A_c": ("n_sines", [100.0, 100.0])},
                      coords={"n_sines": [10, 40]})


def test_the_statistics_of_a_known_law():
    out = tp.compare_member_thresholds(_synthetic(), n_boot=400)
    truth = {"slope": B, "r_squared": B**2 * S1**2 / (B**2 * S1**2 + S2**2),
             "explained": 1 - ((B - 1) ** 2 * S1**2 + S2**2) / (B**2 * S1**2 + S2**2),
             "sd_log_ratio": np.hypot((B - 1) * S1, S2), "sd_log_A_star": np.hypot(B * S1, S2)}
    for name, value in truth.items():
        low, high = out[f"{name}_low"].values, out[f"{name}_high"].values
        assert np.all((low < value) & (value < high)), f"{name}: the true {value:.4f} outside [{low}, {high}]"
        assert np.all(high - low < 0.2 * abs(value) + 0.02), f"{name}: intervals [{low}, {high}] too wide"
    np.testing.assert_allclose(out.correlation.values ** 2, out.r_squared.values)
    np.testing.assert_array_equal(out.n_inside.values, [M, M])


def test_members_outside_the_bracket_are_left_out():
    ds = _synthetic(outside=500)
    out = tp.compare_member_thresholds(ds, n_boot=50)
    kept = tp.compare_member_thresholds(ds.isel(run=slice(500, None)), n_boot=50)
    np.testing.assert_array_equal(out.n_inside.values, [M - 500, M - 500])
    np.testing.assert_allclose(out.slope.values, kept.slope.values, rtol=1e-12)


def test_a_threshold_that_follows_the_prediction_is_explained_whole():
    out = tp.compare_member_thresholds(_synthetic(slope=1.0, noise=1e-9), n_boot=50)
    np.testing.assert_allclose(out.explained.values, 1.0, atol=1e-6)
    np.testing.assert_allclose(out.slope.values, 1.0, atol=1e-6)
    few = tp.compare_member_thresholds(_synthetic(n_runs=2), n_boot=10)
    assert np.all(np.isnan(few.slope.values)), "two members have no statistics"


def test_the_search_carries_each_members_own_threshold():
    cfg = dict(omega_min=[300.0, 350.0], omega_max=600.0, n_sines=[3, 10], length=[0.5, 9.8], n_runs=12, seed=5,
               n_steps=3000, theta0=0.3, rtol=0.02)
    ds = tp.thresholds(**cfg)
    for wmin in cfg["omega_min"]:
        for n in cfg["n_sines"]:
            omega, _ = draw_cell(np.random.SeedSequence(5), wmin, 600.0, n, 12)
            for length in cfg["length"]:
                np.testing.assert_allclose(ds.A_c_member.sel(omega_min=wmin, n_sines=n, length=length).values,
                                           tp.member_critical_amplitude(omega, length=length), rtol=1e-13)
    # the uniform law's mean of sum omega^-2 is N / (omega_min omega_max): A_c,r scatters about A_c
    ratio = (ds.A_c_member / ds.A_c).values
    assert 0.85 < np.median(ratio) < 1.15 and ratio.std() > 0.01
    points = tp.plot_member_thresholds(ds.sel(omega_min=300.0, length=0.5))
    assert list(points) == [3, 10]
    inside = ds.sel(omega_min=300.0, length=0.5, n_sines=10).bracket_status.values == 0
    assert points[10].get_offsets().shape == (inside.sum(), 2)


def test_member_critical_amplitude_is_the_papers_for_the_mean():
    wmin, wmax, n = 300.0, 600.0, 10
    # frequencies whose mean omega^-2 is the uniform law's 1 / (omega_min omega_max)
    omega = np.full(n, np.sqrt(wmin * wmax))
    np.testing.assert_allclose(tp.member_critical_amplitude(omega, length=0.7),
                               tp.critical_amplitude(omega_min=wmin, omega_max=wmax, n_sines=n, length=0.7))
    ragged = tp.member_critical_amplitude(np.array([[300.0, 400.0, 1.0], [300.0, 400.0, 500.0]]), n_sines=[2, 3])
    np.testing.assert_allclose(ragged[0], np.sqrt(2 * 1.0 / (300.0**-2 + 400.0**-2)))
    with pytest.raises(ValueError, match="n_sines"):
        tp.member_critical_amplitude(np.ones((2, 3)), n_sines=[4, 1])
    with pytest.raises(ValueError, match="omega > 0"):
        tp.member_critical_amplitude([300.0, -1.0])


def test_a_shard_and_an_empty_selection_are_refused_by_name():
    ds = _synthetic(n_runs=40)
    shard = ds.assign(computed=("n_sines", np.array([True, False])))  # N = 40 is another shard's
    shard.attrs["shard"] = "1/2"
    with pytest.raises(ValueError, match="compare_member_thresholds: ds is shard 1/2.*merge_shards"):
        tp.compare_member_thresholds(shard, n_boot=10)
    with pytest.raises(ValueError, match="compare_member_thresholds: ds holds no members"):
        tp.compare_member_thresholds(ds.isel(run=[]), n_boot=10)


def test_member_critical_amplitude_names_the_weights_and_the_length_it_cannot_use():
    omega = np.full((2, 3), 300.0)
    with pytest.raises(ValueError, match="weights are 0 for every term of a member"):
        tp.member_critical_amplitude(omega, weights=np.array([[1.0, 0.5, 0.0], [0.0, 0.0, 0.0]]))
    for length in (np.ones(3), np.ones((2, 1))):  # neither one value nor one per member
        with pytest.raises(ValueError, match=r"length of shape .* does not broadcast over the members, shape \(2,\)"):
            tp.member_critical_amplitude(omega, length=length)
    assert tp.member_critical_amplitude(omega, length=np.array([0.5, 2.0])).shape == (2,)
