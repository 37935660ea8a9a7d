"""Critical amplitudes member by member: thresholds against direct scans over A."""

import numpy as np
import pytest
from helpers import band, forbid_kernels

import taichi_pend as tp

# l = 1 m: unforced, the pendulum falls after ~1.7 s, within the 3 s horizon
FAST = dict(omega_min=300, omega_max=600, n_sines=10, length=1.0, n_runs=40, seed=5, n_steps=30_000)


def _compare(kw, ratios, rtol=1e-3, bracket=(0.2, 2.2)):
    """Thresholds and a scan with keep_tau over ``ratios`` on the same members (one cell): the
    fraction of (member, A) pairs outside the tolerance band where (A >= A*) equals 'survived',
    and p(A) from the thresholds at the scan's amplitudes."""
    th = tp.thresholds(**kw, bracket=bracket, rtol=rtol)
    sc = tp.scan(**kw, amplitude_ratio=list(ratios), keep_tau=True)
    n_steps = kw.get("n_steps", 100_000)
    survived = (sc.tau == n_steps).values  # (..., ratio, run); a fall at the last step aside
    A = sc.A.values[..., None]  # (..., ratio, 1)
    a_star = th.A_star.values[..., None, :]  # (..., 1, run)
    status = th.bracket_status.values[..., None, :]
    predicted = (status == -1) | ((status == 0) & (A >= a_star))
    near = (status == 0) & (np.abs(A - a_star) <= 2 * rtol * a_star)
    agree = np.mean((predicted == survived)[~near])
    p_th = tp.p_of_amplitude(th, sc.A.values)
    return th, sc, agree, p_th


def test_thresholds_agree_with_a_direct_scan_member_by_member():
    ratios = np.round(np.arange(0.4, 1.61, 0.1), 4)
    th, sc, agree, p_th = _compare(FAST, ratios)
    assert 0.2 < float(sc.p.mean()) < 0.8, "uninformative case"
    assert agree >= 0.99, f"only {agree:.4f} of (member, A) pairs agree with one threshold per member"
    for k, r in enumerate(ratios):
        p_scan = float(sc.p.isel(amplitude_ratio=k))
        p_thr = float(p_th.p.isel(amplitude=k))
        tol = band(p_scan, p_thr, FAST["n_runs"], FAST["n_runs"], k=3.0)
        assert abs(p_scan - p_thr) <= tol, f"A = {r} A_c: p {p_scan:.3f} from the scan, {p_thr:.3f} from thresholds"
    assert tp.verified_fraction(th) >= 0.95, tp.verified_fraction(th)
    # the members are the scan's: the median threshold lies where the scan's p crosses 1/2
    a0 = float(th.A0)
    crossing = np.interp(0.5, np.maximum.accumulate(sc.p.values), sc.A.values)
    step = float(sc.A.values[1] - sc.A.values[0])
    assert abs(a0 - crossing) <= 2 * step, f"A0 = {a0:.2f}, the scan's p crosses 1/2 at {crossing:.2f}"


def test_statistics_of_a_cell_come_from_its_members():
    th = tp.thresholds(**{**FAST, "n_runs": 20, "n_sines": [5, 10]})
    for n in (5, 10):
        cell = th.sel(n_sines=n)
        inside = cell.bracket_status.values == 0
        assert inside.all(), "every member's threshold should lie in the default bracket here"
        a = np.sort(cell.A_star.values)
        assert float(cell.A_numerical) == a[-1]
        assert float(cell.A0) == a[(a.size - 1) // 2]  # the lower median (inverted CDF)
        p = tp.p_of_amplitude(cell, [a[4], a[4] * 0.999999]).p.values
        np.testing.assert_allclose(p, [5 / 20, 4 / 20])


def test_members_outside_the_bracket_are_marked_not_guessed():
    th = tp.thresholds(**{**FAST, "n_runs": 16}, bracket=(0.9, 1.0), coarse=2)
    status = th.bracket_status.values
    assert (status == 1).any() and (status == -1).any(), f"expected members on both sides: {status}"
    assert np.all(np.isnan(th.A_star.values[status != 0])) and np.all(np.isfinite(th.A_star.values[status == 0]))
    assert np.isnan(float(th.A_numerical)), "p never reaches 1 inside the bracket"
    p = tp.p_of_amplitude(th, [0.5 * float(th.A_c), 0.95 * float(th.A_c)]).p.values
    assert np.isnan(p[0]) and np.isfinite(p[1])


@pytest.mark.parametrize("bad, message", [
    (dict(bracket=(1.0, 0.5)), "bracket"), (dict(bracket=(-1.0, 2.0)), "bracket"), (dict(rtol=0.0), "rtol"),
    (dict(rtol=0.5), "rtol"), (dict(coarse=1), "coarse"), (dict(amplitude=100.0), "searches the amplitude"),
    (dict(amplitude_ratio=[1.0, 2.0]), "searches the amplitude"), (dict(seed=None, shard="0/2"), "integer seed"),
    (dict(dt=1e-3), "too coarse"),
])
def test_thresholds_validate_before_any_kernel(monkeypatch, bad, message):
    forbid_kernels(monkeypatch)
    with pytest.raises(ValueError, match=message):
        tp.thresholds(**{**FAST, **bad})


@pytest.mark.slow
@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_thresholds_against_the_fig5a_sweep(model):
    # the paper's Fig. 5a setting at full horizon: omega in [300, 600], l = g, N = 10 and 40,
    # A = 0.3 ... 2.0 A_c in steps of 0.01 A_c, 200 runs
    kw = dict(omega_min=300, omega_max=600, length=9.8, n_runs=200, seed=11, model=model)
    ratios = np.round(np.arange(0.3, 2.0001, 0.01), 4)
    for n in (10, 40):
        th, sc, agree, p_th = _compare({**kw, "n_sines": n}, ratios, bracket=(0.2, 2.2))
        assert agree >= 0.99, f"N = {n}, {model}: only {agree:.4f} of (member, A) pairs agree"
        p_scan, p_thr = sc.p.values, p_th.p.values
        tol = band(p_scan, p_thr, 200, 200, k=3.0)
        worst = int(np.argmax(np.abs(p_scan - p_thr) - tol))
        assert np.all(np.abs(p_scan - p_thr) <= tol), (
            f"N = {n}, {model}: at A = {ratios[worst]} A_c p = {p_scan[worst]:.3f} (scan) vs {p_thr[worst]:.3f}")


def test_a_search_says_when_its_launches_compile(monkeypatch, capsys):
    # the engine's notice of a kernel it builds reaches the search's progress (which counts
    # launches, not member-steps); a build is forced, whatever this process compiled before
    from taichi_pend._engine import _kernels
    from taichi_pend._engine._lanes import _run as lanes_run

    built = lanes_run.get_lanes_kernel

    def building(spec, workspace):
        _kernels.built("a kernel (as if new)")
        return built(spec, workspace)

    monkeypatch.setattr(lanes_run, "get_lanes_kernel", building)
    th = tp.thresholds(**{**FAST, "n_runs": 4, "n_steps": 2000}, progress="log")
    err = capsys.readouterr().err
    assert "compiling kernels" in err and "a kernel (as if new)" in err and "kernels ready in" in err, err
    assert th.A_star.shape[-1] == 4
