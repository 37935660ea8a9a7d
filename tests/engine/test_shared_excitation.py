"""One excitation for every pendulum that shares it (``_engine._members.excitations``).

Cells of a scan that differ only in amplitude, epsilon or length have the same members' terms
(common random numbers), so both layouts integrate their pendulums from one computation of
s(t) = sum_i sin(omega_i t + phi_i), f = A s: the lanes layout in rows under a SIMD lane, the
member layout in rows of the work policy's ``member_group`` pendulums a thread.  Every kernel forms f = A s,
grouped or not, so grouping changes the work and never a result: these tests compare grouped
with ungrouped runs, the two layouts and the float64 reference member by member, bit for bit.
"""

import dataclasses

import numpy as np
import pytest
from helpers import force_interpolation, record_member_launches

import taichi_pend as tp
from taichi_pend._engine import _members, integrate, prepare_members
from taichi_pend._engine._lanes import _run as lanes_run
from taichi_pend._engine._member import _run as member_run
from taichi_pend._engine._policy import current as current_policy
from taichi_pend._engine._policy import using as using_policy
from taichi_pend._engine._reference import simulate_reference

#: a grid of every kind that shares: amplitude ratios, epsilon and lengths over ragged N, with
#: pendulums that fall within a few steps (epsilon near A_c, short lengths), late, and never
GRID = dict(omega_min=[300.0, 350.0], omega_max=600.0, n_sines=[3, 20], length=[0.05, 0.5], amplitude="critical",
            amplitude_ratio=[0.6, 1.0, 1.4], epsilon=[0.0, 300.0], n_runs=8, seed=7, theta0=0.3, n_steps=6000,
            resync_every=700, keep_tau=True)


