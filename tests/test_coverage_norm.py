"""``[game] coverage_norm = "reach"`` (issue 24): each player's coverage weights renormalised
over the cells within its coverage horizon, so that what one UAV's action changes does not
shrink as 1/n when the ROI grows with the swarm.

Oracles:

- the definition by hand: with the reach norm, every expected coverage of player i is the
  paper's ("roi") times 1 / (sum of the ROI weights of the cells within i's horizon, summed
  here by brute force from the cell distances); where i reaches every cell the payoffs are
  the same floats;
- an invariant: a lone UAV's decision with the reach norm does not depend on how much ROI
  weight lies beyond its horizon (a far second team of UEs with a growing share), while under
  "roi" its payoff range shrinks with that share until the rest tolerance covers it (the
  hand-made game where the old rule rests and the new one moves);
- the reference solver: the fast solver's marginals to 1e-9 and the same actions, both
  coverage modes, horizons that drop cells (counted).
"""

import dataclasses

import numpy as np
import pytest

from cocogames.config import ConfigError, GameParams, Scenario
from cocogames.game.reference import mean_field
from cocogames.game.stage import StageGame
from cocogames.models.roi import Roi
from test_fast import assert_same, random_instance, solve_fast
from test_horizon_bound import _marginals


def _in_reach(game, i, roi, horizon, ue_height=1.5):
    """Brute force: the cells within ``horizon`` m (3D) of one of i's candidate points."""
    use = np.array(game.feasible[i], dtype=bool)
    use[game.coast_action] = True
    pts = np.asarray(game.eval_positions[i])[use]
    cells = np.column_stack([roi.cells, np.full(len(roi.weights), ue_height)])
    d = np.linalg.norm(pts[:, None, :] - cells[None, :, :], axis=-1)
    return (d <= horizon).any(axis=0)


def _build(pos, vel, roi, hop, coverage, horizon, norm):
    return StageGame.build(pos, vel, roi, hop, coverage, settle="braking", horizon=horizon,
                           coverage_norm=norm)


@pytest.mark.parametrize("coverage", ["fixed", "expected"])
def test_reach_norm_divides_each_players_coverage_by_the_weight_it_reaches(coverage):
    rng = np.random.default_rng(24)
    scaled = same = 0
    for seed in range(12):
        pos, vel, roi, hop = random_instance(seed)
        for horizon in (40.0, 90.0, "none"):
            plain = _build(pos, vel, roi, hop, coverage, horizon, "roi")
            reach = _build(pos, vel, roi, hop, coverage, horizon, "reach")
            q = _marginals(plain, rng)
            for i in range(plain.n_players):
                if horizon == "none":
                    mask = np.ones(len(roi.weights), bool)
                else:
                    mask = _in_reach(plain, i, roi, horizon)
                    np.testing.assert_array_equal(mask, plain.in_horizon[i])
                a = plain.expected_coverage(i, q)
                b = reach.expected_coverage(i, q)
                if mask.all() or not mask.any():
                    np.testing.assert_array_equal(b, a)  # factor exactly 1
                    same += 1
                else:
                    np.testing.assert_allclose(b, a / roi.weights[mask].sum(), rtol=1e-12)
                    scaled += 1
    assert scaled > 0 and same > 0  # both cases met


def _two_team_roi(far_share: float) -> Roi:
    """A near team of UEs around the origin and a far one 5 km away holding ``far_share`` of
    the ROI weight: beyond every horizon of a UAV near the origin."""
    near = Roi.from_ue_positions(np.random.default_rng(3).normal(0, 1, (5, 2)) * [60, 30])
    far_cells = near.cells + [5000.0, 0.0]
    cells = np.vstack([near.cells, far_cells])
    w = np.concatenate([near.weights * (1 - far_share), near.weights * far_share])
    return dataclasses.replace(near, cells=cells, weights=w / w.sum())


