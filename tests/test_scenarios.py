"""Scenarios and configuration: round trips, and a clear error for every kind of bad input."""

import math

import numpy as np
import pytest

from cocogames import Scenario, load_scenario
from cocogames.config import (
    ConfigError,
    GameParams,
    SwarmParams,
    UeParams,
    scale_scenario,
    scenario_to_toml,
)
from cocogames.controllers import make_controller
from cocogames.game import make_solver
from cocogames.network import make_backend
from cocogames.world.ues import GoalWalk, StaticUes, initial_ue_positions, make_ue_motion, ue_goals


def test_toml_round_trip_gives_an_equal_scenario(tmp_path):
    """Oracle: equality with the original after write and read back."""
    sc = Scenario(preset="moving", seed=3).replace(swarm__n_uavs=8, game__coverage="fixed")
    path = tmp_path / "s.toml"
    path.write_text(scenario_to_toml(sc))
    assert load_scenario(path) == sc


def test_preset_durations():
    """Oracle: SPEC §1, 40 s stationary and 80 s moving."""
    assert Scenario().duration == 40.0
    assert Scenario(preset="moving").duration == 80.0
    assert Scenario().n_stages == 41


@pytest.mark.parametrize("text,match", [
    ("[swarm]\nn_uav = 3\n", r"unknown key 'swarm.n_uav'.*did you mean 'n_uavs'"),
    ("[swram]\nn_uavs = 3\n", r"unknown section or key 'swram'.*did you mean 'swarm'"),
    ("[scenario]\nduraton = 3\n", r"unknown key 'scenario.duraton'.*did you mean 'duration'"),
    ("[swarm]\nn_uavs = 0\n", r"swarm.n_uavs: need at least one UAV"),
    ("[scenario]\nduration = -5.0\n", r"scenario.duration: must be a positive"),
    ("[scenario]\nduration = nan\n", r"scenario.duration: expected a finite number"),
    ("[swarm]\nn_uavs = 'five'\n", r"swarm.n_uavs: expected a whole number"),
    ("[game]\ncoverage = 'expectd'\n", r"game.coverage: 'expectd' is not one of.*did you mean"),
    ("[channel]\nexponent = -1.0\n", r"channel.exponent: must be > 0"),
    ("[scenario\n", r"is not valid TOML"),
])
def test_bad_files_name_the_key_and_the_file(tmp_path, text, match):
    """Oracle: the message names the offending key (or syntax) and the file, on one line."""
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match) as info:
        load_scenario(path)
    assert "bad.toml" in str(info.value)
    assert "\n" not in str(info.value)


def test_missing_file_is_a_clear_error(tmp_path):
    """Oracle: a missing file raises ConfigError naming it."""
    with pytest.raises(ConfigError, match="cannot read scenario file"):
        load_scenario(tmp_path / "nope.toml")


@pytest.mark.parametrize("make", [
    lambda: SwarmParams(n_uavs=0),
    lambda: GameParams(hop_limit=0),
    lambda: GameParams(solve="both"),
    lambda: Scenario(duration=-1.0),
    lambda: Scenario(duration=math.nan),
    lambda: Scenario(preset="spiral"),
    lambda: make_controller(Scenario(controller="nope")),
    lambda: make_backend(Scenario(backend="nope")),
    lambda: make_solver("nope"),
])
def test_code_and_files_share_one_validation(make):
    """Oracle: the same checks refuse bad values built in code."""
    with pytest.raises(ConfigError):
        make()


def test_random_streams_come_from_the_seed():
    """Oracle: one seed gives the same UEs and goals; another seed gives different ones."""
    a, b = Scenario(seed=1, preset="moving"), Scenario(seed=2, preset="moving")
    np.testing.assert_array_equal(initial_ue_positions(a), initial_ue_positions(a))
    assert not np.allclose(initial_ue_positions(a), initial_ue_positions(b))
    g = ue_goals(a)
    np.testing.assert_array_equal(g, ue_goals(a))


def test_goals_centre_is_100m_from_origin():
    """Statistical law: over many seeds the goal centroid lies near distance 100 m (the goal
    spread of 30 m over 5 UEs moves the centroid by ~13 m rms)."""
    d = [np.linalg.norm(ue_goals(Scenario(seed=s, preset="moving")).mean(axis=0))
         for s in range(200)]
    assert abs(np.median(d) - 100.0) < 8.0


def test_moving_ues_hold_then_walk_at_their_speed():
    """Oracle: still for the first 10 s, then no faster than 1.5 m/s (ORCA caps the speed)."""
    motion = make_ue_motion(Scenario(preset="moving"))
    assert isinstance(motion, GoalWalk)
    start = motion.pos.copy()
    motion.advance(0.0, 10.0)
    np.testing.assert_array_equal(motion.pos, start)
    before = motion.pos.copy()
    motion.advance(10.0, 1.0)
    step = np.linalg.norm(motion.pos[:, :2] - before[:, :2], axis=1)
    assert (step > 0.5).all() and (step <= 1.5 + 1e-6).all()


def test_presets_resolve_their_fields_and_explicit_values_win():
    """Oracle: the preset table (stationary/moving: 2 m grid, 5 UEs spread (60, 30), static or
    goal-walking UEs; scale: 50 m grid, n UEs) and the field set by hand."""
    st, mv = Scenario(), Scenario(preset="moving")
    assert (st.swarm.spacing, st.ues.n_ues, st.ues.spread, st.ues.motion) == \
        (2.0, 5, (60.0, 30.0), "static")
    assert mv.ues.motion == "goal_walk" and mv.duration == 80.0
    sc = Scenario(preset="scale", swarm=SwarmParams(n_uavs=64))
    assert sc.swarm.spacing == 50.0 and sc.ues.n_ues == 64 and sc.duration == 20.0
    assert sc == scale_scenario(64)
    # the ROI's 95 % ellipse holds ~spacing² per UAV: pi * chi2 * sx * sy = n * spacing²
    sx, sy = sc.ues.spread
    assert math.isclose(math.pi * 5.991464547107979 * sx * sy, 64 * 50.0 ** 2, rel_tol=1e-12)
    own = Scenario(preset="moving", ues=UeParams(motion="static", n_ues=9))
    assert own.ues.motion == "static" and own.ues.n_ues == 9
    assert isinstance(make_ue_motion(own), StaticUes)


def test_with_preset_resets_only_the_preset_fields():
    """Oracle: PRESET_FIELDS take the new preset's values, a hand-set seed and k survive."""
    sc = Scenario(seed=4).replace(game__hop_limit=2).with_preset("scale")
    assert (sc.preset, sc.seed, sc.game.hop_limit, sc.swarm.spacing, sc.ues.n_ues) == \
        ("scale", 4, 2, 50.0, 5)
    back = sc.with_preset("stationary")
    assert back.swarm.spacing == 2.0 and back.duration == 40.0


def test_channel_and_roi_errors_are_config_errors():
    """Oracle: ChannelParams and RoiParams raise the project's ConfigError naming the key."""
    from cocogames.config import ChannelParams, RoiParams
    with pytest.raises(ConfigError, match="channel.exponent"):
        ChannelParams(exponent=0.0)
    with pytest.raises(ConfigError, match="roi.level"):
        RoiParams(level=1.5)
