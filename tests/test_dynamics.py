"""Dynamics: speed-limit invariants, exact integration, feasibility."""

import numpy as np
import pytest

from cocogames.models.dynamics import (
    acceleration_grid,
    braking_point,
    feasible_actions,
    integrate_acceleration,
    integrate_velocity,
    predict,
)


def test_grid_has_49_actions_including_zero():
    """Oracle: the 7 x 7 grid on [-3, 3] with step 1 (SPEC §1)."""
    g = acceleration_grid()
    assert g.shape == (49, 2)
    assert (g == 0).all(axis=1).sum() == 1
    assert g.min() == -3 and g.max() == 3


def test_integration_without_clipping_equals_prediction():
    """Oracle: with a constant held acceleration, trapezoidal integration is exact, so the
    integrated state equals the closed-form prediction p + v tau + a tau²/2."""
    pos = np.array([[0.0, 0.0, 20.0]])
    vel = np.array([[1.0, -1.0, 0.0]])
    acc = np.array([[1.0, 2.0]])
    p, v, _ = integrate_acceleration(pos, vel, acc, 1.0, 0.1, 5.0)
    p2, v2 = predict(pos, vel, acc, 1.0)
    np.testing.assert_allclose(p, p2, atol=1e-12)
    np.testing.assert_allclose(v, v2, atol=1e-12)


def test_speed_limit_holds_at_every_step():
    """Invariant: |v_x|, |v_y| <= v_max after every integration step, from random states."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        pos = rng.normal(0, 10, (6, 3))
        vel = np.column_stack([rng.uniform(-5, 5, (6, 2)), np.zeros(6)])
        acc = rng.uniform(-3, 3, (6, 2))
        _, _, history = integrate_acceleration(pos, vel, acc, 1.0, 0.1, 5.0, record=True)
        assert max(np.abs(h[:, :2]).max() for h in history) <= 5.0 + 1e-12


def test_feasibility_keeps_zero_and_allows_braking():
    """Oracle: at |v| = v_max, accelerating further is infeasible, zero and braking are not."""
    acc = acceleration_grid()
    feas = feasible_actions(np.array([5.0, 0.0, 0.0]), acc, 1.0, 5.0)
    by_action = {tuple(a): f for a, f in zip(acc, feas)}
    assert by_action[(0.0, 0.0)] and by_action[(-3.0, 0.0)]
    assert not by_action[(1.0, 0.0)]


def test_braking_point_by_hand():
    """Oracle: from 3 m/s braking at 3 m/s² stops 3²/(2·3) = 1.5 m ahead."""
    np.testing.assert_allclose(braking_point(np.zeros(3), np.array([3.0, -3.0, 0.0]), 3.0),
                               [1.5, -1.5, 0.0])


def test_single_integrator_clips_velocity():
    """Oracle: a commanded 10 m/s is held at 5 m/s, so one stage moves 5 m."""
    p, v = integrate_velocity(np.zeros((1, 3)), np.array([[10.0, -1.0]]), 1.0, 5.0)
    np.testing.assert_allclose(p, [[5.0, -1.0, 0.0]])


@pytest.mark.parametrize("a_max,step", [(-1, 1), (3, 0)])
def test_bad_grid_is_refused(a_max, step):
    """Oracle: impossible grids raise ValueError."""
    with pytest.raises(ValueError):
        acceleration_grid(a_max, step)
