"""The reproduction's Figs. 5a, 5b, 6 from every member's critical amplitude (tp.thresholds)."""

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402

import taichi_pend as tp  # noqa: E402
from taichi_pend._config import Numerics  # noqa: E402
from taichi_pend._paper import _fig5_thresholds, _reproduce  # noqa: E402
from taichi_pend._paper._fig5 import PAPER_FIG5A  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:Covariance of the parameters could not be estimated")


def _shrunk(monkeypatch, **sizes):
    """The thresholds experiment at a smaller size (in its config, so its cache key sees it)."""
    exp = _reproduce.THRESHOLD_EXPERIMENTS["thresholds"]
    monkeypatch.setitem(_reproduce.THRESHOLD_EXPERIMENTS, "thresholds", dataclasses.replace(
        exp, config=lambda quick, model: {**exp.config(quick, model), **sizes}))


def test_quick_thresholds_files_report_and_cache(tmp_path, monkeypatch):
    report = Path(_reproduce.reproduce(only=["thresholds"], out_dir=str(tmp_path), quick=True,
                                       log=lambda s: None)).read_text()
    for stem in ("fig5a-thresholds", "fig5b-thresholds", "fig6-thresholds"):
        assert (tmp_path / f"{stem}-linear.png").stat().st_size > 1000 and (tmp_path / f"{stem}-linear.pdf").exists()
        assert f"({stem}-linear.png)" in report, f"{stem} is not shown in the report"
    ds = tp.load(tmp_path / "data" / "thresholds-linear-quick.nc")
    assert list(ds.n_sines.values) == [10, 40] and ds.sizes["run"] == 40
    # the paper's numbers and our intervals, both weightings, for N = 10 and 40
    for n, (_, _, (a0, _), (delta, _)) in PAPER_FIG5A.items():
        for weighting in ("unweighted", "binomially weighted"):
            rows = [r for r in report.splitlines() if r.startswith(f"| {weighting} | {n} |")]
            assert len(rows) == 1, f"no {weighting} row for N = {n}:\n{report}"
            cells = [c.strip() for c in rows[0].split("|")[1:-1]]
            assert cells[4].startswith(f"{a0:g}(") and cells[5].startswith(f"{delta:g}("), rows[0]
            point, low, high = (float(x) for x in cells[2].replace("[", "").replace("]", "").replace(",", "").split())
            assert low <= point <= high and low < high, f"A0 interval {cells[2]}"
            assert cells[6] == ("yes" if low <= a0 <= high else "no"), rows[0]
    verdict = next(line for line in report.splitlines() if line.startswith("The paper's "))
    assert "unweighted " in verdict and "binomially weighted " in verdict and " of 4" in verdict, verdict
    # A0 per N against A_c: the median threshold of the data, and the A_c of the data
    row = next(r for r in report.splitlines() if r.startswith("| 40 | "))
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert float(cells[1]) == pytest.approx(float(ds.A_c.sel(n_sines=40)), abs=0.005)
    assert float(cells[2].split()[0]) == pytest.approx(float(ds.A0.sel(n_sines=40)), abs=0.005)

    # a second run reuses the cache
    def no_run(**kwargs):
        raise AssertionError("recomputed the cached thresholds")

    monkeypatch.setitem(_reproduce.THRESHOLD_EXPERIMENTS, "thresholds",
                        dataclasses.replace(_reproduce.THRESHOLD_EXPERIMENTS["thresholds"], run=no_run))
    _reproduce.compute("thresholds", quick=True, model="linear", out_dir=str(tmp_path))


def test_members_are_those_of_fig5a():
    cfg = _fig5_thresholds.thresholds_config(True, "linear")
    fig5 = _reproduce.EXPERIMENTS["fig5a"].config(True, "linear")
    for key in ("omega_min", "omega_max", "length", "seed", "model"):
        assert cfg[key] == fig5[key], key
    full = _fig5_thresholds.thresholds_config(False, "linear")
    assert full["n_runs"] == 1000 and full["n_sines"] == list(range(10, 101, 10))


