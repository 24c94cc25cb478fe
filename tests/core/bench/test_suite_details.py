"""Details of loading a suite (uvs_core/bench/suite.py) on the kinematic test world: what a file
that cannot be read or is not a mapping says, a failing pipeline's problem kept with its own key
and place, every problem kept when a later pair loads fine, and the load-time draw check of an arm
whose options are a mapping (in any key order) or a path. The arm that draws starts is fake_arm
with a start distribution of its own (DrawingArm)."""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import pytest
from bench_fakes import StagesPlugin
from pydantic import BaseModel, Field
from test_suite_loading import the_one_problem, write

from uvs_core.bench.suite import load_suite
from uvs_core.errors import ConfigError
from uvs_core.stages import ArmDriver
from uvs_core.testing import kinematic_world


class DrawingArmConfig(kinematic_world.FakeArmConfig):
    calibration: dict[str, float] = Field(default_factory=dict, description="a mapping option (offsets by name)")
    model_file: Path | None = Field(default=None, description="a path option (a file the arm would read)")


class Spread(BaseModel):
    spread_rad: float = 0.05


class DrawingArm(kinematic_world.FakeArm, ArmDriver[DrawingArmConfig]):
    """fake_arm that draws random starts near the goal (RandomStarts); every draw check is counted."""

    name = "drawing_arm"
    StartDistribution = Spread
    checks: ClassVar[list] = []

    @classmethod
    def random_start(cls, configs, desired_joints, rng, distribution, max_draws=1000):
        cls.checks.append(max_draws)
        return desired_joints + rng.uniform(-distribution.spread_rad, distribution.spread_rad, desired_joints.size)


@pytest.fixture
def drawing_host(host, monkeypatch):
    """conftest's host (the kinematic world) with drawing_arm; its draw checks counted from zero."""
    host.register(StagesPlugin(DrawingArm), "drawing_arm")
    monkeypatch.setattr(DrawingArm, "checks", [])
    return host


def drawing_pipeline(tmp_path, name: str = "pipeline.yaml", **parts) -> Path:
    path = tmp_path / name
    path.write_text(kinematic_world.pipeline_text(tmp_path / "runs", mode="lockstep", arm_type="drawing_arm", **parts))
    return path


NEAR = "{random: {spread_rad: 0.05}}"


def test_a_suite_file_that_cannot_be_read_says_it_is_the_suite_file(host, tmp_path):
    """The message names the file as the suite file (not a pipeline), with the OS's reason."""
    path = tmp_path / "missing.yaml"
    problem = the_one_problem(path, host)
    assert problem == f"cannot read suite file {path}: No such file or directory"


def test_a_suite_that_is_not_a_mapping_is_a_problem_of_the_whole_file(host, tmp_path):
    """Key "" (the whole file), so the problem reads `file:1:1: message`."""
    path = write(tmp_path, "- just\n- a list\n")
    with pytest.raises(ConfigError) as caught:
        load_suite(path, host)
    problem, = caught.value.problems
    assert problem.key == "" and problem.where == f"{path}:1:1"
    assert str(problem) == f"{path}:1:1: a suite file must be a mapping"


def test_a_failing_pipeline_keeps_its_own_key_and_place(host, tmp_path):
    """The pipeline's problem keeps its key and its file:line:col in the pipeline file;
    only the message gains where in the suite it was loaded."""
    bad = tmp_path / "bad.yaml"
    bad.write_text(kinematic_world.pipeline_text(tmp_path / "runs", mode="lockstep",
                                                 controller="type: proportional, gain: -1"))
    path = write(tmp_path, """\
name: s
pipeline: bad.yaml
variants:
  - name: v
scenarios:
  - name: x
""")
    with pytest.raises(ConfigError) as caught:
        load_suite(path, host)
    problem, = caught.value.problems
    line = next(n for n, text in enumerate(bad.read_text().splitlines(), 1) if text.startswith("controller:"))
    assert problem.key == "controller.gain" and problem.where.startswith(f"{bad}:{line}:")
    assert str(problem).startswith(f"controller.gain at {bad}:{line}:")
    assert problem.message.endswith(f"(in variants.0 (v) at {path}:4:5 in scenario 'x' at {path}:6:5)")


def near_suite(tmp_path, *variants: str):
    """Suite `s` on the drawing arm's pipeline: the given variants (flow mappings), one scenario
    `near` with the random start NEAR."""
    drawing_pipeline(tmp_path)
    lines = "".join(f"  - {variant}\n" for variant in variants)
    return write(tmp_path, f"name: s\npipeline: pipeline.yaml\nvariants:\n{lines}scenarios:\n"
                           f"  - {{name: near, start: {NEAR}}}\n")


def test_a_failing_pipeline_is_reported_when_a_later_pair_loads_and_draws_fine(drawing_host, tmp_path):
    """The problems of earlier pairs survive a later pair whose random start checks out."""
    path = near_suite(tmp_path, "{name: bad, set: [controller.gain=-1]}", "{name: good}")
    problem = the_one_problem(path, drawing_host)
    assert problem.startswith("controller.gain at --set controller.gain=-1: ")
    assert problem.endswith(f"(in variants.0 (bad) at {path}:4:5 in scenario 'near' at {path}:7:5)")
    assert DrawingArm.checks == [40]  # the good variant's start was checked


def test_arm_options_that_differ_only_in_key_order_share_one_draw_check(drawing_host, tmp_path):
    """A mapping option is the same option in any key order: one check for both variants."""
    path = near_suite(tmp_path, '{name: ab, set: ["arm.calibration={a: 0.1, b: 0.2}"]}',
                      '{name: ba, set: ["arm.calibration={b: 0.2, a: 0.1}"]}',
                      '{name: other, set: ["arm.calibration={a: 0.1, b: 0.3}"]}')
    loaded = load_suite(path, drawing_host)
    assert list(loaded.pipelines[("ba", "near")].stage_configs["arm"].calibration) == ["b", "a"]
    assert DrawingArm.checks == [40, 40]  # ab and ba share one; other values are another


def test_an_arm_with_a_path_option_has_its_random_starts_checked(drawing_host, tmp_path):
    """Options of any type pydantic writes as JSON (a path here) take part in the check's key."""
    drawing_pipeline(tmp_path, arm="model_file: arm_model.json")
    path = write(tmp_path, f"""\
name: s
pipeline: pipeline.yaml
variants: [{{name: a}}, {{name: b}}]
scenarios:
  - {{name: near, start: {NEAR}}}
""")
    loaded = load_suite(path, drawing_host)
    assert loaded.pipelines[("a", "near")].stage_configs["arm"].model_file == Path("arm_model.json")
    assert DrawingArm.checks == [40]  # a and b share one
