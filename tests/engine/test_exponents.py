"""The exponent runs and :func:`taichi_pend.lyapunov`: the kernels against the float64 reference
(both layouts, float64 and float32, summed and interpolated excitations), the renormalisation
against a run without it, the exponents against the Mathieu equation's Floquet values (N = 1)
and the averaged equation, and the searches that stand on them."""

import numpy as np
import pytest
from exponent_checks import check_exponents_against_reference, exponent_ensemble
from scipy.integrate import solve_ivp

import taichi_pend as tp
from taichi_pend._engine import exponents_of, integrate
from taichi_pend._engine._kernels import KernelSpec
from taichi_pend._config import Numerics
from taichi_pend._scan._thresholds import thresholds_fingerprint


@pytest.mark.parametrize("layout", ["lanes", "member"])
@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("excitation_tol", [0.0, None], ids=["summed", "interpolated"])
def test_exponent_runs_equal_the_reference(layout, precision, excitation_tol):
    check_exponents_against_reference(layout, precision, excitation_tol)


def test_both_layouts_give_the_same_exponents():
    # the same arithmetic but for the compiler's contractions: last bits apart, the same crossings
    members = exponent_ensemble(seed=8)
    numerics = Numerics(n_steps=15_000)
    runs = [exponents_of(integrate(members, numerics, layout=layout, exponents=True), members, numerics)
            for layout in ("lanes", "member")]
    assert np.array_equal(runs[0].crossings, runs[1].crossings)
    assert np.allclose(runs[0].lyapunov, runs[1].lyapunov, rtol=0, atol=1e-10)
    assert np.allclose(runs[0].rotation, runs[1].rotation, rtol=1e-10, equal_nan=True)


def test_the_renormalisation_changes_no_bit():
    # scale invariance through the renormalisation: a start 2^-60 smaller (renormalised up at
    # once, then as the other run is) gives the same bits times 2^-60 and the same crossings
    members = exponent_ensemble()
    numerics = Numerics(n_steps=20_000, model="linear")
    run = integrate(members, numerics, exponents=True)
    plain = integrate(members, numerics.replace(theta0=numerics.theta0 * 2.0 ** -60), exponents=True)
    bits = run.tracks[:, 0], plain.tracks[:, 0]
    assert np.array_equal(run.theta * 2.0 ** bits[0], plain.theta * 2.0 ** (bits[1] + 60))
    assert np.array_equal(run.tracks[:, 1:], plain.tracks[:, 1:])


def test_an_exponent_run_needs_the_linear_recurrence():
    with pytest.raises(ValueError, match="exponents=True with method='direct'"):
        KernelSpec(model="linear", method="direct", precision="float64", layout="member", block_dim=8, exponents=True)
    with pytest.raises(ValueError, match="lyapunov: method='direct'"):
        tp.lyapunov(np.full((1, 1), 100.0), np.zeros((1, 1)), 10.0, 1.0, method="direct", n_steps=10)
    with pytest.raises(ValueError, match="criterion='rotation' with method='direct'"):
        tp.thresholds(omega_min=100.0, omega_max=200.0, n_sines=2, n_runs=2, n_steps=10, method="direct",
                      criterion="rotation")
    with pytest.raises(ValueError, match="theta0 = dtheta0 = 0"):
        tp.lyapunov(np.full((1, 1), 100.0), np.zeros((1, 1)), 10.0, 1.0, theta0=0.0, n_steps=10)


# --- N = 1: the Mathieu equation, whose exponents the monodromy matrix gives -------------------

W0_SQ, OMEGA, PHI = 9.8, 150.0, 0.3
A_CR = np.sqrt(2 * W0_SQ) * OMEGA  # the averaged potential's threshold for one term