def test_the_experiments_bracket_keeps_every_threshold_below_its_top():
    # The experiment searches [0, 1.5] A_c with 8 coarse intervals, tp.thresholds' default
    # [0, 3] with 16: the same coarse amplitudes up to 1.5 A_c, so a member whose threshold the
    # default search puts at or below 1.5 A_c (it stands at every coarse amplitude above) has
    # the same threshold, status and verification bit for bit; a member above 1.5 A_c is
    # marked above the experiment's bracket.
    cfg = _fig5_thresholds.thresholds_config(True, "nonlinear")
    assert (tuple(cfg["bracket"]), cfg["coarse"]) == ((0.0, 1.5), 8)
    cfg = dict(cfg, n_runs=24)
    ours = tp.thresholds(**cfg)
    default = tp.thresholds(**{k: v for k, v in cfg.items() if k not in ("bracket", "coarse")})
    ratio = (default.A_star / default.A_c).values
    below = (default.bracket_status.values == 0) & (ratio <= 1.5)
    assert below.sum() > 0.9 * below.size, f"only {below.sum()} of {below.size} thresholds inside [0, 1.5] A_c"
    np.testing.assert_array_equal(ours.A_star.values[below], default.A_star.values[below])
    np.testing.assert_array_equal(ours.verified.values[below], default.verified.values[below])
    assert (ours.bracket_status.values[below] == 0).all()


def test_cache_key_sees_config_version_and_numerics_defaults(monkeypatch):
    cfg = _fig5_thresholds.thresholds_config(True, "linear")
    key = _fig5_thresholds.fingerprint(cfg)
    assert _fig5_thresholds.fingerprint(dict(cfg)) == key
    assert _fig5_thresholds.fingerprint({**cfg, "n_runs": 41}) != key
    monkeypatch.setattr("taichi_pend._scan._plan.__version__", "0.0.0+another")  # what the fingerprint reads
    other_version = _fig5_thresholds.fingerprint(cfg)
    assert other_version != key
    monkeypatch.setitem(Numerics.__init__.__kwdefaults__, "excitation_tol", 1e-12)
    assert _fig5_thresholds.fingerprint(cfg) not in (key, other_version)


def test_model_both_states_the_verdict(tmp_path, monkeypatch):
    _shrunk(monkeypatch, n_runs=8, n_steps=5000)
    calls = {}
    for name in ("threshold_intervals", "boltzmann_intervals"):
        real = getattr(_fig5_thresholds, name)
        monkeypatch.setattr(_fig5_thresholds, name, lambda *a, _real=real, _name=name, **k: (
            calls.__setitem__(_name, calls.get(_name, 0) + 1), _real(*a, **k))[1])
    report = Path(_reproduce.reproduce(only=["thresholds"], out_dir=str(tmp_path), quick=True, model="both",
                                       log=lambda s: None)).read_text()
    # one analysis per model, read by the figures, the report and the verdict across models
    assert calls == {"threshold_intervals": 2, "boltzmann_intervals": 4}, calls
    assert (tmp_path / "fig5a-thresholds-nonlinear.png").exists()
    assert tp.load(tmp_path / "data" / "thresholds-nonlinear-quick.nc").attrs["model"] == "nonlinear"
    assert "## Which equation? Fig. 5a from thresholds, on bootstrap intervals" in report
    verdict = next(line for line in report.splitlines() if line.startswith("Distance:"))
    assert "unweighted: " in verdict and "binomially weighted: " in verdict, verdict


def _fits(a0, low, high):
    """A fake boltzmann_intervals result over the paper's N: A0 and its interval."""
    n = list(PAPER_FIG5A)
    return xr.Dataset({"A0": ("n_sines", a0), "A0_low": ("n_sines", low), "A0_high": ("n_sines", high)},
                      coords={"n_sines": n})


@pytest.mark.parametrize("linear, nonlinear, expected", [
    # the nonlinear intervals contain the paper's A0 (165.3, 82.21), the linear ones do not
    (([160.0, 80.0], [158.0, 79.0], [162.0, 81.0]), ([164.0, 83.0], [162.0, 82.0], [166.0, 84.0]),
     "the nonlinear model's intervals contain the paper's A0 for 2 of 2 N"),
    # both contain it
    (([165.0, 82.0], [160.0, 80.0], [170.0, 85.0]), ([166.0, 82.5], [160.0, 80.0], [170.0, 85.0]),
     "both models' intervals contain the paper's A0: Fig. 5a does not decide"),
    # neither: linear 1 half-width off at N = 10 and 40, nonlinear 10
    (([163.3, 81.21], [161.3, 80.21], [164.3, 81.71]), ([145.3, 72.21], [143.3, 71.21], [147.3, 73.21]),
     "the linear model is closer to the paper's A0 (2.0 against 10.0 half-widths"),
    # neither, by similar distances
    (([161.3, 80.21], [159.3, 79.21], [163.3, 81.21]), ([169.3, 84.21], [167.3, 83.21], [171.3, 85.21]),
     "both models miss the paper's A0 by similar distances"),
])
def test_which_model_decides_on_the_intervals(monkeypatch, linear, nonlinear, expected):
    fake = {"linear": _fits(*linear), "nonlinear": _fits(*nonlinear)}
    text = _fig5_thresholds.which_model(lambda m: {"unweighted": fake[m], "binomially weighted": fake[m]})
    assert f"unweighted: {expected}" in text, text
    assert f"binomially weighted: {expected}" in text, text


