"""A small kinematic world for testing the realtime schedule without SAPIEN: an arm integrating
joint velocities in a thread of its own (like sapien_arm's realtime mode), a camera that sees
four points through a mildly nonlinear joint-to-image map, and stages that fail on request.

Register it in a host with `host.register(realtime_fakes, "realtime_fakes")` and build pipelines
with `fake_pipeline(host, tmp_path, ...)`.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from uvs_core import hookimpl
from uvs_core.config.load import validate_pipeline
from uvs_core.config.yaml_positions import parse_yaml
from uvs_core.errors import DeviceError
from uvs_core.records import Features, Frame, JointState, as_vector
from uvs_core.stages import ArmDriver, CameraDriver, FeatureExtractor, StageConfig
from uvs_plugins.estimators.kalman import KalmanConfig, KalmanJacobian
from uvs_plugins.proportional import Proportional

WORLD_KEY = "fake_world"
N_JOINTS = 6
Q_GOAL = np.array([0.1, -0.2, 0.3, -0.1, 0.2, 0.05])
Q_START = Q_GOAL + np.array([0.10, -0.08, 0.06, 0.09, -0.07, 0.12])
SQUARE = np.array([[260, 180], [260, 300], [380, 300], [380, 180]], float).ravel()
FAILURE_TIMES: list[float] = []  # time.monotonic() of each injected controller failure
FAILURE_JOINT_TIMES: list[float] = []  # timestamp of the joint state the failing call was given
WORLDS: list["FakeWorld"] = []  # every world created, newest last: tests inspect it after a run


class FakeWorld:
    """q (n,) integrated from the commanded velocity at physics_rate_hz of sim time.

    image(q) = SQUARE + A q + B sin(q) px: a Jacobian A + B diag(cos q) that changes with q, so
    the estimator has something to track.
    """

    def __init__(self, physics_rate_hz: float):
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


class FakeArm(ArmDriver):
    """Kinematic arm: Steppable (lockstep), Placeable, RealtimeSimulation."""

    name = "fake_arm"

    class Config(StageConfig):
        physics_rate_hz: float = 1000.0
        velocity_limit_rad_s: float = 2.0
        stop_raises: bool = Field(False, description="stop() commands zero, then raises DeviceError (a driver "
                                  "that cannot confirm the stop)")

    def __init__(self, config=None):
        super().__init__(config)
        self.world: FakeWorld | None = None
        self._seq = 0

    def _connect(self, resources) -> None:
        self.world = resources.get_or_create(WORLD_KEY, lambda: FakeWorld(self.config.physics_rate_hz),
                                             close=FakeWorld.close)

    def _close(self) -> None:
        self.world.close()

    @property
    def n_joints(self) -> int:
        return N_JOINTS

    @property
    def velocity_limits(self) -> np.ndarray:
        return np.full(N_JOINTS, self.config.velocity_limit_rad_s)

    @property
    def position_limits(self) -> np.ndarray:
        return np.tile([-np.pi, np.pi], (N_JOINTS, 1))

    def read_state(self) -> JointState:
        with self.world.lock:
            q, u, t = self.world.q.copy(), self.world.u.copy(), self.world.sim_time
        self._seq += 1
        return JointState(q, u, t, self._seq)

    def send_velocity(self, u: np.ndarray) -> np.ndarray:
        u = as_vector(u, N_JOINTS, "fake_arm: u")
        ratio = np.max(np.abs(u) / self.velocity_limits)
        sent = u / ratio if ratio > 1 else u
        with self.world.lock:
            self.world.u = sent.copy()
            self.world.commands.append((time.monotonic(), self.world.sim_time, sent.copy()))
        return sent

    @property
    def sim_time(self) -> float:
        return self.world.sim_time

    def advance(self, duration_s: float) -> None:
        self.world.step(int(round(duration_s / self.world.dt)))

    def stop(self) -> None:
        super().stop()
        if self.config.stop_raises:
            raise DeviceError("fake_arm: stop not acknowledged")

    def place(self, q: np.ndarray) -> None:
        with self.world.lock:
            self.world.q = np.asarray(q, float).copy()
            self.world.u = np.zeros(N_JOINTS)

    def start_realtime(self, rate_factor: float = 1.0) -> None:
        self.world.start(rate_factor)


@dataclass(frozen=True)
class PointsFrame(Frame):
    """A blank 640x480 image plus the true projections the fake extractor 'finds' in it."""

    points: np.ndarray = None


class FakeCamera(CameraDriver):
    name = "fake_camera"

    class Config(StageConfig):
        render_s: float = Field(0.005, description="wall seconds a frame takes (sleeps, like a GIL-free render)")
        latency_s: float = Field(0.0, description="sim seconds between capture and delivery (realtime only)")
        freeze_after_frames: int | None = Field(None, description="after this many frames, keep returning the last one")
        raise_at_frame: int | None = Field(None, description="read() raises DeviceError at this frame")

    BLANK = np.zeros((480, 640), np.uint8)

    def __init__(self, config=None):
        super().__init__(config)
        self.world: FakeWorld | None = None
        self._seq = 0
        self._last: PointsFrame | None = None

    def _connect(self, resources) -> None:
        self.world = resources.get(WORLD_KEY)
        if self.world is None:
            raise DeviceError("fake_camera needs fake_arm")

    def _close(self) -> None:
        pass

    def read(self) -> Frame:
        if self.config.raise_at_frame is not None and self._seq + 1 >= self.config.raise_at_frame:
            raise DeviceError("fake_camera: USB transfer failed")
        limit = self.config.freeze_after_frames
        if limit is not None and self._seq >= limit and self._last is not None:
            time.sleep(self.config.render_s)
            return self._last  # a stuck driver handing out an old frame: features go stale
        with self.world.lock:
            q, captured = self.world.q.copy(), self.world.sim_time
        time.sleep(self.config.render_s)
        if self.config.latency_s > 0 and self.world.realtime:
            self.world.wait_until(captured + self.config.latency_s)
        self._seq += 1
        self.world.captures[self._seq] = q
        self._last = PointsFrame(image=self.BLANK, timestamp=captured, seq=self._seq,
                                 points=self.world.image_points(q))
        return self._last


class FakeDots(FeatureExtractor):
    name = "fake_dots"

    class Config(StageConfig):
        lose_after_frames: int | None = Field(None, description="from this frame on, dot 3 is lost")
        hide_frames: tuple[int, int] | None = Field(None, description="dot 3 is hidden from the first to the "
                                                    "second frame (counted from the first servo frame)")
        raise_at_frame: int | None = Field(None, description="extract() raises RuntimeError at this frame (a bug)")
        lose_frames: tuple[int, int] | None = Field(None, description="dot 3 is lost from the first to the second "
                                                    "frame (counted from the run's first frame)")
        frozen_frames: tuple[int, int] | None = Field(None, description="from the first to the second frame, the "
                                                      "features of the frame before (a frozen sensor)")

    def __init__(self, config=None):
        super().__init__(config)
        self.frames = 0
        self.servo_frames: int | None = None  # counting once the schedule resets it after the probes
        self.last_f: np.ndarray | None = None

    @property
    def n_points(self) -> int:
        return 4

    def reset(self) -> None:
        self.servo_frames = 0

    def extract(self, frame: Frame) -> Features:
        self.frames += 1
        if self.config.raise_at_frame is not None and self.frames >= self.config.raise_at_frame:
            raise RuntimeError(f"fake_dots: bug at frame {self.frames}")
        valid = np.ones(4, bool)
        f = np.array(frame.points, float)
        frozen = self.config.frozen_frames
        if frozen is not None and frozen[0] <= self.frames < frozen[1] and self.last_f is not None:
            f = self.last_f.copy()
        self.last_f = f.copy()
        reason = None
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


class FailingController(Proportional):
    """The proportional law, until it raises (or returns NaN) at step `fail_at_step`."""

    name = "failing_proportional"

    class Config(Proportional.Config):
        fail_at_step: int = 20
        failure: str = Field("raise", description="raise: RuntimeError; nan: a non-finite command; "
                             "freeze: command zero (a legitimate but useless command) for freeze_steps steps; "
                             "huge: +-1e6 rad/s (joint 1 flipping sign every step, the others always +)")
        freeze_steps: int = 100

    def __init__(self, config=None):
        super().__init__(config)
        self.calls = 0

    def command(self, inputs):
        self.calls += 1
        n = len(inputs.velocity_limits)
        if self.config.failure == "freeze" and self.calls >= self.config.fail_at_step:
            if self.calls < self.config.fail_at_step + self.config.freeze_steps:
                return np.zeros(n)
        elif self.config.failure == "huge" and self.calls >= self.config.fail_at_step:
            u = np.full(n, 1e6)
            u[0] *= (-1) ** self.calls
            return u
        elif self.calls >= self.config.fail_at_step:
            FAILURE_TIMES.append(time.monotonic())
            FAILURE_JOINT_TIMES.append(inputs.joints.timestamp)
            if self.config.failure == "raise":
                raise RuntimeError(f"injected failure at step {self.calls}")
            return np.full(n, np.nan)
        return super().command(inputs)


class FailingKalman(KalmanJacobian):
    """The paper's filter, raising at its `fail_at_update`-th update (a bug in an estimator)."""

    name = "failing_kalman"

    class Config(KalmanConfig):
        fail_at_update: int = 10

    def __init__(self, config=None):
        super().__init__(config)
        self.updates = 0

    def update(self, increment):
        self.updates += 1
        if self.updates >= self.config.fail_at_update:
            raise RuntimeError(f"failing_kalman: bug at update {self.updates}")
        return super().update(increment)


