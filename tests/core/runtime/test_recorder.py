"""Each row of steps.jsonl says what happened at its control step, checked field by field against
the fake world that the lockstep run drove: the time, the joints read, the command the arm took,
the features and their error, the estimate used, the increments fed, the probes of the
initialisation; and the summary's counts agree with the rows."""

import json

import numpy as np
import pytest

from uvs_core.errors import ExitCode
from uvs_core.runtime.recorder import read_steps
from uvs_core.runtime.runner import run_pipeline
from uvs_core.testing import kinematic_world

CONTROL_PERIOD_S = 0.02  # kinematic_world.pipeline_text's schedule
ESTIMATOR_PERIOD_S = 0.04


@pytest.fixture
def lockstep_run(fake_host, tmp_path):
    # A run per test (under a second): mutmut counts the code a fixture runs as called by the test
    # that set it up, so a run shared by the module would be checked by its first test only.
    result = run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path / "record"), mode="lockstep"))
    assert result.exit_code == ExitCode.OK, result.summary["end_reason"]
    return result, read_steps(result.run_dir), json.loads((result.run_dir / "goal.json").read_text()), \
        kinematic_world.WORLDS[-1]


def test_rows_are_numbered_and_timed_one_control_period_apart(lockstep_run):
    result, rows, _, _ = lockstep_run
    assert [row["step"] for row in rows] == list(range(1, len(rows) + 1)) and result.summary["steps"] == len(rows)
    assert np.diff([row["t"] for row in rows]) == pytest.approx(CONTROL_PERIOD_S)
    assert rows[-1]["t"] == pytest.approx(result.summary["start_time_s"] + result.summary["time_to_converge_s"])


def test_each_row_holds_the_joints_then_and_the_command_the_arm_took(lockstep_run):
    result, rows, _, world = lockstep_run
    servo = [(sim, u) for _, sim, u in world.commands if sim >= rows[0]["t"] - 1e-12]
    for row, (sim, u) in zip(rows, servo, strict=False):
        assert sim == pytest.approx(row["t"]) and np.array_equal(row["u"], u)
    assert np.all(servo[len(rows)][1] == 0)  # then the stop at convergence
    for before, after in zip(rows, rows[1:], strict=False):  # q integrates the command sent
        assert np.allclose(after["q"], np.asarray(before["q"]) + CONTROL_PERIOD_S * np.asarray(before["u"]))
        assert np.array_equal(after["q_dot"], before["u"])  # the fake arm reports the velocity commanded
    assert result.summary["peak_joint_velocity_rad_s"] == pytest.approx(max(np.abs(row["u"]).max() for row in rows))


def test_each_row_holds_the_features_seen_then_and_their_error_to_the_goal(lockstep_run):
    _, rows, goal, world = lockstep_run
    for row in rows:
        assert np.allclose(row["f"], world.image_points(np.asarray(row["q"])))
        assert row["f_star"] == goal["f_star"] and row["valid"] == [True] * 4
        assert row["error_px"] == pytest.approx(np.linalg.norm(np.subtract(row["f_star"], row["f"])))
        assert row["feature_age_s"] == pytest.approx(0.0, abs=1e-9)  # lockstep: the frame of the same instant
        assert row["zero_reason"] is None


