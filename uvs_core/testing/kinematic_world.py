"""A small kinematic world for testing and timing the schedules without SAPIEN: an arm integrating
joint velocities in a thread of its own (like sapien_arm's realtime mode), a camera that sees
four points through a mildly nonlinear joint-to-image map, and an extractor that reads them.

Register it in a host with `host.register(kinematic_world, "kinematic_world")` and build
pipelines with `fake_pipeline(host, tmp_path, ...)`.
"""

from __future__ import annotations

import threading
import time
import typing
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from .. import hookimpl
from ..config.load import validate_pipeline
from ..config.yaml_positions import parse_yaml
from ..errors import DeviceError
from ..records import Features, Frame, JointState, as_vector
from ..stages import ArmDriver, CameraDriver, FeatureExtractor, StageConfig

WORLD_KEY = "fake_world"
N_JOINTS = 6
Q_GOAL = np.array([0.1, -0.2, 0.3, -0.1, 0.2, 0.05])
Q_START = Q_GOAL + np.array([0.10, -0.08, 0.06, 0.09, -0.07, 0.12])
SQUARE = np.array([[260, 180], [260, 300], [380, 300], [380, 180]], float).ravel()
WORLDS: list["FakeWorld"] = []  # every world created, newest last: tests inspect it after a run


class FakeWorld:
    """q (n,) integrated from the commanded velocity at physics_rate_hz of sim time.

    image(q) = SQUARE + A q + B sin(q) px: a Jacobian A + B diag(cos q) that changes with q, so
    the estimator has something to track. With `pinhole`, a camera instead (pinhole_points):
    the same pose every 2 pi of the last joint, a roll about the optical axis.
    """

    def __init__(self, physics_rate_hz: float, pinhole: bool = False):
        self.pinhole = pinhole
        rng = np.random.default_rng(7)
        self.A = rng.normal(0.0, 150.0, (8, N_JOINTS))
        self.B = rng.normal(0.0, 40.0, (8, N_JOINTS))
        self.dt = 1.0 / physics_rate_hz
        self.lock = threading.Lock()
        self.q = np.zeros(N_JOINTS)
        self.u = np.zeros(N_JOINTS)
        self.steps = 0
        self.commands: list[tuple[float, float, np.ndarray]] = []  # (time.monotonic(), sim, u) of every command
        self.captures: dict[int, np.ndarray] = {}  # frame seq -> q at its capture
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.rate_factor = 1.0
        WORLDS.append(self)

    @property
    def sim_time(self) -> float:
        return self.steps * self.dt

    def image_points(self, q: np.ndarray) -> np.ndarray:
        if self.pinhole:
            return pinhole_points(q - Q_GOAL)
        return SQUARE + self.A @ (q - Q_GOAL) + self.B @ np.sin(q - Q_GOAL)

    def step(self, count: int) -> None:
        for _ in range(count):
            with self.lock:
                self.q = self.q + self.u * self.dt
                self.steps += 1

    def start(self, rate_factor: float) -> None:
        self.rate_factor = rate_factor
        self._thread = threading.Thread(target=self._run, name="fake-physics", daemon=True)
        self._thread.start()

    @property
    def realtime(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _run(self) -> None:
        wall0, sim0 = time.perf_counter(), self.sim_time
        while not self._stop.is_set():
            due = sim0 + (time.perf_counter() - wall0) * self.rate_factor
            behind = int((due - self.sim_time) / self.dt)
            if behind > 0:
                self.step(behind)
            else:
                self._stop.wait(self.dt / self.rate_factor)

    def wait_until(self, sim_time: float) -> None:
        while self.sim_time < sim_time and self.realtime:
            time.sleep(0.0005)

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)


