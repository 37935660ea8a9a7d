"""Checks of the member layout against the float64 NumPy reference, shared by the tests that run
it on the CPU (``test_member_layout.py``) and on a Vulkan device (``test_vulkan.py``): each runs on
whichever arch the runtime has.  Which members interpolate f is forced (``force_interpolation``).
"""

import numpy as np
from helpers import band, force_interpolation, ragged_amp, random_ensemble, record_member_launches

import taichi_pend as tp
from taichi_pend._engine import integrate, prepare_members
from taichi_pend._engine._interp import K_MAX, member_steps
from taichi_pend._engine._policy import current as current_policy
from taichi_pend._engine._reference import simulate_reference

SCHEMES = {"summed": False, "interpolated": True, "mixed": lambda n: n == 20, "N100": lambda n: n == 100}



def run_both(monkeypatch, ensemble, scheme, *, amp=None, **numerics):
    """(member-layout result, reference (fallen, theta), numerics, K) for ``ensemble``."""
    omega, phi, amplitude, w0, n_sines = ensemble
    use = SCHEMES[scheme]
    force_interpolation(monkeypatch, use)
    numerics = tp.Numerics(**{"n_steps": 3000, "resync_every": 700, "theta0": 0.3, **numerics})
    members = prepare_members(omega, phi, amplitude if amp is None else amp, w0, n_sines)
    k = member_steps(omega, n_sines, numerics)
    wanted = np.asarray(use(n_sines) if callable(use) else np.full(len(n_sines), use))
    assert np.all((k > 0) == wanted), f"{scheme}: interpolation not forced, K {np.unique(k)}"
    res = integrate(members, numerics, layout="member")
    ref_amp = amplitude if amp is None else ragged_amp(np.ones_like(amplitude), n_sines, omega.shape[1]) * amp
    fallen, theta, _ = simulate_reference(omega, phi, ref_amp, w0, numerics.replace(precision="float64"),
                                          n_sines=n_sines)
    return res, fallen, theta, numerics, k



def assert_equal_to_reference(label, res, fallen, theta, n_steps, expect_fall=(0.15, 0.95)):
    ref_tau = np.where(fallen > 0, fallen, n_steps)
    lo, hi = expect_fall
    assert lo < res.fell.mean() < hi, f"{label}: fell fraction {res.fell.mean()} is uninformative"
    bad = np.flatnonzero(res.tau != ref_tau)
    assert bad.size == 0, (f"{label}: {bad.size} members differ, e.g. m={bad[:3]} kernel tau={res.tau[bad[:3]]} "
                           f"reference {ref_tau[bad[:3]]}")
    np.testing.assert_array_equal(res.fell, fallen > 0)
    np.testing.assert_allclose(res.theta, theta, rtol=1e-9, atol=1e-12, err_msg=f"{label}: final angles differ")



def check_per_term_amplitudes(monkeypatch, model):
    """(M, N) amplitudes differing term by term, ragged N (the unused columns hold amplitudes the
    kernel must ignore), interpolated and summed members in one launch: the reference's members."""
    ensemble = random_ensemble(5, n_values=(1, 4, 20))
    rng = np.random.default_rng(50)
    amp = ensemble[2][:, None] * rng.uniform(0.0, 2.0, (ensemble[2].size, 20))
    res, fallen, theta, numerics, _ = run_both(monkeypatch, ensemble, "mixed", amp=amp, model=model)
    assert_equal_to_reference(f"{model} per-term", res, fallen, theta, numerics.n_steps)



def check_resync_periods(monkeypatch, scheme, resync_every, n_steps):
    """Resync periods that divide neither the launches nor K: the reference's members."""
    ensemble = random_ensemble(6, n_values=(1, 4, 20))
    expect = (0.15, 0.95) if n_steps > 1000 else (0.02, 0.95)
    res, fallen, theta, numerics, _ = run_both(monkeypatch, ensemble, scheme, n_steps=n_steps,
                                               resync_every=resync_every, theta0=1.3 if n_steps < 1000 else 0.3)
    assert_equal_to_reference(f"R={resync_every}", res, fallen, theta, n_steps, expect_fall=expect)



