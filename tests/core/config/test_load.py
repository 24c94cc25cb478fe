"""Pipeline validation: every problem reported, each with its key path and YAML position."""

import textwrap

import pytest
import yaml
from checkout import ROOT

from uvs_core.config.load import validate_pipeline
from uvs_core.config.yaml_positions import parse_yaml
from uvs_core.errors import ConfigError

GOOD = textwrap.dedent("""\
    arm: {type: sapien_arm}
    camera: {type: sapien_camera}
    features: {type: white_blobs}
    estimator: {type: kalman, init: identity}
    controller:
      type: proportional
      gain: 0.5
    task:
      desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}
""")


def problems_of(text, host, overrides=()):
    with pytest.raises(ConfigError) as caught:
        validate_pipeline(parse_yaml(text, "p.yaml"), host, list(overrides))
    return [str(problem) for problem in caught.value.problems]


def test_good_pipeline_validates(uvs_host):
    pipeline = validate_pipeline(parse_yaml(GOOD, "p.yaml"), uvs_host)
    assert pipeline.stage_configs["controller"].gain == 0.5
    assert pipeline.stage_classes["estimator"].name == "kalman"


def test_misspelt_key_wrong_type_and_unknown_plugin_all_reported_with_lines(uvs_host):
    text = GOOD.replace("gain: 0.5", "gian: 0.5").replace("init: identity", "init: 3") \
        .replace("type: white_blobs", "type: white_blob")
    problems = problems_of(text, uvs_host)
    assert len(problems) == 3, problems
    features, estimator, controller = problems
    assert features.startswith("features.type at p.yaml:3:")
    assert "unknown features type 'white_blob'" in features and "did you mean 'white_blobs'" in features
    assert estimator.startswith("estimator.init at p.yaml:4:") and "identity" in estimator
    assert controller.startswith("controller.gian at p.yaml:7:3:") and "did you mean 'gain'" in controller


def test_a_world_option_at_the_arm_top_level_is_named_with_its_place_under_world(uvs_host):
    problems = problems_of(GOOD.replace("arm: {type: sapien_arm}", "arm: {type: sapien_arm, physics_rate_hz: 1000}"),
                           uvs_host)
    assert problems == ["arm.physics_rate_hz at p.yaml:1:25: unknown key for plugin 'sapien_arm'; it goes in the "
                        "'world' block: arm.world.physics_rate_hz"]
    assert validate_pipeline(parse_yaml(GOOD, "p.yaml"), uvs_host, ["arm.world.physics_rate_hz=1000"]) \
        .stage_configs["arm"].world.physics_rate_hz == 1000


def test_skeleton_errors_point_at_the_key(uvs_host):
    text = GOOD + "schedule: {mode: lockstep, control_period: 0.02}\nrecord: {plots: maybe}\n"
    problems = problems_of(text, uvs_host)
    assert any(p.startswith("schedule.control_period at p.yaml:10:") and "control_period_s" in p for p in problems)
    assert any(p.startswith("record.plots at p.yaml:11:") for p in problems)


def test_missing_section_and_yaml_syntax_error(uvs_host):
    problems = problems_of(GOOD.replace("task:", "tusk:"), uvs_host)
    assert any(p.startswith("task at ") and "missing" in p for p in problems)
    assert any(p.startswith("tusk at p.yaml:8:1") for p in problems)
    syntax = problems_of("arm: {type: x\n", uvs_host)
    assert syntax == [syntax[0]] and syntax[0].startswith("p.yaml:2:") and "YAML syntax error" in syntax[0]


def test_duplicate_key_is_an_error(uvs_host):
    problems = problems_of(GOOD + "task: {}\n", uvs_host)
    assert "duplicate key" in problems[0] and ":10:1" in problems[0]


