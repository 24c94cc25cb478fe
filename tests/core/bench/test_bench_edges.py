"""Bench details the other bench tests leave open: an exact half turn's rotation log, a figure
without a footer laid out over the whole figure, the suite's load-time draw check with options
JSON has no literal for and its seed, a scenario that leaves out the first variant, a stage from
a module with no file, a trial whose marker went while it ran, and safety metrics of a record
with a reading or command that was not finite (null in steps.jsonl, commands.jsonl)."""

from __future__ import annotations

import enum
import math
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
from bench_fakes import StagesPlugin
from pydantic import Field
from test_excursion_cases import pose, rot
from test_figure_details import union_in_figure
from test_report_figures import drawn, row  # noqa: F401 (drawn: a fixture)
from test_suite_details import Spread
from test_suite_loading import write
from test_trial_details import a_trial, stage_class
from test_trial_metrics import LIMITS, step

from uvs_core.bench import excursion
from uvs_core.bench import trials as trials_module
from uvs_core.bench.excursion import camera_excursions
from uvs_core.bench.report import plot_report
from uvs_core.bench.suite import load_suite
from uvs_core.bench.trials import code_digest, expand, run_trial, running_marker, safety_metrics
from uvs_core.stages import ArmDriver, CameraDriver
from uvs_core.testing import kinematic_world

# --- the rotation log at exactly half a turn ---------------------------------------------------------


def test_an_exact_half_turn_is_read_as_half_a_turn_about_the_positive_axis():
    """diag(-1, -1, 1) has no skew part left at all: either way round is the same rotation, and the
    log takes the axis as eigh gives it (+z), so a camera turning the positive way about z to that
    goal follows the geodesic (no excursion) and one turning the other way is 90 deg off it."""
    half = np.diag([-1.0, -1.0, 1.0])
    np.testing.assert_array_equal(excursion._rotation_log(half), [0.0, 0.0, math.pi])
    np.testing.assert_array_equal(excursion._rotation_log(np.diag([1.0, -1.0, -1.0])), [math.pi, 0.0, 0.0])
    goal = pose(half)
    positive = np.array([pose(rot(2, a)) for a in np.linspace(0.0, math.pi, 7)[:-1]] + [goal])
    assert camera_excursions(positive, goal)[1] == pytest.approx(0.0, abs=0.6)
    negative = np.array([pose(rot(2, -a)) for a in np.linspace(0.0, math.pi, 7)[:-1]] + [goal])
    assert camera_excursions(negative, goal)[1] == pytest.approx(90.0, abs=0.6)



@pytest.mark.parametrize("axis", [(-0.48, 0.6, -0.64), (1.0, 4.0, 8.0), (1.0, 1.0, 1.0), (3.0, 4.0, 12.0),
                                  (1.0, 2.0, 3.0)])
def test_an_exact_half_turn_about_any_axis_is_read_along_the_eigenvector_of_r_itself(axis):
    """2 k k^T - I is symmetric to the last bit (no skew part to choose a sign): the rotation vector
    is pi along R's own unit eigenvector of eigenvalue 1 as eigh gives it (the sign R cannot tell),
    the same axis anyone taking it from R with eigh gets."""
    k = np.array(axis) / np.linalg.norm(axis)
    R = 2 * np.outer(k, k) - np.eye(3)
    values, vectors = np.linalg.eigh(R)
    axis_of_r = vectors[:, np.argmax(values)]
    np.testing.assert_allclose(axis_of_r, np.sign(axis_of_r @ k) * k, atol=1e-12)
    np.testing.assert_allclose(excursion._rotation_log(R), math.pi * axis_of_r, atol=1e-7)

# --- a figure without a footer -----------------------------------------------------------------------


def test_without_a_footer_the_plots_are_laid_out_over_the_whole_figure(tmp_path, drawn):  # noqa: F811
    """No provenance, no footer: tight_layout still runs, over the whole figure (not the default
    subplot margins), so the plots reach the figure's edges on every side."""
    plot_report([row("a", 0, True, 1.0)], tmp_path)
    figure, = drawn
    x0, y0, x1, y1 = union_in_figure(figure)
    assert 0 <= x0 < 0.05 and 0.95 < x1 <= 1 and 0 <= y0 < 0.04 and 0.95 < y1 <= 1
    assert not figure.texts


# --- the suite's load-time draw check ----------------------------------------------------------------


class Mount(enum.Enum):
    FLOOR = "floor"
    CEILING = "ceiling"


class Shape(enum.Enum):
    UNIFORM = "uniform"
    EDGES = "edges"


class MountedArmConfig(kinematic_world.FakeArmConfig):
    mount: Mount = Field(Mount.FLOOR, description="an enum option (JSON writes it as its value)")


