"""Bad input gets one clear error naming the parameter or file, before any kernel runs.

The first part takes the cases one by one (each failed before its check existed); the second is
a property-based sweep over every public name of ``taichi_pend`` and every subcommand of the
command line: each call with an odd value (NaN, inf, 0, negative, huge, wrong types, numpy
scalars, wrong shapes; files missing, empty, of another kind, truncated) either succeeds with a
valid result, or raises ValueError / TypeError / FileNotFoundError whose message names what was
wrong; none reaches a kernel when it raises.  The command line exits 2 with one line, no
traceback and no file written.
"""

import contextlib
import io
import math
import os

import matplotlib
import numpy as np
import pytest
import xarray as xr
from helpers import averaged_fall_time, forbid_kernels
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import taichi_pend as tp
from taichi_pend._cli._main import build_parser, main

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

REACHED = "REACHED A KERNEL"  # forbid_kernels' message: the input passed every check
SMALL = dict(omega_min=[100.0, 200.0], omega_max=500.0, n_sines=3, n_runs=4, n_steps=200, seed=1)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """A small scan, amplitude sweep and thresholds run (computed on the CPU), and files: a
    saved scan, a text file, an empty file, a truncated NetCDF, a NetCDF of another kind."""
    d = tmp_path_factory.mktemp("inputs")
    scan = tp.scan(**SMALL, keep_tau=True)
    sweep = tp.scan(omega_min=300.0, omega_max=600.0, n_sines=[10, 40], length=0.05, n_runs=6, n_steps=300,
                    seed=2, theta0=0.3, amplitude_ratio=[0.5, 1.0, 1.5])
    th = tp.thresholds(omega_min=300.0, omega_max=600.0, n_sines=10, length=0.05, n_runs=6, n_steps=300,
                       seed=2, theta0=0.3, bracket=(0.2, 2.2), rtol=1e-2)
    tp.save(scan, d / "scan.nc")
    data = (d / "scan.nc").read_bytes()
    (d / "truncated.nc").write_bytes(data[: len(data) // 2])
    (d / "notes.txt").write_text("not a result\n")
    (d / "empty.nc").write_bytes(b"")
    xr.Dataset({"a": ("x", [1, 2])}).to_netcdf(d / "other.nc")
    # two shards of different runs (another seed): not parts of one scan
    tp.save(tp.scan(**SMALL, shard=(0, 2)), d / "shard0.nc")
    tp.save(tp.scan(**{**SMALL, "seed": 2}, shard=(1, 2)), d / "shard1-other.nc")
    th_kw = dict(omega_min=[300.0, 400.0], omega_max=600.0, n_sines=10, length=0.05, n_runs=4, n_steps=300, seed=2,
                 theta0=0.3, bracket=(0.2, 2.2), rtol=1e-2)
    # results of every kind a function that reads one may be handed: each kind, a shard of a
    # scan and of a search, empty selections, survival curves, a saved and loaded copy
    kinds = {"scan": scan, "sweep": sweep, "thresholds": th, "scan shard": tp.scan(**SMALL, keep_tau=True, shard=(0, 2)),
             "thresholds shard": tp.thresholds(**th_kw, shard=(1, 2)), "no runs": scan.isel(run=[]),
             "no cells": scan.isel(omega_min=[]), "thresholds, no runs": th.isel(run=[]),
             "survival curves": tp.survival_curve(scan, times=[0.0, 0.01]), "loaded": tp.load(d / "scan.nc")}
    return dict(scan=scan, sweep=sweep, th=th, dir=d, kinds=kinds)


# --- the cases, one by one --------------------------------------------------------------------

@pytest.mark.parametrize("name, match", [
    ("notes.txt", r"'.*notes.txt' cannot be read as a taichi-pend result \(not NetCDF\)"),
    ("empty.nc", r"cannot be read as a taichi-pend result"),
    ("truncated.nc", r"'.*truncated.nc' cannot be read as a taichi-pend result \(truncated or damaged"),
    ("other.nc", r"is NetCDF but not a taichi-pend result \(no config_fingerprint"),
])
def test_load_names_the_file_that_is_not_a_result(results, name, match):
    with pytest.raises(ValueError, match=match):
        tp.load(results["dir"] / name)


def test_save_refuses_paths_it_cannot_write(results, tmp_path):
    with pytest.raises(FileNotFoundError, match=r"the folder .*nowhere.* does not exist; create it first"):
        tp.save(results["scan"], tmp_path / "nowhere" / "x.nc")
    with pytest.raises(ValueError, match=r"is a folder; give a file name in it"):
        tp.save(results["scan"], tmp_path)
    with pytest.raises(TypeError, match=r"ds must be an xarray.Dataset"):
        tp.save(3, tmp_path / "x.nc")
    assert list(tmp_path.iterdir()) == [], "a refused save left a file behind"


@pytest.mark.parametrize("keep, lacks", [(["A0", "A_c"], "'A_star', 'bracket_status'"),
                                         (["A_star", "bracket_status"], "'A_c'")])
def test_variable_subsets_of_a_thresholds_result_are_refused_by_name(results, keep, lacks):
    subset = results["th"][keep]
    for call in (lambda: tp.p_of_amplitude(subset, [100.0]),
                 lambda: tp.boltzmann_intervals(subset, amplitude_ratio=[0.5, 1.0])):
        with pytest.raises(ValueError, match=rf"it lacks {lacks}.*must keep 'A_star', 'bracket_status', 'A_c'"):
            call()


@pytest.mark.parametrize("n_runs", [0, -5, [10, 10]])
def test_fit_boltzmann_refuses_runs_that_are_no_runs(n_runs):
    A = np.linspace(50.0, 250.0, 21)
    p = 1.0 / (1.0 + np.exp(-(A - 150.0) / 10.0))
    with pytest.raises(ValueError, match=r"n_runs=.* must be the runs behind p"):
        tp.fit_boltzmann(A, p, n_runs=n_runs)


@pytest.mark.parametrize("cls, typo, field", [(tp.Numerics, "n_step", "n_steps"), (tp.Grid, "omega_mn", "omega_min"),
                                              (tp.RunOptions, "keep_taus", "keep_tau"), (tp.Search, "rtl", "rtol")])
def test_the_dataclasses_name_the_field_of_a_typo(cls, typo, field):
    with pytest.raises(TypeError, match=rf"{cls.__name__}\(\) got an unexpected keyword argument '{typo}'; "
                                        rf"did you mean '{field}'\?"):
        cls(**{typo: 1})


def test_numpy_scalars_are_numbers():
    numerics = tp.Numerics(theta0=np.float32(0.01), dtheta0=np.float64(0.5), dt=np.float64(1e-4),
                           n_steps=np.int64(100))
    assert isinstance(numerics.theta0, float) and numerics.n_steps == 100


@pytest.mark.parametrize("given", [tp.Grid(omega_min=1.0, omega_max=2.0, n_sines=1), {"dt": 1e-4}, "float32"])
def test_numerics_of_another_type_is_refused_by_name(given):
    with pytest.raises(TypeError, match=r"scan\(\): numerics=.* must be a taichi_pend.Numerics"):
        tp.scan(omega_min=100.0, omega_max=500.0, n_sines=3, numerics=given)


def test_confidence_must_be_a_number(results):
    for call in (lambda: tp.threshold_intervals(results["th"], confidence="0.9"),
                 lambda: tp.p_of_amplitude(results["th"], [100.0], confidence="0.9"),
                 lambda: tp.wilson_interval(3, 10, "0.9")):
        with pytest.raises(ValueError, match=r"confidence='0.9' must be a number in \(0, 1\)"):
            call()


def test_complex_frequencies_and_nan_bounds_are_refused():
    with forbid_kernels_ctx(), pytest.raises(ValueError, match=r"omega has complex values"):
        tp.simulate(np.array([[300 + 1j, 400]]), np.zeros((1, 2)), 100.0, 1.0, n_steps=10)
    with pytest.raises(ValueError, match=r"omega_min contains NaN"):
        tp.critical_amplitude(omega_min=float("nan"), omega_max=600.0, n_sines=10)


def test_a_toml_table_is_named_with_its_line(tmp_path):
    from taichi_pend._scan._scanfile import load_scan_file

    path = tmp_path / "scan.toml"
    path.write_text("seed = 1\n\n[grid]\nomega_min = 100\nomega_max = 400\nn_sines = 10\n")
    with pytest.raises(ValueError, match=r"scan.toml, line 3: \[grid\] is a table; a scan file has no tables"):
        load_scan_file(path)


def test_shards_of_another_configuration_are_refused_by_name(results):
    d = results["dir"]
    with pytest.raises(ValueError, match=r"shard1-other.nc.*config|config.*shard1-other.nc") as info:
        tp.merge_shards([d / "shard0.nc", d / "shard1-other.nc"])
    assert "\n" not in str(info.value)


# --- the command line: the cases, then every subcommand ---------------------------------------

def run_cli(argv, cwd):
    """(exit status, stderr) of ``taichi-pend argv`` run in this process in ``cwd``."""
    err = io.StringIO()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                status = main([str(a) for a in argv])
            except SystemExit as exc:
                status = exc.code
    finally:
        os.chdir(old)
    return status, err.getvalue()


#: A scan file and a thresholds file, small and valid
SCAN_TOML = "omega_min = [100, 200]\nomega_max = 500\nn_sines = 3\nn_runs = 4\nn_steps = 200\nseed = 1\n"
THRESHOLDS_TOML = SCAN_TOML + "bracket = [0.2, 2.2]\n"
#: Bad invocations of every subcommand (``{d}``: the folder of the inputs)
BAD = {
    "diagram": [["--n-runs", 0], ["--step", 0], ["--n-sines", -3], ["--length", "nan"], ["--out", "/proc/d.png"],
                ["--data", "nowhere/d.nc"], ["--n-steps", "many"], ["--arch", "metal"], ["--threads", 0]],
    "reproduce": [["--only", "fig9"], ["--out", "/proc/r"], ["--model", "cubic"], ["--out", "{d}/scan.nc"]],
    "scan": [["{d}/missing.toml", "--out", "x.nc"], ["{d}/notes.txt", "--out", "x.nc"],
             ["scan.toml", "--out", "/proc/x.nc"], ["scan.toml", "--out", "."],
             ["scan.toml", "--out", "x.nc", "--workers", -1], ["scan.toml", "--out", "x.nc", "--shard", "3/2"],
             ["scan.toml", "--out", "x.nc", "--max-memory", "lots"],
             ["scan.toml", "--out", "x.nc", "--checkpoint", "/proc/ck"], ["scan.toml"],
             ["scan.toml", "--out", "x.nc", "--bogus"], ["th.toml", "--out", "x.nc"]],
    "thresholds": [["th.toml", "--out", "/proc/t.nc"], ["th.toml", "--out", "."], ["amp.toml", "--out", "t.nc"],
                   ["th.toml", "--out", "t.nc", "--workers", -2]],
    "info": [["{d}/notes.txt"], ["{d}/truncated.nc"], ["{d}/empty.nc"], ["{d}/other.nc"], ["{d}/missing.nc"], ["{d}"]],
    "plot": [["{d}/truncated.nc"], ["{d}/scan.nc", "--out", "/proc/p.png"], ["{d}/scan.nc", "--var", "nothing"],
             ["{d}/scan.nc", "--sel", "omega_min"], ["{d}/notes.txt"]],
    "merge": [["{d}/truncated.nc", "{d}/scan.nc", "--out", "m.nc"], ["{d}/scan.nc", "--out", "m.nc"],
              ["{d}/scan.nc", "--out", "/proc/m.nc"], ["{d}/missing.nc", "--out", "m.nc"],
              ["{d}/shard0.nc", "{d}/shard1-other.nc", "--out", "m.nc"]],
    "slurm-template": [["{d}/notes.txt"], ["scan.toml", "--shards", 0], ["scan.toml", "--cpus", -1],
                       ["th.toml"], ["scan.toml", "--arch", "metal"]],
}


def test_every_subcommand_has_bad_invocations():
    parser = build_parser()
    commands = set(parser._subparsers._group_actions[0].choices)
    assert commands == set(BAD), f"subcommands without bad-input cases: {sorted(commands - set(BAD))}"


@pytest.mark.parametrize("command, args", [(c, a) for c, cases in BAD.items() for a in cases],
                         ids=[f"{c}:{' '.join(map(str, a))}" for c, cases in BAD.items() for a in cases])
def test_a_bad_invocation_exits_2_with_one_line_and_writes_nothing(results, tmp_path, monkeypatch, command, args):
    (tmp_path / "scan.toml").write_text(SCAN_TOML)
    (tmp_path / "th.toml").write_text(THRESHOLDS_TOML)
    (tmp_path / "amp.toml").write_text(SCAN_TOML + "amplitude = 100\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    forbid_kernels(monkeypatch, REACHED)
    argv = [command, *(str(a).format(d=results["dir"]) for a in args)]
    status, err = run_cli(argv, tmp_path)
    lines = err.strip().splitlines()
    assert status == 2, f"taichi-pend {' '.join(argv)}: exit {status}\n{err}"
    assert len(lines) == 1 and lines[0].startswith("taichi-pend: error: "), f"not one line:\n{err}"
    assert "Traceback" not in err and REACHED not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before, "a refused command left files behind"


def test_verbose_shows_the_traceback(results, tmp_path):
    (tmp_path / "scan.toml").write_text(SCAN_TOML)
    with pytest.raises(ValueError, match="nothing can be written"):
        main(["scan", str(tmp_path / "scan.toml"), "--out", "/proc/x.nc", "--verbose"])


# --- the property: every public name -----------------------------------------------------------

#: Values no parameter should take silently
ODD = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 0, 0.0, -1, -2.5, 1e300, 10**40, None, "", "x", "1e3", [],
                     [1.0, math.nan], {}, {"a": 1}, True, False, 1 + 2j, np.float32(0.5), np.int64(7),
                     np.float64(-3.0), np.array([1.0, 2.0]), np.zeros((2, 2)), np.array([], dtype=float), b"x"]),
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.integers(min_value=-10**9, max_value=10**9),
    st.text(max_size=4),
)