class FakeArmConfig(StageConfig):
    physics_rate_hz: float = 1000.0
    velocity_limit_rad_s: float = 2.0
    pinhole: bool = Field(False, description="the camera is a pinhole whose pose the joints set (pinhole_points): "
                          "the last joint rolls it about its optical axis, the same image every 2 pi")
    wrist_limits_rad: tuple[float, float] | None = Field(None, description="[low, high] of the last joint, rad "
                                                         "(default [-pi, pi], as every joint)")
    stop_raises: bool = Field(False, description="stop() commands zero, then raises DeviceError (a driver "
                              "that cannot confirm the stop)")


class FakeArm(ArmDriver[FakeArmConfig]):
    """Kinematic arm: Steppable (lockstep), Placeable, RealtimeSimulation."""

    name = "fake_arm"

    def __init__(self, config=None):
        super().__init__(config)
        self.world: FakeWorld | None = None
        self._seq = 0

    @property
    def _world(self) -> FakeWorld:
        return self._require_connected(self.world)

    def _connect(self, resources) -> None:
        self.world = resources.get_or_create(WORLD_KEY, lambda: FakeWorld(self.config.physics_rate_hz,
                                                                           self.config.pinhole),
                                             close=FakeWorld.close)

    def _close(self) -> None:
        self._world.close()

    @property
    def n_joints(self) -> int:
        return N_JOINTS

    @property
    def velocity_limits(self) -> np.ndarray:
        return np.full(N_JOINTS, self.config.velocity_limit_rad_s)

    @property
    def position_limits(self) -> np.ndarray:
        limits = np.tile([-np.pi, np.pi], (N_JOINTS, 1))
        if self.config.wrist_limits_rad is not None:
            limits[-1] = self.config.wrist_limits_rad
        return limits

    def read_state(self) -> JointState:
        with self._world.lock:
            q, u, t = self._world.q.copy(), self._world.u.copy(), self._world.sim_time
        self._seq += 1
        return JointState(q, u, t, self._seq)

    def send_velocity(self, u: np.ndarray) -> np.ndarray:
        u = as_vector(u, N_JOINTS, "fake_arm: u")
        ratio = np.max(np.abs(u) / self.velocity_limits)
        sent = u / ratio if ratio > 1 else u
        with self._world.lock:
            self._world.u = sent.copy()
            self._world.commands.append((time.monotonic(), self._world.sim_time, sent.copy()))
        return sent

    @property
    def sim_time(self) -> float:
        return self._world.sim_time

    def advance(self, duration_s: float) -> None:
        self._world.step(int(round(duration_s / self._world.dt)))

    def stop(self) -> None:
        super().stop()
        if self.config.stop_raises:
            raise DeviceError("fake_arm: stop not acknowledged")

    def place(self, q: np.ndarray) -> None:
        with self._world.lock:
            self._world.q = np.asarray(q, float).copy()
            self._world.u = np.zeros(N_JOINTS)

    def start_realtime(self, rate_factor: float = 1.0) -> None:
        self._world.start(rate_factor)


@dataclass(frozen=True)
class PointsFrame(Frame):
    """A blank 640x480 image (its frame number in the first pixels) plus the true projections
    the fake extractor 'finds' in it."""

    points: np.ndarray | None = None


class FakeCameraConfig(StageConfig):
    render_s: float = Field(0.005, description="wall seconds a frame takes (sleeps, like a GIL-free render)")
    latency_s: float = Field(0.0, description="sim seconds between capture and delivery (realtime only)")
    freeze_after_frames: int | None = Field(None, description="after this many frames, keep returning the last one")
    raise_at_frame: int | None = Field(None, description="read() raises DeviceError at this frame")
    frozen_frames: tuple[int, int] | None = Field(None, description="frames (numbered from 1) that repeat the "
                                                  "image before them, stamped as new (a frozen sensor)")
    pose_images: bool = Field(False, description="each image shows the joint positions, not the frame's "
                              "number: as a real camera's, the images of an arm at rest are all the same")


