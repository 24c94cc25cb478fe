"""The SAPIEN plugin: velocity tracking, placing, rendering against ground truth, the true
Jacobian, configs, realtime mode, and the scenario. Tests marked `sim` need SAPIEN and a Vulkan
device (Mesa lavapipe is enough) and are skipped, saying why, without them."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import cv2
import numpy as np
import pytest
from pydantic import ValidationError
from simulator import NO_SIM, needs_sim

from uvs_core.capabilities import GroundTruthSource, Placeable, RealtimeSimulation, Steppable
from uvs_core.errors import ConfigError, DependencyNotInstalled, DeviceError
from uvs_core.resources import Resources
from uvs_core.testing import check_arm_driver, check_camera_driver, check_stage_class
from uvs_plugins.sapien_sim import SapienArm, SapienCamera, scene_setup
from uvs_plugins.sapien_sim.eye_renderer import WINDOW_PX, window_corners
from uvs_plugins.sapien_sim.geometry.scenario import (
    PAPER_DESIRED_JOINTS,
    PAPER_START_JOINTS,
    derive_paper_joints,
    random_start,
)
from uvs_plugins.sapien_sim.geometry.world_config import WorldConfig
from uvs_plugins.sapien_sim.render_process import RenderProcess
from uvs_plugins.sapien_sim.world import SimWorld

SIM_MARKS = [pytest.mark.sim, needs_sim]


@pytest.fixture(scope="module")
def sim():
    """One world (arm + 2x supersampled camera) shared by the module's tests; each test places the arm."""
    resources = Resources()
    arm, camera = SapienArm(), SapienCamera()
    arm.connect(resources)
    camera.connect(resources)
    yield arm, camera
    camera.close()
    arm.close()
    resources.close()


