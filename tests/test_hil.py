"""Hardware in the loop: the serial_arm driver commanding the arm emulator over a pseudo-terminal,
seen by sapien_mirror_camera (a kinematic SAPIEN copy of the arm placed where the driver reports
it), with white_blobs, the Kalman estimator and the proportional law on the realtime schedule.

Tests marked `sim` need SAPIEN and a Vulkan device and are skipped, saying why, without them."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from simulator import needs_sim

from uvs_core.cli import main as uvs_main
from uvs_core.config import load_pipeline
from uvs_core.errors import ConfigError, DeviceError
from uvs_core.records import JointState
from uvs_core.resources import Resources
from uvs_core.runtime.recorder import read_steps
from uvs_core.runtime.runner import run_pipeline
from uvs_core.stages import ArmDriver
from uvs_core.testing import check_camera_driver
from uvs_plugins.sapien_sim import SapienMirrorCamera
from uvs_plugins.sapien_sim.geometry.projection import TruthModel
from uvs_plugins.sapien_sim.geometry.scenario import PAPER_DESIRED_JOINTS, PAPER_START_JOINTS
from uvs_plugins.sapien_sim.geometry.world_config import WorldGeometry
from uvs_plugins.serial_arm.arm_model import ArmSpec
from uvs_plugins.serial_arm.emulator import ArmEmulator
from uvs_plugins.white_blobs import WhiteBlobs

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "hil_serial_emulator.yaml"




def example_camera_options() -> dict:
    """The camera block of the example, without its type."""
    options = dict(yaml.safe_load(EXAMPLE.read_text())["camera"])
    options.pop("type")
    return options


class StillArm(ArmDriver):
    """An arm that stays at q; its k-th state is stamped timestamp + k."""

    name = "still_arm"

    def __init__(self, q, timestamp: float = 123.0):
        super().__init__()
        self.q, self.timestamp, self.reads = np.asarray(q, float), timestamp, 0

    def _connect(self, resources):
        pass

    def _close(self):
        pass

    @property
    def n_joints(self):
        return self.q.size

    @property
    def velocity_limits(self):
        return np.ones(self.q.size)

    @property
    def position_limits(self):
        return np.tile([-np.pi, np.pi], (self.q.size, 1))

    def read_state(self):
        self.reads += 1
        return JointState(self.q.copy(), np.zeros(self.q.size), self.timestamp + self.reads, self.reads)

    def send_velocity(self, u):
        return np.asarray(u, float)


def mirror_camera_on(arm: ArmDriver, **options) -> tuple[SapienMirrorCamera, Resources]:
    resources = Resources()
    arm.connect(resources)
    resources.get_or_create("arm", lambda: arm)
    camera = SapienMirrorCamera.from_options(**options)
    camera.connect(resources)
    return camera, resources


# ----- the example file ---------------------------------------------------------------------------

def test_the_hil_example_validates_with_the_port_given_on_the_command_line(capsys):
    assert EXAMPLE.read_text().startswith("# yaml-language-server: $schema=../schemas/pipeline.schema.json\n")
    assert uvs_main(["validate", str(EXAMPLE), "--set", "arm.port=/dev/null"]) == 0
    assert "arm=serial_arm, camera=sapien_mirror_camera" in capsys.readouterr().out


def test_the_hil_example_says_the_port_is_missing_without_it(capsys):
    assert uvs_main(["validate", str(EXAMPLE)]) == 2
    assert "arm.port at" in capsys.readouterr().err


def test_the_mirror_camera_needs_the_pipelines_arm():
    with pytest.raises(ConfigError, match="no arm was shared under resources 'arm'"):
        SapienMirrorCamera().connect(Resources())


# ----- the mirror camera (renders, fast) ------------------------------------------------------

@pytest.mark.sim
@needs_sim
class TestMirrorCamera:
    def test_renders_where_the_arm_is_and_stamps_the_frame_with_the_state_time(self):
        arm = StillArm(PAPER_START_JOINTS, timestamp=123.0)
        camera, resources = mirror_camera_on(arm, **example_camera_options())
        try:
            frame = camera.read()
            assert frame.timestamp == 124.0  # the timestamp of the state read for this frame
            features = WhiteBlobs().extract(frame)
            assert features.all_valid
            np.testing.assert_allclose(features.f, camera.world.truth.features(PAPER_START_JOINTS), atol=0.05)
            check_camera_driver(camera)
        finally:
            camera.close()
            resources.close()

    def test_the_examples_goal_features_are_what_the_camera_sees_at_the_papers_desired_pose(self):
        f_star = yaml.safe_load(EXAMPLE.read_text())["task"]["desired"]["features"]
        camera, resources = mirror_camera_on(StillArm(PAPER_DESIRED_JOINTS), **example_camera_options())
        try:
            np.testing.assert_allclose(WhiteBlobs().extract(camera.read()).f, f_star, atol=0.01)
        finally:
            camera.close()
            resources.close()

    def test_an_arm_with_another_joint_count_is_refused(self):
        with pytest.raises(ConfigError, match="has 6 joints .* but arm type 'still_arm' has 5"):
            mirror_camera_on(StillArm(np.zeros(5)), supersample=1)

    def test_a_missing_urdf_is_named_at_its_key_under_the_camera(self):
        with pytest.raises(ConfigError, match="camera.world.urdf: URDF file '/nonexistent.urdf' not found"):
            mirror_camera_on(StillArm(PAPER_START_JOINTS), world={"urdf": "/nonexistent.urdf"})

    def test_joints_outside_the_urdf_limits_are_a_device_error(self):
        q = PAPER_START_JOINTS.copy()
        camera, resources = mirror_camera_on(StillArm(q), supersample=1)
        try:
            camera.arm.q[2] = 3.5  # the URDF's elbow range is +-pi
            with pytest.raises(DeviceError, match="outside the URDF's joint limits"):
                camera.read()
        finally:
            camera.close()
            resources.close()


# ----- the loop over serial -------------------------------------------------------------------

def true_features(q: np.ndarray) -> np.ndarray:
    """The dots' true projections (8,) px through the example's camera, from the float64 chain."""
    options = SapienMirrorCamera.Config(**example_camera_options())
    geometry = WorldGeometry(options.world)
    return TruthModel(geometry.chain, geometry.robot_base, geometry.target, options.intrinsics).features(q)


# Servo until the error is below ~5% of the initial ~210 px (~15 s of servoing on a loaded 2-core
# machine), not to the example's 0.1 px: that is measured, not assumed. With the example's settings
# there: < 1 px after ~22 s in most runs, the example's 0.1 px after ~27 s in two `uvs run`s with
# the emulator in its own process, but after 72 s, or not within 80 s, with it in this process (the
# emulator's thread shares this process's GIL with every render, so its replies come late and the
# last pixel creeps). Once in ~8 runs the loop stalled at 4.6 px (J_hat wrong along the error,
# u ~ 0) until the stall re-probe, which the example turns on, recovered it.
HIL_TOLERANCE_PX = 10.0
HIL_MAX_STEPS = 1500  # 60 s at 40 ms
# The emulator's watchdog: a render keeps the GIL of this process (the emulator thread's too), so
# on a loaded machine the line may be silent for longer than the default 0.25 s.
WATCHDOG_S = 0.5


@pytest.mark.slow
@pytest.mark.sim
@needs_sim
def test_the_loop_closes_over_the_serial_emulator(uvs_host, tmp_path):
    spec = ArmSpec(n_joints=6, watchdog_s=WATCHDOG_S, initial_joints_rad=tuple(PAPER_START_JOINTS))
    with ArmEmulator(spec, baudrate=115200) as emulator:
        pipeline = load_pipeline(EXAMPLE, uvs_host, [
            f"arm.port={emulator.port}", f"record.dir={tmp_path}", "record.name=hil", "record.progress=false",
            "record.plots=false", f"task.tolerance_px={HIL_TOLERANCE_PX}", f"task.max_steps={HIL_MAX_STEPS}"])
        result = run_pipeline(pipeline)
        time.sleep(10 * spec.time_constant_s)  # the joints settle after the last command
        counters, state = emulator.counters(), emulator.joint_state()
        commanded = emulator.commanded_velocity()

    summary = result.summary
    assert result.exit_code == 0, summary["end_reason"]
    assert summary["converged"] and summary["final_error_px"] < HIL_TOLERANCE_PX
    initial_error = read_steps(result.run_dir)[0]["error_px"]
    assert initial_error > 150  # the paper's start: rotated ~90 deg, 0.3 m too far
    assert summary["final_error_px"] < 0.05 * initial_error
    # The loop ran over the link: many commands, nothing went wrong, and the arm was stopped at the
    # end (STOPs beyond the two after each exploratory move; target and joint speeds zero).
    assert counters.requests_by_type["SET_VELOCITY"] > 100
    probes = json.loads((result.run_dir / "goal.json").read_text())["probes"]
    assert counters.requests_by_type["STOP"] > 2 * len(probes), counters.requests_by_type
    np.testing.assert_array_equal(commanded, np.zeros(6))
    assert np.max(np.abs(state.q_dot)) < 1e-3, state.q_dot
    assert (counters.watchdog_trips, counters.crc_failures, counters.nacks_sent) == (0, 0, 0), counters
    # The images were of the emulated arm: the features of each frame the estimator was fed are the
    # true projections of the dots at the joints paired with that frame (the state the camera was
    # rendered at, read back over the link). Not the final pose against the last error: the arm keeps
    # moving for up to max_feature_age_s after the last frame it was judged on, and under load that
    # moved the true error by over 3 px (13.2 px against a measured 9.9 px in one CI run). Measured
    # here: median 0.10 px, 95th percentile 0.16 px, largest 0.23 px (supersample 1, no anti-aliasing).
    fed = [i for row in read_steps(result.run_dir) for i in row["increments"]]
    assert len(fed) > 100
    mismatch = np.array([np.max(np.abs(true_features(np.asarray(i["q1"])) - np.asarray(i["f1"]))) for i in fed])
    assert np.median(mismatch) < 0.3 and np.percentile(mismatch, 95) < 1.0, np.percentile(mismatch, [50, 95, 100])
    timing = summary["schedule_timing"]
    assert timing["failed_thread"] is None and timing["threads_not_joined"] == []
    assert summary["peak_joint_velocity_rad_s"] <= pipeline.stage_configs["arm"].joint_velocity_limit_rad_s + 1e-6