class FakeCamera(CameraDriver[FakeCameraConfig]):
    name = "fake_camera"

    BLANK = np.zeros((480, 640), np.uint8)

    def __init__(self, config=None):
        super().__init__(config)
        self.world: FakeWorld | None = None
        self._seq = 0
        self._last: PointsFrame | None = None

    @property
    def _world(self) -> FakeWorld:
        return self._require_connected(self.world)

    def _connect(self, resources) -> None:
        self.world = resources.get(WORLD_KEY)
        if self.world is None:
            raise DeviceError("fake_camera needs fake_arm")

    def _close(self) -> None:
        pass

    def _image(self, seq: int, q: np.ndarray) -> np.ndarray:
        """BLANK with the frame's number in its first pixels: each new frame is a new image, as a
        noisy camera's are (an image equal to the frame before is taken for a frozen sensor); with
        pose_images, the joint positions instead."""
        image = self.BLANK.copy()
        stamp = np.asarray(q, np.float64).tobytes() if self.config.pose_images else seq.to_bytes(8, "little")
        image[0, :len(stamp)] = np.frombuffer(stamp, np.uint8)
        return image

    def read(self) -> Frame:
        if self.config.raise_at_frame is not None and self._seq + 1 >= self.config.raise_at_frame:
            raise DeviceError("fake_camera: USB transfer failed")
        limit = self.config.freeze_after_frames
        if limit is not None and self._seq >= limit and self._last is not None:
            time.sleep(self.config.render_s)
            return self._last  # a stuck driver handing out an old frame: features go stale
        with self._world.lock:
            q, captured = self._world.q.copy(), self._world.sim_time
        time.sleep(self.config.render_s)
        if self.config.latency_s > 0 and self._world.realtime:
            self._world.wait_until(captured + self.config.latency_s)
        self._seq += 1
        self._world.captures[self._seq] = q
        frozen = self.config.frozen_frames
        if frozen is not None and frozen[0] <= self._seq < frozen[1] and self._last is not None:
            self._last = PointsFrame(image=self._last.image, timestamp=captured, seq=self._seq,
                                     points=self._last.points)
        else:
            self._last = PointsFrame(image=self._image(self._seq, q), timestamp=captured, seq=self._seq,
                                     points=self._world.image_points(q))
        return self._last


class FakeDotsConfig(StageConfig):
    lose_after_frames: int | None = Field(None, description="from this frame on, dot 3 is lost")
    hide_frames: tuple[int, int] | None = Field(None, description="dot 3 is hidden from the first to the "
                                                "second frame (counted from the first servo frame)")
    raise_at_frame: int | None = Field(None, description="extract() raises RuntimeError at this frame (a bug)")
    lose_frames: tuple[int, int] | None = Field(None, description="dot 3 is lost from the first to the second "
                                                "frame (counted from the run's first frame)")


class FakeDots(FeatureExtractor[FakeDotsConfig]):
    name = "fake_dots"

    def __init__(self, config=None):
        super().__init__(config)
        self.frames = 0
        self.servo_frames: int | None = None  # counting once the schedule resets it after the probes

    @property
    def n_points(self) -> int:
        return 4

    def reset(self) -> None:
        self.servo_frames = 0

    def extract(self, frame: Frame) -> Features:
        self.frames += 1
        if self.config.raise_at_frame is not None and self.frames >= self.config.raise_at_frame:
            raise RuntimeError(f"fake_dots: bug at frame {self.frames}")
        f = np.array(typing.cast(PointsFrame, frame).points, float)
        valid: np.ndarray = np.asarray(np.isfinite(f).reshape(4, 2).all(axis=1))  # pinhole: NaN outside the image
        reason = None if valid.all() else f"dot {int(np.argmin(valid)) + 1} left the image"
        if self.config.lose_after_frames is not None and self.frames > self.config.lose_after_frames:
            valid[2], f[4:6], reason = False, np.nan, "dot 3 left the image"
        lost = self.config.lose_frames
        if lost is not None and lost[0] <= self.frames < lost[1]:
            valid[2], f[4:6], reason = False, np.nan, "dot 3 glitched"
        hide = self.config.hide_frames
        if hide is not None and self.servo_frames is not None:
            self.servo_frames += 1
            if hide[0] <= self.servo_frames < hide[1]:
                valid[2], f[4:6], reason = False, np.nan, "dot 3 hidden"
        return Features(f=f, valid=valid, timestamp=frame.timestamp, seq=self.frames, frame_seq=frame.seq,
                        lost_reason=reason)