@contextlib.contextmanager
def forbid_kernels_ctx():
    mp = pytest.MonkeyPatch()
    try:
        forbid_kernels(mp, REACHED)
        yield
    finally:
        mp.undo()


def _finite(value) -> bool:
    if isinstance(value, (int, float, np.number, np.ndarray)):
        return bool(np.all(np.isfinite(np.asarray(value, dtype=float))))
    if isinstance(value, tuple):
        return all(_finite(v) for v in value)
    return True


def probes(results):
    """name -> [(parameter, call(value), result check or None)] for every public name."""
    scan, sweep, th, d = results["scan"], results["sweep"], results["th"], results["dir"]
    A = np.linspace(50.0, 250.0, 21)
    p = 1.0 / (1.0 + np.exp(-(A - 150.0) / 10.0))
    out = {}
    grid_base = dict(SMALL)

    def field_probes(function, base, fields):
        return [(f, (lambda v, f=f: function(**{**base, f: v})), None) for f in fields]

    grid_fields = ["omega_min", "omega_max", "n_sines", "length", "damping", "amplitude", "amplitude_ratio",
                   "epsilon", "frequency_law", "amplitude_exponent", "problem", "g", "n_runs", "seed"]
    numerics_fields = ["dt", "n_steps", "theta0", "dtheta0", "model", "method", "precision", "resync_every",
                       "excitation_tol"]
    options = ["keep_tau", "max_memory", "allow_chunking", "chunk_members", "progress", "shard"]
    out["scan"] = field_probes(tp.scan, grid_base, grid_fields + numerics_fields + options) + [
        ("numerics", lambda v: tp.scan(**grid_base, numerics=v), None),
        ("grid", lambda v: tp.scan(v), None)]
    th_base = dict(omega_min=300.0, omega_max=600.0, n_sines=10, n_runs=4, n_steps=200, seed=1)
    out["thresholds"] = field_probes(tp.thresholds, th_base, ["bracket", "rtol", "coarse", "criterion", "n_runs",
                                                              "length"])
    out["predict_thresholds"] = field_probes(tp.predict_thresholds, {**th_base, "model": "nonlinear"},
                                             ["bracket", "rtol", "coarse", "n_runs", "length", "damping", "theta0",
                                              "dtheta0", "model", "n_steps", "seed"]) + [
        ("grid", lambda v: tp.predict_thresholds(v), None),
        ("grid", lambda v: tp.predict_thresholds(th.assign_attrs(seed_entropy=v)), None)]
    members = dict(omega=np.full((2, 3), 300.0), phi=np.zeros((2, 3)), amplitude=100.0, omega0_sq=1.0)
    out["simulate"] = [(k, (lambda v, k=k: tp.simulate(**{**members, k: v}, n_steps=50)), None)
                       for k in ("omega", "phi", "amplitude", "omega0_sq", "n_sines")] + field_probes(
        lambda **kw: tp.simulate(*members.values(), **kw), {"n_steps": 50}, numerics_fields)
    out["lyapunov"] = [(k, (lambda v, k=k: tp.lyapunov(**{**members, k: v}, n_steps=50)), None)
                       for k in ("omega", "phi", "amplitude", "omega0_sq", "n_sines", "damping")] + field_probes(
        lambda **kw: tp.lyapunov(*members.values(), **kw), {"n_steps": 50}, numerics_fields)
    out["Exponents"] = []  # a record the package makes, not input
    out["Numerics"] = field_probes(tp.Numerics, {}, numerics_fields)
    out["Grid"] = field_probes(tp.Grid, dict(omega_min=100.0, omega_max=500.0, n_sines=3), grid_fields)
    out["RunOptions"] = field_probes(tp.RunOptions, {}, options + ["checkpoint", "executor"])
    out["Search"] = field_probes(tp.Search, {}, ["bracket", "rtol", "coarse", "criterion"])
    a_c = dict(omega_min=300.0, omega_max=600.0, n_sines=10, length=9.8, g=9.8, problem="pendulum",
               frequency_law="log-uniform", amplitude_exponent=0.5)
    out["critical_amplitude"] = field_probes(tp.critical_amplitude, a_c, list(a_c))
    hf = dict(omega0_sq=1.0, horizon=10.0, theta0=0.02, damping=0.0, model="linear")
    out["horizon_factor"] = field_probes(tp.horizon_factor, hf, list(hf))
    wil = dict(n_success=3, n_trials=10, confidence=0.95)
    out["wilson_interval"] = field_probes(tp.wilson_interval, wil, list(wil))
    bz = dict(A=150.0, p_min=0.0, p_max=1.0, A0=150.0, delta=10.0)
    out["boltzmann"] = field_probes(tp.boltzmann, bz, list(bz))
    out["fit_boltzmann"] = field_probes(tp.fit_boltzmann, dict(A=A, p=p, n_runs=100), ["A", "p", "n_runs"])
    out["p_of_amplitude"] = field_probes(tp.p_of_amplitude, dict(ds=th, A=[100.0], confidence=0.9),
                                         ["ds", "A", "confidence"])
    out["threshold_intervals"] = field_probes(tp.threshold_intervals, dict(ds=th, n_boot=20, confidence=0.9, seed=0),
                                              ["ds", "n_boot", "confidence", "seed"])
    out["boltzmann_intervals"] = field_probes(
        tp.boltzmann_intervals, dict(ds=th, amplitude_ratio=np.linspace(0.2, 2.2, 8), n_boot=10, seed=0),
        ["ds", "amplitude_ratio", "n_boot", "seed"])
    out["numerical_critical_amplitude"] = field_probes(tp.numerical_critical_amplitude,
                                                       dict(ds=sweep, dim="amplitude_ratio"), ["ds", "dim", "var"])
    out["verified_fraction"] = field_probes(tp.verified_fraction, dict(ds=th), ["ds"])
    out["experiment_config"] = field_probes(tp.experiment_config, dict(name="fig1"), ["name", "quick", "model"])
    out["init"] = field_probes(tp.init, dict(arch="cpu"), ["arch", "threads"])
    out["load"] = [("path", tp.load, None)]
    out["save"] = field_probes(tp.save, dict(ds=scan, path=str(d / "saved.nc")), ["ds", "path"])
    out["merge_shards"] = [("parts", tp.merge_shards, None)]
    for name in ("plot_diagram", "plot_vs_ratio"):
        out[name] = field_probes(getattr(tp, name), dict(ds=scan) if name != "plot_diagram" else dict(data=scan),
                                 ["ds" if name != "plot_diagram" else "data", "var"])
    out["plot_diagrams"] = field_probes(lambda **kw: tp.plot_diagrams(axes=plt.subplots(1, 2)[1], **kw),
                                        dict(ds=scan, dim="omega_min"), ["ds", "dim", "var"])
    out["plot_threshold_map"] = field_probes(tp.plot_threshold_map, dict(ds=th), ["ds", "var"])
    for name in ("plot_p_vs_amplitude", "plot_collapse", "plot_critical_amplitude"):
        out[name] = field_probes(getattr(tp, name), dict(ds=sweep), ["ds"])
    out["member_critical_amplitude"] = field_probes(
        tp.member_critical_amplitude, dict(omega=np.full((2, 3), 300.0), n_sines=[3, 2], length=9.8, g=9.8,
                                           problem="pendulum", weights=np.ones((2, 3))),
        ["omega", "n_sines", "length", "g", "problem", "weights"])
    out["survival_curve"] = field_probes(tp.survival_curve, dict(ds=scan, times=[0.0, 0.01], confidence=0.9),
                                         ["ds", "times", "confidence"])
    out["plot_survival"] = field_probes(tp.plot_survival, dict(curves=scan.isel(omega_min=0)),
                                        ["curves", "dim", "band"])
    out["compare_member_thresholds"] = field_probes(tp.compare_member_thresholds,
                                                    dict(ds=th, n_boot=20, confidence=0.9, seed=0),
                                                    ["ds", "n_boot", "confidence", "seed"])
    out["plot_member_thresholds"] = field_probes(tp.plot_member_thresholds, dict(ds=th), ["ds", "dim"])
    out["runtime_info"] = []  # takes no input
    out["BoltzmannFit"] = out["MemberResult"] = []  # records the package makes, not input
    out["__version__"] = []
    return out