def test_each_row_holds_the_estimate_it_used_and_the_increments_fed_since_the_last(lockstep_run):
    _, rows, goal, _ = lockstep_run
    # At t0 the estimator has one sample, no increment: the first row uses J0 from the probes; then
    # each estimator tick (every other step) feeds one increment and numbers a new estimate.
    steps_per_update = round(ESTIMATOR_PERIOD_S / CONTROL_PERIOD_S)
    assert rows[0]["J_hat"] == goal["J0"]
    assert [row["J_hat_seq"] for row in rows] == [k // steps_per_update for k in range(len(rows))]
    assert [len(row["increments"]) for row in rows] == [int(k > 0 and k % steps_per_update == 0)
                                                       for k in range(len(rows))]
    for row in rows:
        J = np.asarray(row["J_hat"])
        assert row["cond_J_hat"] == pytest.approx(np.linalg.cond(J))
        assert np.asarray(row["J_std"]).shape == J.shape and np.all(np.asarray(row["J_std"]) > 0)
        assert isinstance(row["estimator_info"], dict)
    fed = [row["increments"] for row in rows]
    chain = [increment for increments in fed for increment in increments]
    for earlier, later in zip(chain, chain[1:], strict=False):
        assert later["t0"] == earlier["t1"] and later["q0"] == earlier["q1"]  # one chain of samples
    for row, increments in zip(rows, fed, strict=True):
        for increment in increments:  # fed at this step: the sample of this step ends it
            assert increment["t1"] == pytest.approx(row["t"]) and increment["f1"] == row["f"]


def test_the_first_row_carries_the_probes_that_initialised_the_estimate(lockstep_run):
    _, rows, goal, _ = lockstep_run
    assert rows[0]["estimator_init"] == {"probes": goal["probes"]} and len(goal["probes"]) == 6
    assert all("estimator_init" not in row for row in rows[1:])
    for probe in goal["probes"]:
        assert probe["t1"] > probe["t0"] and not probe["after_gap"]


# ----- the recorder on its own ---------------------------------------------------------------------

def test_a_run_without_a_name_gets_a_timestamped_directory_and_a_second_one_beside_it(tmp_path):
    import re

    from uvs_core.config.model import RecordConfig
    from uvs_core.runtime.recorder import make_run_dir

    first = make_run_dir(RecordConfig(dir=str(tmp_path)), max_steps=10)
    second = make_run_dir(RecordConfig(dir=str(tmp_path)), max_steps=10)
    assert re.fullmatch(r"\d{8}-\d{6}", first.name), first.name
    assert second != first and re.fullmatch(r"\d{8}-\d{6}(-2)?", second.name), second.name  # -2: the same second
    assert (first / "steps.jsonl").exists() and (second / "steps.jsonl").exists()


def test_numpy_values_become_plain_json_and_non_finite_numbers_null():
    from uvs_core.runtime.recorder import to_jsonable

    out = to_jsonable({"nan": np.float64("nan"), "inf": float("inf"), "x": np.float32(0.5), "n": np.int64(3),
                       "ok": np.bool_(True), "no": np.bool_(False), "v": np.array([1.0, np.nan]), 7: (np.int8(1),)})
    assert out == {"nan": None, "inf": None, "x": 0.5, "n": 3, "ok": True, "no": False, "v": [1.0, None], "7": [1]}
    assert [type(out[k]) for k in ("x", "n", "ok")] == [float, int, bool]
    json.dumps(out, allow_nan=False)  # strict JSON


def test_each_step_is_on_disk_once_written_and_json_files_are_indented_for_people(tmp_path):
    from uvs_core.runtime.recorder import RunRecorder

    recorder = RunRecorder(tmp_path)
    recorder.step({"step": 0, "u": np.zeros(2)})
    assert read_steps(tmp_path) == [{"step": 0, "u": [0.0, 0.0]}]  # read while the recorder is still open
    summary = recorder.write_json("summary.json", {"steps": 1, "end": {"reason": "done"}})
    assert summary.read_text() == '{\n  "steps": 1,\n  "end": {\n    "reason": "done"\n  }\n}\n'
    recorder.close()
    recorder.close()  # twice is harmless
    with pytest.raises(ValueError, match="closed file"):
        recorder.step({"step": 1})  # closed: nothing more is written


def test_runs_of_the_same_name_are_numbered_from_2(tmp_path):
    from uvs_core.config.model import RecordConfig
    from uvs_core.runtime.recorder import make_run_dir

    names = [make_run_dir(RecordConfig(dir=str(tmp_path), name="demo"), max_steps=10).name for _ in range(3)]
    assert names == ["demo", "demo-2", "demo-3"]


@pytest.mark.parametrize("video", [False, True])
def test_the_room_a_run_needs_is_its_steps_and_frames_on_top_of_the_fixed_files(tmp_path, monkeypatch, video):
    from uvs_core.config.model import RecordConfig
    from uvs_core.errors import ConfigError
    from uvs_core.runtime import recorder as record

    steps = 375 if video else 500  # with video 45.5 MB: a half that rounds up
    needed = record.MIN_FREE_BYTES + steps * (record.BYTES_PER_STEP + (record.BYTES_PER_VIDEO_FRAME if video else 0))
    for free, fits in ((needed, True), (needed - 1, False), (23_500_000, False)):  # 23.5: rounds to 24
        monkeypatch.setattr(record.shutil, "disk_usage", lambda path, free=free: type("Usage", (), {"free": free})())
        config = RecordConfig(dir=str(tmp_path), name=f"r{free}", video=video)
        if fits:
            assert record.make_run_dir(config, max_steps=steps).is_dir()
        else:
            with pytest.raises(ConfigError) as caught:
                record.make_run_dir(config, max_steps=steps)
            assert [problem.key for problem in caught.value.problems] == ["record.dir"]
            assert caught.value.problems[0].message == (
                f"{free / 1e6:.0f} MB free on the disk of {tmp_path}, and a run of task.max_steps={steps} steps may "
                f"record {needed / 1e6:.0f} MB: free some space or set record.dir to another disk")
            assert not (tmp_path / f"r{free}").exists()


def test_a_run_directory_that_cannot_be_created_says_what_to_set(tmp_path):
    from uvs_core.config.model import RecordConfig
    from uvs_core.errors import ConfigError
    from uvs_core.runtime.recorder import make_run_dir

    (tmp_path / "a_file").write_text("not a folder")
    with pytest.raises(ConfigError, match="cannot create the run directory .*; set record.dir to a writable folder$"):
        make_run_dir(RecordConfig(dir=str(tmp_path / "a_file" / "runs")), max_steps=10)


def test_rows_kept_in_memory_are_copies_of_the_arrays_handed_in(tmp_path):
    """A stage may reuse an array after handing it on: the kept row must not change with it."""
    from uvs_core.runtime.recorder import RunRecorder
    recorder = RunRecorder(tmp_path, in_memory=True)
    q, u = np.array([1.0, 2.0]), np.array([0.5, 0.5])
    recorder.step({"step": 1, "q": q, "note": "x"})
    recorder.commands([{"u": u, "cause": "control"}])
    q[0], u[0] = 9.0, 9.0
    assert recorder.kept_steps[0]["q"].tolist() == [1.0, 2.0] and recorder.kept_steps[0]["note"] == "x"
    assert recorder.kept_commands[0]["u"].tolist() == [0.5, 0.5] and recorder.kept_commands[0]["cause"] == "control"
    assert not (tmp_path / "steps.jsonl").exists()


def test_the_commands_file_is_read_back_and_a_record_without_one_gives_none(tmp_path):
    from uvs_core.runtime.recorder import read_commands
    assert read_commands(tmp_path) is None
    (tmp_path / "commands.jsonl").write_text('{"t": 0.02, "cause": "stop"}\n{"t": 0.04, "cau')  # cut short by a crash
    assert read_commands(tmp_path) == [{"t": 0.02, "cause": "stop"}]
    assert read_commands(str(tmp_path)) == [{"t": 0.02, "cause": "stop"}]
