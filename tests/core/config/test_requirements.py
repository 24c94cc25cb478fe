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


class Plugin:
    @hookimpl
    def uvs_register_stages(self, register):
        register(SteppedDots)


@pytest.fixture(scope="module")
def host() -> PluginHost:
    host = PluginHost(discover="builtin", disabled=set())
    host.register(Plugin(), "requirement_tests")
    return host


def line_of(text: str, fragment: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if fragment in line)


# (requirement, pipeline that trips it, key, the line's text, message fragment, a pipeline that meets it)
CASES = [
    ("lockstep needs a steppable arm", SERIAL.replace("{mode: realtime}", "{mode: lockstep}"), "schedule.mode",
     "schedule:", "lockstep needs a simulated arm", SERIAL),
    ("lockstep by default on a wall-clock arm: at the arm", SERIAL.replace("schedule: {mode: realtime}\n", ""),
     "schedule.mode", "arm:", "lockstep (the default) needs a simulated arm", SERIAL),
    ("rate_factor below 1 on a wall-clock arm",
     SERIAL.replace("{mode: realtime}", "{mode: realtime, rate_factor: 0.5}"),
     "schedule.rate_factor", "rate_factor", "only a simulated arm can run at rate_factor != 1",
     SERIAL.replace("{mode: realtime}", "{mode: realtime, rate_factor: 1.0}")),
    ("rate_factor above 1 on a wall-clock arm", SERIAL.replace("{mode: realtime}", "{mode: realtime, rate_factor: 4}"),
     "schedule.rate_factor", "rate_factor", "moves on the wall clock",
     SIM.replace("{mode: lockstep}", "{mode: realtime, rate_factor: 4}")),
    ("safety.workspace without ground truth", SERIAL + WORKSPACE, "safety.workspace", "safety:",
     "the camera's position is known only in simulation", SIM + WORKSPACE),
    ("a calibrated baseline without ground truth", SERIAL.replace("{type: kalman, init: identity}", "{type: oracle}"),
     "estimator.type", "estimator:", "'oracle' is a calibrated baseline",
     SIM.replace("{type: kalman, init: identity}", "{type: oracle}")),
    ("a stage that needs another plugin type", SERIAL.replace("{type: opencv_camera}", "{type: sapien_camera}"),
     "camera.type", "camera:", "'sapien_camera' needs arm type 'sapien_arm'", SIM),
    ("a stage that needs a capability", SERIAL.replace("{type: white_blobs}", "{type: stepped_dots}"),
     "features.type", "features:", "'stepped_dots' needs arm type one that is Steppable (it counts simulated steps); "
     "the pipeline has 'serial_arm'", SIM.replace("{type: white_blobs}", "{type: stepped_dots}")),
    ("joint positions on an arm that cannot be placed",
     SERIAL.replace("desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}", GOAL_JOINTS), "task.desired.from_joints",
     "from_joints", "cannot be placed at joint positions", SIM.replace("desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}",
                                                                       GOAL_JOINTS)),
    ("as many joint angles as the arm has joints",
     SIM.replace("desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}", "desired: {from_joints: [0, 0, 0]}"),
     "task.desired.from_joints", "from_joints", "expected 6 joint angles", SIM.replace(
         "desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}", GOAL_JOINTS)),
    ("two numbers per feature point", SIM.replace("[1, 2, 3, 4, 5, 6, 7, 8]", "[1, 2, 3, 4, 5, 6]"),
     "task.desired.features", "desired", "expected 8 numbers", SIM),
    ("the goal Jacobian needs the goal pose", SIM.replace("gain: 0.5}", "gain: 0.5, jacobian: goal}"),
     "task.desired.features", "desired", "uses the goal Jacobian", SIM.replace(
         "gain: 0.5}", "gain: 0.5, jacobian: goal}").replace("desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}",
                                                              GOAL_JOINTS)),
]


@pytest.mark.parametrize("requirement, trips, key, line_text, message, meets", CASES, ids=[c[0] for c in CASES])
def test_each_requirement_both_ways(host, requirement, trips, key, line_text, message, meets):
    with pytest.raises(ConfigError) as caught:
        validate_pipeline(parse_yaml(trips, "p.yaml"), host)
    problems = [str(p) for p in caught.value.problems]
    where = f"{key} at p.yaml:{line_of(trips, line_text)}:"
    assert len(problems) == 1 and problems[0].startswith(where) and message in problems[0], (where, problems)
    validate_pipeline(parse_yaml(meets, "p.yaml"), host)  # raises if the requirement is not met


def test_a_requirement_tripped_by_an_override_points_at_the_override(host):
    with pytest.raises(ConfigError) as caught:
        validate_pipeline(parse_yaml(SERIAL, "p.yaml"), host, ["schedule.rate_factor=0.5"])
    problems = [str(p) for p in caught.value.problems]
    assert len(problems) == 1 and problems[0].startswith("schedule.rate_factor at --set schedule.rate_factor=0.5")