class MountedCameraConfig(kinematic_world.FakeCameraConfig):
    mount: Mount = Field(Mount.FLOOR, description="an enum option")
    lens_file: Path | None = Field(None, description="a path option")


class ShapedSpread(Spread):
    shape: Shape = Shape.UNIFORM


class MountedArm(kinematic_world.FakeArm, ArmDriver[MountedArmConfig]):
    """fake_arm with an enum option whose start distribution has one too; each draw check records
    the first number its generator gives."""

    name = "mounted_arm"
    StartDistribution = ShapedSpread
    checks: ClassVar[list] = []

    @classmethod
    def random_start(cls, configs, desired_joints, rng, distribution, max_draws=1000):
        cls.checks.append(rng.random())
        return desired_joints + rng.uniform(-distribution.spread_rad, distribution.spread_rad, desired_joints.size)


class MountedCamera(kinematic_world.FakeCamera, CameraDriver[MountedCameraConfig]):
    name = "mounted_camera"


@pytest.fixture
def mounted_host(host, monkeypatch):
    host.register(StagesPlugin(MountedArm, MountedCamera), "mounted_arm")
    monkeypatch.setattr(MountedArm, "checks", [])
    return host


def mounted_suite(tmp_path, first_seed: int = 0) -> Path:
    """Two variants of one pipeline (mounted_arm, mounted_camera), one random start `near`."""
    text = kinematic_world.pipeline_text(tmp_path / "runs", mode="lockstep", arm_type="mounted_arm",
                                         arm="mount: ceiling", camera="mount: ceiling, lens_file: lens.json")
    (tmp_path / "pipeline.yaml").write_text(text.replace("type: fake_camera", "type: mounted_camera"))
    return write(tmp_path, f"name: s\npipeline: pipeline.yaml\nfirst_seed: {first_seed}\n"
                           "variants: [{name: a}, {name: b}]\n"
                           "scenarios:\n  - {name: near, start: {random: {spread_rad: 0.05, shape: edges}}}\n")


def test_enum_and_path_options_of_the_arm_camera_and_start_take_part_in_the_draw_checks_key(mounted_host,
                                                                                             tmp_path):
    """Options pydantic writes as JSON but json.dumps cannot write as they are (an enum, a path) in
    the arm, the camera and the start distribution: the suite loads, both variants share one check."""
    loaded = load_suite(mounted_suite(tmp_path), mounted_host)
    configs = loaded.pipelines[("a", "near")].stage_configs
    assert configs["arm"].mount is Mount.CEILING and configs["camera"].lens_file == Path("lens.json")
    assert len(MountedArm.checks) == 1


def test_the_draw_check_draws_from_the_suites_first_seed(mounted_host, tmp_path):
    """The load-time check samples from first_seed's generator: the same draws on every load, and
    the seed the problem message names is the one the draws came from."""
    load_suite(mounted_suite(tmp_path, first_seed=7), mounted_host)
    assert MountedArm.checks == [np.random.default_rng(7).random()]


# --- expand: a scenario that leaves out the first variant --------------------------------------------


def test_a_scenario_that_leaves_out_the_first_variant_still_runs_the_later_ones(host, tmp_path):
    """variants: [c] in the scenario: a and b are skipped, c (after them) still has its trials."""
    (tmp_path / "pipeline.yaml").write_text(kinematic_world.pipeline_text(tmp_path / "runs", mode="lockstep"))
    path = write(tmp_path, "name: s\npipeline: pipeline.yaml\ntrials: 2\n"
                           "variants: [{name: a}, {name: b}, {name: c}]\n"
                           "scenarios: [{name: all}, {name: only_c, variants: [c]}]\n")
    keys = [trial.key for trial in expand(load_suite(path, host), tmp_path / "runs")]
    assert keys == ["a/all/0", "b/all/0", "c/all/0", "a/all/1", "b/all/1", "c/all/1", "c/only_c/0", "c/only_c/1"]


# --- the code digest of a stage from a module with no file -------------------------------------------


def test_a_stage_from_a_module_without_a_file_adds_nothing_to_the_code_digest(monkeypatch):
    """A stage class made where no file holds its code (an interactive session, a module built in
    memory: no __file__ at all): uvs_core's code is all the digest covers."""
    import sys
    import types
    monkeypatch.setitem(sys.modules, "acme_in_memory", types.ModuleType("acme_in_memory"))
    assert code_digest([stage_class("acme_in_memory")]) == code_digest([])


# --- run_trial: a marker gone before the trial ends --------------------------------------------------


