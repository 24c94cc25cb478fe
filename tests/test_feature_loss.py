"""A dot hidden for a while, in both schedules (the kinematic test world): the arm holds still
with the reason recorded, the estimator is not fed across the gap, the run goes on when the dot
is back; a loss longer than schedule.feature_loss_timeout_s ends the run (exit 3), arm stopped."""

import numpy as np
import pytest

from uvs_core.errors import ExitCode
from uvs_core.runtime.recorder import read_steps
from uvs_core.runtime.runner import run_pipeline
from uvs_core.testing import kinematic_world

HIDDEN = "dot 3 hidden"


def _run(fake_host, tmp_path, mode, hide, timeout_s=2.0):
    pipeline = kinematic_world.fake_pipeline(
        fake_host, str(tmp_path / "runs"), name=mode, mode=mode, features=f"hide_frames: {list(hide)}",
        controller="type: proportional, gain: 1.0", schedule=f"feature_loss_timeout_s: {timeout_s}")
    result = run_pipeline(pipeline)
    return result, read_steps(result.run_dir)


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_dot_hidden_for_a_second_holds_the_arm_then_the_run_converges(fake_host, tmp_path, mode):
    result, rows = _run(fake_host, tmp_path, mode, (150, 200))
    assert result.exit_code == ExitCode.OK, result.summary["end_reason"]
    held = [i for i, row in enumerate(rows) if row["zero_reason"] and HIDDEN in row["zero_reason"]]
    assert 40 <= len(held) <= 60, len(held)  # ~1 s of 50 Hz control steps
    assert all(rows[i]["u"] == [0.0] * 6 for i in held)
    gap_start = rows[held[0]]["t"]
    increments = [inc for row in rows for inc in row["increments"]]
    assert max(inc["t1"] - inc["t0"] for inc in increments) < 0.5  # none spans the 1 s gap
    first_after = next(inc for inc in increments if inc["t0"] >= gap_start)
    assert first_after["after_gap"]
    moving_before = np.abs(rows[held[0] - 1]["u"]).max()
    assert moving_before > 0 and np.abs(rows[held[-1] + 3]["u"]).max() > 0  # it was moving, and moves again


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_loss_longer_than_the_timeout_ends_the_run_with_the_arm_stopped(fake_host, tmp_path, mode):
    result, rows = _run(fake_host, tmp_path, mode, (150, 400), timeout_s=0.5)
    assert result.exit_code == ExitCode.ABORTED
    assert HIDDEN in result.summary["end_reason"] and "feature_loss_timeout_s (0.5 s)" in result.summary["end_reason"]
    held = [row for row in rows if row["zero_reason"] and HIDDEN in row["zero_reason"]]
    assert held[-1]["t"] - held[0]["t"] == pytest.approx(0.5, abs=0.1)
    world = kinematic_world.WORLDS[-1]
    assert world.commands[-1][2].tolist() == [0.0] * 6  # what the arm received last



def test_frames_late_at_rest_are_waited_for_on_the_clock():
    """A camera 0.1 s late while the arm is at rest (the goal image, a probe's ends): in lockstep
    only the simulated clock brings a frame captured after the arm came to rest."""
    from types import SimpleNamespace

    from uvs_core.records import Features, Frame, JointState
    from uvs_core.runtime.sampler import LastImage
    from uvs_core.runtime.task import grab_at_rest

    class Clock:
        t = 1.0

        def wait(self, dt):
            self.t += dt

        def now(self):
            return self.t

    clock, image = Clock(), np.zeros((4, 4), np.uint8)
    session = SimpleNamespace(
        arm=SimpleNamespace(read_state=lambda: JointState(np.zeros(6), np.zeros(6), clock.t, 0)),
        camera=SimpleNamespace(name="late", read=lambda: Frame(image, clock.t - 0.1, 0)))
    sampler = SimpleNamespace(
        rest_image=LastImage(),
        measure_at_rest=lambda frame: Features(np.zeros(8), np.ones(4, bool), frame.timestamp, 0))
    features, joints, size = grab_at_rest(session, sampler, clock, 0.02)
    assert features.timestamp >= 1.0 and clock.t == pytest.approx(1.1) and size == (4, 4)

