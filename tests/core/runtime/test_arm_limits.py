"""The connected arm's limits are checked before the guard is built from them: a driver that
reports limits the guard cannot keep an arm safe with fails the run at connect time naming the
driver and what it reported, and the arm, already connected, is still commanded to zero (a stop
that fails is kept). (The guard itself: test_safety_limits.py.)"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from uvs_core.errors import DeviceError, ExitCode
from uvs_core.runtime.runner import run_pipeline
from uvs_core.runtime.session import RunSession
from uvs_core.testing import kinematic_world
from uvs_core.testing.kinematic_world import fake_pipeline

PI = float(np.pi)
RANGES = [[-PI, PI]] * 5


@pytest.mark.parametrize("arm, message", [
    ("velocity_limit_rad_s: 0.0", "fake_arm: velocity_limits must be 6 speeds above 0 rad/s, one per joint; "
                                  "the driver reports [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"),
    ("wrist_limits_rad: [1.0, 1.0]", "fake_arm: position_limits must be 6 ranges [lower, upper] rad with "
                                     f"lower < upper, one per joint; the driver reports {RANGES + [[1.0, 1.0]]}"),
])
@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # the fake arm's own stop() at a limit of 0
def test_an_arm_reporting_limits_no_guard_can_keep_fails_the_run_naming_the_driver(fake_host, tmp_path, arm, message):
    result = run_pipeline(fake_pipeline(fake_host, str(tmp_path), mode="lockstep", arm=arm))
    assert result.exit_code == ExitCode.STAGE_FAILED and result.summary["end_reason"] == message
    assert kinematic_world.WORLDS[-1].commands[-1][2].tolist() == [0.0] * 6


@pytest.mark.parametrize("limits, wrong, reported", [
    ("velocity_limits", np.full(5, 2.0), [2.0] * 5),  # a joint short
    ("position_limits", np.full(6, PI), [PI] * 6),  # not [lower, upper] pairs
    ("velocity_limits", [None] * 6, [math.nan] * 6),  # None becomes NaN: refused as no speed, not a TypeError
    ("position_limits", [[None, None]] * 6, [[math.nan, math.nan]] * 6),
])
def test_limits_of_the_wrong_shape_or_not_numbers_are_refused(fake_host, tmp_path, monkeypatch, limits, wrong,
                                                                reported):
    monkeypatch.setattr(kinematic_world.FakeArm, limits, property(lambda self: wrong))
    reported = re.escape(f"the driver reports {reported}")
    with pytest.raises(DeviceError, match=rf"^fake_arm: {limits} must be 6 .*; {reported}$"):
        with RunSession(fake_pipeline(fake_host, str(tmp_path), mode="lockstep")):
            pass


@pytest.mark.parametrize("limits, wrong", [("velocity_limits", ["fast"] * 6),
                                          ("position_limits", [[-1.0, 1.0]] * 5 + [[-1.0]])])  # ragged
def test_limits_that_are_no_array_of_numbers_are_refused_naming_the_driver(fake_host, tmp_path, monkeypatch, limits,
                                                                             wrong):
    monkeypatch.setattr(kinematic_world.FakeArm, limits, property(lambda self: wrong))
    with pytest.raises(DeviceError, match=rf"^fake_arm: {limits} must be numbers, .*{re.escape(repr(wrong))}$"):
        with RunSession(fake_pipeline(fake_host, str(tmp_path), mode="lockstep")):
            pass


def test_any_speed_limit_above_zero_is_accepted(fake_host, tmp_path):
    pipeline = fake_pipeline(fake_host, str(tmp_path), mode="lockstep", arm="velocity_limit_rad_s: 0.5")
    with RunSession(pipeline) as session:
        np.testing.assert_array_equal(session.commands.guard.velocity_limits, np.full(6, 0.5))


def test_a_failed_stop_after_refused_limits_is_kept(fake_host, tmp_path):
    session = RunSession(fake_pipeline(fake_host, str(tmp_path), mode="lockstep",
                                       arm="velocity_limit_rad_s: -1.0, stop_raises: true"))
    with pytest.raises(DeviceError, match="velocity_limits must be"):
        with session:
            pass
    assert len(session.stop_failures) == 1 and "stop not acknowledged" in session.stop_failures[0]
