"""Each load-time requirement between blocks (uvs_core.config.requirements) both ways: a pipeline
that trips it, refused with the key and the file:line:col of the YAML that is wrong, and the
nearest pipeline that meets it, accepted."""

from __future__ import annotations

import textwrap

import pytest

from uvs_core import hookimpl
from uvs_core.capabilities import Steppable
from uvs_core.config.load import validate_pipeline
from uvs_core.config.yaml_positions import parse_yaml
from uvs_core.errors import ConfigError
from uvs_core.host import PluginHost
from uvs_core.stages import Needs
from uvs_core.testing import kinematic_world

SIM = textwrap.dedent("""\
    arm: {type: sapien_arm}
    camera: {type: sapien_camera}
    features: {type: white_blobs}
    estimator: {type: kalman, init: identity}
    controller: {type: proportional, gain: 0.5}
    task:
      desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}
    schedule: {mode: lockstep}
""")
SERIAL = (SIM.replace("arm: {type: sapien_arm}", "arm: {type: serial_arm, port: /dev/ttyUSB0}")
          .replace("camera: {type: sapien_camera}", "camera: {type: opencv_camera}")
          .replace("schedule: {mode: lockstep}", "schedule: {mode: realtime}"))
WORKSPACE = "safety: {workspace: {min_xyz: [-1, -1, 0], max_xyz: [1, 1, 2]}}\n"
GOAL_JOINTS = "desired: {from_joints: [0, 0.3, 0, -1.9, 0, 2.2]}"


class SteppedDots(kinematic_world.FakeDots):
    """fake_dots that declares it needs a Steppable arm (the `capability` form of Needs)."""

    name = "stepped_dots"
    needs = (Needs("arm", capability=Steppable, why="it counts simulated steps"),)


class TwinDots(kinematic_world.FakeDots):
    """fake_dots that needs one of two arm types, and declares a need on a block pipelines do not
    have (skipped: it is checked against no plugin), before it."""

    name = "twin_dots"
    needs = (Needs("tool", types=("gripper",)), Needs("arm", types=("sapien_arm", "projected_arm")))


class Plugin:
    @hookimpl
    def uvs_register_stages(self, register):
        register(SteppedDots)
        register(TwinDots)


@pytest.fixture(scope="module")
def host() -> PluginHost:
    host = PluginHost(discover="builtin", disabled=set())
    host.register(Plugin(), "requirement_tests")
    return host


