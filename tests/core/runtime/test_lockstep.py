"""The lockstep schedule's own logic, against a recording stand-in for ServoRun and a stepped
arm: each stage at its own period from the start, features before estimator before controller, a
repeated frame keeping the last sample, frames paired with the joints at capture, what the arm
returns being what is recorded, and a re-probe restarting the ticks without a sample. (The closed
loop through the real ServoRun is in test_closed_loop*.py and test_exit_paths.py.)"""

from __future__ import annotations

import contextlib
from types import SimpleNamespace

import numpy as np
import pytest

from uvs_core.errors import ConfigError
from uvs_core.records import JointState
from uvs_core.runtime.lockstep import run_lockstep
from uvs_core.runtime.verdict import CONTINUE, REPROBE, Verdict

PERIODS = SimpleNamespace(feature_period_s=0.04, estimator_period_s=0.08, control_period_s=0.02)
NO_FAULTS = SimpleNamespace(camera=SimpleNamespace(latency=SimpleNamespace(on=False)))


class SteppedArm:
    name = "stepped_arm"

    def __init__(self):
        self.sim_time = 0.0
        self.reads = 0

    def advance(self, duration_s: float) -> None:
        self.sim_time = round(self.sim_time + duration_s, 9)

    def read_state(self) -> JointState:
        self.reads += 1
        return JointState(np.array([self.sim_time]), np.zeros(1), self.sim_time, self.reads)


class RecordingRun:
    """A stand-in for ServoRun that records what the schedule hands each part; frames listed in
    `repeated` (0-based) give no sample, a re-probe is asked for at control tick `reprobe_at`
    and takes 1 s; the run ends after `controls` control ticks."""

    def __init__(self, controls: int, repeated=(), reprobe_at: int | None = None, unwind_at: int | None = None):
        self.controls, self.repeated, self.reprobe_at, self.unwind_at = controls, set(repeated), reprobe_at, unwind_at
        self.events: list[tuple] = []
        self.frames = 0
        self.timer = SimpleNamespace(section=self.section)
        self.sampler = SimpleNamespace(sample=self.sample)
        self.feed = SimpleNamespace(offer=self.offer)
        self.commands = SimpleNamespace(forward=lambda command: command.u / 2)  # what the arm took: a clamp
        self.sections = 0
        self.ended: Verdict | None = None

    def section(self, name):
        # A schedule whose clock stalls would loop forever, ticking one stage or none.
        self.sections += 1
        if self.sections > 10_000:
            raise AssertionError(f"the schedule ran away: {self.events[-3:]}")
        return contextlib.nullcontext()

    def record(self, *event) -> None:
        self.events.append(event)

    def prepare(self, clock):
        self.clock = clock
        clock.wait(0.5)  # probing before the servo loop
        return "J0"

    def read_frame(self, camera):
        self.frames += 1
        return SimpleNamespace(n=self.frames - 1, timestamp=self.clock.now() - 0.01)  # captured 10 ms ago

    def sample(self, frame, joints_at, estimate):
        paired = joints_at(frame.timestamp)
        self.record("features", self.clock.now(), frame.n, float(paired.q[0]), estimate)
        return None if frame.n in self.repeated else f"s{frame.n}"

    def offer(self, sample):
        self.record("estimator", self.clock.now(), sample)
        return None if sample is None else f"J({sample})"

    def command(self, sample, estimate, joints, now):
        assert now == self.clock.now() == joints.timestamp
        self.record("control", now, sample, estimate)
        return SimpleNamespace(u=np.array([1.0]), reason="servo", position_limited=())

    def end_step(self, now, sample, joints, sent, reason, estimate, limited=()):
        self.record("after", now, float(sent[0]), reason, estimate)
        controls = len([e for e in self.events if e[0] == "control"])
        if controls >= self.controls:
            return Verdict("converged", "enough")
        if controls == self.unwind_at:
            return Verdict("unwind")
        return REPROBE if controls == self.reprobe_at else CONTINUE

    def unwind(self, clock, verdict):
        self.record("unwind", clock.now())
        clock.wait(1.0)
        return CONTINUE

    def end(self, verdict):
        self.ended = verdict

    def reprobe(self, clock):
        self.record("reprobe", clock.now())
        clock.wait(1.0)
        return "J_reprobed"