def test_distance_is_in_half_widths_on_the_papers_side():
    assert _fig5_thresholds._distance(12.0, 10.0, 9.0, 11.0) == pytest.approx(2.0)
    assert _fig5_thresholds._distance(7.0, 10.0, 9.5, 14.0) == pytest.approx(6.0)
    assert np.isinf(_fig5_thresholds._distance(12.0, 10.0, 9.0, 10.0))


def test_a_member_above_the_bracket_is_reported_not_a_nan():
    ds = tp.thresholds(omega_min=300.0, omega_max=600.0, n_sines=[10, 40], length=9.8, n_runs=8, seed=5)
    status = ds.bracket_status.values.copy()
    a_star = ds.A_star.values.copy()
    status[0, 3], a_star[0, 3] = 1, np.nan  # N = 10, run 3: falls at the top of the bracket
    ds = ds.assign(bracket_status=(ds.bracket_status.dims, status), A_star=(ds.A_star.dims, a_star))
    rows = {r.split("|")[1].strip(): r for r in _fig5_thresholds.report(ds, "linear").splitlines()
            if r.startswith("| 10 |") or r.startswith("| 40 |")}
    assert "> 3 A_c (1 members fall at the bracket's top)" in rows["10"], rows["10"]
    assert "nan" not in rows["10"] and "bracket's top" not in rows["40"], rows


# ---- beyond the paper: maps of A0 / A_c and A_numerical / A_c over the Fig. 1 plane ----

def test_maps_members_are_those_of_fig1():
    from taichi_pend._paper import _maps

    for quick in (True, False):
        fig1 = _reproduce.EXPERIMENTS["fig1"].config(quick, "linear")
        for maps in _maps.maps_config(quick, "linear")["parts"]:
            for key in ("seed", "n_runs", "length"):
                assert maps[key] == fig1[key], key
            for key in ("omega_min", "omega_max", "n_sines"):
                assert set(maps[key]) <= set(fig1[key]), f"{key}: {maps[key]} not among Fig. 1's {fig1[key]}"
    assert [part["n_sines"] for part in _maps.maps_config(False, "linear")["parts"]] == [[10], [100]]


def test_maps_per_n_brackets_give_the_thresholds_of_one_default_search():
    # each N over its own bracket (N = 100: [0, 1.5] with 8 intervals) gives every member the
    # threshold, status and verification of one search of both N over tp.thresholds' default
    # [0, 3] with 16 intervals, and p is known up to each N's own top only
    from taichi_pend._paper import _maps

    parts = [dict(part, omega_min=[100, 250], omega_max=[450, 600], n_runs=8)
             for part in _maps.maps_config(True, "linear")["parts"]]
    joined = _maps.run(parts)
    common = {k: v for k, v in parts[0].items() if k not in ("n_sines", "bracket", "coarse")}
    default = tp.thresholds(**common, n_sines=list(_maps.MAP_N))
    for name in ("A_star", "bracket_status", "verified", "A0", "A_numerical"):
        assert np.array_equal(joined[name].transpose(*default[name].dims).values, default[name].values,
                              equal_nan=True), name
    assert joined.bracket_high.values.tolist() == [_maps.SEARCH[n]["bracket"][1] for n in _maps.MAP_N]
    assert joined.attrs["config_fingerprint"] == _maps.fingerprint({"parts": parts})
    cell = joined.isel(omega_min=[0], omega_max=[0])
    a = 2.0 * float(cell.A_c.sel(n_sines=100).item())  # 2 A_c at N = 100, 0.63 A_c at N = 10
    p = tp.p_of_amplitude(cell, a).p
    assert np.isnan(p.sel(n_sines=100).item()) and np.isfinite(p.sel(n_sines=10).item()), p.values
    # the bootstrap's fits refuse a grid beyond N = 100's top, not beyond N = 10's
    wide = np.linspace(0.5, 2.0, 11)
    with pytest.raises(ValueError, match=r"\[0, 1.5\] A_c at N = 100"):
        tp.boltzmann_intervals(joined, amplitude_ratio=wide, n_boot=2)
    tp.boltzmann_intervals(joined.sel(n_sines=[10]), amplitude_ratio=wide, n_boot=2)
    with pytest.raises(ValueError, match="bracket_low and bracket_high"):
        tp.p_of_amplitude(joined[["A_star", "bracket_status", "A_c"]], a)
    # a search of another bracket is another cache key
    other = [parts[0], dict(parts[1], bracket=[0.0, 3.0], coarse=16)]
    assert _maps.fingerprint({"parts": other}) != _maps.fingerprint({"parts": parts})