# (requirement, pipeline that trips it, the problem as `uvs validate` prints it, a pipeline that meets it)
CASES = [
    ("lockstep needs a steppable arm", SERIAL.replace("{mode: realtime}", "{mode: lockstep}"),
     "schedule.mode at p.yaml:8:12: lockstep needs a simulated arm whose clock it steps; arm type 'serial_arm' runs "
     "on the wall clock: set schedule.mode: realtime", SERIAL),
    ("lockstep by default on a wall-clock arm: at the arm", SERIAL.replace("schedule: {mode: realtime}\n", ""),
     "schedule.mode at p.yaml:1:7: lockstep (the default) needs a simulated arm whose clock it steps; arm type "
     "'serial_arm' runs on the wall clock: set schedule.mode: realtime", SERIAL),
    ("rate_factor below 1 on a wall-clock arm",
     SERIAL.replace("{mode: realtime}", "{mode: realtime, rate_factor: 0.5}"),
     "schedule.rate_factor at p.yaml:8:28: arm type 'serial_arm' moves on the wall clock; only a simulated arm can "
     "run at rate_factor != 1", SERIAL.replace("{mode: realtime}", "{mode: realtime, rate_factor: 1.0}")),
    ("rate_factor above 1 on a wall-clock arm", SERIAL.replace("{mode: realtime}", "{mode: realtime, rate_factor: 4}"),
     "schedule.rate_factor at p.yaml:8:28: arm type 'serial_arm' moves on the wall clock; only a simulated arm can "
     "run at rate_factor != 1", SIM.replace("{mode: lockstep}", "{mode: realtime, rate_factor: 4}")),
    ("safety.workspace without ground truth", SERIAL + WORKSPACE,
     "safety.workspace at p.yaml:9:10: the camera's position is known only in simulation; arm type 'serial_arm' "
     "cannot report it: remove safety.workspace", SIM + WORKSPACE),
    ("a calibrated baseline without ground truth", SERIAL.replace("{type: kalman, init: identity}", "{type: oracle}"),
     "estimator.type at p.yaml:4:13: 'oracle' is a calibrated baseline that reads the simulator's ground truth, and "
     "arm type 'serial_arm' has none: use it with a simulated arm (sapien_arm)",
     SIM.replace("{type: kalman, init: identity}", "{type: oracle}")),
    ("a stage that needs another plugin type", SERIAL.replace("{type: opencv_camera}", "{type: sapien_camera}"),
     "camera.type at p.yaml:2:10: 'sapien_camera' needs arm type 'sapien_arm' (it renders the simulated world that "
     "sapien_arm creates); the pipeline has 'serial_arm'", SIM),
    ("a stage that needs one of two plugin types", SERIAL.replace("{type: white_blobs}", "{type: twin_dots}"),
     "features.type at p.yaml:3:12: 'twin_dots' needs arm type 'sapien_arm' or 'projected_arm'; the pipeline has "
     "'serial_arm'", SIM.replace("{type: white_blobs}", "{type: twin_dots}")),
    ("a stage that needs a capability", SERIAL.replace("{type: white_blobs}", "{type: stepped_dots}"),
     "features.type at p.yaml:3:12: 'stepped_dots' needs arm type one that is Steppable (it counts simulated steps); "
     "the pipeline has 'serial_arm'", SIM.replace("{type: white_blobs}", "{type: stepped_dots}")),
    ("joint positions on an arm that cannot be placed",
     SERIAL.replace("desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}", GOAL_JOINTS),
     "task.desired.from_joints at p.yaml:7:13: arm type 'serial_arm' cannot be placed at joint positions (only a "
     "simulated arm can): give task.desired.features and omit task.start.joints",
     SIM.replace("desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}", GOAL_JOINTS)),
    ("as many joint angles as the arm has joints",
     SIM.replace("desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}", "desired: {from_joints: [0, 0, 0]}"),
     "task.desired.from_joints at p.yaml:7:13: expected 6 joint angles (rad; arm type 'sapien_arm' has 6 joints), "
     "got 3", SIM.replace("desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}", GOAL_JOINTS)),
    ("two numbers per feature point", SIM.replace("[1, 2, 3, 4, 5, 6, 7, 8]", "[1, 2, 3, 4, 5, 6]"),
     "task.desired.features at p.yaml:7:13: expected 8 numbers (u, v of each of the 4 points features type "
     "'white_blobs' reports), got 6", SIM),
    ("the goal Jacobian needs the goal pose", SIM.replace("gain: 0.5}", "gain: 0.5, jacobian: goal}"),
     "task.desired.features at p.yaml:7:13: controller 'proportional' uses the goal Jacobian, which is probed at the "
     "goal pose: give task.desired.from_joints instead", SIM.replace(
         "gain: 0.5}", "gain: 0.5, jacobian: goal}").replace("desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}",
                                                              GOAL_JOINTS)),
]


@pytest.mark.parametrize("requirement, trips, problem, meets", CASES, ids=[c[0] for c in CASES])
def test_each_requirement_both_ways(host, requirement, trips, problem, meets):
    with pytest.raises(ConfigError) as caught:
        validate_pipeline(parse_yaml(trips, "p.yaml"), host)
    assert [str(p) for p in caught.value.problems] == [problem]
    validate_pipeline(parse_yaml(meets, "p.yaml"), host)  # raises if the requirement is not met


def test_a_requirement_tripped_by_an_override_points_at_the_override(host):
    with pytest.raises(ConfigError) as caught:
        validate_pipeline(parse_yaml(SERIAL, "p.yaml"), host, ["schedule.rate_factor=0.5"])
    assert [str(p) for p in caught.value.problems] == [
        "schedule.rate_factor at --set schedule.rate_factor=0.5: arm type 'serial_arm' moves on the wall clock; only a "
        "simulated arm can run at rate_factor != 1"]


def test_lockstep_set_on_the_command_line_is_refused_at_the_option_not_as_the_default(host):
    with pytest.raises(ConfigError) as caught:
        validate_pipeline(parse_yaml(SERIAL, "p.yaml"), host, ["schedule.mode=lockstep"])
    assert [str(p) for p in caught.value.problems] == [
        "schedule.mode at --set schedule.mode=lockstep: lockstep needs a simulated arm whose clock it steps; arm type "
        "'serial_arm' runs on the wall clock: set schedule.mode: realtime"]


def test_an_arm_that_cannot_count_its_joints_is_refused_at_the_option_that_says_why(host):
    text = SIM.replace("arm: {type: sapien_arm}", "arm:\n  type: sapien_arm\n  world: {urdf: missing.urdf}")
    with pytest.raises(ConfigError) as caught:
        validate_pipeline(parse_yaml(text, "p.yaml"), host)
    assert [str(p) for p in caught.value.problems] == [
        "arm.world.urdf at p.yaml:3:11: URDF file 'missing.urdf' not found"]