# pinhole: the square's corners (in SQUARE's order) 0.5 m in front of the goal's camera
BOARD = np.array([[-0.05, -0.05, 0.5], [-0.05, 0.05, 0.5], [0.05, 0.05, 0.5], [0.05, -0.05, 0.5]])
FOCAL_PX, CENTER_PX, IMAGE_PX = 600.0, np.array([320.0, 240.0]), np.array([640.0, 480.0])


def _rotation(axis: int, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def pinhole_points(d: np.ndarray) -> np.ndarray:
    """The board's corners (8,) px seen by a camera at d[:3] m from the goal's, rotated by
    Rx(d[3]) Ry(d[4]) Rz(d[5]) (the last about its own optical axis); NaN for a corner outside the image."""
    R = _rotation(0, d[3]) @ _rotation(1, d[4]) @ _rotation(2, d[5])
    in_camera = (BOARD - d[:3]) @ R  # R^T (P - c), row by row
    depth = in_camera[:, 2:3]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = CENTER_PX + FOCAL_PX * in_camera[:, :2] / depth
    seen = (depth[:, 0] > 0.05) & np.all((uv >= 0) & (uv <= IMAGE_PX), axis=1)
    return np.where(seen[:, None], uv, np.nan).ravel()


STAGES = (FakeArm, FakeCamera, FakeDots)


@hookimpl
def uvs_register_stages(register):
    for cls in STAGES:
        register(cls)


ESTIMATOR = "type: kalman, measurement_noise_px: 0.1, state_noise: 1.0, init: explore, explore_step_rad: 0.01"


def pipeline_text(record_dir, name: str = "run", camera: str = "", features: str = "",
                  controller: str = "type: proportional, gain: 3.0", schedule: str = "",
                  tolerance_px: float = 0.1, max_steps: int = 1500, mode: str = "realtime", arm: str = "",
                  estimator: str = ESTIMATOR, arm_type: str = "fake_arm", start=Q_START, task: str = "",
                  record: str = "", extra: str = "") -> str:
    """The kinematic world's pipeline as YAML. The str parts are flow-mapping entries added to their
    block (`arm: "joint_limits: ..."`), but `task` (lines added to the task block, `"hold_steps: 4"`)
    and `extra` (YAML appended: whole top-level blocks)."""
    task_lines = "".join(f"  {line}\n" for line in task.splitlines())
    return f"""
arm: {{type: {arm_type}{', ' + arm if arm else ''}}}
camera: {{type: fake_camera{', ' + camera if camera else ''}}}
features: {{type: fake_dots{', ' + features if features else ''}}}
estimator: {{{estimator}}}
controller: {{{controller}}}
task:
  desired: {{from_joints: {Q_GOAL.tolist()}}}
  start: {{joints: {np.asarray(start).tolist()}}}
  tolerance_px: {tolerance_px}
  max_steps: {max_steps}
{task_lines}schedule: {{mode: {mode}, control_period_s: 0.02, estimator_period_s: 0.04, feature_period_s: 0.02,
           probe_duration_s: 0.1{', ' + schedule if schedule else ''}}}
record: {{dir: {record_dir}, name: {name}, plots: false, progress: false{', ' + record if record else ''}}}
""" + extra


def fake_pipeline(host, record_dir, **parts):
    return validate_pipeline(parse_yaml(pipeline_text(record_dir, **parts), "fake.yaml"), host)
