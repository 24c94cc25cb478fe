"""The five stage interfaces. Plugins subclass one of them, set a unique `name`, and nest a
pydantic `Config` (extra keys forbidden) holding their options.

A stage never calls another stage: the schedules in uvs_core.runtime move the values of
uvs_core.records between them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict

from .records import Features, Frame, JacobianEstimate, JointState
from .resources import Resources


class StageConfig(BaseModel):
    """Base of every plugin's Config: unknown keys are errors, never ignored."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class Stage(ABC):
    """Common part of all stages.

    Subclasses set `name` (the `type:` used in YAML) and `Config`. `kind` is set by the five
    stage bases below and is the YAML block the stage goes in.
    """

    kind: ClassVar[str]
    name: ClassVar[str]
    Config: ClassVar[type[StageConfig]] = StageConfig

    def __init__(self, config: StageConfig | None = None):
        self.config = config if config is not None else self.Config()

    @classmethod
    def from_options(cls, **options):
        """Build the stage from plain options, validated by its Config."""
        return cls(cls.Config(**options))


class Driver(Stage):
    """A stage that owns a device: explicit connect/close lifecycle, usable as a context manager.

    `connect(resources)` receives the pipeline's shared resources (e.g. one simulated world used
    by both the arm and the camera). `close()` must be safe to call twice and after a failed
    connect.
    """

    def __init__(self, config: StageConfig | None = None):
        super().__init__(config)
        self._connected = False

    @property
    def is_connected(self) -> bool:
        return self._connected

    def connect(self, resources: Resources | None = None) -> None:
        self._connect(resources if resources is not None else Resources())
        self._connected = True

    def close(self) -> None:
        if self._connected:
            self._connected = False
            self._close()

    @abstractmethod
    def _connect(self, resources: Resources) -> None: ...

    @abstractmethod
    def _close(self) -> None: ...

    def __enter__(self):
        if not self._connected:
            self.connect()
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


class CameraDriver(Driver):
    """Produces image frames."""

    kind = "camera"

    @abstractmethod
    def read(self) -> Frame:
        """Return the next frame, blocking until it is available.

        Raises uvs_core.errors.DeviceError naming the device when no frame arrives in time.
        """


class ArmDriver(Driver):
    """Takes joint velocity commands, reports joint state."""

    kind = "arm"

    @property
    @abstractmethod
    def n_joints(self) -> int: ...

    @property
    @abstractmethod
    def velocity_limits(self) -> np.ndarray:
        """Per-joint speed limits, shape (n,), rad/s."""

    @abstractmethod
    def read_state(self) -> JointState:
        """Latest joint state."""

    @abstractmethod
    def send_velocity(self, u: np.ndarray) -> np.ndarray:
        """Command joint velocities u (n,), rad/s; return the command actually sent (clamped)."""

    def stop(self) -> None:
        """Command zero velocity. Must work in any connected state; drivers may do more."""
        self.send_velocity(np.zeros(self.n_joints))


class FeatureExtractor(Stage):
    """Turns a frame into a labelled feature vector."""

    kind = "features"

    @property
    @abstractmethod
    def n_points(self) -> int: ...

    @abstractmethod
    def extract(self, frame: Frame) -> Features:
        """Features of one frame. Lost or ambiguous points are reported in `valid` and
        `lost_reason`, never guessed."""

    def reset(self) -> None:
        """Forget any tracking state (e.g. before a new run)."""


class JacobianEstimator(Stage):
    """Estimates the joint-image Jacobian online from feature and joint increments."""

    kind = "estimator"

    def probe_moves(self, n_joints: int) -> list[np.ndarray]:
        """Joint increments (n,), rad, the schedule should execute before servoing, one at a
        time, reporting each measured (dq, df) to `initialize`. Empty when none are needed."""
        return []

    @abstractmethod
    def initialize(self, m: int, n: int, probes: list[tuple[np.ndarray, np.ndarray]]) -> JacobianEstimate:
        """Start a new estimate for m features and n joints from the executed probes. Raise
        ValueError, leaving any current estimate unchanged, when the probes are insufficient."""

    @abstractmethod
    def update(self, dq: np.ndarray, df: np.ndarray, timestamp: float) -> JacobianEstimate:
        """Take one increment: dq (n,) rad, df (m,) px over the same interval; return J_hat."""


class Controller(Stage):
    """Computes joint velocity commands from the feature error and the Jacobian estimate."""

    kind = "controller"

    @abstractmethod
    def command(self, f: np.ndarray, f_star: np.ndarray, J_hat: np.ndarray,
                joints: JointState, velocity_limits: np.ndarray) -> np.ndarray:
        """Joint velocity command u (n,), rad/s, for features f (m,), goal f_star (m,) and
        J_hat (m, n), respecting velocity_limits (n,)."""

    def error_norm(self, f: np.ndarray, f_star: np.ndarray) -> float:
        """The number compared with the task tolerance: ||f* - f||_2 over the whole vector, px,
        as in the paper's stop test."""
        return float(np.linalg.norm(np.asarray(f_star) - np.asarray(f)))


STAGE_BASES: dict[str, type[Stage]] = {
    base.kind: base
    for base in (ArmDriver, CameraDriver, FeatureExtractor, JacobianEstimator, Controller)
}
