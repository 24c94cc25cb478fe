"""SapienArm: the simulated arm as an ArmDriver, with the simulator's extra abilities
(Steppable, Placeable, GroundTruthSource, RealtimeSimulation)."""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field, field_validator, model_validator

from uvs_core.errors import ConfigError, DeviceError
from uvs_core.records import GroundTruth, JointState, as_vector, clamp_preserving_direction
from uvs_core.resources import Resources
from uvs_core.stages import ArmDriver, StageConfig

from .geometry.scenario import StartDistribution, random_start, scenario_truth
from .geometry.target_motion import follow_speed_limit_m_s
from .geometry.world_config import WorldConfig, WorldGeometry
from .rendered_image import RenderedImageConfig

WORLD_KEY = "sapien_world"


class SapienArmConfig(StageConfig):
    world: WorldConfig = Field(default_factory=WorldConfig, description="the simulated robot, physics, board "
                               "and dots (the camera renders this world)")
    joint_velocity_limit_rad_s: float | list[float] = Field(default=
        3.15, description="speed limit per joint, rad/s (one number for all, or one per joint); commands "
                          "above it are scaled down as a whole, keeping their direction")

    @field_validator("joint_velocity_limit_rad_s")
    @classmethod
    def _positive(cls, value):
        if not all(math.isfinite(v) and v > 0 for v in np.atleast_1d(value)):
            raise ValueError(f"every limit must be positive and finite, got {value}")
        return value

    @model_validator(mode="after")
    def _target_can_be_followed(self):
        motion, world = self.world.target_motion, self.world
        if motion is None:
            return self
        base_limit = float(np.atleast_1d(self.joint_velocity_limit_rad_s)[0])
        fastest = follow_speed_limit_m_s(world.board_center_xy, world.robot_base_xyz, base_limit)
        if motion.peak_speed_m_s() > fastest:
            raise ValueError(f"world.target_motion: the board's peak speed {motion.peak_speed_m_s():.3f} m/s is beyond "
                             f"what the arm can follow ({fastest:.3f} m/s: the base joint's limit {base_limit} rad/s "
                             "times the board's distance from the base axis)")
        if motion.peak_yaw_rate_rad_s() > base_limit:
            raise ValueError(f"world.target_motion: the board turns at {motion.peak_yaw_rate_rad_s()} rad/s, beyond "
                             f"the joint limit {base_limit} rad/s")
        return self


