"""Stage game and mean field: brute force on tiny games, Monte Carlo, hand-computed payoffs, and
the scenario defaults of the game's constructors."""

import dataclasses
import itertools

import numpy as np
import pytest

from cocogames.config import GameParams
from cocogames.game import StageTables
from cocogames.game.reference import ReferenceSolver, mean_field, softmax_feasible
from cocogames.game.stage import StageGame, expected_max_coverage, neighbourhoods
from cocogames.models.channel import rss_between_dbm
from cocogames.models.dynamics import acceleration_grid
from cocogames.models.roi import Roi

COARSE = acceleration_grid(3.0, 3.0)  # 3 x 3 actions keep brute force small


def _random_state(seed, n):
    """``(pos, vel)`` of n moving UAVs within ~50 m."""
    rng = np.random.default_rng(seed)
    pos = np.column_stack([rng.normal(0, 25, (n, 2)), np.full(n, 20.0)])
    vel = np.column_stack([rng.uniform(-4, 4, (n, 2)), np.zeros(n)])
    return pos, vel


def _random_game(seed, n, coverage, roi, settle="none", hop_counts=None):
    pos, vel = _random_state(seed, n)
    if hop_counts is None:
        hop_counts = np.ones((n, n)) - np.eye(n)
    return StageGame.build(pos, vel, roi, hop_counts, coverage, accelerations=COARSE,
                           settle=settle)


def _brute_expected_payoffs(game, i, marginals):
    """E_{Q-i}[M_i(a, x-i)] by enumerating every joint action of the other players."""
    n, a_n = game.n_players, game.n_actions
    others = [j for j in range(n) if j != i]
    out = np.zeros(a_n)
    for a in range(a_n):
        for combo in itertools.product(range(a_n), repeat=len(others)):
            x = np.empty(n, dtype=int)
            x[i] = a
            x[others] = combo
            p = np.prod([marginals[j][x[j]] for j in others])
            if p > 0:
                out[a] += p * game.payoff(i, x)
    return out


@pytest.mark.parametrize("coverage", ["expected", "fixed"])
@pytest.mark.parametrize("n", [2, 3, 4])
def test_mean_field_is_a_fixed_point_by_brute_force(coverage, n, small_roi):
    """Oracle: brute-force enumeration of payoff() over all joint actions. At the returned
    marginals, log Q_i = E[M_i] - log Z_i (residual < 1e-6) and argmax Q_i is a best response
    (gap 0), for every player, in both coverage modes."""
    game = _random_game(10 + n, n, coverage, small_roi)
    res = mean_field(game, tol=1e-10, max_sweeps=500, rest_tolerance=0.0)
    assert res.converged
    for i in range(n):
        e = _brute_expected_payoffs(game, i, res.marginals)
        np.testing.assert_allclose(e, game.expected_payoffs(i, res.marginals), atol=1e-9)
        feas = game.feasible[i]
        q_fixed_point = softmax_feasible(e, feas)
        assert np.max(np.abs(np.log(res.marginals[i][feas]) - np.log(q_fixed_point[feas]))) < 1e-6
        assert e[feas].max() - e[res.actions[i]] == pytest.approx(0.0, abs=1e-12)
    assert res.residual < 1e-6
    assert res.best_response_gap == 0.0


def test_expected_mode_matches_monte_carlo(small_roi):
    """Oracle: sampling neighbour actions from their marginals; the sample mean of the
    coverage term converges to expected_coverage within 5 standard errors."""
    game = _random_game(3, 4, "expected", small_roi)
    rng = np.random.default_rng(0)
    q = [softmax_feasible(rng.normal(0, 1, game.n_actions), f) for f in game.feasible]
    exact = game.expected_coverage(0, q)
    n_samples = 20000
    draws = np.stack([rng.choice(game.n_actions, size=n_samples, p=q[j]) for j in (1, 2, 3)])
    nb_best = np.max(np.stack([game.fields[j][draws[k]] for k, j in enumerate((1, 2, 3))]),
                     axis=0)                                       # [S, R]
    for a in range(game.n_actions):
        samples = np.maximum(game.fields[0][a], nb_best) @ game.weights
        se = samples.std() / np.sqrt(n_samples)
        assert abs(samples.mean() - exact[a]) < 5 * se + 1e-9