def run(servo: RecordingRun) -> list[tuple]:
    session = SimpleNamespace(arm=SteppedArm(), camera=object())
    run_lockstep(session, SimpleNamespace(schedule=PERIODS, faults=NO_FAULTS), servo)  # type: ignore[arg-type]
    assert servo.ended is not None and servo.ended.converged  # the verdict that ended the run, acted on
    return servo.events


def times(events, kind: str) -> list[float]:
    return [round(e[1], 9) for e in events if e[0] == kind]


def test_each_stage_runs_at_its_own_period_from_the_start_features_first():
    events = run(RecordingRun(controls=8))
    assert times(events, "features") == [0.5, 0.54, 0.58, 0.62]
    assert times(events, "estimator") == [0.5, 0.58]
    assert times(events, "control") == [0.5, 0.52, 0.54, 0.56, 0.58, 0.6, 0.62, 0.64]
    assert [e[0] for e in events[:4]] == ["features", "estimator", "control", "after"]
    assert events[1] == ("estimator", 0.5, "s0")  # the sample of the same instant
    assert events[2] == ("control", 0.5, "s0", "J(s0)")  # and the estimate made from it
    assert events[3] == ("after", 0.5, 0.5, "servo", "J(s0)")  # what the arm took, not what was asked


def test_a_frame_is_paired_with_the_joints_when_it_was_captured():
    events = run(RecordingRun(controls=4))
    # frames are captured 10 ms before they are read; the joints are interpolated to that time
    assert [e[3] for e in events if e[0] == "features"] == pytest.approx([0.5, 0.53])


def test_a_repeated_frame_keeps_the_last_sample_and_an_estimate_of_none_keeps_the_last_estimate():
    events = run(RecordingRun(controls=8, repeated={2}))
    controls = [e for e in events if e[0] == "control"]
    assert [c[2] for c in controls] == ["s0", "s0", "s1", "s1", "s1", "s1", "s3", "s3"]
    assert [e[2] for e in events if e[0] == "estimator"] == ["s0", "s1"]  # at 0.58 the last sample is s1
    first_repeated = run(RecordingRun(controls=2, repeated={0}))
    assert first_repeated[1] == ("estimator", 0.5, None) and first_repeated[2][2] is None  # no sample yet


def test_a_reprobe_restarts_every_stage_after_it_with_no_sample():
    events = run(RecordingRun(controls=5, reprobe_at=2, repeated={1}))
    assert times(events, "reprobe") == [0.52]
    assert times(events, "features") == [0.5, 1.52, 1.56]
    assert times(events, "control") == [0.5, 0.52, 1.52, 1.54, 1.56]
    after = [e for e in events if e[0] in ("estimator", "control") and e[1] >= 1.52]
    assert after[0] == ("estimator", 1.52, None)  # the frame at 1.52 repeated: no sample since the re-probe
    assert after[1] == ("control", 1.52, None, "J_reprobed")  # the re-probed estimate until the next update
    assert [e[2] for e in events if e[0] == "control"][-1] == "s2"


def test_an_arm_without_simulated_time_is_refused_naming_the_schedule_mode():
    session = SimpleNamespace(arm=SimpleNamespace(name="serial_arm"), camera=object())
    with pytest.raises(ConfigError) as caught:
        run_lockstep(session, SimpleNamespace(schedule=PERIODS), RecordingRun(controls=1))
    (problem,) = caught.value.problems
    assert (problem.key, problem.message) == ("schedule.mode", "lockstep needs a simulated arm; arm type 'serial_arm' "
                                                               "runs on the wall clock: use schedule.mode=realtime")


def test_an_unwind_restarts_every_stage_after_it_with_no_sample():
    """The turn takes simulated time without samples: the ticks start again from its end, not
    replaying the ticks it missed at one instant."""
    events = run(RecordingRun(controls=4, unwind_at=2))
    assert times(events, "unwind") == [0.52]
    assert times(events, "control") == [0.5, 0.52, 1.52, 1.54]
    assert times(events, "features") == [0.5, 1.52]  # the period's grid starts at the unwind's end
    assert ("control", 1.52, "s1", "J(s1)") in events  # the first frame after it, not one from before