@hookimpl
def uvs_register_stages(register):
    for cls in (FakeArm, FakeCamera, FakeDots, FailingController, FailingKalman):
        register(cls)


ESTIMATOR = "type: kalman, measurement_noise_px: 0.1, state_noise: 1.0, init: explore, explore_step_rad: 0.01"


def pipeline_text(record_dir, name: str = "run", camera: str = "", features: str = "",
                  controller: str = "type: proportional, gain: 3.0", schedule: str = "",
                  tolerance_px: float = 0.1, max_steps: int = 1500, mode: str = "realtime", arm: str = "",
                  estimator: str = ESTIMATOR) -> str:
    return f"""
arm: {{type: fake_arm{', ' + arm if arm else ''}}}
camera: {{type: fake_camera{', ' + camera if camera else ''}}}
features: {{type: fake_dots{', ' + features if features else ''}}}
estimator: {{{estimator}}}
controller: {{{controller}}}
task:
  desired: {{from_joints: {Q_GOAL.tolist()}}}
  start: {{joints: {Q_START.tolist()}}}
  tolerance_px: {tolerance_px}
  max_steps: {max_steps}
schedule: {{mode: {mode}, control_period_s: 0.02, estimator_period_s: 0.04, feature_period_s: 0.02,
           probe_duration_s: 0.1{', ' + schedule if schedule else ''}}}
record: {{dir: {record_dir}, name: {name}, plots: false, progress: false}}
"""


def fake_pipeline(host, record_dir, **parts):
    return validate_pipeline(parse_yaml(pipeline_text(record_dir, **parts), "fake.yaml"), host)
