"""Results stay what they were when recorded (``tools/recorded_results.py``), on any x86-64 CPU.

Survival times, counts, p and <tau> of the float64 calls are compared bit for bit; final angles
within the cross-CPU tolerance the script derives from the precision and the horizon; float32
survival times may differ only for members whose fall was decided within that tolerance of pi/2.
The bit-for-bit comparison of everything (``compare --exact``) is the refactor check on the
machine of the record, run by hand, not here: another CPU's code generation moves final angles.
"""

from pathlib import Path

import numpy as np
import pytest
from helpers import load_script

RECORD = Path(__file__).resolve().parents[1] / "data" / "recorded_results.npz"


@pytest.fixture(scope="module")
def rr():
    return load_script("recorded_results")


@pytest.fixture(scope="module")
def record():
    with np.load(RECORD) as z:
        return {k: z[k] for k in z.files}


def _check(rr, recorded, full: bool):
    recorded = {k: v for k, v in recorded.items() if full or not rr.in_full_record(k)}
    now = rr.results(full=full)
    problems = rr.compare(recorded, now)
    assert not problems, (f"results changed since they were recorded ({rr.machine()}; record: "
                          f"{recorded.get(rr.MACHINE_KEY)}):\n" + "\n".join(problems))


def test_scans_and_members_agree_with_the_record(rr, record):
    _check(rr, record, full=False)


@pytest.mark.slow
def test_the_full_record_agrees(rr, record):
    # the cases beyond the paper's and the reproduce --quick data of every experiment
    _check(rr, record, full=True)


def test_the_record_holds_every_case_and_where_it_was_made(rr, record):
    cases = {k.split("/")[0] for k in record if k != rr.MACHINE_KEY}
    expected = ({f"scan_{name}" for name in {**rr.SCANS, **rr.FULL_SCANS}} | {"scan_checkpointed", "scan_sharded"}
                | {f"members_{m}_{label}" for m in ("linear", "nonlinear")
                   for label, _, _ in rr.MEMBER_CALLS + rr.FULL_MEMBER_CALLS}
                | {f"search_{m}_{name}" for m in ("linear", "nonlinear") for name in rr.SEARCHES})
    # every kind of result: friction, the frequency laws, an amplitude exponent, searches, and
    # the data of every experiment of reproduce --quick for both models
    from taichi_pend._paper._reproduce import all_experiments

    experiments = {name for name, e in all_experiments().items() if not e.data_from}
    expected |= {f"reproduce_{name}{suffix}" for name in experiments for suffix in ("", "_nonlinear")}
    assert {"scan_damped", "scan_log_uniform", "scan_normal", "scan_comb", "scan_amplitude_exponent",
            "members_linear_damped_member", "search_nonlinear_damped", "reproduce_maps_nonlinear"} <= expected
    assert {"A_star", "bracket_status"} <= {k.split("/")[1] for k in record if k.startswith("search_linear_default/")}
    assert expected <= cases, f"cases missing from the record: {sorted(expected - cases)}"
    machine = str(record[rr.MACHINE_KEY])
    assert "NumPy " in machine and "Taichi " in machine, f"the record does not say where it was made: {machine!r}"
    # every float32 case carries its final angles, which decide whether a moved fall is explained
    for case in cases:
        if rr.case_numerics(case)[0] == "float32" and f"{case}/tau" in record:
            assert f"{case}/theta" in record, f"{case} is float32 but its final angles are not recorded"


def test_the_tolerance_holds_two_addition_orders_of_the_record(rr, record):
    """The lanes and member layouts sum the same terms in other orders (as two CPUs' vector widths
    do): their recorded results must lie within the cross-CPU comparison, with room to spare."""
    for model in ("linear", "nonlinear"):
        for lanes, member in (("lanes", "member"), ("float32", "float32_member")):
            a, b = f"members_{model}_{lanes}", f"members_{model}_{member}"
            precision, n_steps = rr.case_numerics(a)
            rtol = rr.angle_tolerance(precision, n_steps)
            ta, tb = record[f"{a}/tau"], record[f"{b}/tau"]
            assert np.array_equal(ta, tb), f"{a} and {b}: survival times differ"
            tha, thb = record[f"{a}/theta"], record[f"{b}/theta"]
            spread = float(np.max(np.abs(tha - thb) / np.maximum(np.abs(tha), rr.THETA0)))
            assert spread < rtol / 10, (f"{a} against {b}: spread {spread:.2e}, tolerance {rtol:.2e} "
                                        "(the layouts should differ in the last bits, well within it)")


