"""CommandGuard.limit at the edges of its bounds: the acceleration bound holds to the last bit
for every command the position bound does not overrule (the direction-preserving scaling alone
leaves rounding dust), a command at its stoppable speed or within floating-point dust of it is
not counted as held back by its position bound, and a brake by no more than that dust over a_max dt is not
a hard brake. (The limits' behaviour in closed loop: test_safety_limits.py.)"""

import numpy as np
import pytest

from uvs_core.runtime.safety import TOLERANCE, CommandGuard

A_MAX, DT = 40.0, 0.02


def test_no_command_changes_by_more_than_a_max_dt_unless_the_guard_counts_a_hard_brake():
    guard = CommandGuard(np.full(6, 2.0), np.array([[-3.0, 3.0]] * 6), DT, 0.02, A_MAX, 3 * DT)
    step = A_MAX * DT
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(5000):
        previous, hard_brakes = guard.previous.copy(), guard.counts.hard_brake
        u = guard.limit(rng.normal(0.0, 1.5, 6), rng.uniform(-3.2, 3.2, 6))
        if guard.counts.hard_brake == hard_brakes:
            assert np.all(u >= previous - step) and np.all(u <= previous + step), (previous, u)
            checked += 1
        if rng.random() < 0.05:
            guard.stopped()
    assert checked > 4000  # the position bound overrules few of them


def one_joint_guard(a_max=None) -> CommandGuard:
    """Range [-1, 1] rad, no margin; without a_max a joint at 0 can stop from 2 rad/s (1 rad in 0.5 s)."""
    return CommandGuard(np.array([10.0]), np.array([[-1.0, 1.0]]), 0.5, 0.0, a_max)


@pytest.mark.parametrize("speed", [2.0, 2.0 + TOLERANCE, -2.0, -2.0 - TOLERANCE])
def test_a_command_at_its_stoppable_speed_or_within_dust_of_it_is_not_held_back(speed):
    guard = one_joint_guard()
    np.testing.assert_allclose(guard.limit([speed], np.zeros(1)), [speed], rtol=0, atol=2 * TOLERANCE)  # dust clipped
    assert guard.position_limited == ()


@pytest.mark.parametrize("speed", [2.0 + 1e-9, -2.0 - 1e-9])
def test_a_command_beyond_its_stoppable_speed_is_held_back(speed):
    guard = one_joint_guard()
    np.testing.assert_allclose(guard.limit([speed], np.zeros(1)), [np.sign(speed) * 2.0])
    assert guard.position_limited == (0,)


@pytest.mark.parametrize("over, hard", [(TOLERANCE, 0), (1e-9, 1)])
def test_a_brake_by_more_than_a_max_dt_is_hard_only_beyond_floating_point_dust(over, hard):
    """A joint at its upper limit, told a_max dt + `over` toward it the period before (the arm
    went further than commanded): braked to zero at once, by `over` more than a_max dt."""
    guard = CommandGuard(np.array([10.0]), np.array([[-1.0, 1.0]]), DT, 0.0, A_MAX)
    guard.previous = np.array([A_MAX * DT + over])
    np.testing.assert_array_equal(guard.limit([0.0], np.ones(1)), [0.0])
    assert guard.counts.hard_brake == hard