#: What a probe's message may name instead of the parameter
_A_FILE = ("no scan result at", "taichi-pend result", "is a folder")  # a message that names the file
ALIASES = {"ds": ("the dataset",), "data": ("ds", "the dataset"), "curves": ("ds",), "grid": ("omega_min", "Grid"),
           "parts": ("merge", "shard", "part", *_A_FILE), "path": _A_FILE, "A": ("A ", "A=")}


def test_every_public_name_is_probed(results):
    table = probes(results)
    assert set(table) == set(tp.__all__), f"public names without probes: {sorted(set(tp.__all__) - set(table))}"


def _check_call(name, param, call, value):
    try:
        with forbid_kernels_ctx():
            result = call(value)
    except AssertionError as exc:
        assert REACHED in str(exc), f"{name}({param}={value!r}): {exc}"
        return  # passed every check: a valid input
    except (ValueError, TypeError, FileNotFoundError) as exc:
        message = str(exc)
        named = [param, *ALIASES.get(param, ())]
        assert any(n in message for n in named), (f"{name}({param}={value!r}) raised {type(exc).__name__} not "
                                                  f"naming {param}: {message}")
        assert "\n" not in message.strip(), f"{name}({param}={value!r}): a message of several lines: {message}"
        return
    except Exception as exc:  # noqa: BLE001 (any other type is the failure under test)
        pytest.fail(f"{name}({param}={value!r}) raised {type(exc).__name__}: {exc}")
    finally:
        plt.close("all")
    if name == "horizon_factor" and np.any(np.isnan(result)):
        kw = {"omega0_sq": 1.0, "horizon": 10.0, "theta0": 0.02, "damping": 0.0, "model": "linear", param: value}
        w, t, d = (float(np.max(kw[k])) for k in ("omega0_sq", "horizon", "damping"))
        if math.sqrt(w) * t <= 1e4 and d <= 1e3 * math.sqrt(w):  # where integrating is cheap, check it
            undriven = averaged_fall_time(0.0, w, float(np.min(kw["theta0"])), d, kw["model"], t)
            assert undriven == math.inf, f"horizon_factor({param}={value!r}) is NaN; undriven it falls at {undriven}"
        return  # NaN: the documented answer where even the undriven pendulum stands to the horizon
    if name == "verified_fraction" and not bool((value.bracket_status == 0).any()):
        assert math.isnan(result), f"verified_fraction of a search with no member inside: {result!r}, not NaN"
        return  # NaN: the documented answer where no member lies inside the bracket
    assert _finite(result), f"{name}({param}={value!r}) returned a non-finite {result!r}"


