"""``taichi-pend reproduce --only beyond`` at the quick size: friction, each member's own
threshold, survival over time; their figures and report sections, and that the default run
leaves them out."""

import matplotlib

matplotlib.use("Agg")

import re  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import taichi_pend as tp  # noqa: E402
from taichi_pend._cli._main import main  # noqa: E402
from taichi_pend._paper import _beyond, _reproduce  # noqa: E402


def test_beyond_runs_and_reports_each_finding_with_its_interval(tmp_path, monkeypatch):
    out = tmp_path / "res"
    calls = {}
    for module, name in ((_beyond._damping, "threshold_intervals"), (_beyond._spectra, "threshold_intervals"),
                         (_beyond._own, "compare_member_thresholds"), (_beyond._survival, "survival_curve")):
        real = getattr(module, name)
        monkeypatch.setattr(module, name, lambda *a, _real=real, _name=name, **k: (
            calls.__setitem__(_name, calls.get(_name, 0) + 1), _real(*a, **k))[1])
    assert main(["reproduce", "--quick", "--only", "beyond", "--out", str(out), "--arch", "cpu"]) == 0
    # each experiment analyses once, for its figure and its report: the bootstrap of damping (to
    # the horizon and without one) and of spectra, the members' comparison, and survival's two
    # curves (S(t), and at tau_max / 2)
    assert calls == {"threshold_intervals": 3, "compare_member_thresholds": 1, "survival_curve": 2}, calls
    for stem in ("beyond-damping-linear", "beyond-own-thresholds-linear", "beyond-survival-linear",
                 "beyond-spectra-linear"):
        assert (out / f"{stem}.png").stat().st_size > 1000, stem
    report = (out / "report.md").read_text()
    for title in ("friction", "own A_c,r", "survival over time", "other frequency spectra"):
        assert title in report, f"no section on {title}"
    # every finding with an interval: "x (low–high)" or a table column of intervals
    assert re.search(r"A0 / A_c goes from \d\.\d+ \(\d\.\d+–\d\.\d+\)", report)
    assert re.search(r"explains -?\d\.\d+ \(-?\d\.\d+–-?\d\.\d+\) of the variance", report)
    assert re.search(r"95 % interval \d\.\d+–\d\.\d+\)", report)
    damping = tp.load(out / "data" / "damping-linear-quick.nc")
    assert list(damping.damping.values) == list(_beyond.DAMPING[True]) and "A_c_member" in damping
    # beside it, the same members without a horizon, at the friction rates above 0
    free = damping.A_star_decay / damping.A_c_member
    assert bool(free.sel(damping=0.0).isnull().all()) and bool(free.sel(damping=[0.5, 1.5]).notnull().any())
    assert re.search(r"damped members' A0 lies at \d\.\d+ to \d\.\d+ A_c", report)
    survival = tp.load(out / "data" / "survival-linear-quick.nc")
    assert "tau" in survival
    spectra = tp.load(out / "data" / "spectra-linear-quick.nc")
    assert list(spectra.frequency_law.values) == [law for law, _ in _beyond.SPECTRA]
    assert re.search(r"A0 / A_c lies in \d\.\d+–\d\.\d+ over the spectra", report)
    # taichi-pend info reads every data file the run wrote (the spectra's has a string coordinate)
    for data in sorted((out / "data").glob("*.nc")):
        assert main(["info", str(data)]) == 0, data.name


def test_the_default_run_leaves_beyond_out():
    assert not set(_reproduce.GROUPS["beyond"]) & set(_reproduce.DEFAULT)
    assert _reproduce._expand(["beyond"]) == ["damping", "own_thresholds", "survival", "spectra"]
    # the survival experiment is the Fig. 5a sweep with its fall steps
    cfg = tp.experiment_config("survival", quick=True)
    fig5 = tp.experiment_config("fig5a", quick=True)
    assert cfg == {**fig5, "keep_tau": True}
    assert np.all(np.isin(_beyond.SURVIVAL_RATIOS, tp.experiment_config("survival")["amplitude_ratio"]))


def test_the_undriven_fall_time_is_the_exact_solutions():
    # gamma = 0: theta0 cosh(omega0 t) = pi/2
    w0, theta0 = 19.6, np.radians(1.0)
    assert _beyond.undriven_fall(w0, 0.0, theta0) == pytest.approx(np.arccosh(np.pi / 2 / theta0) / np.sqrt(w0),
                                                                   rel=1e-9)
    res = tp.simulate(np.full((3, 1), 300.0), np.zeros((3, 1)), 0.0, w0, damping=np.array([0.0, 3.0, 30.0]),
                      n_steps=100_000, return_state=True)
    expected = [_beyond.undriven_fall(w0, g, theta0) for g in (0.0, 3.0, 30.0)]
    np.testing.assert_allclose(res.tau * 1e-4, expected, atol=2e-4)


