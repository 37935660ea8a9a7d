"""The reproduction pipeline at --quick size: data cached with its config, figures, report."""

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import taichi_pend as tp  # noqa: E402
from taichi_pend._analysis._fits import critical_amplitude_sweep  # noqa: E402
from taichi_pend._cli._main import main  # noqa: E402
from taichi_pend._config import Numerics  # noqa: E402
from taichi_pend._paper import _diagrams, _fig5, _reproduce  # noqa: E402
from taichi_pend._scan import _io, _survival  # noqa: E402


def _small_experiments(monkeypatch):
    """Shrink the scan of every experiment to 200 steps and 2 runs per cell, in its config (so
    the scan fingerprint that keys the cache sees it), and count the scans that run."""
    calls = []
    real_scan = _survival.scan

    def counting_scan(**kwargs):
        calls.append(kwargs)
        return real_scan(**kwargs)

    def shrunk(config):
        return lambda quick, model: {**config(quick, model), "n_steps": 200, "n_runs": 2}

    monkeypatch.setattr("taichi_pend._scan._survival.scan", counting_scan)
    for name, exp in list(_reproduce.EXPERIMENTS.items()):
        monkeypatch.setitem(_reproduce.EXPERIMENTS, name, dataclasses.replace(exp, config=shrunk(exp.config)))
    return calls


def test_quick_fig1_fig2_cli(tmp_path, capsys, monkeypatch):
    out = tmp_path / "res"
    assert main(["reproduce", "--quick", "--only", "fig1,fig2", "--out", str(out), "--arch", "cpu"]) == 0
    for stem in ("fig1-linear", "fig2-linear"):
        assert (out / f"{stem}.png").stat().st_size > 1000 and (out / f"{stem}.pdf").exists()
    ds = tp.load(out / "data" / "fig1-linear-quick.nc")
    assert list(ds.n_sines.values) == list(_diagrams.FIG1_N)
    assert ds.p.shape == (5, 5, 4) and ds.attrs["n_runs"] == 20 and ds.attrs["n_steps"] == 100_000
    report = (out / "report.md").read_text()
    assert "![fig1](fig1-linear.png)" in report and "Fig. 2" in report
    assert "done in" in capsys.readouterr().out

    # a second run reuses the cache: no scan may run
    def no_scan(**kwargs):
        raise AssertionError("recomputed a cached experiment")

    monkeypatch.setattr("taichi_pend._scan._survival.scan", no_scan)
    _reproduce.reproduce(only=["fig2"], out_dir=str(out), quick=True)


def test_cache_with_another_config_is_recomputed(tmp_path, monkeypatch):
    calls = _small_experiments(monkeypatch)
    said = []
    _reproduce.compute("fig1", quick=True, model="linear", out_dir=str(tmp_path), log=said.append)
    assert said == [], "a first run said it reused data"
    _reproduce.compute("fig1", quick=True, model="linear", out_dir=str(tmp_path), log=said.append)
    assert len(calls) == 1
    assert len(said) == 1 and "fig1 (linear): the data of an earlier run" in said[0] and "--recompute" in said[0], said
    monkeypatch.setattr(_diagrams, "FIG1_N", (10, 20))  # a different configuration
    _reproduce.compute("fig1", quick=True, model="linear", out_dir=str(tmp_path))
    assert len(calls) == 2


def test_unknown_experiment_is_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown experiment"):
        _reproduce.reproduce(only=["fig9"], out_dir=str(tmp_path))


def test_group_names_stand_for_their_experiments(tmp_path):
    paper, members = list(_reproduce.EXPERIMENTS), list(_reproduce.THRESHOLD_EXPERIMENTS)
    assert "fig1" in paper and "table1" in paper and members == ["thresholds", "maps"]
    # each experiment once, in the order given, a group expanded in place
    assert _reproduce._expand(["fig3", "paper", "members", "maps"]) == ["fig3"] + \
        [n for n in paper if n != "fig3"] + members
    assert _reproduce._expand(["paper", "members"]) == paper + members
    assert _reproduce._expand("members") == members  # a string is one name, not its letters
    with pytest.raises(ValueError, match="or the groups paper, members"):
        _reproduce.reproduce(only=["papers"], out_dir=str(tmp_path))