def _cases():
    import taichi_pend

    return [n for n in taichi_pend.__all__
            if n not in ("runtime_info", "BoltzmannFit", "Exponents", "MemberResult", "__version__")]


@pytest.mark.parametrize("name", _cases())
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                   HealthCheck.too_slow])
@given(data=st.data())
def test_odd_values_are_refused_by_name_or_accepted(results, name, data):
    table = probes(results)
    param, call, _ = data.draw(st.sampled_from(table[name]), label="parameter")
    if name in ("load", "merge_shards"):
        value = data.draw(st.one_of(ODD, st.sampled_from([str(results["dir"] / f) for f in (
            "notes.txt", "empty.nc", "truncated.nc", "other.nc", "missing.nc")] + [str(results["dir"])])),
            label="value")
        if name == "merge_shards" and data.draw(st.booleans(), label="shards of two runs"):
            value = [str(results["dir"] / "shard0.nc"), str(results["dir"] / "shard1-other.nc")]
        if name == "merge_shards" and isinstance(value, str):
            value = data.draw(st.sampled_from([[value], value]), label="as")
    elif param in ("ds", "data", "curves") and data.draw(st.booleans(), label="a result of some kind"):
        kind = data.draw(st.sampled_from(sorted(results["kinds"])), label="kind")
        value = results["kinds"][kind]
    else:
        value = data.draw(ODD, label="value")
    cwd = os.getcwd()
    written = results["dir"] / "written"  # where a path drawn as text ("x", "1e3") that is saved lands
    written.mkdir(exist_ok=True)
    os.chdir(written)
    try:
        _check_call(name, param, call, value)
    finally:
        os.chdir(cwd)


@pytest.mark.parametrize("rtol", [5e-324, 1e-300, 1e-13])
def test_a_search_refuses_an_rtol_below_what_bisection_can_reach(rtol):
    # found by the property below: 5e-324 overflowed the launch count, and a bisection to below
    # float64's rounding would never end
    with pytest.raises(ValueError, match=r"rtol=.* must lie in \[1e-12, 0.1\)"):
        with forbid_kernels_ctx():
            tp.thresholds(omega_min=300.0, omega_max=600.0, n_sines=10, n_runs=4, n_steps=200, rtol=rtol)