def test_theory_puts_the_prediction_beside_every_measured_a0(tmp_path):
    # the horizon experiment at the quick size: every cell with a finite-horizon threshold has its
    # measured A0, interval and prediction, the prediction within 0.05 A_c of the measurement, and
    # the cells where the undriven pendulum stands to the horizon are reported as such
    out = tmp_path / "res"
    assert main(["reproduce", "--quick", "--only", "horizon", "--out", str(out), "--arch", "cpu"]) == 0
    assert (out / "theory-horizon-linear.png").stat().st_size > 1000
    report = (out / "report.md").read_text()
    held = re.search(r"inside the measured A0's 95 % interval in (\d+) of (\d+) cells", report)
    assert held and int(held.group(2)) == 6, report[:2000]
    row = r"^\| (\d+) \| (\d+) \| (\d+) \| ([\d.]+) \| (\d\.\d+) \| \d\.\d+–\d\.\d+ \| (\d\.\d+) \| \d\.\d+ \|$"
    rows = re.findall(row, report, flags=re.M)
    assert len(rows) == 6, rows
    for t, angle, n, damping, measured, predicted in rows:
        assert abs(float(measured) - float(predicted)) < 0.05, (t, angle, n, damping, measured, predicted)
    assert report.count("| none: ") == 2 and "no finite-horizon threshold" in report
    # p(A) itself, member by member: the predicted curve near the measured one, where it is open
    assert (out / "theory-p-of-A-linear.png").stat().st_size > 1000
    gap = re.search(r"N = 10: predicted within (\d\.\d+) of measured, inside its 95 % interval at (\d+) %", report)
    assert gap and float(gap.group(1)) <= 0.15, report[-3000:]
    assert not set(_reproduce.GROUPS["theory"]) & (set(_reproduce.DEFAULT) | set(_reproduce.GROUPS["beyond"]))
    data = tp.load(out / "data" / "horizon-linear-quick.nc")
    assert {"A_star_predicted", "A0_predicted"} <= set(data) and list(data.horizon.values) == [5.0, 5.0, 10.0, 10.0]


def test_exponents_put_each_members_exponents_beside_the_averaged_equation(tmp_path):
    # the exponents experiment at the quick size: its two figures, a row per (criterion, T, N) with
    # the move from the run of half the length, and the members' rotation numbers at r = 2 near
    # the averaged sqrt(r^2 - 1) omega0 (l = g: omega0 = 1 rad/s; N = 10 and 40 at 300-600 rad/s)
    out = tmp_path / "res"
    assert main(["reproduce", "--quick", "--only", "exponents", "--out", str(out), "--arch", "cpu"]) == 0
    assert (out / "theory-exponents-linear.png").stat().st_size > 1000
    assert (out / "theory-stability-linear.png").stat().st_size > 1000
    report = (out / "report.md").read_text()
    rows = re.findall(r"^\| (rotation|exponent) \| (\d+) \| (\d+) \| 0 \| (\d\.\d+) \|", report, flags=re.M)
    assert sorted((c, int(t), int(n)) for c, t, n, _ in rows) == sorted(
        (c, t, n) for c in ("rotation", "exponent") for t in (5, 10) for n in (10, 40)), rows
    # the damped search without a tolerance: each member's threshold at its own A_c,r (the
    # averaged equation's, where its slow part stops growing), the median within 5 %
    decay = re.findall(r"^\| decay \| (\d+) \| (\d+) \| 0\.5 \| [\d.]+ \| [\d.–]+ \| (\d\.\d+) \|", report, flags=re.M)
    assert len(decay) == 4 and all(abs(float(own) - 1) < 0.05 for *_, own in decay), decay
    data = tp.load(out / "data" / "exponents-linear-quick.nc")
    at_two = data.rotation.sel(ratio=2.0)
    assert np.all(np.abs(at_two / np.sqrt(3.0) - 1) < 0.1), (
        f"Omega at r = 2: {at_two.values}, averaged {np.sqrt(3):.3f}")
    below = data.lyapunov.sel(ratio=0.5)
    assert np.all(below > 0.5), f"lambda_T at r = 0.5: {below.values} (averaged: 0.866 1/s)"