def _scan(monkeypatch, share, **kw):
    with using_policy(share_excitations=share):
        return tp.scan(**{**GRID, **kw})


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
@pytest.mark.parametrize("interpolate", [True, False, "N20"])
def test_grouped_and_ungrouped_lanes_give_the_same_members(monkeypatch, model, interpolate):
    force_interpolation(monkeypatch, (lambda n: n == 20) if interpolate == "N20" else interpolate)
    grouped = _scan(monkeypatch, True, model=model)
    alone = _scan(monkeypatch, False, model=model)
    tau = grouped.tau.values
    fell = tau < GRID["n_steps"]
    assert 0.2 < fell.mean() < 0.9, f"fell fraction {fell.mean()} is uninformative"
    early, late = np.quantile(tau[fell], [0.1, 0.9])
    assert late > 3 * early, f"the falls must spread over the horizon: {early}..{late}"
    np.testing.assert_array_equal(tau, alone.tau.values, err_msg="grouping changed a survival time")
    np.testing.assert_array_equal(grouped.p.values, alone.p.values)


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_grouped_lanes_match_the_member_layout_and_the_reference(monkeypatch, model):
    # members that share terms, as a scan draws them: 6 excitations, each with 5 pendulums of
    # their own A and omega0^2, ragged N, interpolated (N = 20) and summed (N = 3)
    force_interpolation(monkeypatch, lambda n: n == 20)
    rng = np.random.default_rng(3)
    n_sines = np.repeat([3, 20, 20, 3, 20, 3], 5).astype(np.int32)
    omega = np.repeat(rng.uniform(300.0, 600.0, (6, 20)), 5, axis=0)
    phi = np.repeat(rng.uniform(-np.pi, np.pi, (6, 20)), 5, axis=0)
    w0 = rng.choice([100.0, 400.0, 900.0], 30)
    amp = rng.uniform(0.5, 1.5, 30) * np.sqrt(2 * w0 * 300 * 600 / n_sines)  # about the Kapitza A_c
    members = prepare_members(omega, phi, amp, w0, n_sines)
    assert np.unique(_members.excitations(members)).size == 6
    numerics = tp.Numerics(n_steps=2500, model=model, theta0=0.3, resync_every=600)
    lanes = integrate(members, numerics, layout="lanes")
    member = integrate(members, numerics, layout="member")
    fallen, theta, _ = simulate_reference(omega, phi, amp, w0, numerics, n_sines=n_sines)
    assert 0.2 < lanes.fell.mean() < 0.95, f"fell fraction {lanes.fell.mean()} is uninformative"
    np.testing.assert_array_equal(lanes.tau, member.tau)
    np.testing.assert_array_equal(lanes.tau, np.where(fallen > 0, fallen, 2500))
    np.testing.assert_allclose(lanes.theta, theta, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("hashes", ["own", "all equal"])
def test_excitations_group_equal_terms_only(monkeypatch, hashes):
    if hashes == "all equal":  # every row collides: the rows themselves decide
        monkeypatch.setattr(_members, "_row_hashes", lambda key: np.zeros(key.shape[0], dtype=np.uint64))
    rng = np.random.default_rng(0)
    omega = rng.uniform(1.0, 2.0, (6, 4))
    phi = rng.uniform(-1.0, 1.0, (6, 4))
    omega[1], phi[1] = omega[0], phi[0]  # the same terms as member 0
    omega[2], phi[2] = omega[0], phi[0]
    phi[2, 3] += 1e-12  # ... but for one phase
    omega[4, :2], phi[4, :2] = omega[3, :2], phi[3, :2]  # 3 and 4 share their first two terms
    n = np.array([4, 4, 4, 2, 2, 3], dtype=np.int32)
    shared = _members.excitations(prepare_members(omega, phi, np.arange(6.0), 1.0, n))
    np.testing.assert_array_equal(shared, [0, 0, 2, 3, 3, 5])
    per_term = prepare_members(omega, phi, np.ones((6, 4)), 1.0, n)  # f = sum a_i sin: nothing to share
    np.testing.assert_array_equal(_members.excitations(per_term), np.arange(6))


def test_the_packing_gives_every_pendulum_one_place_with_its_excitation():
    rng = np.random.default_rng(1)
    M = 500
    drawn = rng.integers(0, 60, M)
    excitation = np.array([np.flatnonzero(drawn == e)[0] for e in drawn])  # the first member as its id
    n_sines = np.where(drawn % 2, 4, 30).astype(np.int32)  # an excitation has one N
    k_of = np.where(n_sines == 30, 5, 0)
    rows = np.sort(rng.choice(M, 400, replace=False))
    pack = lanes_run.pack(n_sines, k_of, excitation, rows)
    assert sorted(pack.order) == sorted(rows)
    places = pack.row * lanes_run.LANES + pack.lane
    assert np.unique(places).size == rows.size, "two pendulums in one place"
    batch = np.searchsorted(pack.row_start, pack.row, side="right") - 1
    assert np.all(pack.row < pack.row_start[batch] + pack.n_rows[batch])
    held = pack.member[batch * lanes_run.LANES + pack.lane]
    np.testing.assert_array_equal(excitation[held], excitation[pack.order])
    np.testing.assert_array_equal(n_sines[held], n_sines[pack.order])
    np.testing.assert_array_equal(pack.n_terms[batch], n_sines[pack.order])
    np.testing.assert_array_equal(pack.n_coarse[batch], k_of[pack.order])
    counts = np.bincount(excitation[rows])
    assert pack.n_batches < -(-rows.size // lanes_run.LANES), "the pendulums must share batches"
    assert pack.n_rows.max() == counts.max()


def test_a_cell_computed_alone_is_the_same_as_in_a_grid_that_shares(monkeypatch):
    grid = _scan(monkeypatch, True)
    cell = dict(omega_min=350.0, n_sines=20, length=0.5, amplitude_ratio=1.0, epsilon=300.0)
    alone = tp.scan(**{**GRID, **cell})
    np.testing.assert_array_equal(grid.tau.sel(**cell).values, alone.tau.values.reshape(-1))


def test_chunks_that_split_the_groups_give_the_same_result(monkeypatch):
    whole = _scan(monkeypatch, True)
    chunked = _scan(monkeypatch, True, chunk_members=24)  # 3 cells a chunk: groups cut across chunks
    np.testing.assert_array_equal(whole.tau.values, chunked.tau.values)


@pytest.mark.parametrize("width, levels", [(1, 1), (2, 3), (3, 1), (None, 4)])
def test_the_search_gives_the_same_thresholds_whatever_it_integrates_together(monkeypatch, width, levels):
    # plain search: one coarse amplitude and one bisection step a launch, as (1, 1)
    kw = dict(omega_min=300.0, omega_max=600.0, n_sines=[10, 40], length=[0.02, 0.05], n_runs=12, seed=2,
              theta0=0.3, n_steps=3000, bracket=(0.0, 2.0), coarse=6, rtol=1e-2)
    together = tp.thresholds(**kw)  # the default policy's coarse_amplitudes and bisection_levels
    with using_policy(coarse_amplitudes=width, bisection_levels=levels):
        apart = tp.thresholds(**kw)
    for name in ("A_star", "bracket_status", "verified"):
        np.testing.assert_array_equal(together[name].values, apart[name].values, err_msg=name)
    assert 0.3 < float((together.bracket_status == 0).mean()), "most thresholds must lie inside the bracket"


def test_a_threshold_search_launch_shares_each_members_excitation(monkeypatch):
    seen = []
    real = lanes_run.pack

    def pack(n_sines, k_of, excitation, rows):
        seen.append(rows.size / np.unique(excitation[rows]).size)
        return real(n_sines, k_of, excitation, rows)

    monkeypatch.setattr(lanes_run, "pack", pack)
    tp.thresholds(omega_min=300.0, omega_max=600.0, n_sines=10, length=0.02, n_runs=4, seed=2, theta0=0.3,
                  n_steps=3000, bracket=(0.0, 2.0), coarse=6, rtol=1e-2)
    together = min(current_policy().coarse_amplitudes or 7, 7)  # coarse = 6: 7 amplitudes
    assert max(seen) == pytest.approx(together), (
        f"the coarse pass must integrate {together} amplitudes of a member together")
    assert 2 ** current_policy().bisection_levels - 1 in seen, "a bisection launch must share the member's midpoints"


def test_sharing_is_off_with_amplitudes_per_term():
    rng = np.random.default_rng(4)
    omega = np.repeat(rng.uniform(300.0, 600.0, (1, 5)), 4, axis=0)
    phi = np.repeat(rng.uniform(-np.pi, np.pi, (1, 5)), 4, axis=0)
    amp = np.outer([0.5, 1.0, 1.5, 2.0], np.full(5, 400.0))
    members = prepare_members(omega, phi, amp, 9.8, None)
    res = integrate(members, tp.Numerics(n_steps=2000, theta0=0.3))
    scaled = integrate(dataclasses.replace(members, amp=amp[:, :1].copy()), tp.Numerics(n_steps=2000, theta0=0.3))
    # sum_i a sin and A sum_i sin agree up to rounding: the fates, not necessarily the last bits
    np.testing.assert_array_equal(res.fell, scaled.fell)
    assert np.unique(_members.excitations(members)).size == 4


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
@pytest.mark.parametrize("interpolate", [True, "N20"])
def test_the_member_layouts_rows_give_the_same_members_as_a_thread_each(monkeypatch, model, interpolate):
    # rows of up to member_group pendulums of one excitation against rows of one pendulum (the
    # sharing off, the same kernel), and against the lanes layout; 2 x 2 x 3 cells share each
    # run's terms: 12 pendulums, rows of 4
    force_interpolation(monkeypatch, (lambda n: n == 20) if interpolate == "N20" else interpolate)
    lanes = _scan(monkeypatch, True, model=model)
    with using_policy(layout="member"):  # the member layout (the GPU's default) on the CPU
        calls, widths = [], []
        record_member_launches(monkeypatch, calls)
        real_rows = member_run.member_rows

        def rows(*args):
            out = real_rows(*args)
            widths.append(int((out >= 0).sum(axis=1).max()))
            return out

        monkeypatch.setattr(member_run, "member_rows", rows)
        grouped = _scan(monkeypatch, True, model=model)
        assert calls and all(spec.group == current_policy().member_group for (spec, _), _k in calls)
        assert widths[0] == current_policy().member_group, (
            f"the first launch's rows hold at most {widths[0]} pendulums")
        alone = _scan(monkeypatch, False, model=model)
        tau = grouped.tau.values
        fell = tau < GRID["n_steps"]
        assert 0.2 < fell.mean() < 0.9, f"fell fraction {fell.mean()} is uninformative"
        np.testing.assert_array_equal(tau, alone.tau.values, err_msg="rows of pendulums changed a survival time")
        np.testing.assert_array_equal(tau, lanes.tau.values, err_msg="the layouts differ")
        np.testing.assert_array_equal(grouped.p.values, lanes.p.values)


def test_the_member_layouts_rows_hold_one_excitation_each():
    rng = np.random.default_rng(2)
    M, G = 600, 4
    drawn = rng.integers(0, 70, M)
    excitation = np.array([np.flatnonzero(drawn == e)[0] for e in drawn])
    # an excitation has one (N, K); its pendulums with friction run another kernel (another key)
    key = np.where(drawn % 3, 5, 31 * 8 + 2) + 1000 * (rng.random(M) < 0.3)
    live = np.sort(rng.choice(M, 450, replace=False))
    rows = member_run.member_rows(key, excitation, live, G)
    placed = rows[rows >= 0]
    assert sorted(placed) == sorted(live), "every standing pendulum in one place"
    assert np.all(rows[:, 0] >= 0), "a row starts with a pendulum"
    for row in rows:
        mine = row[row >= 0]
        assert np.unique(excitation[mine]).size == 1, f"a row of two excitations: {row}"
        assert np.unique(key[mine]).size == 1, f"a row of two kernels: {row}"
        assert np.all(row[mine.size:] == -1), f"empty places only at a row's end: {row}"
    assert np.all(np.diff(key[rows[:, 0]]) >= 0), "rows not sorted by (N, K)"
    _, counts = np.unique(np.stack([excitation[live], key[live]]), axis=1, return_counts=True)
    assert rows.shape[0] == int(np.sum(-(-counts // G))), "an excitation's pendulums must fill its rows"


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_the_member_layouts_rows_do_not_depend_on_their_width(monkeypatch, model):
    # rows of 1, 3 and 4 pendulums (another kernel each): the same tau
    force_interpolation(monkeypatch, lambda n: n == 20)
    with using_policy(layout="member"):  # the member layout (the GPU's default) on the CPU
        runs = {}
        for width in (1, 3, 4):
            with using_policy(member_group=width):
                runs[width] = _scan(monkeypatch, True, model=model)
        for width in (1, 3):
            np.testing.assert_array_equal(runs[width].tau.values, runs[4].tau.values, err_msg=f"rows of {width}")


def test_a_threshold_search_in_the_member_layout_is_the_lanes_layouts(monkeypatch):
    cfg = dict(omega_min=300.0, omega_max=600.0, n_sines=[3, 20], n_runs=6, seed=4, n_steps=3000, theta0=0.3,
               resync_every=700, rtol=0.02)
    lanes = tp.thresholds(**cfg)
    with using_policy(layout="member"):  # the member layout (the GPU's default) on the CPU
        calls = []
        record_member_launches(monkeypatch, calls)
        member = tp.thresholds(**cfg)
        assert calls, "the search did not run in the member layout"
        np.testing.assert_array_equal(member.A_star.values, lanes.A_star.values)
        np.testing.assert_array_equal(member.bracket_status.values, lanes.bracket_status.values)


def test_the_member_layouts_rows_are_decided_by_the_grid_not_the_chunk(monkeypatch):
    # a grid whose cells share draws: rows of member_group in every chunk, even a chunk of one
    # cell; a grid that shares nothing: rows of one (the kernel that pays there)
    with using_policy(layout="member"):  # the member layout (the GPU's default) on the CPU
        calls = []
        record_member_launches(monkeypatch, calls)
        whole = _scan(monkeypatch, True)
        one_cell = _scan(monkeypatch, True, chunk_members=GRID["n_runs"])
        assert {spec.group for (spec, _), _k in calls} == {current_policy().member_group}
        np.testing.assert_array_equal(whole.tau.values, one_cell.tau.values)
        calls.clear()
        alone = tp.scan(omega_min=[300.0, 350.0], omega_max=600.0, n_sines=[3, 20], length=0.05, amplitude_ratio=0.8,
                        n_runs=8, seed=7, theta0=0.3, n_steps=3000, resync_every=700)
        assert {spec.group for (spec, _), _k in calls} == {1}
        assert 0 < float(alone.p.mean()) < 1