def check_repacking(monkeypatch, method):
    """Each launch of the member layout hands the kernel exactly the members still standing,
    sorted by (N, K) (one body per warp), and the launches cover the horizon in whole resync
    segments."""
    force_interpolation(monkeypatch, lambda n: n == 20)
    omega, phi, amp, w0, n_sines = random_ensemble(3, M=64, n_values=(1, 4, 20))
    numerics = tp.Numerics(n_steps=3000, resync_every=70, theta0=0.3, method=method)
    members = prepare_members(omega, phi, amp, w0, n_sines)
    calls = []
    launches = record_member_launches(monkeypatch, calls)
    res = integrate(members, numerics, layout="member")
    assert 0.3 < res.fell.mean() < 0.95, f"uninformative: fell {res.fell.mean()}"
    k = member_steps(omega, n_sines, numerics)
    key = n_sines.astype(np.int64) * (K_MAX + 1) + k
    assert 2 < len(launches) <= current_policy().member_launches
    if method == "recurrence":  # each kernel: the members of its N and scheme, only those, in one
        schemes = set()         # launch per round
        per_round = {}
        for (spec, rows), k_start in calls:
            group = (spec.n_sines[0], bool(spec.points))
            assert group not in per_round.setdefault(k_start, set()), f"{group} launched twice at {k_start}"
            per_round[k_start].add(group)
            assert spec.n_sines == (n_sines[rows[0]],) and np.all(n_sines[rows] == spec.n_sines[0]), spec
            assert np.all((k[rows] > 0) == bool(spec.points)), f"{spec}: members of the other scheme"
            schemes.add(group)
        assert schemes == {(1, False), (4, False), (20, True)}, schemes
    next_start = 0
    for n_rows, rows, k_start, n_run in launches:
        standing = np.flatnonzero((res.tau > k_start) | ~res.fell)  # those that had not fallen by k_start
        assert n_rows == standing.size
        np.testing.assert_array_equal(np.sort(rows), standing, err_msg=f"launch at step {k_start}")
        assert np.all(np.diff(key[rows]) >= 0), f"launch at step {k_start}: rows not sorted by (N, K)"
        assert k_start == next_start and k_start % numerics.resync_every == 0, f"launch at step {k_start}"
        next_start = k_start + n_run
    assert launches[-1][0] < launches[0][0], "no member fell: the repacking was not exercised"



def check_float32_bands(monkeypatch, model, scheme):
    """float32 state, phases formed in float64, resync every 50 steps: the survival probability
    within a 4-sigma band of the float64 reference's, and most members share its fate."""
    force_interpolation(monkeypatch, SCHEMES[scheme])
    rng = np.random.default_rng(21)
    M, N = 300, 30
    omega = rng.uniform(100.0, 400.0, (M, N))
    phi = rng.uniform(-np.pi, np.pi, (M, N))
    a_c = np.sqrt(2 * 200.0 * 100.0 * 400.0 / N)
    numerics = tp.Numerics(precision="float32", n_steps=3000, theta0=0.3, model=model)
    k = member_steps(omega, np.full(M, N), numerics)
    assert np.all((k > 0) == SCHEMES[scheme]), f"unexpected K {np.unique(k)}"
    res = integrate(prepare_members(omega, phi, a_c, np.full(M, 200.0)), numerics, layout="member")
    fallen, _, _ = simulate_reference(omega, phi, a_c, np.full(M, 200.0), numerics.replace(precision="float64"))
    p64, p32 = 1 - (fallen > 0).mean(), 1 - res.fell.mean()
    assert 0.1 < p64 < 0.9, f"uninformative case p={p64}"
    tol = band(p64, p32, M, M)
    assert abs(p32 - p64) <= tol, f"float32 p={p32:.3f} vs float64 p={p64:.3f}, band +-{tol:.3f}"
    same = np.mean(res.fell == (fallen > 0))
    assert same >= 0.95, f"only {same:.3f} of members have the same fate in float32"
    both = res.fell & (fallen > 0)
    close = np.mean(np.abs(res.tau[both] - fallen[both]) <= 0.01 * fallen[both])
    assert close >= 0.9, f"only {close:.3f} of the fallen members fall within 1 % of the reference's step"