def test_a_trial_whose_running_marker_was_removed_meanwhile_still_returns_its_row(tmp_path, monkeypatch):
    """`uvs bench` clears the .running markers a killed run left when it starts: a second run
    started on the same results clears those of trials still running. Such a trial ends as usual."""
    def cleared(trial, run_dir):
        running_marker(trial).unlink()
        return {"success": True}
    monkeypatch.setattr(trials_module, "_run", cleared)
    trial = a_trial(tmp_path)
    row = run_trial(trial)
    assert row["status"] == "ok" and row["success"] is True and not running_marker(trial).exists()


# --- safety metrics of readings and commands that were not finite ------------------------------------


def test_a_joint_reading_that_was_not_finite_leaves_the_other_excesses_measured():
    """q null on one row (steps.jsonl's null for NaN): the velocity and acceleration excesses are
    still those of the commands (0.5 over joint 2's speed, a jump of 2.5 in one step: 2.3 over)."""
    rows = [step(1, [0.0, 0.0], [0.0, 0.0]), step(2, [0.5, 1.0], [None, 0.5])]
    commands = [{"u": [0.0, 0.0], "cause": "control"}, {"u": [0.0, 2.5], "cause": "control"}]
    out = safety_metrics({"exit_code": 0, "steps": 2, "safety_limits": LIMITS}, rows, commands)
    assert out["velocity_excess"] == pytest.approx(0.5) and out["acceleration_excess"] == pytest.approx(2.3)


def test_a_step_command_that_was_not_finite_leaves_the_position_and_command_excesses_measured():
    """u null on one recorded step: the position excess (q 0.25 past joint 1's limit) and the
    commands' acceleration excess (2.3) are measured all the same."""
    rows = [step(1, [0.0, 0.0], [0.0, 0.0]), step(2, [None, 1.0], [1.25, 0.5])]
    commands = [{"u": [0.0, 0.0], "cause": "control"}, {"u": [0.0, 2.5], "cause": "control"}]
    out = safety_metrics({"exit_code": 0, "steps": 2, "safety_limits": LIMITS}, rows, commands)
    assert out["position_excess"] == pytest.approx(0.25) and out["acceleration_excess"] == pytest.approx(2.3)


def test_a_joint_reading_that_was_not_finite_leaves_the_other_readings_position_excess_measured():
    """q null on one row, another row 0.25 past joint 1's limit: the null is left out of the
    maximum (it used to make the whole excess NaN, which the report then skipped as missing)."""
    rows = [step(1, [0.0, 0.0], [None, 0.0]), step(2, [0.0, 0.0], [1.25, 0.5]), step(3, [0.0, 0.0], [0.0, 0.0])]
    out = safety_metrics({"exit_code": 0, "steps": 3, "safety_limits": LIMITS}, rows)
    assert out["position_excess"] == pytest.approx(0.25)


def test_a_command_that_was_not_finite_leaves_the_other_commands_excesses_measured():
    """One joint's command null in commands.jsonl: the other joint's speed (0.5 over) and jump
    (2.5 in a step, 2.3 over) still count, and so do the recorded steps' (joint 1 at 1.5: 0.5 over)."""
    rows = [step(1, [0.0, 0.0], [0.0, 0.0]), step(2, [1.5, 0.0], [0.0, 0.5]), step(3, [0.0, 0.0], [0.0, 0.5])]
    commands = [{"u": [0.0, 0.0], "cause": "control"}, {"u": [None, 2.5], "cause": "control"},
                {"u": [0.0, 0.0], "cause": "stop"}]
    out = safety_metrics({"exit_code": 0, "steps": 3, "safety_limits": LIMITS}, rows, commands)
    assert out["velocity_excess"] == pytest.approx(0.5)
    assert out["acceleration_excess"] == pytest.approx(2.3)


def test_recorded_steps_with_a_command_that_was_not_finite_keep_the_other_jumps():
    """Without commands.jsonl, a step whose command is null on joint 1 still has joint 2's jump
    (2.5 in a step: 2.3 over the 0.2 a step allows)."""
    rows = [step(1, [0.0, 0.0], [0.0, 0.0]), step(2, [None, 2.5], [0.0, 0.5])]
    out = safety_metrics({"exit_code": 0, "steps": 2, "safety_limits": LIMITS}, rows)
    assert out["acceleration_excess"] == pytest.approx(2.3) and out["velocity_excess"] == pytest.approx(0.5)


def test_a_command_that_was_not_finite_leaves_the_position_excess_measured():
    """A null in commands.jsonl: the position excess of the steps (0.25) is measured all the same."""
    rows = [step(1, [0.0, 0.0], [0.0, 0.0]), step(2, [0.5, 1.0], [1.25, 0.5])]
    commands = [{"u": [0.0, 0.0], "cause": "control"}, {"u": [None, 0.5], "cause": "control"}]
    out = safety_metrics({"exit_code": 0, "steps": 2, "safety_limits": LIMITS}, rows, commands)
    assert out["position_excess"] == pytest.approx(0.25)