def floquet(amplitude, damping=0.0):
    """(lambda, Omega) of theta'' + gamma theta' = (omega0^2 - A sin(omega t + phi)) theta from
    its monodromy matrix over one period 2 pi / omega (scipy, rtol 1e-12): lambda = ln max |mu| / P;
    where the multipliers lie on a circle, Omega = arccos(tr M / (2 sqrt(det M))) / P (the
    first rotation band: Omega < omega / 2)."""
    period = 2 * np.pi / OMEGA

    def rhs(t, y):
        a = W0_SQ - amplitude * np.sin(OMEGA * t + PHI)
        return [y[1], a * y[0] - damping * y[1], y[3], a * y[2] - damping * y[3]]

    sol = solve_ivp(rhs, (0.0, period), [1.0, 0.0, 0.0, 1.0], method="DOP853", rtol=1e-12, atol=1e-14)
    monodromy = sol.y[:, -1].reshape(2, 2).T
    lam = np.log(np.max(np.abs(np.linalg.eigvals(monodromy)))) / period
    half_trace = np.trace(monodromy) / (2 * np.sqrt(np.linalg.det(monodromy)))
    rotation = np.arccos(half_trace) / period if abs(half_trace) < 1 else 0.0
    return lam, rotation


RATIOS = np.array([0.5, 0.9, 0.98, 1.02, 1.1, 1.5, 2.0])  # A / A_c,r, both sides of the boundary


@pytest.fixture(scope="module")
def mathieu():
    n = RATIOS.size
    runs = {T: tp.lyapunov(np.full((n, 1), OMEGA), np.full((n, 1), PHI), RATIOS * A_CR, W0_SQ, n_steps=int(T * 1e4))
            for T in (10, 40)}
    return runs, [floquet(r * A_CR) for r in RATIOS]


def test_the_rotation_number_equals_floquets(mathieu):
    runs, exact = mathieu
    for T, run in runs.items():
        for r, got, (lam, rot) in zip(RATIOS, run.rotation, exact, strict=True):
            if rot > 0:  # stable: the run resolves Omega far below pi / T
                assert got == pytest.approx(rot, rel=2e-3), f"T = {T} s, A = {r} A_c,r: Omega {got} against {rot}"
            else:
                assert np.isnan(got), f"T = {T} s, A = {r} A_c,r: Omega {got} where the member is unstable"


def test_the_exponent_tends_to_floquets(mathieu):
    runs, exact = mathieu
    for T, run in runs.items():
        for r, got, tol, (lam, rot) in zip(RATIOS, run.lyapunov, run.tolerance, exact, strict=True):
            # the start's projection on the unstable direction, and a bounded orbit's spread of
            # norms: of order one, over T
            assert abs(got - lam) < 2.0 / T, f"T = {T} s, A = {r} A_c,r: lambda_T {got} against Floquet's {lam}"
            assert (got <= tol) == (rot > 0) or abs(got - tol) < 1.5 / T, (
                f"T = {T} s, A = {r} A_c,r: stable = {got <= tol} with lambda_T {got}, tolerance {tol}")


def test_floquet_against_the_averaged_equation():
    # kappa^2 = omega0^2 (1 - r^2): lambda = kappa below the boundary, Omega = sqrt(-kappa^2) above;
    # for one term at omega = 150 rad/s = 48 omega0 both hold to 0.5 % of omega0 (measured: at most
    # 0.0033 rad/s in lambda, at r = 0.98, and 0.013 rad/s in Omega, at r = 2)
    omega0 = np.sqrt(W0_SQ)
    for r in RATIOS:
        lam, rot = floquet(r * A_CR)
        kappa_sq = W0_SQ * (1 - r**2)
        assert abs(lam - np.sqrt(max(kappa_sq, 0.0))) < 5e-3 * omega0, f"lambda at r = {r}: {lam}"
        assert abs(rot - np.sqrt(max(-kappa_sq, 0.0))) < 5e-3 * omega0, f"Omega at r = {r}: {rot}"


def test_a_damped_stable_member_decays_at_half_gamma():
    gamma = 0.8
    run = tp.lyapunov(np.full((2, 1), OMEGA), np.full((2, 1), PHI), np.array([1.5, 2.0]) * A_CR, W0_SQ,
                      damping=gamma, n_steps=400_000)
    for r, got in zip((1.5, 2.0), run.lyapunov, strict=True):
        lam, _ = floquet(r * A_CR, gamma)
        assert lam == pytest.approx(-gamma / 2, abs=1e-6), f"Floquet's lambda {lam} at A = {r} A_c,r"
        assert abs(got + gamma / 2) < 2.0 / run.horizon, f"A = {r} A_c,r: lambda_T {got}, not -gamma/2"