def test_quick_fig3_and_table1(tmp_path):
    report = Path(_reproduce.reproduce(only=["fig3", "table1"], out_dir=str(tmp_path), quick=True)).read_text()
    assert (tmp_path / "fig3-linear.png").exists()
    rows = [line for line in report.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert len(rows) == len(_diagrams.FIG3_EPSILON) + len(_diagrams.FIG4_LENGTHS)
    assert "paper p_max" in report and "| 9.8 |" in report


def test_table1_picks_the_best_cell_per_length():
    import numpy as np
    import xarray as xr

    p = np.zeros((2, 3, 2))
    p[1, 2, 0] = 0.7  # l = 0.5: best at (150, 600)
    p[0, 0, 1] = 1.0  # l = 9.8: best at (100, 400)
    ds = xr.Dataset({"p": (("omega_min", "omega_max", "length"), p)},
                    coords={"omega_min": [100.0, 150.0], "omega_max": [400.0, 500.0, 600.0],
                            "length": [0.5, 9.8]})
    assert _diagrams.table1(ds) == [(0.5, 150.0, 600.0, 0.7), (9.8, 100.0, 400.0, 1.0)]


def test_quick_fig5_fig6(tmp_path):
    report = Path(_reproduce.reproduce(only=["fig5a", "fig5b", "fig6"], out_dir=str(tmp_path),
                                       quick=True)).read_text()
    for stem in ("fig5a", "fig5b", "fig6"):
        assert (tmp_path / f"{stem}-linear.png").exists()
    assert "paper A0" in report and "numerical A_c" in report
    ds = tp.load(tmp_path / "data" / "fig5a-linear-quick.nc")
    n, numerical, analytic = critical_amplitude_sweep(ds)
    assert list(n) == list(_fig5.FIG5_N_QUICK)
    assert np.isfinite(numerical).any(), f"p reached 1 for no N of the quick sweep: {numerical}"
    for k, num in zip(n, numerical, strict=True):
        if not np.isfinite(num):
            continue
        sweep = ds.sel(n_sines=k).sortby("A")
        a, p = sweep.A.values, sweep.p.values
        at = np.flatnonzero(np.isclose(a, num, rtol=1e-12, atol=0))
        assert at.size == 1, f"N = {k}: the numerical A_c {num} is not a swept amplitude {a}"
        assert p[at[0]] == 1.0 and np.all(p[:at[0]] < 1.0), (
            f"N = {k}: A_c = {num} should be the smallest A with p = 1; A = {a}, p = {p}")


def test_model_both_states_which_equation(tmp_path):
    report = Path(_reproduce.reproduce(only=["fig5a"], out_dir=str(tmp_path), quick=True,
                                       model="both")).read_text()
    assert (tmp_path / "fig5a-nonlinear.png").exists() and (tmp_path / "fig5a-linear.png").exists()
    assert "## Which equation did the paper integrate?" in report
    assert "Fig. 5a: mean relative abs(A0 − paper)" in report
    ds = tp.load(tmp_path / "data" / "fig5a-nonlinear-quick.nc")
    assert ds.attrs["model"] == "nonlinear"


def test_fig1_report_names_a_maximal_cell():
    import xarray as xr

    # N = 10: maxima at (100, 500) and (150, 400); the first omega_min and the first omega_max of
    # the maxima, taken apart, would name (100, 400) where p = 0.5
    p = np.stack([[[0.5, 1.0], [1.0, 0.5]], [[0.2, 0.1], [0.1, 0.1]]], axis=-1)
    ds = xr.Dataset({"p": (("omega_min", "omega_max", "n_sines"), p)},
                    coords={"omega_min": [100.0, 150.0], "omega_max": [400.0, 500.0], "n_sines": [10, 25]})
    report = _reproduce.EXPERIMENTS["fig1"].report(ds, "linear")
    rows = {line.split("|")[1].strip(): line for line in report.splitlines() if line.startswith("| ")}
    assert "(100, 500)" in rows["10"], report
    assert "(100, 400)" in rows["25"], report


@pytest.mark.filterwarnings("ignore:Covariance of the parameters could not be estimated")
def test_recompute_computes_each_data_source_once(tmp_path, monkeypatch):
    calls = _small_experiments(monkeypatch)
    _reproduce.reproduce(out_dir=str(tmp_path), quick=True, recompute=True, log=lambda s: None)
    sources = {e.data_from or e.name for e in _reproduce.EXPERIMENTS.values()}
    assert len(calls) == len(sources), f"{len(calls)} scans for the {len(sources)} data sources {sorted(sources)}"


def test_cache_is_keyed_on_the_package_version_and_the_numerics_defaults(tmp_path, monkeypatch):
    calls = _small_experiments(monkeypatch)

    def compute(name):
        return _reproduce.compute(name, quick=True, model="linear", out_dir=str(tmp_path))

    compute("fig4")
    compute("table1")  # the same data source
    assert len(calls) == 1, "an unchanged configuration must reuse the cache"
    # another package version (the plan's config() records the __version__ it imported)
    monkeypatch.setattr("taichi_pend._scan._plan.__version__", "0.0.0+another")
    compute("fig4")
    assert len(calls) == 2, "a cache made by another package version was reused"
    compute("fig4")
    assert len(calls) == 2, "the cache made by this version was not reused"
    # another default of the numerics (the experiments do not set excitation_tol)
    assert "excitation_tol" not in _reproduce.EXPERIMENTS["fig4"].config(True, "linear")
    monkeypatch.setitem(Numerics.__init__.__kwdefaults__, "excitation_tol", 1e-12)
    compute("fig4")
    assert len(calls) == 3, "a cache made under another numerics default was reused"
    ds = compute("fig4")
    assert len(calls) == 3, "the cache made under these numerics was not reused"
    assert ds.attrs["excitation_tol"] == 1e-12


def test_cache_key_is_the_scans_own_config_fingerprint(tmp_path, monkeypatch):
    calls = _small_experiments(monkeypatch)
    ds = _reproduce.compute("fig4", quick=True, model="linear", out_dir=str(tmp_path))
    assert "reproduce_fingerprint" not in ds.attrs, "the scan's config_fingerprint is the key; no second one"
    # a file that tp.scan wrote with the same configuration is the experiment's data
    path = tmp_path / "other" / "data" / "fig4-linear-quick.nc"
    path.parent.mkdir(parents=True)
    _io.save(_survival.scan(**_reproduce.EXPERIMENTS["fig4"].config(True, "linear")), str(path))
    assert len(calls) == 2
    again = _reproduce.compute("table1", quick=True, model="linear", out_dir=str(tmp_path / "other"))
    assert len(calls) == 2, "a cache with the experiment's config_fingerprint was recomputed"
    assert again.attrs["config_fingerprint"] == ds.attrs["config_fingerprint"]


def test_table1_report_gives_each_p_max_its_interval_and_says_how_wide_they_are():
    import xarray as xr

    p = np.array([[[0.30, 0.55], [0.45, 0.40]], [[0.10, 0.05], [0.20, 0.15]]])
    ds = xr.Dataset({"p": (("length", "omega_min", "omega_max"), p)},
                    coords={"length": [0.5, 9.8], "omega_min": [100.0, 200.0], "omega_max": [400.0, 500.0]},
                    attrs={"n_runs": 20})
    text = _diagrams.table1_report(ds, "linear")
    low, high = tp.wilson_interval(11, 20)
    assert f"| 0.55 ({float(low):.2f}–{float(high):.2f}) |" in text, text
    assert "With 20 runs a cell" in text and "lies above its cell's own p" in text, text


def test_which_model_compares_table1_of_both_models():
    # the section of --model both: Table I's mean distance to the paper per model, in one table
    import xarray as xr

    from taichi_pend._paper import _verdict

    lengths = sorted(_diagrams.PAPER_TABLE1)
    rng = np.random.default_rng(0)
    made = {m: xr.Dataset({"p": (("length", "omega_min", "omega_max"), rng.uniform(0, 1, (len(lengths), 2, 2)))},
                          coords={"length": lengths, "omega_min": [100.0, 200.0], "omega_max": [400.0, 500.0]},
                          attrs={"n_runs": 20}) for m in ("linear", "nonlinear")}
    text = _verdict.which_model({"table1"}, lambda name, m: made[m])
    assert "| Table I: mean abs(p_max − paper) |" in text, text
    assert "closer to the paper" in text or "equally well" in text, text
