"""ServoRun.unwind on its own, against stand-ins for the parts it drives: the arm brought to rest,
the joint turned, the stages restarted, the judge told how it went; a failed verdict (exit 3)
naming the joint when the points are not back. (Unwinds in a closed loop: test_joint_limits.py.)"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from uvs_core.errors import ExitCode
from uvs_core.runtime import servo_run as servo_run_module
from uvs_core.runtime.limit_block import Blocked
from uvs_core.runtime.servo_run import ServoRun
from uvs_core.runtime.unwind import UnwindOutcome
from uvs_core.runtime.verdict import CONTINUE, Verdict

BLOCKED = Blocked(joint=5, position_rad=-6.2, limit_rad=-6.26, side="lower", error_px=4.0, held_s=2.0)
UNWIND = Verdict("unwind", "blocked", blocked=BLOCKED, turn_rad=2 * math.pi)


def servo_run(calls: list, lost_at_end: str | None, monkeypatch) -> ServoRun:
    def turn_joint(commands, session, sampler, clock, config, joint, turn_rad):
        calls.append(("turn", joint, turn_rad))
        return UnwindOutcome(joint, -6.2, -6.2 + turn_rad, duration_s=6.3, lost_at_end=lost_at_end)

    monkeypatch.setattr(servo_run_module, "turn_joint", turn_joint)
    run = object.__new__(ServoRun)  # the parts unwind uses, and nothing else
    run.session = SimpleNamespace(arm=SimpleNamespace(n_joints=6))
    run.config = SimpleNamespace(schedule=SimpleNamespace(control_period_s=0.02))
    run.commands = SimpleNamespace(at_rest=True, stop=lambda: calls.append(("stop",)))
    run.sampler = SimpleNamespace(restart=lambda: calls.append(("sampler restart",)))
    run.feed = SimpleNamespace(break_chain=lambda: calls.append(("break chain",)))
    run._judge = SimpleNamespace(unwind_ended=lambda outcome: calls.append(("judge", outcome)))
    return run


def test_an_unwind_rests_the_arm_turns_the_joint_restarts_the_stages_and_tells_the_judge(monkeypatch):
    calls: list = []
    verdict = servo_run(calls, None, monkeypatch).unwind(clock=None, verdict=UNWIND)
    assert verdict == CONTINUE
    outcome = UnwindOutcome(5, -6.2, -6.2 + 2 * math.pi, duration_s=6.3).as_dict()
    assert calls == [("stop",), ("turn", 5, 2 * math.pi), ("stop",), ("sampler restart",), ("break chain",),
                     ("judge", outcome)]


def test_points_not_back_after_an_unwind_fail_the_run_naming_the_joint(monkeypatch):
    calls: list = []
    verdict = servo_run(calls, "dot 2 not seen for 1.0 s", monkeypatch).unwind(clock=None, verdict=UNWIND)
    assert verdict == Verdict.failed("after unwinding joint 6: dot 2 not seen for 1.0 s", ExitCode.ABORTED)
    assert calls[-1][0] == "judge" and calls[-1][1]["points_back"] is False


@pytest.mark.parametrize("judge, blocked", [(None, BLOCKED), (object(), None)])
def test_an_unwind_needs_the_judge_and_the_joint_it_named(judge, blocked, monkeypatch):
    run = servo_run([], None, monkeypatch)
    run._judge = judge
    with pytest.raises(AssertionError, match=r"^the judge's unwind verdict names the joint(\n|$)"):
        run.unwind(clock=None, verdict=Verdict("unwind", blocked=blocked, turn_rad=2 * math.pi))


class BrakingCommands:
    """Moving until it has been sent `moving_for` zeros."""

    def __init__(self, calls: list, moving_for: int):
        self.calls, self.moving_for = calls, moving_for

    @property
    def at_rest(self) -> bool:
        return self.moving_for <= 0

    def send_at_present(self, u, cause):
        self.calls.append(("send", list(u), cause))
        self.moving_for -= 1

    def stop(self):
        self.calls.append(("stop",))


def test_braking_sends_zero_for_every_joint_as_brake_each_period_until_at_rest_then_stops(monkeypatch):
    calls: list = []
    run = servo_run(calls, None, monkeypatch)
    run.commands = BrakingCommands(calls, moving_for=2)
    clock = SimpleNamespace(wait=lambda s: calls.append(("wait", s)))
    run._brake(clock)
    assert calls == [("send", [0.0] * 6, "brake"), ("wait", 0.02), ("send", [0.0] * 6, "brake"), ("wait", 0.02),
                     ("stop",)]


@pytest.mark.parametrize("judge, goal", [(None, object()), (object(), None)])
def test_a_reprobe_needs_prepare_to_have_run(judge, goal, monkeypatch):
    run = servo_run([], None, monkeypatch)
    run._judge, run._goal = judge, goal
    with pytest.raises(AssertionError, match=r"^prepare\(\) runs first(\n|$)"):
        run.reprobe(clock=None)


def test_the_schedules_timing_report_is_kept_for_the_summary(monkeypatch):
    """(The realtime schedule hands it over; its end-to-end check is in the realtime tests, which
    the mutation run leaves out for their wall-clock timing.)"""
    run = servo_run([], None, monkeypatch)
    report = {"control_jitter_ms": {"p99": 0.1}}
    run.report_schedule_timing(report)
    assert run._schedule_timing is report


def test_a_command_needs_prepare_to_have_made_the_commander(monkeypatch):
    run = servo_run([], None, monkeypatch)
    run._commander = None
    with pytest.raises(AssertionError, match=r"^prepare\(\) creates the commander(\n|$)"):
        run.command(None, None, None, 0.0)  # type: ignore[arg-type]


def test_before_its_first_step_the_step_recorder_has_an_empty_last_row():
    """RunStats and the summary read the last row of a run that ended before any step."""
    from uvs_core.runtime.step_rows import StepRecorder
    steps = StepRecorder(None, None, None, None, None, None)  # type: ignore[arg-type]
    assert steps.last_row == {} and steps.steps == 0 and steps.peak_velocity == 0.0


def test_end_step_records_the_commands_names_the_held_joints_records_the_step_and_judges_it(monkeypatch):
    from uvs_core.records import JointState
    from uvs_core.runtime.step_rows import RecordedStep
    calls: list = []
    run = servo_run(calls, None, monkeypatch)
    limits = np.array([[-1.0, 1.0], [-2.0, 2.0]])
    run.commands = SimpleNamespace(take_received=lambda: ["received"], guard=SimpleNamespace(hard_limits=limits))
    run._recorder = SimpleNamespace(commands=lambda received: calls.append(("commands", received)))
    run._progress = SimpleNamespace(note_limits=lambda note: calls.append(("note", note)))
    run.feed = SimpleNamespace(take_for_record=lambda: (None, ["increment"]))

    def record(now, sample, joints, sent, zero_reason, estimate, init_probes, increments):
        calls.append(("record", now, increments))
        return RecordedStep(7, 1.5, {"error_px": 1.4})

    def judged(step, now, error, zero_reason, truth, limited, q, u, q_dot):
        calls.append(("judge", step, error, truth, limited, list(q), list(u), list(q_dot)))
        return CONTINUE

    run._steps, run._judge = SimpleNamespace(record=record), SimpleNamespace(judge=judged)
    joints = JointState(np.array([0.99, 0.0]), np.array([0.3, -0.1]), 0.14, 7)
    assert run.end_step(0.14, None, joints, np.array([0.2, 0.0]), None, None, limited=(0,)) == CONTINUE
    assert calls == [("commands", ["received"]), ("note", "joint 1 at 0.990 rad, limit 1.000"),
                     ("record", 0.14, ["increment"]),
                     ("judge", 7, 1.5, {"error_px": 1.4}, (0,), [0.99, 0.0], [0.2, 0.0], [0.3, -0.1])]


@pytest.mark.parametrize("steps, judge", [(None, object()), (object(), None)])
def test_end_step_needs_prepare_to_have_run(steps, judge, monkeypatch):
    run = servo_run([], None, monkeypatch)
    run._steps, run._judge = steps, judge
    with pytest.raises(AssertionError, match=r"^prepare\(\) runs first(\n|$)"):
        run.end_step(0.0, None, None, None, None, None)  # type: ignore[arg-type]


def test_prepare_hands_the_goal_images_size_to_the_commander(monkeypatch):
    """The law's keep_in_view knows the image from the goal frame (controller.keep_in_view)."""
    from uvs_core.config.model import ExcitationConfig
    from uvs_core.records import JacobianEstimate
    from uvs_core.runtime.task import Goal
    goal = Goal(np.zeros(8), None, image_size=(640, 480))
    monkeypatch.setattr(servo_run_module, "teach_goal", lambda *args: goal)
    monkeypatch.setattr(servo_run_module, "go_to_start", lambda *args: None)
    monkeypatch.setattr(servo_run_module, "StepRecorder", lambda *args: None)
    monkeypatch.setattr(servo_run_module, "Judge", lambda *args: None)
    run = object.__new__(ServoRun)
    run.session = SimpleNamespace(start_run=lambda seed: None, controller=None, truth=None,
                                  arm=SimpleNamespace(velocity_limits=np.ones(6), position_limits=np.ones((6, 2)),
                                                      n_joints=6),
                                  estimator=SimpleNamespace(probe_moves=lambda n: []))
    run.config = SimpleNamespace(schedule=SimpleNamespace(seed=0, control_period_s=0.02, max_feature_age_s=0.25,
                                                          latency_compensation=False),
                                 task=SimpleNamespace(path=None), excitation=ExcitationConfig(amplitude=0.0))
    run.commands = SimpleNamespace(stamp_with=lambda now: None, guard=SimpleNamespace(hard_limits=None))
    run.feed = SimpleNamespace(initialize=lambda *args: (JacobianEstimate(np.zeros((8, 6)), 0.0, 0), []))
    run._recorder = SimpleNamespace(write_json=lambda name, data: None)
    run._progress = SimpleNamespace(start=lambda: None)
    run.sampler, run.timer = None, None
    run.prepare(SimpleNamespace(now=lambda: 0.0))
    assert run._commander is not None and run._commander.image_size == (640, 480)