def test_the_late_exponent_is_floquets_far_closer_than_the_exponent():
    # damped, on both sides of the boundary: the run's first half lets the start's part along
    # the other direction die away, and the slow norm shrinks at gamma / 2 all round a damped
    # orbit, so lambda_late meets Floquet's lambda where lambda_T is off by the start's logarithm
    # over T (measured: at most 0.023 1/s at T = 10 s and 0.0005 at 40 s, where lambda_T is off
    # by up to 0.21 and 0.044)
    gamma, n = 0.8, RATIOS.size
    exact = np.array([floquet(r * A_CR, gamma)[0] for r in RATIOS])
    for T, bound in ((10, 0.03), (40, 0.002)):
        run = tp.lyapunov(np.full((n, 1), OMEGA), np.full((n, 1), PHI), RATIOS * A_CR, W0_SQ, damping=gamma,
                          n_steps=int(T * 1e4), late=True)
        assert np.all(np.abs(run.late - exact) < bound), f"T = {T} s: lambda_late {run.late}, Floquet's {exact}"
        assert np.array_equal(run.decays, exact < 0), f"T = {T} s: decays {run.decays}, Floquet's lambda {exact}"


@pytest.mark.parametrize("per_term", [False, True], ids=["A", "a_i"])
def test_the_late_exponent_equals_the_reference(per_term):
    # the kernels' states at T/2 and T (times 2^bits) against the float64 reference's, each less
    # its micromotion in the slow norm, term by term here; one amplitude a member, or one a term
    # (ragged N: the padding has frequencies but no amplitude)
    from taichi_pend._engine._reference import exponents_reference

    members = exponent_ensemble(seed=4)
    amp = members.amp[:, 0]
    if per_term:
        terms = np.arange(members.omega.shape[1])[None, :] < members.n_sines[:, None]
        amp = np.where(terms, amp[:, None] * np.random.default_rng(2).uniform(0.5, 1.5, members.omega.shape), 0.0)
    numerics = Numerics(n_steps=20_000)
    omega0_sq, damping = members.pendulum["omega0_sq"], members.pendulum["damping"]
    run = tp.lyapunov(members.omega, members.phi, amp, omega0_sq, n_sines=members.n_sines, damping=damping, late=True,
                      numerics=numerics)

    def slow_log_norm(n_steps):
        theta, dtheta, *_ = exponents_reference(members.omega, members.phi, amp if per_term else amp[:, None],
                                                omega0_sq, numerics.replace(n_steps=n_steps), members.n_sines,
                                                damping=damping)
        t = n_steps * numerics.dt
        out = []
        for m in range(members.size):
            n = members.n_sines[m]
            omega, phi = members.omega[m, :n], members.phi[m, :n]
            a = amp[m, :n] if per_term else np.full(n, amp[m])
            xi = sum(a / omega**2 * np.sin(omega * t + phi))
            dxi = sum(a / omega * np.cos(omega * t + phi))
            slow = theta[m] / (1 + xi)
            dslow = (dtheta[m] - slow * dxi) / (1 + xi)
            gamma = damping[m]
            rate_sq = abs(omega0_sq[m] - sum(a**2 / (2 * omega**2)) + gamma**2 / 4)
            out.append(0.5 * np.log((dslow + gamma / 2 * slow) ** 2 + rate_sq * slow**2))
        return np.array(out)

    want = (slow_log_norm(20_000) - slow_log_norm(10_000)) / 1.0
    assert np.allclose(run.late, want, rtol=0, atol=1e-9), f"lambda_late {run.late} against the reference's {want}"