class SapienArm(ArmDriver[SapienArmConfig]):
    """A UR5-like arm in SAPIEN that tracks joint velocity commands (PD drive toward a
    float64-integrated reference plus velocity feed-forward, gravity compensated).

    It creates the simulated world, whose options (robot, physics, target board) are its `world:`
    block. Besides the ArmDriver contract it is Steppable (sim_time, advance), Placeable (place), a
    GroundTruthSource (ground_truth: features ordered [u1, v1, ..., u4, v4], dot 1 the large
    one, see geometry/projection.py) and a RealtimeSimulation (start_realtime).
    """

    name = "sapien_arm"

    def __init__(self, config=None):
        super().__init__(config)
        self.world = None
        self._seq = 0
        self._requested_time = 0.0
        self._limits_option = np.atleast_1d(np.asarray(self.config.joint_velocity_limit_rad_s, dtype=float))

    # ----- lifecycle ---------------------------------------------------------------------------
    def _connect(self, resources: Resources) -> None:
        from .world import SimWorld  # keeps plugin import light

        self.world = resources.get_or_create(WORLD_KEY, lambda: SimWorld(self.config.world), close=SimWorld.close)
        if self._limits_option.size not in (1, self.world.n):
            raise ConfigError.at("arm.joint_velocity_limit_rad_s", f"give 1 or {self.world.n} values (the arm has "
                                 f"{self.world.n} joints), got {self._limits_option.size}")
        self._limits = np.broadcast_to(self._limits_option, (self.world.n,)).copy()

    def _close(self) -> None:
        if self.world is not None:
            self.world.physics_thread.stop()
            if not self.world.closed:
                self.world.set_command(np.zeros(self.world.n))
        self.world = None

    def _require_world(self):
        world = self._require_connected(self.world)
        if world.physics_thread.error is not None:
            raise DeviceError(f"sapien_arm: realtime physics thread failed: {world.physics_thread.error!r}")
        return world

    # ----- ArmDriver ---------------------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        return self._require_world().n

    @classmethod
    def joint_count(cls, config: SapienArmConfig) -> int:
        """The URDF's joints up to the camera link (read without SAPIEN)."""
        return WorldGeometry(config.world).chain.n

    @property
    def velocity_limits(self) -> np.ndarray:
        """Per-joint speed limits, shape (n,), rad/s."""
        self._require_world()
        return self._limits.copy()

    @property
    def position_limits(self) -> np.ndarray:
        """The URDF's joint ranges, shape (n, 2), rad."""
        world = self._require_world()
        return np.column_stack([world.lower, world.upper])

    def read_state(self) -> JointState:
        """q (n,) rad and q_dot (n,) rad/s from the articulation; timestamp = sim time.

        q_dot is PhysX's joint velocity: within ~3e-4 relative at 0.1 rad/s, but below ~1e-3 rad/s
        it jitters by up to ~1e-4 rad/s (float32 joints advance in ulp steps); difference q over
        time for slow motions.
        """
        world = self._require_world()
        with world.lock:
            q, q_dot, t = world.joint_positions(), world.joint_velocities(), world.sim_time
        self._seq += 1
        return JointState(q=q, q_dot=q_dot, timestamp=t, seq=self._seq)

    def send_velocity(self, u: np.ndarray) -> np.ndarray:
        """Command joint velocities u (n,), rad/s, held from the next physics step on.

        Returns the command actually sent, shape (n,): u scaled down as a whole when a joint
        would exceed its limit. Raises ValueError for a wrong shape or non-finite values.
        """
        world = self._require_world()
        u = as_vector(u, world.n, "sapien_arm.send_velocity(u)")
        sent = clamp_preserving_direction(u, self._limits)
        world.set_command(sent)
        return sent.copy()

    # ----- simulator capabilities -------------------------------------------------------------
    StartDistribution = StartDistribution

    @classmethod
    def random_start(cls, configs: dict, desired_joints: np.ndarray, rng: np.random.Generator,
                     distribution: StartDistribution, max_draws: int = 1000) -> np.ndarray:
        """A random start q (n,), rad, for the world of configs["arm"] seen by configs["camera"]
        (scenario.random_start; needs no simulator); NoAcceptableStart after max_draws rejections."""
        camera = configs.get("camera")
        intrinsics = camera.intrinsics if isinstance(camera, RenderedImageConfig) else None
        geometry, truth = scenario_truth(configs["arm"].world, intrinsics)
        return random_start(geometry, truth, rng, desired_joints, distribution, max_draws=max_draws)

    @property
    def sim_time(self) -> float:
        """Simulated seconds since the world was created."""
        return self._require_world().sim_time

    def advance(self, duration_s: float) -> None:
        """Advance by whole physics steps (dt = 1 / physics_rate_hz): the requested times add
        up exactly and sim time stays within dt/2 of their sum, so durations that are not a
        multiple of dt do not drift."""
        world = self._require_world()
        if world.physics_thread.running:
            raise DeviceError("sapien_arm: advance() is not available while the simulation runs in realtime")
        if not (math.isfinite(duration_s) and duration_s >= 0):
            raise ValueError(f"advance: duration_s must be finite and >= 0, got {duration_s}")
        self._requested_time = max(self._requested_time, world.sim_time - world.dt / 2) + duration_s
        world.step(max(0, math.floor(self._requested_time / world.dt + 0.5) - world.steps))

    def place(self, q: np.ndarray) -> None:
        """Set joint positions q (n,), rad, instantly, at rest and with zero command."""
        self._require_world().place(as_vector(q, self.n_joints, "sapien_arm.place(q)"))

    def ground_truth(self) -> GroundTruth:
        """True optical-frame pose (4, 4), projections (8,) px and joint-image Jacobian (8, n) px/rad."""
        return self._require_world().ground_truth()

    def true_jacobian(self, q: np.ndarray) -> np.ndarray:
        """The true joint-image Jacobian (8, n), px/rad, at joint positions q (n,), rad."""
        world = self._require_world()
        return world.truth.jacobian(as_vector(q, world.n, "sapien_arm.true_jacobian(q)"))

    def start_realtime(self, rate_factor: float = 1.0) -> None:
        """Advance physics in a daemon thread so sim time follows wall time x rate_factor, until close()."""
        self._require_world().physics_thread.start(rate_factor)