def test_expected_max_with_degenerate_marginals_is_the_plain_max(small_roi):
    """Oracle: with point-mass neighbour marginals the expectation is the deterministic max."""
    rng = np.random.default_rng(1)
    own = rng.normal(-80, 5, (4, 7))
    others = rng.normal(-80, 5, (2, 3, 7))
    probs = np.zeros((2, 3))
    probs[0, 2] = probs[1, 0] = 1.0
    w = np.full(7, 1 / 7)
    expected = np.maximum(own, np.maximum(others[0, 2], others[1, 0])) @ w
    np.testing.assert_allclose(expected_max_coverage(own, others, probs, w), expected)


def test_payoff_by_hand_for_two_uavs_and_one_cell():
    """Oracle: a hand-built ROI of one cell;
    M_0 = alpha_a * max(RSS_0, RSS_1) + alpha_b * RSS_01."""
    roi = Roi(mean=np.zeros(2), cov=np.eye(2) * 100, threshold=5.991,
              cells=np.array([[0.0, 0.0]]), weights=np.array([1.0]), cell_size=10.0)
    pos = np.array([[10.0, 0.0, 20.0], [40.0, 0.0, 20.0]])
    vel = np.zeros((2, 3))
    zero = np.array([[0.0, 0.0]])
    game = StageGame.build(pos, vel, roi, np.array([[0, 1], [1, 0.0]]), "expected",
                           accelerations=zero, alpha_b=0.5, settle="none")
    cell = np.array([0.0, 0.0, 1.5])
    r0, r1 = rss_between_dbm(pos[0], cell), rss_between_dbm(pos[1], cell)
    expected = max(r0, r1) + 0.5 * rss_between_dbm(pos[0], pos[1])
    assert game.payoff(0, [0, 0]) == pytest.approx(expected)


def test_isolated_player_maximises_its_own_coverage(small_roi):
    """Oracle: with N_i empty the coverage term is sum_r psi_R(c_i(a), r) p(r), computed
    directly."""
    game = _random_game(5, 2, "expected", small_roi,
                        hop_counts=np.array([[0, np.inf], [np.inf, 0]]))
    assert len(game.neighbours[0]) == 0
    direct = game.fields[0] @ game.weights
    np.testing.assert_allclose(game.expected_payoffs(0, [None, None]), direct)


def test_candidates_are_one_stage_predictions(small_roi):
    """Oracle: p' = p + v tau + a tau² / 2 on the 7 x 7 grid, computed by hand for one action."""
    pos = np.array([[1.0, 2.0, 20.0]])
    vel = np.array([[0.5, -1.0, 0.0]])
    game = StageGame.build(pos, vel, small_roi, np.zeros((1, 1)), "fixed", tau=2.0)
    a = np.flatnonzero((game.accelerations == [3.0, -1.0]).all(axis=1))[0]
    np.testing.assert_allclose(game.candidates[0][a], [1 + 1 + 6, 2 - 2 - 2, 20.0])
    np.testing.assert_allclose(game.velocities[0][a], [0.5 + 6, -1 - 2, 0.0])


def test_neighbourhoods_follow_the_hop_limit():
    """Oracle: a hand-written hop matrix of a 4-node line."""
    hop_counts = np.array([[0, 1, 2, 3], [1, 0, 1, 2], [2, 1, 0, 1], [3, 2, 1, 0]], dtype=float)
    nb = neighbourhoods(hop_counts, 2)
    assert [list(x) for x in nb] == [[1, 2], [0, 2, 3], [0, 1, 3], [1, 2]]