def test_overrides_are_validated_like_the_file(uvs_host):
    overrides = ["controller.gain=0.3", "schedule.mode=realtime"]
    pipeline = validate_pipeline(parse_yaml(GOOD, "p.yaml"), uvs_host, overrides)
    assert pipeline.stage_configs["controller"].gain == 0.3
    assert pipeline.config.schedule.mode == "realtime"
    problems = problems_of(GOOD, uvs_host, ["controller.gain=-1", "controller.gian=2"])
    assert any(p.startswith("controller.gain at --set controller.gain=-1:") for p in problems)
    assert any(p.startswith("controller.gian at --set controller.gian=2:") for p in problems)
    assert "expected KEY.PATH=VALUE" in problems_of(GOOD, uvs_host, ["controller.gain"])[0]


def test_desired_needs_exactly_one_source(uvs_host):
    text = GOOD.replace("desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}", "desired: {}")
    assert any("exactly one of from_joints or features" in p for p in problems_of(text, uvs_host))


REALTIME_SERIAL = GOOD.replace("arm: {type: sapien_arm}", "arm: {type: serial_arm, port: /dev/ttyUSB0}") \
    .replace("camera: {type: sapien_camera}", "camera: {type: opencv_camera}") + "schedule: {mode: realtime}\n"


def test_a_calibrated_baseline_on_an_arm_without_ground_truth_is_refused_at_its_line(uvs_host):
    text = REALTIME_SERIAL.replace("estimator: {type: kalman, init: identity}", "estimator: {type: oracle}")
    problems = problems_of(text, uvs_host)
    assert len(problems) == 1 and problems[0].startswith("estimator.type at p.yaml:4:"), problems
    assert "'oracle' is a calibrated baseline" in problems[0] and "'serial_arm' has none" in problems[0]


def test_what_a_pipeline_needs_from_its_arm_is_checked_at_load_time_with_lines(uvs_host):
    serial = GOOD.replace("arm: {type: sapien_arm}", "arm: {type: serial_arm, port: /dev/ttyUSB0}")
    problems = problems_of(serial, uvs_host)
    assert len(problems) == 2, problems
    assert problems[0].startswith("schedule.mode at p.yaml:1:") and "lockstep (the default) needs a simulated arm" \
        in problems[0] and "schedule.mode: realtime" in problems[0]
    assert problems[1].startswith("camera.type at p.yaml:2:") and "needs arm type 'sapien_arm'" in problems[1]
    placed = REALTIME_SERIAL.replace("desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}",
                                     "desired: {from_joints: [0, 0, 0, 0, 0, 0]}\n  start: {joints: [0, 0]}")
    problems = problems_of(placed, uvs_host)
    assert [p.split(":")[0] for p in problems] == ["task.desired.from_joints at p.yaml", "task.start.joints at p.yaml"]
    assert all("cannot be placed at joint positions" in p for p in problems)
    rate = problems_of(REALTIME_SERIAL.replace("{mode: realtime}", "{mode: realtime, rate_factor: 2}"), uvs_host)
    assert len(rate) == 1 and rate[0].startswith("schedule.rate_factor at p.yaml:10:"), rate


def test_vector_sizes_are_checked_at_load_time(uvs_host):
    short = problems_of(GOOD.replace("[1, 2, 3, 4, 5, 6, 7, 8]", "[1, 2, 3]"), uvs_host)
    assert len(short) == 1 and short[0].startswith("task.desired.features at p.yaml:9:"), short
    assert "expected 8 numbers" in short[0] and "got 3" in short[0]
    joints = problems_of(GOOD.replace("desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}",
                                      "desired: {from_joints: [0, 0, 0, 0, 0]}\n  start: {joints: [0, 0]}")
                         .replace("gain: 0.5", "gain: 0.5\n  jacobian: estimate"), uvs_host)
    assert [p.split(" at ")[0] for p in joints] == ["task.desired.from_joints", "task.start.joints"], joints
    assert "expected 6 joint angles" in joints[0] and "got 5" in joints[0] and "got 2" in joints[1]
    goal = problems_of(GOOD.replace("gain: 0.5", "gain: 0.5\n  jacobian: goal"), uvs_host)
    assert len(goal) == 1 and "uses the goal Jacobian" in goal[0], goal
    assert goal[0].startswith("task.desired.features at"), goal