def test_each_case_is_compared_at_its_own_precision_and_horizon(rr):
    assert rr.case_numerics("scan_float32") == ("float32", rr.BASE["n_steps"])
    assert rr.case_numerics("scan_linear_ragged") == ("float64", rr.BASE["n_steps"])
    assert rr.case_numerics("members_nonlinear_float32_member") == ("float32", rr.MEMBER_STEPS)
    assert rr.case_numerics("members_linear_lanes_r7") == ("float64", rr.MEMBER_STEPS)
    # a tenth of float32's tolerance is still far below any change of the numerics
    assert rr.angle_tolerance("float32", 3000) < 0.01 and rr.angle_tolerance("float64", 2500) < 1e-11


def _small_record():
    """A record of one float64 and one float32 member case and a float32 scan cell of 4 runs."""
    half_pi = np.pi / 2
    return {
        "members_linear_lanes/tau": np.array([100, 2500, 2500]),
        "members_linear_lanes/theta": np.array([half_pi + 0.01, 0.2, -0.4]),
        "members_linear_float32/tau": np.array([100, 2500, 2500]),
        "members_linear_float32/theta": np.array([half_pi + 1e-5, 0.2, -0.4]),
        "scan_float32/tau": np.array([[700, 3000, 3000, 3000]]),
        "scan_float32/theta": np.array([[-(half_pi + 1e-4), 0.1, 0.2, 0.3]]),
        "scan_float32/n_survived": np.array([3]),
        "scan_float32/p": np.array([0.75]),
        "scan_float32/mean_tau": np.array([(700 + 9000) / 4 / 3000]),
    }


def _scan_cell(tau, theta, n_steps=3000):
    """A float32 scan case of one cell, its counts from its survival times and angles."""
    tau, theta = np.array([tau]), np.array([theta], dtype=float)
    fell = (tau < n_steps) | (np.abs(theta) > np.pi / 2)
    n_runs = tau.shape[-1]
    return {"scan_float32/tau": tau, "scan_float32/theta": theta,
            "scan_float32/n_survived": np.array([int(np.sum(~fell))]),
            "scan_float32/p": np.array([np.sum(~fell) / n_runs]),
            "scan_float32/mean_tau": np.array([tau.mean() / n_steps])}


def _changed(base, **changes):
    out = {k: v.copy() for k, v in base.items()}
    for key, (index, value) in changes.items():
        out[key.replace("__", "/")][index] = value
    return out


def test_compare_accepts_what_another_cpu_can_change(rr):
    rec = _small_record()
    assert rr.compare(rec, rec) == [] and rr.compare(rec, rec, exact=True) == []
    # angles within the tolerance
    rtol64 = rr.angle_tolerance("float64", rr.MEMBER_STEPS)
    now = _changed(rec, members_linear_lanes__theta=(1, 0.2 + 0.5 * rtol64 * 0.3))
    assert rr.compare(rec, now) == []
    assert rr.compare(rec, now, exact=True) == ["members_linear_lanes/theta: differs (1 elements)"]
    # a float32 member whose fall was decided 1e-5 rad past pi/2 stands one step longer
    now = _changed(rec, members_linear_float32__tau=(0, 101), members_linear_float32__theta=(0, np.pi / 2 + 3e-3))
    assert rr.compare(rec, now) == []
    # a float32 scan member that fell 1e-4 past -pi/2 stands in the other run: the cell's count,
    # p and <tau> move by that member alone
    now = _changed(rec, scan_float32__tau=((0, 0), 3000), scan_float32__theta=((0, 0), -1.2),
                   scan_float32__n_survived=(0, 4), scan_float32__p=(0, 1.0), scan_float32__mean_tau=(0, 1.0))
    assert rr.compare(rec, now) == []
    # the same with 24 runs, 2 -> 3 standing, where 3/24 - 2/24 exceeds 1/24 by an ulp
    taus = [3000, 3000] + [500 + 10 * i for i in range(22)]
    angles = [0.1, 0.2] + [np.pi / 2 + 1e-2] * 22
    angles[2] = np.pi / 2 + 1e-4
    one, other = _scan_cell(taus, angles), _scan_cell([3000] * 3 + taus[3:], [0.1, 0.2, 1.0] + angles[3:])
    assert 3 / 24 - 2 / 24 > 1 / 24, "the case needs the ulp"
    assert rr.compare(one, other) == []
    # a member that falls at the last step on one CPU and stands on the other: tau is n_steps in
    # both; its angle (just past pi/2) says it fell, and explains the count
    at_end = _scan_cell([3000, 3000, 700], [np.pi / 2 + 1e-5, 0.2, 1.6])
    standing = _scan_cell([3000, 3000, 700], [1.5, 0.2, 1.6])
    assert rr.compare(at_end, standing) == [] and rr.compare(standing, at_end) == []
    far_past = _scan_cell([3000, 3000, 700], [np.pi / 2 + 0.1, 0.2, 1.6])
    assert any("scan_float32/tau" in line for line in rr.compare(far_past, standing))