def test_rest_tolerance_prefers_coming_to_rest(small_roi):
    """Oracle: when every action has the same payoff (alpha 0), a positive tolerance picks the
    action whose predicted velocity is closest to zero."""
    pos = np.array([[0.0, 0.0, 20.0]])
    vel = np.array([[2.0, -1.0, 0.0]])
    game = StageGame.build(pos, vel, small_roi, np.zeros((1, 1)), "fixed", alpha_a=0.0,
                           alpha_b=0.0, settle="none")
    res = mean_field(game, rest_tolerance=0.01)
    np.testing.assert_allclose(game.accelerations[res.actions[0]], [-2.0, 1.0])


def _assert_same_games(a: StageGame, b: StageGame):
    """Every data field of two stage games equal (caches excluded)."""
    for f in dataclasses.fields(StageGame):
        if f.name.startswith("_"):
            continue
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, list):
            assert len(x) == len(y), f.name
            for u, v in zip(x, y, strict=True):
                np.testing.assert_array_equal(u, v, err_msg=f.name)
        elif isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        else:
            assert x == y, f.name


def test_stage_game_with_no_options_is_the_scenario_default_game(small_roi):
    """Oracle: the game built from GameParams() defaults through the solver interface,
    StageGame.from_local(StageTables.build(..., GameParams()).local_game(...)). StageGame.build
    with no keyword options must give the same fields (coverage, hop limit via the
    neighbourhoods, weights, settle via the evaluation points, effort) and the same expected
    payoffs; mean_field with no options must give ReferenceSolver's answer with GameParams()
    (tol, sweep cap, rest tolerance)."""
    n = 5
    pos, vel = _random_state(2, n)
    line = np.arange(n)
    hop_counts = np.abs(line[:, None] - line[None, :]).astype(float)  # 0 and 4 are 4 hops apart
    members = np.arange(n)
    default = StageGame.build(pos, vel, small_roi, hop_counts)
    tables = StageTables.build(pos, vel, small_roi, hop_counts, GameParams())
    assert tables.game == GameParams()
    assert StageTables.build(pos, vel, small_roi, hop_counts).game == GameParams()
    local = tables.local_game(members)
    scenario = StageGame.from_local(local)
    _assert_same_games(default, scenario)
    # the defaults are in effect, not a coincidence of two plain games
    assert default.coverage == GameParams().coverage
    assert [list(x) for x in default.neighbours] == [
        list(x) for x in neighbourhoods(hop_counts, GameParams().hop_limit)]
    assert 4 not in default.neighbours[0]
    if "braking" in GameParams().settle:
        assert not np.allclose(np.array(default.eval_positions), np.array(default.candidates))
    rng = np.random.default_rng(0)
    q = [softmax_feasible(rng.normal(0, 1, default.n_actions), f) for f in default.feasible]
    for i in range(n):
        np.testing.assert_array_equal(default.expected_payoffs(i, q),
                                      scenario.expected_payoffs(i, q))
    ref = mean_field(default)
    via_solver = ReferenceSolver().solve(local)
    np.testing.assert_array_equal(ref.marginals, via_solver.marginals)
    np.testing.assert_array_equal(ref.actions, via_solver.actions)
    assert (ref.sweeps, ref.converged) == (via_solver.sweeps, via_solver.converged)


def test_auto_horizon_is_where_rss_plus_some_sigmas_meets_the_sensitivity():
    """Oracle: hand value, d = d0 10^((T0 - L0 + s sigma - S) / (10 n)): 451.06 m with the SPEC
    channel and the default s = 5, 189.28 m with s = 3; "none" is infinite, a number is
    itself; bad values are refused in one line."""
    from cocogames.config import ChannelParams, ConfigError
    assert GameParams().horizon == "auto"
    for sigmas, want in ((5.0, 451.06), (3.0, 189.28)):
        d = 10 ** ((16.0206 - 46.6777 + sigmas * np.sqrt(32.0) + 82.0) / 30.0)
        assert GameParams(horizon_sigmas=sigmas).horizon_m() == pytest.approx(d, rel=1e-12)
        assert d == pytest.approx(want, abs=0.01)
    ch = ChannelParams(fading_var_db2=0.0)
    assert GameParams().horizon_m(ch) == pytest.approx(10 ** ((16.0206 - 46.6777 + 82) / 30))
    assert GameParams(horizon="none").horizon_m() == np.inf
    assert GameParams(horizon=250).horizon_m() == 250.0
    for key, bad in (("horizon", "far"), ("horizon", -5.0), ("horizon", 0), ("horizon", True),
                     ("horizon_sigmas", -1.0)):
        with pytest.raises(ConfigError, match=rf"^game\.{key}: ") as err:
            GameParams(**{key: bad})
        assert "\n" not in str(err.value)