def blob_centroids(image: np.ndarray) -> list[tuple[float, float, int]]:
    """Grey-weighted centroids (u, v) px, pixel-centre convention, and areas of bright blobs, largest first."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats((image > 127).astype(np.uint8))
    blobs = []
    for i in range(1, count):
        x, y, w, h = stats[i, :4]
        rows, cols = slice(max(y - 2, 0), y + h + 2), slice(max(x - 2, 0), x + w + 2)
        patch = image[rows, cols].astype(float)
        weight = np.clip(patch - np.percentile(patch, 5), 0, None)  # minus the board's grey level
        ys, xs = np.mgrid[rows, cols]
        blobs.append(((xs * weight).sum() / weight.sum() + 0.5, (ys * weight).sum() / weight.sum() + 0.5,
                      int(stats[i, 4])))
    return sorted(blobs, key=lambda b: -b[2])


# ----- without a simulator ------------------------------------------------------------------------

def test_configs_reject_unknown_keys_and_defaults_work():
    assert SapienArm.Config().world.urdf == "builtin:ur5_like" and SapienCamera.Config().width == 640
    for cls in (SapienArm, SapienCamera):
        check_stage_class(cls)
        with pytest.raises(ValidationError, match="extra"):
            cls.Config(colour="red")
    with pytest.raises(ValidationError):
        SapienCamera.Config(near_m=2.0, far_m=1.0)


def test_registered_through_the_hook(bare_uvs_host):
    import uvs_plugins.sapien_sim as plugin
    bare_uvs_host.register(plugin, "sapien_sim")
    assert bare_uvs_host.registry.get("arm", "sapien_arm") is SapienArm
    assert bare_uvs_host.registry.get("camera", "sapien_camera") is SapienCamera


def test_missing_sapien_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "sapien", None)  # makes `import sapien` raise ImportError
    with pytest.raises(DependencyNotInstalled, match="install"):
        SapienArm().connect(Resources())


def test_the_geometry_works_without_sapien():
    # A fresh interpreter in which `import sapien` fails: the geometry subpackage must not need it.
    script = textwrap.dedent("""
        import sys
        sys.modules["sapien"] = None
        import numpy as np
        from uvs_plugins.sapien_sim.geometry.scenario import PAPER_DESIRED_JOINTS, random_start, scenario_truth
        geometry, truth = scenario_truth()
        q = random_start(geometry, truth, np.random.default_rng(0), PAPER_DESIRED_JOINTS)
        assert truth.inside_image(q, 30.0) and geometry.chain.n == 6
        assert not [name for name in sys.modules if name.startswith("uvs_plugins.sapien_sim.world")]
    """)
    subprocess.run([sys.executable, "-c", script], check=True, timeout=60)


def test_scenario_constants_are_what_the_derivation_gives():
    desired, start = derive_paper_joints()
    np.testing.assert_allclose(PAPER_DESIRED_JOINTS, desired, atol=6e-7)
    np.testing.assert_allclose(PAPER_START_JOINTS, start, atol=6e-7)


@pytest.mark.skipif(NO_SIM is not None and "needs SAPIEN" in NO_SIM, reason="SAPIEN not installed")
def test_no_vulkan_device_says_how_to_install_one(monkeypatch):
    sapien = scene_setup.import_sapien()

    def no_device(alias):
        raise RuntimeError(f'failed to find device "{alias}"')

    monkeypatch.setattr(sapien, "Device", no_device)
    with pytest.raises(DeviceError, match="install-system.sh"):
        SapienArm().connect(Resources())


def test_camera_without_a_sapien_world_is_a_config_error():
    with pytest.raises(ConfigError, match="sapien_camera needs arm type sapien_arm"):
        SapienCamera().connect(Resources())


# ----- with the simulator -------------------------------------------------------------------------

class TestWithSimulator:
    pytestmark = SIM_MARKS

    def test_conformance_and_capabilities(self, sim):
        arm, camera = sim
        arm.place(PAPER_DESIRED_JOINTS)
        check_arm_driver(arm)
        check_camera_driver(camera)
        for capability in (Steppable, Placeable, GroundTruthSource, RealtimeSimulation):
            assert isinstance(arm, capability)

    @pytest.mark.parametrize("speed, duration, tolerance", [(0.1, 0.5, 0.01), (1e-4, 1.0, 0.02)])
    def test_commanded_velocity_is_tracked_even_when_tiny(self, sim, speed, duration, tolerance):
        arm, _ = sim
        arm.place(PAPER_DESIRED_JOINTS)
        q0, t0 = arm.read_state().q, arm.sim_time
        assert np.array_equal(arm.send_velocity(np.full(6, speed)), np.full(6, speed))
        arm.advance(duration)
        state = arm.read_state()
        assert state.timestamp == pytest.approx(t0 + duration)
        # within 1% at 0.1 rad/s; 1e-4 rad/s still moves every joint (no float32 dead zone)
        np.testing.assert_allclose((state.q - q0) / (speed * duration), 1.0, atol=tolerance)
        if speed >= 1e-2:  # PhysX's q_dot jitters by ~1e-4 rad/s as float32 joints step by ulps
            np.testing.assert_allclose(state.q_dot, speed, rtol=tolerance)

    def test_zero_command_holds_still_against_gravity(self, sim):
        arm, _ = sim
        arm.place(PAPER_START_JOINTS)
        q0 = arm.read_state().q
        arm.advance(2.0)
        np.testing.assert_allclose(arm.read_state().q, q0, atol=2e-6)

    def test_commands_are_validated_and_clamped_keeping_direction(self, sim):
        arm, _ = sim
        arm.place(PAPER_DESIRED_JOINTS)
        with pytest.raises(ValueError, match=r"shape \(6,\)"):
            arm.send_velocity(np.zeros(5))
        with pytest.raises(ValueError, match="non-finite"):
            arm.send_velocity([0, 0, np.inf, 0, 0, 0])
        u = np.array([6.3, -3.15, 1.0, 0, 0, 0])
        sent = arm.send_velocity(u)
        np.testing.assert_allclose(sent, u / 2)
        arm.stop()

    def test_place_is_instant_at_rest_and_matches_sapien_link_pose(self, sim):
        arm, _ = sim
        arm.send_velocity(np.full(6, 0.3))
        arm.advance(0.1)
        arm.place(PAPER_START_JOINTS)
        state = arm.read_state()
        np.testing.assert_allclose(state.q, PAPER_START_JOINTS, atol=3e-7)  # float32 joints
        np.testing.assert_array_equal(state.q_dot, 0.0)
        arm.advance(0.1)  # the command was reset: it stays
        np.testing.assert_allclose(arm.read_state().q, state.q, atol=1e-6)
        np.testing.assert_allclose(arm.ground_truth().cam2world, arm.world.link_pose(), atol=2e-6)

    def test_chain_jacobian_matches_pinocchio(self, sim):
        arm, _ = sim
        world = arm.world
        model = world.robot.create_pinocchio_model()
        index = [link.name for link in world.robot.get_links()].index("camera_optical")
        q = PAPER_START_JOINTS
        J = model.compute_single_link_local_jacobian(q.astype(np.float32), index)
        np.testing.assert_allclose(world.geometry.chain.body_jacobian(q, world.geometry.robot_base), J, atol=2e-6)

    @pytest.mark.parametrize("pose", ["desired", "start"])
    def test_rendered_blobs_sit_on_the_true_projections(self, sim, pose):
        arm, camera = sim
        arm.place({"desired": PAPER_DESIRED_JOINTS, "start": PAPER_START_JOINTS}[pose])
        frame = camera.read()
        assert frame.image.shape == (480, 640) and frame.image.dtype == np.uint8
        blobs = blob_centroids(frame.image)
        assert len(blobs) == 4
        truth = arm.ground_truth().features.reshape(4, 2)
        np.testing.assert_allclose(blobs[0][:2], truth[0], atol=0.3)  # the largest blob is dot 1
        assert blobs[0][2] > 1.8 * blobs[1][2]
        for u, v, _ in blobs:
            assert np.min(np.hypot(truth[:, 0] - u, truth[:, 1] - v)) < 0.3

    @pytest.mark.parametrize("pose", ["desired", "start"])
    def test_supersampling_in_windows_equals_a_full_supersampled_render_around_the_dots(self, sim, pose):
        arm, camera = sim
        arm.place({"desired": PAPER_DESIRED_JOINTS, "start": PAPER_START_JOINTS}[pose])
        windowed, full = camera.read().image, arm.world.renderer.render_full()
        corners = window_corners(windowed, camera.intrinsics)
        assert len(corners) == 4 and arm.world.renderer.full_renders == 0
        for x0, y0 in corners:
            window = (slice(y0, y0 + WINDOW_PX), slice(x0, x0 + WINDOW_PX))
            np.testing.assert_array_equal(windowed[window], full[window])
        np.testing.assert_array_equal(blob_centroids(windowed), blob_centroids(full))

    def test_rendering_in_a_child_process_gives_the_same_image(self):
        world = SimWorld()
        try:
            SapienCamera.Config().mount_on(world)
            world.place(PAPER_START_JOINTS)
            inline, captured = world.render()
            world.offload_rendering()
            assert world.rendering_offloaded
            offloaded, captured_offloaded = world.render()
            np.testing.assert_array_equal(offloaded, inline)
            assert captured_offloaded == captured and offloaded.flags.writeable
        finally:
            world.close()
        assert not world.rendering_offloaded

    def test_a_render_process_that_fails_or_dies_is_a_device_error(self):
        camera = SapienCamera.Config(supersample=1).camera_spec
        with pytest.raises(DeviceError, match="render process: cannot build the scene"):
            RenderProcess(WorldConfig(camera_link="no_such_link"), camera)
        process = RenderProcess(WorldConfig(), camera)
        try:
            assert process.render(PAPER_START_JOINTS).shape == (480, 640)
            os.kill(process.pid, signal.SIGKILL)
            with pytest.raises(DeviceError, match="the render process died during render"):
                process.render(PAPER_START_JOINTS)
        finally:
            process.close()
        process.close()  # twice is fine

    def test_desired_view_layout(self, sim):
        arm, _ = sim
        arm.place(PAPER_DESIRED_JOINTS)
        (u1, v1), (u2, v2), (u3, v3), (u4, v4) = arm.ground_truth().features.reshape(4, 2)
        assert u1 < u4 and v1 < v2 and u2 < u3 and v4 < v3  # 1 top-left, 2 bottom-left, 3 bottom-right, 4 top-right
        np.testing.assert_allclose(np.mean([u1, u2, u3, u4]), 320, atol=1)
        np.testing.assert_allclose(np.mean([v1, v2, v3, v4]), 240, atol=1)

    @staticmethod
    def central_differences(arm, q, steps, measure):
        """Columns (m, n) of d measure / dq from placing the arm at q +- step_i e_i (the joint
        moves read back from the float32 articulation)."""
        columns = []
        for i, step in enumerate(steps):
            ends = []
            for sign in (1, -1):
                arm.place(q + sign * step * np.eye(6)[i])
                ends.append((arm.read_state().q[i], measure()))
            columns.append((ends[0][1] - ends[1][1]) / (ends[0][0] - ends[1][0]))
        return np.column_stack(columns)

    @pytest.mark.parametrize("q", [PAPER_DESIRED_JOINTS, PAPER_START_JOINTS], ids=["desired", "start"])
    def test_true_jacobian_matches_finite_differences(self, sim, q):
        arm, camera = sim
        arm.place(q)
        J = arm.ground_truth().jacobian
        norms = np.linalg.norm(J, axis=0)
        of_truth = self.central_differences(arm, q, np.full(6, 1e-4), lambda: arm.ground_truth().features)
        np.testing.assert_array_less(np.linalg.norm(of_truth - J, axis=0), 1e-3 * norms)

        def measured():  # blob centroids, labelled by the nearest true projection
            blobs, truth = blob_centroids(camera.read().image), arm.ground_truth().features.reshape(4, 2)
            return np.concatenate([min(blobs, key=lambda b: np.hypot(b[0] - u, b[1] - v))[:2] for u, v in truth])

        # steps that move the dots ~10 px, so the ~0.03 px centroid noise stays under 1%
        of_image = self.central_differences(arm, q, 10.0 / norms, measured)
        np.testing.assert_array_less(np.linalg.norm(of_image - J, axis=0), 0.04 * norms)

    def test_random_start_shows_every_dot_with_a_margin(self, sim):
        arm, _ = sim
        stats = {}
        rng = np.random.default_rng(3)
        for _ in range(5):
            q = random_start(arm.world.geometry, arm.world.truth, rng, PAPER_DESIRED_JOINTS, stats=stats)
            assert arm.world.truth.inside_image(q, 30.0)
        assert stats["draws"] >= 5

    def test_realtime_mode_follows_the_wall_clock_and_delays_frames(self):
        resources = Resources()
        arm, camera = SapienArm(), SapienCamera(SapienCamera.Config(supersample=1, latency_s=0.1))
        try:
            arm.connect(resources)
            camera.connect(resources)
            arm.place(PAPER_DESIRED_JOINTS)
            sim0, wall0 = arm.sim_time, time.perf_counter()
            arm.start_realtime(1.0)
            arm.send_velocity(np.full(6, 0.05))
            commanded_at = arm.sim_time
            frames = []
            for _ in range(8):
                frames.append(camera.read())
                assert arm.sim_time >= frames[-1].timestamp + 0.1  # delivered latency_s after capture
            # streamed: frames keep coming at the render rate, not one per latency
            assert np.median(np.diff([f.timestamp for f in frames])) < 0.05
            time.sleep(0.2)
            with pytest.raises(DeviceError, match="realtime"):
                arm.advance(0.1)
            elapsed_sim, elapsed_wall = arm.sim_time - sim0, time.perf_counter() - wall0
            assert elapsed_sim == pytest.approx(elapsed_wall, abs=0.1)
            assert np.all(np.diff([f.seq for f in frames]) > 0) and np.all(np.diff([f.timestamp for f in frames]) > 0)
            state = arm.read_state()
            np.testing.assert_allclose(state.q - PAPER_DESIRED_JOINTS, 0.05 * (state.timestamp - commanded_at),
                                       atol=0.05 * 0.01)
        finally:
            camera.close()
            arm.close()
            resources.close()
        assert not arm.is_connected
