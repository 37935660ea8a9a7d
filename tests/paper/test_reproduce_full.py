"""The full-size reproduction (about ten minutes here): every script at the paper's resolution,
and what the paper says of each result.  Marked slow: ``pytest -m slow tests/paper/test_reproduce_full.py``."""

from pathlib import Path

import numpy as np
import pytest
from helpers import load_script

import taichi_pend as tp
from taichi_pend._analysis._fits import critical_amplitude_sweep
from taichi_pend._paper import _diagrams, _fig5

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    return tmp_path_factory.mktemp("full")


def run_script(name, out):
    report = Path(load_script(name).main(["--out", str(out)])).read_text()
    if name != "table1":
        assert (out / f"{name}-linear.png").exists() and (out / f"{name}-linear.pdf").exists()
    return report


def test_fig1_p_rises_with_n(out):
    run_script("fig1", out)
    ds = tp.load(out / "data" / "fig1-linear-full.nc")
    assert ds.p.shape == (21, 21, 4) and ds.attrs["n_runs"] == 100 and ds.attrs["n_steps"] == 100_000
    mean = ds.p.mean(["omega_min", "omega_max"]).values
    assert np.all(np.diff(mean) > 0), f"mean p over the diagram should rise with N = {_diagrams.FIG1_N}: {mean}"


def test_fig2_reports_the_correlations_of_its_data(out):
    report = run_script("fig2", out)
    ds = tp.load(out / "data" / "fig1-linear-full.nc")
    ratio = (ds.omega_min / ds.omega_max).transpose("omega_min", "omega_max").values.ravel()
    for n in ds.n_sines.values:
        p = ds.p.sel(n_sines=n).transpose("omega_min", "omega_max").values.ravel()
        assert f"| {int(n)} | {np.corrcoef(ratio, p)[0, 1]:+.2f} |" in report


def test_fig3_mean_tau_falls_with_epsilon(out):
    run_script("fig3", out)
    ds = tp.load(out / "data" / "fig3-linear-full.nc")
    mean = ds.mean_tau.mean(["omega_min", "omega_max"]).values
    assert list(ds.epsilon.values) == [0.0, 2.0, 10.0]
    assert mean[0] > mean[2], f"<tau>/tau_max should drop as A goes below A_c: {mean}"


def test_table1_p_max_grows_with_length_to_one_at_g(out):
    run_script("fig4", out)
    report = run_script("table1", out)
    rows = _diagrams.table1(tp.load(out / "data" / "fig4-linear-full.nc"))
    p_max = {ell: p for ell, _, _, p in rows}
    assert p_max[9.8] == 1.0, "the paper's Table I has p_max = 1 at l = g"
    assert p_max[0.5] < p_max[9.8]
    assert "paper p_max" in report


def test_fig5_fits_and_fig6_critical_amplitude(out):
    report = run_script("fig5a", out)
    run_script("fig5b", out)
    run_script("fig6", out)
    assert "paper A0" in report
    fits = _fig5.boltzmann_fits(tp.load(out / "data" / "fig5a-linear-full.nc"))
    a0_paper = _fig5.PAPER_FIG5A[40][2][0]
    assert fits[40] is not None and abs(fits[40].A0 - a0_paper) < 0.02 * a0_paper, (
        f"N = 40: A0 = {fits[40].A0:.2f}, the paper's {a0_paper}")
    # the collapse of Fig. 5b: N^1/2 A0 nearly the same for N = 10 and 40
    c10, c40 = fits[10].A0 * 10**0.5, fits[40].A0 * 40**0.5
    assert abs(c10 - c40) < 0.1 * c40, f"N^1/2 A0: {c10:.1f} (N = 10) vs {c40:.1f} (N = 40)"
    n, numerical, analytic = critical_amplitude_sweep(tp.load(out / "data" / "fig5a-linear-full.nc"))
    ratio = numerical / analytic
    assert np.all(np.isfinite(ratio)), f"p never reached 1 for some N: {dict(zip(n, ratio, strict=True))}"
    assert abs(ratio[-1] - 1) < abs(ratio[0] - 1), f"numerical/analytic A_c should approach 1 with N: {ratio}"