def test_an_override_of_a_whole_block_is_located_at_the_override(uvs_host):
    problems = problems_of(GOOD, uvs_host, ["estimator={type: kalmann}"])
    assert problems[0].startswith("estimator.type at --set estimator={type: kalmann}: unknown estimator type")



EXAMPLES = ["examples/four_dots.yaml", "examples/four_dots_fast.yaml"]


def test_selecting_a_plugin_by_its_type_starts_the_block_from_its_defaults(uvs_host):
    pipeline = validate_pipeline(parse_yaml(GOOD, "p.yaml"), uvs_host, ["estimator.type=broyden"])
    assert pipeline.stage_classes["estimator"].name == "broyden"
    assert pipeline.stage_configs["estimator"] == pipeline.stage_classes["estimator"].Config()
    assert pipeline.notes == ("estimator.type=broyden: dropped estimator.init (options of kalman)",)


@pytest.mark.parametrize("order", [["estimator.type=broyden", "estimator.alpha=0.5"],
                                   ["estimator.alpha=0.5", "estimator.type=broyden"]])
def test_options_set_with_the_type_are_kept_whatever_the_order(uvs_host, order):
    text = GOOD.replace("init: identity", "init: identity, alpha: 0.9")  # alpha: set in the file and again
    pipeline = validate_pipeline(parse_yaml(text, "p.yaml"), uvs_host, order)
    assert pipeline.stage_configs["estimator"].alpha == 0.5
    assert pipeline.notes == ("estimator.type=broyden: dropped estimator.init (options of kalman)",)


def test_the_same_type_keeps_the_options_and_a_whole_block_needs_no_note(uvs_host):
    same = validate_pipeline(parse_yaml(GOOD, "p.yaml"), uvs_host, ["estimator.type=kalman"])
    assert same.stage_configs["estimator"].init == "identity" and same.notes == ()
    whole = validate_pipeline(parse_yaml(GOOD, "p.yaml"), uvs_host, ["estimator={type: broyden}"])
    assert whole.stage_classes["estimator"].name == "broyden" and whole.notes == ()
    controller = validate_pipeline(parse_yaml(GOOD, "p.yaml"), uvs_host, ["controller.type=proportional"])
    assert controller.stage_configs["controller"].gain == 0.5


def test_an_option_the_new_plugin_lacks_is_refused_at_its_option_with_the_note(uvs_host):
    with pytest.raises(ConfigError) as caught:
        validate_pipeline(parse_yaml(GOOD, "p.yaml"), uvs_host, ["estimator.alpah=1", "estimator.type=broyden"])
    assert [str(p) for p in caught.value.problems] == [
        "estimator.alpah at --set estimator.alpah=1: unknown key for plugin 'broyden'; did you mean 'alpha'?"]
    assert caught.value.notes == ("estimator.type=broyden: dropped estimator.init (options of kalman)",)
    missing = problems_of(GOOD, uvs_host, ["estimator.type=kalmann"])
    assert missing[0].startswith("estimator.type at --set estimator.type=kalmann: unknown estimator type")


@pytest.mark.parametrize("example", EXAMPLES)
def test_uvs_validate_selects_another_estimator_on_the_shipped_examples(example, capsys):
    from uvs_core import cli
    path = str(ROOT / example)
    assert cli.main(["validate", path, "--set", "estimator.type=broyden", "--set", "estimator.alpha=0.5"]) == 0
    out, err = capsys.readouterr()
    assert "estimator=broyden" in out
    old = yaml.safe_load((ROOT / example).read_text())["estimator"]
    dropped = ", ".join(f"estimator.{key}" for key in old if key != "type")
    assert err == f"note: estimator.type=broyden: dropped {dropped} (options of {old['type']})\n"
