"""The fast solver (cocogames.game.fast) gives the reference path's answers.

Random instances: 1-7 players scattered over ~100 m, moving, random (possibly asymmetric,
partly unreachable) hop matrices, ROIs from random UEs; both coverage modes, settle "none" and
"braking", rest tolerance 0 and > 0. Marginals must agree to 1e-9, actions and sweep counts
exactly.

The reference answer is built independently of the stage tables wherever possible:
``mean_field(StageGame.build(...))`` over the members' own states, against
``FastSolver().solve(StageTables.build(...).local_game(members), prepared)``.
"""

import numpy as np
import pytest

from cocogames.config import ChannelParams, GameParams, Scenario, scale_scenario
from cocogames.controllers.coco import CocoController
from cocogames.game import StageTables, make_solver
from cocogames.game.fast import FastSolver
from cocogames.game.reference import ReferenceSolver, mean_field
from cocogames.game.stage import StageGame, neighbourhoods
from cocogames.models.dynamics import Vertical, action_grid
from cocogames.models.roi import Roi
from cocogames.sim.simulator import simulate


def random_instance(seed):
    """``(pos, vel, roi, hop_counts)`` of a random swarm of 1-7 UAVs."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 8))
    pos = np.column_stack([rng.normal(0, 40, (n, 2)), np.full(n, 20.0)])
    vel = np.column_stack([rng.uniform(-5, 5, (n, 2)), np.zeros(n)])
    roi = Roi.from_ue_positions(rng.normal(0, 1, (int(rng.integers(2, 8)), 2)) * [60, 30])
    hop_counts = rng.integers(1, 5, (n, n)).astype(float)
    hop_counts[rng.random((n, n)) < 0.2] = np.inf
    if rng.random() < 0.5:
        hop_counts = np.minimum(hop_counts, hop_counts.T)
    np.fill_diagonal(hop_counts, 0)
    return pos, vel, roi, hop_counts


def solve_fast(pos, vel, roi, hop_counts, members, params, prepare=True, **table_options):
    """The fast solver through the StageSolver interface: stage tables over the whole swarm,
    the stage-wide preparation (shared pair tables) unless ``prepare`` is false, one local
    game over ``members``."""
    tables = StageTables.build(pos, vel, roi, hop_counts, params, **table_options)
    solver = FastSolver()
    prepared = solver.prepare(tables) if prepare else None
    return solver.solve(tables.local_game(members), prepared)


def assert_same(ref, fast):
    assert ref.sweeps == fast.sweeps
    assert ref.converged == fast.converged
    np.testing.assert_array_equal(ref.actions, fast.actions)
    assert np.shape(ref.marginals) == np.shape(fast.marginals)
    for a, b in zip(ref.marginals, fast.marginals, strict=True):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-9)
    assert fast.residual == pytest.approx(ref.residual, abs=1e-7)
    assert fast.best_response_gap == pytest.approx(ref.best_response_gap, abs=1e-7)


@pytest.mark.golden
@pytest.mark.parametrize("coverage", ["expected", "fixed"])
@pytest.mark.parametrize("settle", ["none", "braking"])
@pytest.mark.parametrize("rest_tolerance", [0.0, 0.05])
def test_fast_matches_reference_on_random_instances(coverage, settle, rest_tolerance):
    """Oracle: the reference path, mean_field(StageGame.build(...)) with the same settings;
    marginals to 1e-9, actions, sweeps and convergence exactly, diagnostics to 1e-7."""
    for seed in range(12):
        pos, vel, roi, hop_counts = random_instance(seed)
        ref = mean_field(StageGame.build(pos, vel, roi, hop_counts, coverage, settle=settle),
                         rest_tolerance=rest_tolerance)
        params = GameParams(coverage=coverage, settle=settle, rest_tolerance_db=rest_tolerance)
        fast = solve_fast(pos, vel, roi, hop_counts, np.arange(len(pos)), params)
        assert_same(ref, fast)


@pytest.mark.golden
@pytest.mark.parametrize("coverage", ["expected", "fixed"])
def test_fast_matches_reference_with_effort_and_a_coarse_action_grid(coverage):
    """Oracle: the reference path, mean_field(StageGame.build(...)) with settle
    "braking+effort", effort weight 0.05 and a 3 x 3 action grid; marginals to 1e-9, actions
    and sweeps exactly."""
    accels = np.array([[a, b] for a in (-2.0, 0.0, 2.0) for b in (-2.0, 0.0, 2.0)])
    for seed in range(12, 20):
        pos, vel, roi, hop_counts = random_instance(seed)
        ref = mean_field(StageGame.build(pos, vel, roi, hop_counts, coverage,
                                         settle="braking+effort", effort_weight=0.05,
                                         accelerations=accels), rest_tolerance=0.0)
        params = GameParams(coverage=coverage, settle="braking+effort", effort_weight=0.05,
                            rest_tolerance_db=0.0)
        fast = solve_fast(pos, vel, roi, hop_counts, np.arange(len(pos)), params,
                          accelerations=accels)
        assert_same(ref, fast)


@pytest.mark.golden
def test_fast_matches_reference_on_a_dense_clique_with_many_cells():
    """Oracle: the reference path, mean_field(StageGame.build(...)). Many contested cells and
    neighbours per cell, so the sorted supports are exercised (n_contested > 0)."""
    rng = np.random.default_rng(3)
    pos = np.column_stack([rng.uniform(-15, 15, (9, 2)), np.full(9, 20.0)])
    vel = np.column_stack([rng.uniform(-3, 3, (9, 2)), np.zeros(9)])
    roi = Roi.from_ue_positions(rng.normal(0, 1, (20, 2)) * [40, 40])
    hop_counts = np.ones((9, 9)) - np.eye(9)
    for coverage in ("expected", "fixed"):
        ref = mean_field(StageGame.build(pos, vel, roi, hop_counts, coverage, settle="braking"),
                         rest_tolerance=0.0)
        params = GameParams(coverage=coverage, settle="braking", rest_tolerance_db=0.0)
        fast = solve_fast(pos, vel, roi, hop_counts, np.arange(9), params)
        assert_same(ref, fast)
        assert fast.extra["n_contested"] > 0


@pytest.mark.golden
@pytest.mark.parametrize("prepare", [True, False])
def test_fast_handles_members_subset_in_player_order(prepare):
    """Oracle: the reference path on the members' own states and hop counts,
    mean_field(StageGame.build(pos[members], ...)). A local game over a subset of the swarm,
    in V_i order (i first), with the stage's shared pair tables (prepared) and with per-game
    ones (no preparation)."""
    pos, vel, roi, _ = random_instance(5)
    pos = np.vstack([pos, pos + [30.0, -20.0, 0.0]])
    vel = np.vstack([vel, -vel])
    n = len(pos)
    hop_counts = np.ones((n, n)) * 2 - 2 * np.eye(n)
    members = np.array([3, 0, 1, 5])[: n]
    sub = hop_counts[np.ix_(members, members)]
    ref = mean_field(StageGame.build(pos[members], vel[members], roi, sub, "expected",
                                     settle="braking"), rest_tolerance=0.0)
    params = GameParams(coverage="expected", settle="braking", rest_tolerance_db=0.0)
    fast = solve_fast(pos, vel, roi, hop_counts, members, params, prepare=prepare)
    assert_same(ref, fast)


@pytest.mark.golden
@pytest.mark.parametrize("coverage", ["expected", "fixed"])
def test_fast_and_reference_solvers_agree_on_every_local_game(coverage):
    """Oracle: ReferenceSolver (StageGame.from_local + mean_field) on the same StageTables.
    Every UAV's local game V_i = {i} ∪ N_i of random swarms, solvers from the registry
    (make_solver), one preparation per stage; marginals to 1e-9, actions and sweeps
    exactly."""
    fast_solver, ref_solver = make_solver("fast"), make_solver("reference")
    assert isinstance(fast_solver, FastSolver) and isinstance(ref_solver, ReferenceSolver)
    for seed in range(20, 28):
        pos, vel, roi, hop_counts = random_instance(seed)
        params = GameParams(coverage=coverage)
        tables = StageTables.build(pos, vel, roi, hop_counts, params)
        fast_prep, ref_prep = fast_solver.prepare(tables), ref_solver.prepare(tables)
        for i, nb in enumerate(neighbourhoods(hop_counts, params.hop_limit)):
            game = tables.local_game(np.concatenate([[i], nb]))
            assert_same(ref_solver.solve(game, ref_prep), fast_solver.solve(game, fast_prep))


@pytest.mark.golden
@pytest.mark.parametrize("solve", ["distributed", "centralized"])
def test_simulation_is_the_same_with_both_solvers(solve):
    """Oracle: the same scenario simulated with the reference solver; trajectories and
    RSS to 1e-9, sweep counts exactly."""
    sc = Scenario(duration=6.0, swarm=Scenario().swarm, game=Scenario().game).replace(
        game__solve=solve)
    fast = simulate(sc)
    ref = simulate(sc.replace(game__solver="reference"))
    np.testing.assert_allclose(fast.trajectory[["x", "y", "vx", "vy"]].to_numpy(),
                               ref.trajectory[["x", "y", "vx", "vy"]].to_numpy(), atol=1e-9)
    np.testing.assert_allclose(fast.metrics["avg_ue_rss_dbm"], ref.metrics["avg_ue_rss_dbm"],
                               atol=1e-9)
    assert (fast.metrics["sweeps"] == ref.metrics["sweeps"]).all()


@pytest.mark.golden
def test_disk_controller_is_the_same_with_both_solvers():
    """Oracle: the disk baseline simulated with the reference solver; positions to 1e-9."""
    sc = Scenario(duration=4.0, controller="disk")
    fast = simulate(sc)
    ref = simulate(sc.replace(game__solver="reference"))
    np.testing.assert_allclose(fast.trajectory[["x", "y"]].to_numpy(),
                               ref.trajectory[["x", "y"]].to_numpy(), atol=1e-9)


def test_controller_picks_and_rejects_solvers_by_name():
    """Oracle: the registry's names; GameParams.solver "reference" gives a ReferenceSolver,
    the default a FastSolver, an instance passed in is used as it is, and an unknown name is a
    ValueError naming the solver key."""
    assert isinstance(CocoController().solver, FastSolver)
    assert isinstance(CocoController(GameParams(solver="reference")).solver, ReferenceSolver)
    mine = ReferenceSolver()
    assert CocoController(solver=mine).solver is mine
    with pytest.raises(ValueError, match="solver"):
        CocoController(GameParams(solver="gpu"))


def test_scale_preset_grows_with_n():
    """Oracle: the preset's documented scaling: n UEs, spread ∝ sqrt(n), 50 m spacing, about
    25 ROI cells per UAV."""
    small, big = scale_scenario(8), scale_scenario(200)
    assert small.preset == big.preset == "scale"
    assert (small.ues.n_ues, big.ues.n_ues) == (8, 200)
    assert big.ues.spread[0] / small.ues.spread[0] == pytest.approx(np.sqrt(200 / 8))
    assert big.swarm.spacing == small.swarm.spacing == 50.0
    roi = Roi.from_ue_positions(np.random.default_rng(0).normal(0, 1, (4000, 2))
                                * np.asarray(big.ues.spread))
    assert roi.n_cells / 200 == pytest.approx(25, rel=0.15)  # ~ spacing² per UAV


@pytest.mark.golden
def test_tiled_classification_equals_the_per_cell_one():
    """Oracle: the plain per-cell classification _classify; the tiled one must give the
    same class for every player and cell."""
    from cocogames.game.fast import _classify, _classify_tiled
    for seed in range(10):
        pos, vel, roi, hop_counts = random_instance(seed)
        tables = StageTables.build(pos, vel, roi, hop_counts, GameParams(settle="braking"))
        t = FastSolver().prepare(tables)
        nbs = neighbourhoods(hop_counts, 3)
        ptr = np.concatenate([[0], np.cumsum([len(x) for x in nbs])]).astype(np.int64)
        idx = (np.concatenate(nbs) if ptr[-1] else np.zeros(0)).astype(np.int64)
        c = [np.ascontiguousarray(t.centres[:, i]) for i in range(3)]
        plain = _classify(t.cells, 1.5, *c, t.radii, ptr, idx)
        tiled = _classify_tiled(t.cells, *t.tiles, 1.5, *c, t.radii, ptr, idx, *c, t.radii)
        np.testing.assert_array_equal(plain, tiled)


def _best_actions_per_player(q, velocities, accelerations, rest_tolerance, rule="absolute"):
    """The executed actions one player at a time: the tied set (log Q within the tolerance of
    the max, or Q within 1e-12 of it at tolerance 0; with the relative rule the tolerance
    times the player's range of log Q over its actions with Q > 0), then a lexsort of it by
    predicted speed (rounded to 1e-9), then |a|², then index."""
    effort = np.einsum("ak,ak->a", accelerations, accelerations)
    out = np.empty(len(q), dtype=int)
    for i, qi in enumerate(q):
        if rest_tolerance > 0:
            with np.errstate(divide="ignore"):
                logq = np.log(qi)
            width = rest_tolerance
            if rule == "relative":
                width *= logq.max() - logq[qi > 0].min()
            ties = np.flatnonzero(logq >= logq.max() - width)
        else:
            ties = np.flatnonzero(qi >= qi.max() - 1e-12)
        v = velocities[i][ties]
        speed = np.round(np.einsum("ak,ak->a", v, v), 9)
        out[i] = ties[np.lexsort((effort[ties], speed))[0]]
    return out


@pytest.mark.golden
def test_best_actions_break_ties_like_a_per_player_loop():
    """Oracle: a hand-written per-player loop (lexsort over each player's tied set by speed,
    then |a|, then index). Random marginals with many exact ties and integer velocities (many
    equal speeds), tolerances 0, 0.01 and 0.5 dB, and the relative rule at 0, 0.1 and 0.4."""
    from cocogames.game.solver import best_actions
    from cocogames.models.dynamics import acceleration_grid
    rng = np.random.default_rng(0)
    accels = acceleration_grid()
    for _ in range(200):
        P = int(rng.integers(1, 6))
        vel = np.concatenate([rng.integers(-4, 5, (P, 49, 2)).astype(float),
                              np.zeros((P, 49, 1))], axis=2)
        q = rng.choice([0.0, 0.5, 1.0, 1.0 + 1e-3], size=(P, 49))  # many exact ties
        q[:, 0] += 1e-9
        q /= q.sum(axis=1, keepdims=True)
        for tol in (0.0, 0.01, 0.5):
            np.testing.assert_array_equal(best_actions(q, vel, accels, tol),
                                          _best_actions_per_player(q, vel, accels, tol))
        for frac in (0.0, 0.1, 0.4):  # the relative rule of issue 24
            np.testing.assert_array_equal(
                best_actions(q, vel, accels, frac, "relative"),
                _best_actions_per_player(q, vel, accels, frac, "relative"))


@pytest.mark.golden
def test_thread_pool_gives_the_same_run():
    """Oracle: the single-threaded run of the same scenario; 40 UAVs make 40 local games per
    stage, above the pool's threshold, and the trajectories must agree bit for bit."""
    import pandas as pd

    from cocogames import simulate

    sc = scale_scenario(40).replace(duration=3.0)
    assert 40 >= CocoController.MIN_GAMES_FOR_THREADS
    one = simulate(sc.replace(game__threads=1))
    two = simulate(sc.replace(game__threads=2))
    pd.testing.assert_frame_equal(one.trajectory, two.trajectory)


@pytest.mark.golden
@pytest.mark.parametrize("coverage", ["expected", "fixed"])
@pytest.mark.parametrize("horizon", ["none", 60.0, 25.0])
def test_fast_matches_reference_with_a_coverage_horizon(coverage, horizon, monkeypatch):
    """Oracle: the reference path with the same horizon, mean_field(StageGame.build(...,
    horizon=...)), whose coverage sums over each player's cells within the horizon; marginals
    to 1e-9, same actions. The finite horizons drop cells (checked), so the fast path's crop
    to the box of the members' horizon discs, its per-cell horizon test and its per-belief
    totals (a player's own cells as its total less the cells it cedes; counted) are
    exercised."""
    from cocogames.game import fast
    totals = []
    real = fast.FastStage.horizon_total
    monkeypatch.setattr(fast.FastStage, "horizon_total",
                        lambda self, *a: totals.append(1) or real(self, *a))
    dropped = 0
    for seed in range(12):
        pos, vel, roi, hop_counts = random_instance(seed)
        game = StageGame.build(pos, vel, roi, hop_counts, coverage, settle="braking",
                               horizon=horizon)
        ref = mean_field(game, rest_tolerance=0.0)
        params = GameParams(coverage=coverage, settle="braking", rest_tolerance_db=0.0,
                            horizon=horizon)
        fast = solve_fast(pos, vel, roi, hop_counts, np.arange(len(pos)), params)
        assert_same(ref, fast)
        if game.in_horizon is not None:
            dropped += int((~game.in_horizon).sum())
    assert (dropped > 0) == (horizon != "none")
    assert (len(totals) > 0) == (horizon != "none")


@pytest.mark.golden
def test_a_horizon_that_drops_no_cell_gives_the_same_floats_as_none():
    """Oracle: the run without a horizon. A horizon beyond every cell changes nothing, bit for
    bit: marginals, actions and diagnostics of both solvers."""
    for seed in range(6):
        pos, vel, roi, hop_counts = random_instance(seed)
        for coverage in ("expected", "fixed"):
            far, none = (GameParams(coverage=coverage, horizon=h) for h in (1e5, "none"))
            a = solve_fast(pos, vel, roi, hop_counts, np.arange(len(pos)), far)
            b = solve_fast(pos, vel, roi, hop_counts, np.arange(len(pos)), none)
            np.testing.assert_array_equal(a.marginals, b.marginals)
            np.testing.assert_array_equal(a.actions, b.actions)
            assert (a.residual, a.best_response_gap) == (b.residual, b.best_response_gap)
            ra, rb = (mean_field(StageGame.build(pos, vel, roi, hop_counts, coverage,
                                                 horizon=h)) for h in (1e5, "none"))
            np.testing.assert_array_equal(ra.marginals, rb.marginals)


@pytest.mark.golden
def test_pair_cache_gives_the_same_floats_as_computing_each_table():
    """Oracle: the tables computed afresh (no cache). Tables kept by content and reused in
    another game, in the other orientation or after eviction are the same floats, so the
    answers do not depend on which game (or thread) computed a table first; numpy's log of
    an element does not depend on its position in the array (the cache's premise)."""
    from cocogames.config import ChannelParams
    from cocogames.game.fast import PairCache, _pair_store, _to_rss
    rng = np.random.default_rng(0)
    x = rng.uniform(1.0, 400.0, 5003)
    whole = np.log(x)
    for start, length in [(0, 1), (3, 7), (11, 49), (100, 2401), (4000, 1003)]:
        np.testing.assert_array_equal(np.log(x[start:start + length].copy()),
                                      whole[start:start + length])
    ch = ChannelParams()
    evalp = np.ascontiguousarray(rng.normal(0, 30, (6, 49, 3)))
    pu, pv = np.triu_indices(6, 1)
    fresh = _to_rss(_pair_store(evalp, pu.astype(np.int64), pv.astype(np.int64), 1.0), ch)
    cache = PairCache(max_tables=8)
    for order in (np.arange(len(pu)), np.arange(len(pu))[::-1], np.arange(len(pu))):
        np.testing.assert_array_equal(cache.tables(evalp, pu[order], pv[order], ch),
                                      fresh[order])
        np.testing.assert_array_equal(cache.tables(evalp, pv[order], pu[order], ch),
                                      fresh[order].transpose(0, 2, 1))
    assert cache.hits > 0 and len(cache._slot) <= 8
    # a cache sent to another process (pickled) arrives empty and computes the same floats
    import pickle
    copy = pickle.loads(pickle.dumps(cache))
    assert copy.max_tables == 8 and not copy._slot and copy.hits == 0
    np.testing.assert_array_equal(copy.tables(evalp, pu, pv, ch), fresh)


@pytest.mark.golden
def test_lent_pair_tables_are_the_computed_ones_and_outlive_a_flood():
    """Oracle: the tables computed afresh. A lease reads the cache's store in place: pair k
    is ``store[slots[k]]`` (transposed where ``flip[k]``), the same floats as computing it;
    its slots are not reused while it lives, however many tables are stored meanwhile, and
    are given back when it is collected; a lease larger than half the store is refused."""
    import gc

    from cocogames.config import ChannelParams
    from cocogames.game.fast import PairCache, _pair_store, _to_rss
    rng = np.random.default_rng(1)
    ch = ChannelParams()

    def fresh(evalp, pu, pv):
        return _to_rss(_pair_store(evalp, pu.astype(np.int64), pv.astype(np.int64), 1.0), ch)

    def read(lease):
        t = lease.store[lease.slots]
        return np.where(lease.flip[:, None, None], t.transpose(0, 2, 1), t)

    cache = PairCache(max_tables=16)
    evalp = np.ascontiguousarray(rng.normal(0, 30, (4, 9, 3)))
    pu, pv = np.array([0, 2, 3]), np.array([1, 0, 1])  # (2, 0) and (3, 1): flipped ids
    cache.tables(evalp, pu[:1], pv[:1], ch)  # one of the three already stored
    lease = cache.lend(evalp, pu, pv, ch)
    assert lease.flip.any() and cache._lent == 3
    np.testing.assert_array_equal(read(lease), fresh(evalp, pu, pv))
    for _ in range(5):  # 50 other tables through a store of 16 slots
        other = np.ascontiguousarray(rng.normal(0, 30, (6, 9, 3)))
        qu, qv = np.triu_indices(6, 1)
        np.testing.assert_array_equal(cache.tables(other, qu, qv, ch), fresh(other, qu, qv))
    np.testing.assert_array_equal(read(lease), fresh(evalp, pu, pv))
    assert cache.lend(evalp, *np.triu_indices(4, 1), ch) is None  # 3 + 6 > 16 / 2
    del lease
    gc.collect()
    assert cache._lent == 0 and not cache._pins.any()
    again = cache.lend(evalp, *np.triu_indices(4, 1), ch)
    np.testing.assert_array_equal(read(again), fresh(evalp, *np.triu_indices(4, 1)))


def test_leases_on_four_threads_read_their_own_tables():
    """Oracle: the tables computed afresh, and the invariant that a lent slot is not reused.
    Four threads lend and copy tables of pairs drawn from 12 beliefs through a cache of 40
    slots (evictions and refused leases all the time); every lease, read after the others
    have stored tables meanwhile, holds the computed floats, and when all are gone no slot is
    lent."""
    import gc
    import threading

    from cocogames.config import ChannelParams
    from cocogames.game.fast import PairCache, _pair_store, _to_rss
    ch = ChannelParams()
    pool = np.ascontiguousarray(np.random.default_rng(3).normal(0, 30, (12, 9, 3)))
    cache = PairCache(max_tables=40)
    bad = []

    def work(seed):
        rng = np.random.default_rng(seed)
        for _ in range(150):
            rows = rng.choice(12, size=5, replace=False)
            evalp = np.ascontiguousarray(pool[rows])
            pu, pv = np.triu_indices(5, 1)
            k = rng.integers(3, len(pu) + 1)
            pu, pv = pu[:k], pv[:k]
            fresh = _to_rss(_pair_store(evalp, pu, pv, 1.0), ch)
            lease = cache.lend(evalp, pu, pv, ch)
            got = cache.tables(evalp, pu, pv, ch) if lease is None else None
            cache.tables(evalp, pv, pu, ch)  # others' tables stored meanwhile
            if lease is not None:
                t = lease.store[lease.slots]
                got = np.where(lease.flip[:, None, None], t.transpose(0, 2, 1), t)
            if not np.array_equal(got, fresh):
                bad.append(seed)
            del lease

    threads = [threading.Thread(target=work, args=(s,)) for s in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    gc.collect()
    assert not bad and cache._lent == 0 and not cache._pins.any() and cache.hits > 0


def test_the_pair_cache_grows_with_the_swarm():
    """Oracle: hand values of 64 tables per UAV within [16 384, 65 536]. The fast solver
    told the swarm's size sizes its cache; a resized cache starts afresh, the tables lent
    before stay readable, and a pickled one keeps its size."""
    import pickle

    from cocogames.config import ChannelParams
    from cocogames.game.fast import FastSolver, _pair_store, _to_rss
    from cocogames.game.fast.pairs import cache_tables
    assert [cache_tables(n) for n in (3, 256, 1000, 4000, 10000)] == [
        16384, 16384, 64000, 65536, 65536]
    solver = FastSolver()
    ch = ChannelParams()
    evalp = np.ascontiguousarray(np.random.default_rng(2).normal(0, 30, (3, 9, 3)))
    pu, pv = np.array([0, 1]), np.array([1, 2])
    lease = solver.pair_cache.lend(evalp, pu, pv, ch)
    solver.plan_for(5)
    assert solver.pair_cache.max_tables == 16384 and solver.pair_cache._store is not None
    solver.plan_for(1000)
    assert solver.pair_cache.max_tables == 64000 and solver.pair_cache._store is None
    fresh = _to_rss(_pair_store(evalp, pu, pv, 1.0), ch)
    np.testing.assert_array_equal(lease.store[lease.slots], fresh)  # flip: none here
    np.testing.assert_array_equal(solver.pair_cache.tables(evalp, pu, pv, ch), fresh)
    assert solver.pair_cache._store.shape[0] == 64000 and solver.pair_cache.misses == 4
    assert pickle.loads(pickle.dumps(solver)).pair_cache.max_tables == 64000


@pytest.mark.parametrize("threads", [1, 2])
def test_lending_pair_tables_changes_no_decision(threads):
    """Oracle: the same run with every table copied out of the cache (two code paths in one
    process). CoCo with network information in the city preset, where each UAV's game reads
    the tables in place (on two threads, two games hold leases at once): the trajectory and
    every metric but wall times are equal, to the last bit."""
    from cocogames.config import Scenario, SwarmParams
    from cocogames.game.fast import PairCache
    from cocogames.sim import simulate
    sc = Scenario(preset="city", swarm=SwarmParams(n_uavs=24)).replace(
        controller="coco", duration=6, game__threads=threads)
    real = PairCache.lend
    lent_to = []

    def counted(self, *a):
        lease = real(self, *a)
        lent_to.append(lease is not None)
        return lease

    try:
        PairCache.lend = counted
        lent = simulate(sc)
        assert sum(lent_to) == len(lent_to) > 24  # every view's game read in place
        PairCache.lend = lambda self, *a: None
        copied = simulate(sc)
    finally:
        PairCache.lend = real
    timed = [c for c in lent.metrics.columns if c.endswith("_time_s")]
    import pandas as pd
    pd.testing.assert_frame_equal(lent.metrics.drop(columns=timed),
                                  copied.metrics.drop(columns=timed), check_exact=True)
    pd.testing.assert_frame_equal(lent.trajectory, copied.trajectory, check_exact=True)


def test_the_order_in_which_games_fill_the_pair_cache_moves_no_float():
    """Oracle: the same stages solved game by game in order (the one-thread executor) and in
    other orders through one shared copy of the stage (as a Ray worker or a second thread
    meets them, each filling the pair cache for the next): every game's result is equal to
    the last bit, the residual included. With the tables read where the cache stored them
    and the sum's order taken from the storage, a reversed order moved the residual by an
    ulp (found by tests/test_ray_swarm.py under load)."""
    import pickle

    from cocogames.controllers.executor import ThreadExecutor
    from cocogames.sim.simulator import Simulator

    class InOrder(ThreadExecutor):
        def __init__(self, order):
            super().__init__(1)
            self.order, self.solved = order, []

        def map(self, solve, shared, items):
            items = list(items)
            copy = pickle.loads(pickle.dumps(shared))  # a worker's: an empty pair cache
            got = {k: solve(copy, items[k]) for k in self.order(len(items))}
            self.solved.append([got[k] for k in range(len(items))])
            return self.solved[-1]

        def __getstate__(self):
            return {"threads": 1}

    sc = scale_scenario(16, duration=2.0)
    plain = simulate(sc).metrics["residual"].to_numpy()
    runs = []
    for order in (lambda n: range(n), lambda n: range(n)[::-1],
                  lambda n: np.random.default_rng(3).permutation(n)):
        sim = Simulator(sc)
        sim.controller.executor = executor = InOrder(order)
        res = sim.run()
        runs.append((res.metrics["residual"].to_numpy(), executor.solved))
    np.testing.assert_array_equal(runs[0][0], plain)
    for residual, solved in runs[1:]:
        np.testing.assert_array_equal(residual, plain)
        for stage, want in zip(solved, runs[0][1], strict=True):
            for (_, _, r), (_, _, w) in zip(stage, want, strict=True):
                np.testing.assert_array_equal(r.marginals, w.marginals)


# --- altitude decisions (issue 27): candidates at several altitudes -------------------------

_VERTICAL = Vertical(10.0, 80.0, 3.0)
_ACCELS_3D = action_grid(2.0, 2.0, 2.0, 2.0)  # 3 x 3 planar x 3 vertical steps: 27 actions


def random_instance_3d(seed):
    """``(pos, vel, roi, hop_counts)`` of :func:`random_instance` with every UAV at its own
    altitude (12-60 m) and climbing or descending (|vz| <= 2 m/s)."""
    pos, vel, roi, hop_counts = random_instance(seed)
    rng = np.random.default_rng(1000 + seed)
    pos[:, 2] = rng.uniform(12.0, 60.0, len(pos))
    vel[:, 2] = rng.uniform(-2.0, 2.0, len(pos))
    return pos, vel, roi, hop_counts


_A2G = ChannelParams(ue_model="al_hourani", environment="urban")


@pytest.mark.golden
@pytest.mark.parametrize("channel", ["log_distance", "al_hourani"])
@pytest.mark.parametrize("coverage", ["expected", "fixed"])
@pytest.mark.parametrize("settle", ["none", "braking"])
def test_fast_matches_reference_with_altitude_decisions(channel, coverage, settle):
    """Oracle: the reference path, mean_field(StageGame.build(...)) over the same 3D action
    set (planar grid x vertical steps) and altitude band, each UAV at its own altitude:
    marginals to 1e-9, actions, sweeps and convergence exactly. Under the air-to-ground
    channel the cell classes compare equivalent distances (distance times the excess loss at
    the elevation), under the log-distance one 3D distances; in both some cells are decided
    by the bounds alone (own-only or dropped, counted) and some are contested."""
    ch = _A2G if channel == "al_hourani" else ChannelParams()
    contested = decided = 0
    for seed in range(10):
        pos, vel, roi, hop_counts = random_instance_3d(seed)
        game = StageGame.build(pos, vel, roi, hop_counts, coverage, settle=settle,
                               accelerations=_ACCELS_3D, vertical=_VERTICAL, channel=ch)
        assert np.ptp(np.asarray(game.eval_positions)[..., 2]) > 1.0
        ref = mean_field(game, rest_tolerance=0.0)
        params = GameParams(coverage=coverage, settle=settle, rest_tolerance_db=0.0)
        fast = solve_fast(pos, vel, roi, hop_counts, np.arange(len(pos)), params,
                          accelerations=_ACCELS_3D, vertical=_VERTICAL, channel=ch)
        assert_same(ref, fast)
        n_players = len(pos)
        contested += fast.extra["n_contested"]
        decided += n_players * len(roi.weights) - fast.extra["n_contested"]
    assert contested > 0 and decided > 0


@pytest.mark.golden
@pytest.mark.parametrize("channel", ["log_distance", "al_hourani"])
@pytest.mark.parametrize("coverage", ["expected", "fixed"])
@pytest.mark.parametrize("horizon", ["auto", 40.0])
def test_fast_matches_reference_with_altitude_decisions_and_a_horizon(channel, coverage,
                                                                      horizon):
    """Oracle: the reference's local games (ReferenceSolver: StageGame.from_local +
    mean_field, the horizon at the members' largest height gap) on the same 3D StageTables,
    every UAV's local game; marginals to 1e-9, actions and sweeps exactly. The horizons drop
    cells (checked on the reference's masks), so the crop to the cylinders' box (taken at
    each cylinder's height nearest the UEs), the per-cell horizon test (3D distances, never
    equivalent ones) and the per-game horizon (air-to-ground "auto") are exercised."""
    from cocogames.game.stage import StageGame as SG
    # a sensitivity of -45 dBm makes "auto" short (47 m at a 10 m gap, 134 m at 60 m under
    # Al-Hourani urban), so each game's own horizon decides which cells it reads
    ch = ChannelParams(sensitivity_dbm=-45.0, **(
        dict(ue_model="al_hourani", environment="urban") if channel == "al_hourani" else {}))
    params = GameParams(coverage=coverage, settle="braking", horizon=horizon,
                        rest_tolerance_db=0.0)
    fast_solver, ref_solver = make_solver("fast"), make_solver("reference")
    dropped = 0
    for seed in range(30, 38):
        pos, vel, roi, hop_counts = random_instance_3d(seed)
        pos[:, :2] *= 2.5  # spread beyond the horizons
        tables = StageTables.build(pos, vel, roi, hop_counts, params,
                                   accelerations=_ACCELS_3D, vertical=_VERTICAL, channel=ch)
        fast_prep, ref_prep = fast_solver.prepare(tables), ref_solver.prepare(tables)
        for i, nb in enumerate(neighbourhoods(hop_counts, params.hop_limit)):
            game = tables.local_game(np.concatenate([[i], nb]))
            assert_same(ref_solver.solve(game, ref_prep), fast_solver.solve(game, fast_prep))
            mask = SG.from_local(game).in_horizon
            dropped += 0 if mask is None else int((~mask).sum())
    assert dropped > 0


@pytest.mark.golden
def test_simulation_with_altitude_decisions_is_the_same_with_both_solvers():
    """Oracle: the same altitude-decision scenario (Al-Hourani urban, 3 UAVs) simulated with
    the reference solver: trajectories (z and vz included) to 1e-9, the same decisions."""
    from cocogames.config import SwarmParams
    base = Scenario(duration=4.0, swarm=SwarmParams(n_uavs=3, accel_z_max=1.0,
                                                    accel_z_step=1.0),
                    channel=_A2G)
    runs = [simulate(base.replace(game__solver=s)) for s in ("reference", "fast")]
    ref, fast = (r.trajectory for r in runs)
    assert ref.shape == fast.shape
    for col in ("x", "y", "z", "vx", "vy", "vz"):
        np.testing.assert_allclose(fast[col].to_numpy(), ref[col].to_numpy(), rtol=0,
                                   atol=1e-9)
    assert ref["z"].max() - ref["z"].min() > 0.1  # the UAVs did change altitude


def test_cylinder_bounds_hold_for_every_point_by_brute_force():
    """Oracle: brute force: for random cylinders (a disc times an altitude interval) and
    receivers, the squared distance (log-distance) and the squared equivalent distance
    (Al-Hourani urban, d 10^(eta(theta)/20) at the reference's elevation) of 2000 random points
    of the cylinder, and of its extreme points, lie within the bounds the cell classes use;
    the geometric bounds hold for the 3D distance under both channels; and the RSS of an
    equivalent distance, T0 - FSPL(d_eq), is the reference's (ue_rss_between_dbm) to 1e-9."""
    from numba import njit

    from cocogames.game.fast.contested import _dist
    from cocogames.game.fast.rss import _bounds2, _geo_bounds2, _to_ue_rss, a2g_fields
    from cocogames.game.fast.structures import Candidates
    from cocogames.models.channel import ue_rss_between_dbm

    @njit
    def bounds(cand, lo, hi, zlo, zhi, ue_h):
        return _bounds2(cand, lo, hi, zlo, zhi, ue_h)

    @njit
    def geo(lo, hi, zlo, zhi, ue_h):
        return _geo_bounds2(lo, hi, zlo, zhi, ue_h)

    @njit
    def dists(cand, x, y, ue_h):
        out = np.empty(cand.pos.shape[1])
        for a in range(cand.pos.shape[1]):
            out[a] = _dist(cand, 0, a, x, y, ue_h)
        return out

    rng = np.random.default_rng(7)
    for trial in range(60):
        cx, cy = rng.uniform(-50, 50, 2)
        rho = rng.uniform(0.0, 8.0)
        zlo = rng.uniform(0.5, 60.0)
        zhi = zlo + rng.choice([0.0, rng.uniform(0.0, 20.0)])
        ue_h = rng.choice([1.5, rng.uniform(0.0, 70.0)])  # receivers below, inside, above
        r = rho * np.sqrt(rng.random(2000))
        phi = rng.uniform(0, 2 * np.pi, 2000)
        pts = np.column_stack([cx + r * np.cos(phi), cy + r * np.sin(phi),
                               rng.uniform(zlo, zhi, 2000)])
        pts[:2, 2] = zlo, zhi
        x, y = rng.uniform(-80, 80, 2)
        D = np.hypot(x - cx, y - cy)
        lo, hi = max(D - rho, 0.0), D + rho
        for fields in ({}, a2g_fields(_A2G)):
            cand = Candidates(pts[None], np.ones((1, len(pts)), bool), 0, 1.0, **fields)
            d = dists(cand, x, y, ue_h)
            b_lo, b_hi = bounds(cand, lo, hi, zlo, zhi, ue_h)
            assert (d * d >= b_lo * (1 - 1e-12) - 1e-9).all(), trial
            assert (d * d <= b_hi * (1 + 1e-12) + 1e-9).all(), trial
            if fields:  # T0 - FSPL(d_eq) is the reference's RSS
                np.testing.assert_allclose(
                    _to_ue_rss(d.copy(), _A2G, 0.0, eq=True),
                    ue_rss_between_dbm(pts, np.array([x, y, ue_h]), _A2G), rtol=0, atol=1e-9)
            g = np.sqrt(((pts - [x, y, ue_h]) ** 2).sum(axis=1))
            g_lo, g_hi = geo(lo, hi, zlo, zhi, ue_h)
            assert (g * g >= g_lo * (1 - 1e-12) - 1e-9).all() and (
                g * g <= g_hi * (1 + 1e-12) + 1e-9).all()
