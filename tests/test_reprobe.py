"""Stall recovery in lockstep (ServoRun.reprobe): when the error stops falling the arm brakes within
its acceleration limit, comes to rest, the exploratory moves run again and the estimator starts
afresh from them; when those probes cannot initialise it, the old estimate is kept and the run goes
on. Checked on what the fake arm received and what the record says."""

import json

import numpy as np
import pytest

from uvs_core.errors import ExitCode
from uvs_core.runtime.recorder import read_steps
from uvs_core.runtime.runner import run_pipeline
from uvs_core.testing import kinematic_world
from uvs_plugins.estimators.kalman import KalmanJacobian

# The controller commands zero from its 20th call for 100 steps: the error sits still, and after
# stall_window_s (0.5 s = 25 steps) that is a stall.
FREEZE = "type: failing_proportional, gain: 3.0, fail_at_step: 20, failure: freeze"
STALL = "reprobe_on_stall: true, stall_window_s: 0.5"


def stalled_run(fake_host, tmp_path, schedule: str = STALL):
    result = run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path), mode="lockstep", controller=FREEZE,
                                                        schedule=schedule))
    return result, read_steps(result.run_dir), kinematic_world.WORLDS[-1]


def test_a_stall_reprobes_and_the_estimator_starts_afresh_from_the_new_probes(fake_host, tmp_path):
    result, rows, world = stalled_run(fake_host, tmp_path)
    assert result.exit_code == ExitCode.OK, result.summary["end_reason"]
    reprobe = result.summary["reprobes"][0]
    window = round(0.5 / 0.02)
    errors = [row["error_px"] for row in rows]
    k = reprobe["step"] - 1  # the stalled row
    assert reprobe["error_px"] == errors[k]
    # the first step whose error fell by less than stall_ratio (0.8) over the window
    assert errors[k] > 0.8 * errors[k - window] and errors[k - 1] <= 0.8 * errors[k - 1 - window]
    stalled = rows[k]
    # the row after the re-probe carries its probes; the estimate starts again from them
    after = rows[reprobe["step"]]
    assert len(after["estimator_init"]["probes"]) == 6 and after["J_hat_seq"] == 0
    assert after["t"] > after["estimator_init"]["probes"][-1]["t1"] > stalled["t"]
    assert [row["step"] for row in rows] == list(range(1, len(rows) + 1))
    # each re-probe starts a new window: they are at least a window apart
    steps = [r["step"] for r in result.summary["reprobes"]]
    assert all(later - earlier > window for earlier, later in zip(steps, steps[1:], strict=False))


def test_a_stall_while_moving_brakes_within_the_acceleration_limit_to_rest_before_the_probes(fake_host, tmp_path,
                                                                                                   monkeypatch):
    # joint 1 driven at full speed, away from the goal: the error grows, a stall; the brake
    # ramps the command down at a_max dt per step (a re-probe is no emergency stop)
    stops = []
    stop = kinematic_world.FakeArm.stop

    def recorded_stop(arm):
        stops.append(arm.sim_time)
        stop(arm)

    monkeypatch.setattr(kinematic_world.FakeArm, "stop", recorded_stop)
    result = run_pipeline(kinematic_world.fake_pipeline(
        fake_host, str(tmp_path), mode="lockstep", schedule=STALL,
        controller="type: failing_proportional, gain: 3.0, fail_at_step: 20, failure: drift, freeze_steps: 40"))
    rows, world = read_steps(result.run_dir), kinematic_world.WORLDS[-1]
    assert result.exit_code == ExitCode.OK, result.summary["end_reason"]
    reprobe = result.summary["reprobes"][0]
    stalled = rows[reprobe["step"] - 1]
    assert reprobe["error_px"] == stalled["error_px"] != rows[reprobe["step"] - 2]["error_px"]
    assert stalled["u"][0] == 2.0
    sent = [u for _, sim, u in world.commands if sim >= stalled["t"] - 1e-9]
    assert np.array_equal(sent[0], stalled["u"])
    step = result.summary["safety_limits"]["max_acceleration_rad_s2"] * 0.02
    braking = [u[0] for u in sent[:4]]
    assert braking == pytest.approx([2.0, 2.0 - step, 2.0 - 2 * step, 0.0])  # 2 -> 1.2 -> 0.4 -> 0
    first_probe = next(k for k, u in enumerate(sent) if k > 3 and np.any(u))
    assert all(not np.any(u) for u in sent[3:first_probe])  # at rest before the probes
    braked_at = [sim for _, sim, u in world.commands if sim >= stalled["t"] - 1e-9][3]
    assert any(braked_at <= t <= braked_at + 0.1 for t in stops)  # and the driver's stop() called once at rest


