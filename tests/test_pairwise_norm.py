"""``[game] pairwise_norm = "mean"`` (issue 24): each player's pairwise term divided by its
number of neighbours, so that its pull toward the neighbours does not grow with |N_i|.

Oracles:

- the definition by hand: with "mean", player i's payoff at a joint action is the paper's
  coverage plus ``alpha_b`` times the average, over its neighbours, of the RSS between the
  two candidate points (recomputed here from the channel), and every expected pairwise term
  is the paper's sum divided by |N_i|; with "sum" the same floats as the paper's game;
- an invariant: a UAV beside k coincident neighbours has the same expected payoffs under
  "mean" for k = 1, 4, 16, while under "sum" the pull grows with k until it takes the
  UAV's decision away from the UEs (the premise, computed);
- the reference solver: the fast solver's marginals to 1e-9 and the same actions, both
  coverage modes.
"""

import numpy as np
import pytest

from cocogames.config import ConfigError, GameParams, Scenario
from cocogames.game.reference import mean_field
from cocogames.game.stage import StageGame
from cocogames.models.channel import rss_between_dbm
from cocogames.models.roi import Roi
from test_fast import assert_same, random_instance, solve_fast
from test_horizon_bound import _marginals


def _build(pos, vel, roi, hop, coverage, norm, **kw):
    return StageGame.build(pos, vel, roi, hop, coverage, settle="braking", pairwise_norm=norm,
                           **kw)


@pytest.mark.parametrize("coverage", ["fixed", "expected"])
def test_mean_norm_averages_each_players_pairwise_term_over_its_neighbours(coverage):
    rng = np.random.default_rng(24)
    checked = 0
    for seed in range(12):
        pos, vel, roi, hop = random_instance(seed)
        plain = _build(pos, vel, roi, hop, coverage, "sum")
        mean = _build(pos, vel, roi, hop, coverage, "mean")
        q = _marginals(plain, rng)
        x = np.array([int(rng.choice(np.flatnonzero(f))) for f in plain.feasible])
        for i in range(plain.n_players):
            nb = plain.neighbours[i]
            np.testing.assert_array_equal(plain.expected_pairwise(i, q),
                                          sum((plain.pair_table(i, j) @ q[j] for j in nb),
                                              np.zeros(plain.n_actions)))
            if len(nb) == 0:
                np.testing.assert_array_equal(mean.expected_payoffs(i, q),
                                              plain.expected_payoffs(i, q))
                continue
            np.testing.assert_allclose(mean.expected_pairwise(i, q),
                                       plain.expected_pairwise(i, q) / len(nb), rtol=1e-12)
            # the payoff at a joint action, by hand from the channel
            e = [np.asarray(plain.eval_positions[j])[x[j]] for j in range(plain.n_players)]
            pair = np.mean([rss_between_dbm(e[i], e[j], plain.channel) for j in nb])
            cov = plain.payoff(i, x) - plain.alpha_b * sum(
                rss_between_dbm(e[i], e[j], plain.channel) for j in nb) + plain.effort[x[i]]
            assert mean.payoff(i, x) == pytest.approx(
                cov + mean.alpha_b * pair - mean.effort[x[i]], abs=1e-9)
            checked += 1
    assert checked > 20


def _beside_a_cluster(k, norm, alpha_b=0.05):
    """UAV 0 at rest at the origin, k UAVs coasting at rest 40 m to its -x, UEs around
    (80, 0) m: the coverage pulls UAV 0 to +x, the pairwise term to -x."""
    roi = Roi.from_ue_positions(np.random.default_rng(3).normal(0, 1, (5, 2)) * [20, 10]
                                + [80, 0])
    pos = np.vstack([[0.0, 0.0, 20.0]] + [[-40.0, 0.0, 20.0]] * k)
    hop = np.ones((k + 1, k + 1))
    np.fill_diagonal(hop, 0)
    game = _build(pos, np.zeros((k + 1, 3)), roi, hop, "fixed", norm, alpha_b=alpha_b,
                  horizon="none")
    q = [None] + [np.eye(game.n_actions)[game.coast_action]] * k
    e = game.expected_payoffs(0, q)
    best = int(np.argmax(np.where(game.feasible[0], e, -np.inf)))
    return e, game.accelerations[best]


def test_under_the_mean_norm_a_uavs_payoff_does_not_depend_on_how_many_neighbours_pull():
    mean = {k: _beside_a_cluster(k, "mean") for k in (1, 4, 16)}
    total = {k: _beside_a_cluster(k, "sum") for k in (1, 4, 16)}
    for k in (4, 16):
        np.testing.assert_allclose(mean[k][0], mean[1][0], rtol=0, atol=1e-9)
    # one neighbour: the two norms are the same game, and the UEs win (+x)
    np.testing.assert_array_equal(total[1][0], mean[1][0])
    assert total[1][1][0] > 0 and all(m[1][0] > 0 for m in mean.values())
    # 16 neighbours summed: the pull takes the decision toward the cluster (-x)
    assert total[16][1][0] < 0


@pytest.mark.golden
@pytest.mark.parametrize("coverage", ["fixed", "expected"])
def test_fast_matches_reference_with_the_mean_norm(coverage):
    games = 0
    for seed in range(16):
        pos, vel, roi, hop = random_instance(seed)
        game = _build(pos, vel, roi, hop, coverage, "mean", alpha_b=0.01)
        ref = mean_field(game, rest_tolerance=0.02)
        params = GameParams(coverage=coverage, settle="braking", rest_tolerance_db=0.02,
                            alpha_b=0.01, pairwise_norm="mean")
        assert_same(ref, solve_fast(pos, vel, roi, hop, np.arange(len(pos)), params))
        games += any(len(nb) > 1 for nb in game.neighbours)
    assert games > 3  # games where the factor is not 1


def test_pairwise_norm_is_decided_by_the_preset_and_checked():
    """"sum" (the paper's game) for stationary, moving and city, "mean" for scale; an
    explicit key wins; a bad value is a one-line error naming the key."""
    for preset in ("stationary", "moving", "city"):
        assert Scenario(preset=preset).game.pairwise_norm == "sum"
    assert Scenario(preset="scale").game.pairwise_norm == "mean"
    assert Scenario(preset="scale").with_preset("stationary").game.pairwise_norm == "sum"
    assert Scenario(game=GameParams(pairwise_norm="mean")).game.pairwise_norm == "mean"
    with pytest.raises(ConfigError, match="game.pairwise_norm"):
        GameParams(pairwise_norm="median")
