"""Pipeline validation: every problem reported, each with its key path and YAML position."""

import textwrap

import pytest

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
    return caught.value.problems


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
    assert syntax == [syntax[0]] and "YAML syntax error at p.yaml:2:" in syntax[0]


def test_duplicate_key_is_an_error(uvs_host):
    problems = problems_of(GOOD + "task: {}\n", uvs_host)
    assert "duplicate key" in problems[0] and ":10:1" in problems[0]


def test_overrides_are_validated_like_the_file(uvs_host):
    pipeline = validate_pipeline(parse_yaml(GOOD, "p.yaml"), uvs_host, ["controller.gain=0.3", "schedule.mode=realtime"])
    assert pipeline.stage_configs["controller"].gain == 0.3
    assert pipeline.config.schedule.mode == "realtime"
    problems = problems_of(GOOD, uvs_host, ["controller.gain=-1", "controller.gian=2"])
    assert any(p.startswith("controller.gain at --set controller.gain=-1:") for p in problems)
    assert any(p.startswith("controller.gian at --set controller.gian=2:") for p in problems)
    assert "expected KEY.PATH=VALUE" in problems_of(GOOD, uvs_host, ["controller.gain"])[0]


def test_desired_needs_exactly_one_source(uvs_host):
    text = GOOD.replace("desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}", "desired: {}")
    assert any("exactly one of from_joints or features" in p for p in problems_of(text, uvs_host))


def test_a_calibrated_baseline_on_an_arm_without_ground_truth_is_refused_at_its_line(uvs_host):
    text = GOOD.replace("arm: {type: sapien_arm}", "arm: {type: serial_arm, port: /dev/ttyUSB0}") \
        .replace("estimator: {type: kalman, init: identity}", "estimator: {type: oracle}")
    problems = problems_of(text, uvs_host)
    assert len(problems) == 1 and problems[0].startswith("estimator.type at p.yaml:4:")
    assert "'oracle' is a calibrated baseline" in problems[0] and "'serial_arm' has none" in problems[0]


def test_an_override_of_a_whole_block_is_located_at_the_override(uvs_host):
    problems = problems_of(GOOD, uvs_host, ["estimator={type: kalmann}"])
    assert problems[0].startswith("estimator.type at --set estimator={type: kalmann}: unknown estimator type")