def test_the_late_exponent_refuses_bad_input():
    args = (np.full((1, 1), 100.0), np.zeros((1, 1)), 10.0, 1.0)
    with pytest.raises(ValueError, match="late='yes'"):
        tp.lyapunov(*args, late="yes", n_steps=10)
    with pytest.raises(ValueError, match="n_steps >= 2"):
        tp.lyapunov(*args, late=True, n_steps=1)
    with pytest.raises(ValueError, match="late=True"):
        tp.lyapunov(*args, n_steps=10).decays
    with pytest.raises(ValueError, match="criterion='decay' with n_steps=1"):
        tp.thresholds(omega_min=100.0, omega_max=200.0, n_sines=2, n_runs=2, n_steps=1, damping=0.5, criterion="decay")
    with pytest.raises(ValueError, match="criterion='decay' with damping"):
        tp.thresholds(omega_min=100.0, omega_max=200.0, n_sines=2, n_runs=2, n_steps=10, damping=[0.0, 0.5],
                      criterion="decay")


# --- the searches without a horizon -------------------------------------------------------------

SMALL_SEARCH = dict(omega_min=100.0, omega_max=200.0, n_sines=4, n_runs=6, length=1.0, n_steps=50_000, seed=3,
                    bracket=(0.5, 2.0), coarse=6, rtol=1e-2, progress=False)


@pytest.mark.parametrize("criterion", ["exponent", "rotation", "decay"])
def test_a_search_without_a_horizon_brackets_each_member(criterion):
    ds = tp.thresholds(**SMALL_SEARCH, criterion=criterion, damping=0.5 if criterion == "decay" else 0.0)
    assert ds.attrs["criterion"] == criterion
    assert ds.attrs["config_fingerprint"] != thresholds_fingerprint(
        **{k: v for k, v in SMALL_SEARCH.items() if k != "progress"})
    inside = ds.bracket_status.values.ravel() == 0
    assert inside.any(), f"no member inside the bracket: {ds.bracket_status.values}"
    assert bool(ds.verified.values.ravel()[inside].all()), "a threshold the criterion does not bracket"


@pytest.mark.parametrize("criterion", ["exponent", "decay"])
def test_the_searchs_threshold_is_where_the_exponent_crosses_its_bar(criterion):
    # member by member, tp.lyapunov on the search's own members (drawn again from the seed) is
    # stable just above the threshold and not just below it: lambda_T against its tolerance, or
    # (damped) lambda_late against zero
    from taichi_pend._scan._thresholds import member_draw_sums, search_plan

    damping = 0.5 if criterion == "decay" else 0.0
    ds = tp.thresholds(**SMALL_SEARCH, criterion=criterion, damping=damping)
    search = tp.Search(bracket=SMALL_SEARCH["bracket"], coarse=6, rtol=1e-2, criterion=criterion)
    grid = tp.Grid(**{k: SMALL_SEARCH[k] for k in ("omega_min", "omega_max", "n_sines", "n_runs", "length", "seed")},
                   damping=damping)
    plan = search_plan(grid, Numerics(n_steps=SMALL_SEARCH["n_steps"]), search)
    (omega, phi), = member_draw_sums(plan, lambda omega, phi, weights: (omega, phi))
    a_star = ds.A_star.values.ravel()
    inside = np.flatnonzero(np.isfinite(a_star))
    assert inside.size >= 2, f"too few members inside the bracket: {ds.bracket_status.values}"
    for factor, stable in ((1 + 2 * search.rtol, True), (1 - 2 * search.rtol, False)):
        run = tp.lyapunov(omega[inside], phi[inside], a_star[inside] * factor, 9.8, damping=damping,
                          n_steps=SMALL_SEARCH["n_steps"], late=criterion == "decay")
        got = run.decays if criterion == "decay" else run.stable
        assert np.all(got == stable), (f"at A* x {factor}: lambda_T {run.lyapunov} against the tolerance "
                                       f"{run.tolerance}, lambda_late {run.late}")


def test_the_prediction_refuses_a_search_without_a_horizon():
    with pytest.raises(ValueError, match="criterion='exponent'"):
        tp.predict_thresholds(**{k: v for k, v in SMALL_SEARCH.items() if k != "progress"}, criterion="exponent")