def test_compare_refuses_what_another_cpu_cannot_change(rr):
    rec = _small_record()
    rtol64 = rr.angle_tolerance("float64", rr.MEMBER_STEPS)

    def problems(**changes):
        return rr.compare(rec, _changed(rec, **changes))

    # a float64 survival time: never moves across CPUs
    assert any("members_linear_lanes/tau" in line
               for line in problems(members_linear_lanes__tau=(0, 101), members_linear_lanes__theta=(0, 1.6)))
    # a final angle beyond the tolerance (relative to max(|theta|, theta0))
    assert any("members_linear_lanes/theta" in line
               for line in problems(members_linear_lanes__theta=(1, 0.2 + 2 * rtol64 * 0.3)))
    # a float32 fall that was decided far from pi/2 (0.01 rad past it) cannot move
    rec32 = _changed(rec, members_linear_float32__theta=(0, np.pi / 2 + 0.01))
    assert any("members_linear_float32/tau" in line
               for line in rr.compare(rec32, _changed(rec32, members_linear_float32__tau=(0, 99))))
    # a float32 count that moves without a member to explain it
    assert any("scan_float32/n_survived" in line for line in problems(scan_float32__n_survived=(0, 4)))
    assert any("scan_float32/mean_tau" in line for line in problems(scan_float32__mean_tau=(0, 0.9)))
    # a missing array or another shape
    smaller = {k: v for k, v in rec.items() if k != "scan_float32/p"}
    assert rr.compare(rec, smaller) == ["scan_float32/p: recorded but not computed now"]
    now = dict(rec, **{"members_linear_lanes/tau": np.array([100, 2500])})
    assert any("shapes" in line for line in rr.compare(rec, now))


def test_compare_holds_a_search_to_its_counts_and_its_statistics_to_1e_9(rr):
    # a search's and an experiment's other variables: integers exact, floats to STATISTIC_RTOL
    rec = {"search_linear_default/status": np.array([0, 1, 2]),
           "search_linear_default/A_star": np.array([100.0, np.nan, 250.0])}
    assert rr.compare(rec, {k: v.copy() for k, v in rec.items()}) == []
    near = {**rec, "search_linear_default/A_star": np.array([100.0 * (1 + 1e-12), np.nan, 250.0])}
    assert rr.compare(rec, near) == []
    assert rr.compare(rec, near, exact=True) == ["search_linear_default/A_star: differs (1 elements)"]
    far = {**rec, "search_linear_default/A_star": np.array([100.0 * (1 + 1e-6), np.nan, 250.0])}
    assert rr.compare(rec, far) == ["search_linear_default/A_star: differs (1 elements)"]
    status = {**rec, "search_linear_default/status": np.array([0, 1, 1])}
    assert rr.compare(rec, status) == ["search_linear_default/status: differs (1 elements)"]


def test_explained_fall_needs_the_first_fall_near_the_threshold(rr):
    half_pi = np.pi / 2
    tau_a, tau_b = np.array([10, 10, 10, 3000]), np.array([11, 9, 11, 3000])
    theta_a = np.array([half_pi + 1e-6, 1.0, half_pi + 0.1, 0.2])
    theta_b = np.array([1.5, half_pi + 1e-6, 1.6, 0.2])
    got = rr.explained_fall(tau_a, theta_a, tau_b, theta_b, rtol=1e-5, n_steps=3000)
    assert got.tolist() == [True, True, False, True]