def _lone_uav(roi, norm):
    """One UAV at rest 30 m off the near team's centre, horizon 451 m ("auto")."""
    pos = np.array([[roi.mean[0] + 30.0, roi.mean[1], 20.0]])
    game = StageGame.build(pos, np.zeros((1, 3)), roi, np.zeros((1, 1)), "fixed",
                           alpha_b=0.0, settle="braking", horizon="auto", coverage_norm=norm)
    return game, mean_field(game, rest_tolerance=0.02, rest_rule="absolute")


def test_a_lone_uavs_decision_under_the_reach_norm_ignores_the_weight_beyond_its_reach():
    """The old rule rests where the far share is large (its payoff range under 0.02 dB: the
    premise, computed) and moves at a small share; the reach norm takes the same action at
    every share (it renormalises over the near team, the only cells within 451 m)."""
    rest = None
    actions = {}
    for share in (0.0, 0.9, 0.999):
        roi = _two_team_roi(share)
        old_game, old = _lone_uav(roi, "roi")
        new_game, new = _lone_uav(roi, "reach")
        assert not new_game.in_horizon[0][len(roi.cells) // 2:].any()  # far team unreached
        rest = int(np.flatnonzero((old_game.accelerations == 0).all(axis=1))[0])
        exp = old_game.expected_payoffs(0, [np.ones(old_game.n_actions)])
        actions[share] = (old.actions[0], new.actions[0], float(np.ptp(exp)))
    # share 0: the whole ROI is within reach, so the two norms are the same game
    assert actions[0.0][0] == actions[0.0][1] != rest
    # share 0.999: the old rule's payoff range is below its tolerance, so it rests
    assert actions[0.999][2] < 0.02 and actions[0.999][0] == rest
    # the reach norm: the same action at every share, toward the near team (-x)
    assert len({a[1] for a in actions.values()}) == 1
    assert old_game.accelerations[actions[0.999][1]][0] < 0


@pytest.mark.golden
@pytest.mark.parametrize("coverage", ["fixed", "expected"])
def test_fast_matches_reference_with_the_reach_norm(coverage):
    dropped = 0
    for seed in range(12):
        pos, vel, roi, hop = random_instance(seed)
        for horizon in (40.0, 90.0):
            game = StageGame.build(pos, vel, roi, hop, coverage, settle="braking",
                                   horizon=horizon, coverage_norm="reach")
            ref = mean_field(game, rest_tolerance=0.02)
            params = GameParams(coverage=coverage, settle="braking", rest_tolerance_db=0.02,
                                horizon=horizon, coverage_norm="reach")
            assert_same(ref, solve_fast(pos, vel, roi, hop, np.arange(len(pos)), params))
            dropped += int((~game.in_horizon).sum())
    assert dropped > 0


def test_coverage_norm_is_decided_by_the_preset_and_checked():
    """The documented defaults: "roi" (the paper's game) for stationary and moving, "reach"
    for scale and city, "roi" under a bounded horizon; an explicit key wins; a bad value or
    "reach" with a bounded horizon is a one-line error naming the key."""
    assert Scenario().game.coverage_norm == "roi"
    assert Scenario(preset="moving").game.coverage_norm == "roi"
    assert Scenario(preset="scale").game.coverage_norm == "reach"
    assert Scenario(preset="city").game.coverage_norm == "reach"
    assert Scenario(preset="city", game=GameParams(horizon="bounded")).game.coverage_norm \
        == "roi"
    assert Scenario(game=GameParams(coverage_norm="reach")).game.coverage_norm == "reach"
    assert Scenario(preset="city").with_preset("stationary").game.coverage_norm == "roi"
    with pytest.raises(ConfigError, match="game.coverage_norm"):
        GameParams(coverage_norm="cells")
    with pytest.raises(ConfigError, match="game.coverage_norm"):
        GameParams(coverage_norm="reach", horizon="bounded")