def test_quick_maps_figure_report_and_agreement_with_fig1(tmp_path):
    report = Path(_reproduce.reproduce(only=["fig1", "maps"], out_dir=str(tmp_path), quick=True,
                                       log=lambda s: None)).read_text()
    assert (tmp_path / "maps-linear.png").stat().st_size > 1000 and "(maps-linear.png)" in report
    scan = tp.load(tmp_path / "data" / "fig1-linear-quick.nc")
    maps = tp.load(tmp_path / "data" / "maps-linear-quick.nc")
    check = next(line for line in report.splitlines() if line.startswith("Check: the maps' members"))
    words = check.replace(",", "").split()
    n_scan = int(words[words.index("counts") + 1])
    n_thr = int(words[words.index("(A*_r") + 3].rstrip(":"))
    sub = scan.sel(n_sines=list(maps.n_sines.values))
    assert n_scan == int(sub.n_survived.sum()), check
    # p(A_c) from the thresholds, cell by cell through the public p_of_amplitude
    from_p = sum(int(round(float(p_of(maps, n, wmin, wmax)) * maps.sizes["run"]))
                 for n in maps.n_sines.values for wmin in maps.omega_min.values for wmax in maps.omega_max.values)
    assert n_thr == from_p, check
    members = maps.A_star.size
    assert abs(n_scan - n_thr) <= 0.02 * members, f"thresholds and Fig. 1 disagree at A_c on > 2 % of members: {check}"
    # the same members: the counts agree cell by cell (other members' would differ in most cells)
    n_differ, n_cells = int(words[words.index("cells") - 3]), int(words[words.index("cells") - 1])
    assert n_cells == maps.A0.size and n_differ <= 0.1 * n_cells, f"too many cells differ: {check}"
    for n in (10, 100):
        assert any(r.startswith(f"| {n} | A_numerical / A_c | ") for r in report.splitlines()), report
    assert "brackets [0, 3] A_c at N = 10, [0, 1.5] A_c at N = 100" in report, report


def p_of(maps, n, wmin, wmax):
    cell = maps.sel(n_sines=[n], omega_min=[wmin], omega_max=[wmax])
    return tp.p_of_amplitude(cell, cell.A_c.values.item()).p.values.item()


def test_plot_threshold_map_draws_the_ratio_and_hatches_unknown_cells():
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(0)
    wmin, wmax = [100.0, 150.0, 200.0], [400.0, 500.0]
    a_c = xr.DataArray(rng.uniform(50, 150, (3, 2)), dims=("omega_min", "omega_max"),
                       coords={"omega_min": wmin, "omega_max": wmax})
    a0 = a_c * rng.uniform(0.7, 1.4, (3, 2))
    a0[2, 1] = np.nan  # a statistic among members above the bracket
    ds = xr.Dataset({"A0": a0, "A_numerical": a0 * 1.2, "A_c": a_c})
    fig, ax = plt.subplots()
    mesh, cbar, hatched = tp.plot_threshold_map(ds, ax, var="A0")
    drawn = np.ma.filled(mesh.get_array(), np.nan).reshape(2, 3)  # rows omega_max, columns omega_min
    np.testing.assert_allclose(drawn, (a0 / a_c).values.T)
    assert hatched == 1 and len(ax.patches) == 1
    assert mesh.norm.vmin == pytest.approx(1 / mesh.norm.vmax), "the scale is not symmetric about 1"
    plt.close(fig)
    with pytest.raises(ValueError, match="omega_min, omega_max"):
        tp.plot_threshold_map(ds.expand_dims(n_sines=[10, 20]), var="A0")
    with pytest.raises(ValueError, match="var="):
        tp.plot_threshold_map(ds, var="p")
