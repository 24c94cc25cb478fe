import math

import numpy as np
import pytest

from uvs_core.runtime.limit_block import BlockDetector, Blocked, limit_note, unwind_turn

LIMITS = np.array([[-np.pi, np.pi], [-2 * np.pi, 2 * np.pi]])


def feed(detector, errors, limited, dt=0.02):
    found, q = None, np.array([0.0, -6.26])
    for k, error in enumerate(errors):
        found = detector.update(k * dt, error, limited, q) or found
    return found


def test_a_joint_held_at_its_limit_while_the_error_stands_still_is_blocked_after_the_window():
    detector = BlockDetector(1.0, 0.8, LIMITS)
    assert feed(detector, [50.0] * 50, (1,)) is None  # 0.98 s: not yet
    blocked = detector.update(1.0, 50.0, (1,), np.array([0.0, -6.26]))
    assert blocked == Blocked(1, -6.26, -2 * np.pi, "lower", 50.0, 1.0)
    assert blocked is not None
    assert blocked.describe() == "joint 2 (q[1]) at its lower limit: q = -6.260 rad, limit -6.283 rad"


def test_no_block_while_the_error_falls_or_no_joint_is_held_or_another_joint_is():
    assert feed(BlockDetector(1.0, 0.8, LIMITS), np.linspace(100, 10, 80), (1,)) is None
    assert feed(BlockDetector(1.0, 0.8, LIMITS), [50.0] * 80, ()) is None
    alternating = BlockDetector(1.0, 0.8, LIMITS)
    for k in range(80):
        assert alternating.update(k * 0.02, 50.0, ((0,), (1,))[k % 2], np.zeros(2)) is None


def test_unwinding_helps_only_a_joint_whose_range_spans_more_than_2pi_with_room_for_the_turn():
    at_lower = Blocked(1, -6.26, -2 * np.pi, "lower", 50.0, 2.0)
    assert unwind_turn(at_lower, LIMITS, 0.02) == (pytest.approx(2 * math.pi), "")
    at_upper = Blocked(1, 6.26, 2 * np.pi, "upper", 50.0, 2.0)
    assert unwind_turn(at_upper, LIMITS, 0.02)[0] == pytest.approx(-2 * math.pi)
    turn, why = unwind_turn(Blocked(0, 3.12, np.pi, "upper", 50.0, 2.0), LIMITS, 0.02)
    assert turn is None and "spans no more than 2 pi" in why
    narrow = np.array([[-3.15, 3.15]])  # 6.3 rad: more than 2 pi, but -3.13 + 2 pi is past 3.15 - 0.02
    turn, why = unwind_turn(Blocked(0, -3.13, -3.15, "lower", 50.0, 2.0), narrow, 0.02)
    assert turn is None and "outside [-3.150, 3.150]" in why


def test_the_note_names_each_held_joint_and_its_nearer_limit():
    assert limit_note((), np.zeros(2), LIMITS) is None
    assert limit_note((1,), np.array([0.0, 6.2]), LIMITS) == "joint 2 at 6.200 rad, limit 6.283"