@pytest.mark.golden
def test_horizon_mask_is_the_cells_near_some_candidate(small_roi):
    """Oracle: brute force over every cell and every feasible or coasting candidate; the
    reference's coverage under a horizon is the sum over those cells only."""
    pos, vel = _random_state(4, 3)
    vel[0] = [6.0, 0.0, 0.0]  # over the limit: some actions infeasible
    h = 30.0
    game = StageGame.build(pos, vel, small_roi, np.ones((3, 3)) - np.eye(3), "fixed",
                           accelerations=COARSE, horizon=h)
    cells = small_roi.cells_3d(1.5)
    for i in range(3):
        use = game.feasible[i].copy()
        use[game.coast_action] = True
        d = np.linalg.norm(game.eval_positions[i][use][:, None] - cells[None], axis=-1)
        np.testing.assert_array_equal(game.in_horizon[i], (d <= h).any(axis=0))
        m = game.in_horizon[i]
        nb = game.neighbours[i]
        best = np.maximum(game.fields[i][:, m], game.fields[nb, game.coast_action][:, m].max(0))
        np.testing.assert_allclose(game.fixed_coverage(i), best @ small_roi.weights[m],
                                   rtol=0, atol=1e-12)
    assert not game.in_horizon.all()


@pytest.mark.golden
def test_payoff_at_positions_under_a_horizon_is_the_brute_force_sum():
    """Oracle: brute force, M_i = alpha_a sum over the cells within h of some member of
    {i} ∪ N_i of the members' best RSS, plus alpha_b times the pairwise RSS; with no cell
    beyond reach the same floats as without a horizon."""
    from cocogames.game.stage import payoff_at_positions
    rng = np.random.default_rng(1)
    for _ in range(15):
        n = int(rng.integers(1, 10))
        pos = np.column_stack([rng.normal(0, 120, (n, 2)), np.full(n, 20.0)])
        roi = Roi.from_ue_positions(rng.normal(0, 1, (6, 2)) * [150, 80])
        nbs = [np.flatnonzero((rng.random(n) < 0.4) & (np.arange(n) != i)) for i in range(n)]
        h = float(rng.choice([30.0, 80.0, 189.0]))
        cells = roi.cells_3d(1.5)
        f = rss_between_dbm(pos[:, None], cells[None])
        d = np.linalg.norm(pos[:, None] - cells[None], axis=-1)
        want = []
        for i in range(n):
            g = np.concatenate([[i], nbs[i]]).astype(int)
            m = d[g].min(axis=0) <= h
            want.append(f[g][:, m].max(axis=0) @ roi.weights[m]
                        + 0.001 * rss_between_dbm(pos[i], pos[nbs[i]]).sum())
        got = payoff_at_positions(pos, roi, nbs, horizon=h)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(payoff_at_positions(pos, roi, nbs, horizon=1e5),
                                      payoff_at_positions(pos, roi, nbs))


def _lone_uav_game(small_roi, alpha_a):
    """One UAV at rest 30 m off the ROI's centre, coverage weighted by ``alpha_a`` (a ROI
    weight shrunk as 1/n shrinks every payoff difference the same way), no pairwise term."""
    pos = np.array([[small_roi.mean[0] + 30.0, small_roi.mean[1], 20.0]])
    return StageGame.build(pos, np.zeros((1, 3)), small_roi, np.zeros((1, 1)), "fixed",
                           alpha_a=alpha_a, alpha_b=0.0, settle="braking")


