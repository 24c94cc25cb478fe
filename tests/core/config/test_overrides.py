"""`--set` on a parsed file, without a plugin host: the value parsed as YAML (or kept as text),
split at the first '='; a key under a value that is not a section refused with the option named;
each key set located at its option; `BLOCK.type=X` starting the block from X's defaults, with a
note of the options dropped, none when the block had none or was set whole; and the loader's own
steps on a host of the test's: a file that is not a mapping, a block that is not one, every
unknown plugin reported with the host's hint, nested plugin options suggested at their level."""

from __future__ import annotations

import pytest

from uvs_core.config.load import apply_overrides, validate_pipeline
from uvs_core.config.yaml_positions import parse_yaml
from uvs_core.errors import ConfigError

FILE = "features: {type: white_blobs}\nestimator: {type: kalman, init: identity, alpha: 0.9}\ncontroller: {gain: 0.5}\n"


def overridden(*overrides: str, text: str = FILE):
    doc = parse_yaml(text, "p.yaml")
    notes = apply_overrides(doc, list(overrides))
    return doc, notes


def refusal(*overrides: str) -> str:
    with pytest.raises(ConfigError) as caught:
        overridden(*overrides)
    (problem,) = caught.value.problems
    return str(problem)


def test_a_value_is_parsed_as_yaml_and_kept_as_text_where_yaml_cannot_read_it():
    doc, _ = overridden("controller.gain=0.25", "controller.name=[unclosed", "controller.expr=a=b")
    assert doc.data["controller"] == {"gain": 0.25, "name": "[unclosed", "expr": "a=b"}  # split at the first '='


def test_an_option_without_a_value_is_refused_naming_the_option():
    assert refusal("controller.gain") == "--set 'controller.gain': expected KEY.PATH=VALUE, e.g. controller.gain=0.3"


def test_a_key_under_a_value_that_is_not_a_section_is_refused_naming_the_value():
    assert refusal("controller.gain.x.y=1") == "--set 'controller.gain.x.y=1': controller.gain is not a section"


def test_each_key_set_is_located_at_its_option_and_new_sections_are_made():
    doc, _ = overridden("features.type=white_blobs", "schedule.mode=realtime")
    assert doc.where(("features", "type")) == "--set features.type=white_blobs"
    assert doc.where(("schedule", "mode")) == "--set schedule.mode=realtime"
    assert doc.data["schedule"] == {"mode": "realtime"}


def test_selecting_other_plugins_resets_each_block_after_a_block_kept_its_type():
    doc, notes = overridden("features.type=white_blobs", "estimator.type=rls")
    assert doc.data["features"] == {"type": "white_blobs"} and doc.data["estimator"] == {"type": "rls"}
    assert notes == ["estimator.type=rls: dropped estimator.init, estimator.alpha (options of kalman)"]


def test_options_set_for_another_block_do_not_keep_this_blocks():
    _, notes = overridden("estimator.type=rls", "controller.init=3")
    assert notes == ["estimator.type=rls: dropped estimator.init, estimator.alpha (options of kalman)"]


def test_a_block_set_whole_or_one_without_options_gives_no_note():
    doc, notes = overridden("estimator.type=rls", "estimator={type: rls, forgetting: 0.99}")
    assert notes == [] and doc.data["estimator"] == {"type": "rls", "forgetting": 0.99}
    doc, notes = overridden("features.type=markers")
    assert notes == [] and doc.data["features"] == {"type": "markers"}


class Registry:
    def get(self, block, name):
        raise KeyError(f"unknown {block} type {name!r}")


class Host:
    """No plugin is installed; the hint names what was asked for, or is None for `features`."""

    registry = Registry()

    def failure_for(self, block, name):
        return None if block == "features" else f"hint for {block} {name}"


STAGES = ("arm: {type: a}\ncamera: {type: c}\nfeatures: {type: f}\nestimator: {type: e}\ncontroller: {type: k}\n"
          "task: {desired: {features: [1, 2]}}\n")


def validation_problems(text: str, host=None) -> list[str]:
    with pytest.raises(ConfigError) as caught:
        validate_pipeline(parse_yaml(text, "p.yaml"), host or Host())  # type: ignore[arg-type]
    return [str(problem) for problem in caught.value.problems]


def test_a_file_that_is_not_a_mapping_is_refused_at_its_start():
    with pytest.raises(ConfigError) as caught:
        validate_pipeline(parse_yaml("- arm\n- camera\n", "p.yaml"), Host())  # type: ignore[arg-type]
    (problem,) = caught.value.problems
    assert (problem.key, problem.message, problem.where) == ("", "a pipeline file must be a mapping of sections",
                                                             "p.yaml:1:1")


def test_every_unknown_plugin_is_reported_at_its_type_with_the_hosts_hint():
    problems = validation_problems(STAGES.replace("arm: {type: a}", "arm: {}"))
    assert problems[0] == "arm.type at p.yaml:1:1: required key is missing"  # the skeleton's, and the blocks after it
    assert problems[1:] == [
        "camera.type at p.yaml:2:10: unknown camera type 'c' (hint for camera c)",
        "features.type at p.yaml:3:12: unknown features type 'f'",
        "estimator.type at p.yaml:4:13: unknown estimator type 'e' (hint for estimator e)",
        "controller.type at p.yaml:5:14: unknown controller type 'k' (hint for controller k)"]


def test_a_stage_block_that_is_not_a_mapping_is_the_skeletons_problem():
    problems = validation_problems(STAGES.replace("arm: {type: a}", "arm: sapien_arm"))
    assert problems[0] == ("arm at p.yaml:1:1: Input should be a valid dictionary or instance of StageBlock "
                           "(got 'sapien_arm')")
    assert problems[1].startswith("camera.type at p.yaml:2:10: ")


def test_a_misspelt_nested_plugin_option_is_suggested_at_its_own_level(uvs_host):
    text = ("arm: {type: sapien_arm, world: {physics_rate: 1000}}\ncamera: {type: sapien_camera}\n"
            "features: {type: white_blobs}\nestimator: {type: kalman}\ncontroller: {type: proportional}\n"
            "task: {desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}}\n")
    assert validation_problems(text, uvs_host) == [
        "arm.world.physics_rate at p.yaml:1:33: unknown key for plugin 'sapien_arm'; did you mean 'physics_rate_hz'?"]


def test_a_validated_pipeline_keeps_its_file_and_builds_each_stage_from_its_options(uvs_host):
    text = ("arm: {type: sapien_arm}\ncamera: {type: sapien_camera}\nfeatures: {type: white_blobs}\n"
            "estimator: {type: kalman}\ncontroller: {type: proportional, gain: 0.25}\n"
            "task: {desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}}\n")
    doc = parse_yaml(text, "p.yaml")
    pipeline = validate_pipeline(doc, uvs_host)
    assert pipeline.source == "p.yaml" and pipeline.document is doc
    assert pipeline.build_stages()["controller"].config.gain == 0.25