def test_the_stall_test_needs_the_whole_window_and_respects_max_reprobes(fake_host, tmp_path):
    result, rows, _ = stalled_run(fake_host, tmp_path / "none", STALL + ", max_reprobes: 0")
    assert result.summary["reprobes"] == []
    result, rows, _ = stalled_run(fake_host, tmp_path / "off", "reprobe_on_stall: false, stall_window_s: 0.5")
    assert result.summary["reprobes"] == []
    result, rows, _ = stalled_run(fake_host, tmp_path / "long", "reprobe_on_stall: true, stall_window_s: 3.0")
    assert result.summary["reprobes"] == []  # the freeze (2 s) ends within the window: no stall


def test_probes_that_cannot_initialise_the_estimator_keep_the_estimate_and_the_run_goes_on(fake_host, tmp_path,
                                                                                              monkeypatch):
    initialize = KalmanJacobian.initialize
    calls = []

    def failing_the_second_time(self, m, n, probes):
        calls.append(len(probes))
        if len(calls) == 2:
            raise ValueError("the probes did not excite joint 3")
        return initialize(self, m, n, probes)

    monkeypatch.setattr(KalmanJacobian, "initialize", failing_the_second_time)
    result, rows, _ = stalled_run(fake_host, tmp_path)
    assert result.exit_code == ExitCode.OK, result.summary["end_reason"]
    reprobe = result.summary["reprobes"][0]
    assert reprobe["skipped"] == "the probes did not excite joint 3"
    after = rows[reprobe["step"]]
    assert "estimator_init" not in after and after["J_hat_seq"] >= rows[reprobe["step"] - 1]["J_hat_seq"]
    # the arm moved in the probes: the increment chain starts again after them, not across them
    fed_after = [i for row in rows[reprobe["step"]:] for i in row["increments"]]
    assert fed_after and fed_after[0]["t0"] > rows[reprobe["step"] - 1]["t"]
    summary = json.loads((result.run_dir / "summary.json").read_text())
    assert summary["reprobes"] == result.summary["reprobes"]


def stall_test(window_s: float, ratio: float):
    """The judge's stall test on its own: errors in a row with no tolerance reached."""
    from types import SimpleNamespace

    from uvs_core.runtime.verdict import Judge

    schedule = SimpleNamespace(stall_window_s=window_s, control_period_s=0.02, reprobe_on_stall=True,
                               max_reprobes=3, stall_ratio=ratio)
    config = SimpleNamespace(task=SimpleNamespace(track=None), schedule=schedule, safety=None)
    judge = Judge(config, 0.0, can_probe=True)  # type: ignore[arg-type]
    return judge._stalled


def test_a_window_shorter_than_a_control_period_compares_with_the_step_before():
    stalled = stall_test(window_s=0.001, ratio=0.95)
    assert [stalled(e) for e in (10.0, 10.0, 5.0)] == [False, True, False]


def test_an_error_that_fell_by_exactly_the_stall_ratio_is_not_a_stall():
    stalled = stall_test(window_s=0.04, ratio=0.5)  # 2 periods
    assert [stalled(e) for e in (10.0, 8.0, 5.0, 4.0, 2.5)] == [False, False, False, False, False]
    assert stalled(1.5) is False and stalled(2.0) is True  # 1.5 < 0.5 * 4.0; 2.0 > 0.5 * 2.5


def test_a_reprobe_is_in_the_progress_lines_and_the_printed_summary(fake_host, tmp_path):
    import io

    from uvs_core.runtime.report import print_summary

    progress = io.StringIO()
    from uvs_core.config.load import validate_pipeline
    from uvs_core.config.yaml_positions import parse_yaml

    text = kinematic_world.pipeline_text(str(tmp_path), mode="lockstep", controller=FREEZE, schedule=STALL)
    pipeline = validate_pipeline(parse_yaml(text, "fake.yaml"), fake_host, ["record.progress=true"])
    result = run_pipeline(pipeline, progress_stream=progress)
    reprobe = result.summary["reprobes"][0]
    assert (f"re-probe 1 at step {reprobe['step']}: the error stalled at {reprobe['error_px']:.3f} px; "
            "braking and probing again\n") in progress.getvalue()
    printed = io.StringIO()
    print_summary(result, printed)
    assert f"  re-probes {len(result.summary['reprobes'])}: step {reprobe['step']} at {reprobe['error_px']:.3f} px" \
        in printed.getvalue()