def test_relative_rest_rule_moves_where_the_absolute_rule_rests(small_roi):
    """Oracle: a hand-made game whose whole payoff range (max - min over the UAV's actions)
    is below 0.02 dB: under the absolute rule every action ties, so the UAV rests (action
    (0, 0), its velocity is already 0); under the relative rule rest is more than 40 % of
    the range below the best, so it moves toward the ROI's centre (-x) with an action within
    40 % of the range of the best (the rule's definition, from the payoffs by hand)."""
    game = _lone_uav_game(small_roi, alpha_a=1e-3)
    exp = game.expected_payoffs(0, [np.ones(game.n_actions) / game.n_actions])
    assert exp.max() - exp.min() < 0.02  # the premise: the absolute tolerance covers all
    old = mean_field(game, rest_tolerance=0.02, rest_rule="absolute")
    new = mean_field(game, rest_tolerance=0.4, rest_rule="relative")
    np.testing.assert_array_equal(game.accelerations[old.actions[0]], [0.0, 0.0])
    a = game.accelerations[new.actions[0]]
    assert a[0] < 0
    rest = int(np.flatnonzero((game.accelerations == 0).all(axis=1))[0])
    assert exp[rest] < exp.max() - 0.4 * (exp.max() - exp.min())
    assert exp[new.actions[0]] >= exp.max() - 0.4 * (exp.max() - exp.min()) - 1e-12


def test_rest_rules_agree_at_the_optimum_and_the_relative_one_is_scale_free(small_roi):
    """Oracle: a UAV at rest over the ROI's weighted centre is at its best already (every
    action moves it off the peak of the coverage), so both rules keep it at rest (action
    (0, 0)); and the relative rule takes the same action whatever the payoffs' scale, here
    off the centre (an invariant: for a lone player log Q = E[M] - log Z scales with
    alpha_a, and so does its payoff range)."""
    pos = np.array([[*np.average(small_roi.cells, axis=0, weights=small_roi.weights), 20.0]])
    game = StageGame.build(pos, np.zeros((1, 3)), small_roi, np.zeros((1, 1)), "fixed",
                           alpha_a=1.0, alpha_b=0.0, settle="braking")
    old = mean_field(game, rest_tolerance=0.02, rest_rule="absolute")
    new = mean_field(game, rest_tolerance=0.4, rest_rule="relative")
    np.testing.assert_array_equal(game.accelerations[old.actions[0]], [0.0, 0.0])
    assert old.actions[0] == new.actions[0]
    ref = mean_field(_lone_uav_game(small_roi, alpha_a=1.0), rest_tolerance=0.4,
                     rest_rule="relative")
    for scale in (1e-2, 1e-4):
        small = mean_field(_lone_uav_game(small_roi, alpha_a=scale), rest_tolerance=0.4,
                           rest_rule="relative")
        assert small.actions[0] == ref.actions[0]


def test_rest_rule_is_decided_by_the_preset_and_checked():
    """Oracle: the documented defaults (absolute for the paper's presets and the city, whose
    scale invariance comes from its coverage norm; relative for scale, with the reach norm
    and the mean pairwise term), an explicit key wins, and a bad value is a one-line error
    naming the key."""
    from cocogames.config import ConfigError, Scenario
    assert Scenario().game.rest_rule == "absolute"
    assert Scenario(preset="moving").game.rest_rule == "absolute"
    assert Scenario(preset="scale").game.rest_rule == "relative"
    assert Scenario(preset="city").game.rest_rule == "absolute"
    assert Scenario(game=GameParams(rest_rule="relative")).game.rest_rule == "relative"
    assert Scenario(preset="city", game=GameParams(rest_rule="relative")).with_preset(
        "stationary").game.rest_rule == "absolute"
    with pytest.raises(ConfigError, match="game.rest_rule"):
        GameParams(rest_rule="scaled")
    with pytest.raises(ConfigError, match="game.rest_fraction"):
        GameParams(rest_fraction=1.0)
