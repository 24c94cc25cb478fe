"""The five stage interfaces. Plugins subclass one of them, set a unique `name`, and give a
pydantic `Config` (a StageConfig: extra keys forbidden) holding their options as the generic
parameter, which also types `self.config` in an editor:

    class MyControllerConfig(StageConfig):
        gain: float = Field(default=0.5, description="...")

    class MyController(Controller[MyControllerConfig]):
        name = "my_controller"          # MyController.Config is MyControllerConfig

That is the one way: a `Config` written in the class body is refused with the line to write
instead. A stage without options leaves the parameter out (its Config is StageConfig); a stage
meant to be extended with more options stays generic in a TypeVar bound to its own Config
(`class Proportional(Controller[ProportionalT])`), so that `Proportional[MoreOptions]` works.

A stage never calls another stage: the schedules in uvs_core.runtime move the values of
uvs_core.records between them.
"""

from __future__ import annotations

import typing
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar, Generic, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict

from .context import RunContext, context_for
from .errors import DeviceError
from .records import ControlInput, Features, Frame, Increment, JacobianEstimate, JointState
from .resources import Resources


class StageConfig(BaseModel):
    """Base of every plugin's Config: unknown keys are errors, never ignored."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)  # NaN or inf in a file is a mistake


ConfigT = TypeVar("ConfigT", bound=StageConfig)
HandleT = TypeVar("HandleT")


@dataclass(frozen=True)
class Needs:
    """What a stage needs from another block of the same pipeline, declared on the stage class
    (`needs = (Needs("arm", types=("sapien_arm",), why="..."),)`) and checked by `uvs validate`
    before any device is touched: the other block's plugin is one of `types`, or its class has
    `capability` (a protocol of uvs_core.capabilities)."""

    block: str
    types: tuple[str, ...] = ()
    capability: type | None = None
    why: str = ""


class Stage(ABC, Generic[ConfigT]):
    """Common part of all stages.

    Subclasses set `name` (the `type:` used in YAML) and give their Config as the generic
    parameter (set as `Config` by __init_subclass__). `kind` is set by the five
    stage bases below and is the YAML block the stage goes in. `context` is the run context
    (seeded generator, ground truth in simulation) handed over by `start_run`; before a run it
    is a context with seed 0 and no ground truth.
    """

    kind: ClassVar[str]
    name: ClassVar[str]
    Config: ClassVar[type[StageConfig]] = StageConfig
    calibrated: ClassVar[bool] = False  # True: uses the simulator's ground truth (a baseline); `uvs plugins` says so
    needs: ClassVar[tuple[Needs, ...]] = ()  # what it needs from the other blocks (checked at load time)

    def __init__(self, config: ConfigT | None = None):
        # Config is the generic parameter (set by __init_subclass__), which the class attribute's
        # declared type cannot say.
        self.config: ConfigT = config if config is not None else typing.cast(ConfigT, self.Config())
        self.context: RunContext = context_for(getattr(self, "kind", "stage"))

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "Config" in cls.__dict__:
            raise TypeError(f"{cls.__module__}.{cls.__qualname__}: give the Config as the generic parameter, not in "
                            f"the class body: define `class {cls.__name__}Config(StageConfig)` (or a subclass of "
                            f"the Config you extend) at module level and write {_declaration_with_config(cls)}")
        generic = _config_parameter(cls)
        if generic is not None:
            cls.Config = generic

    @classmethod
    def from_options(cls, **options):
        """Build the stage from plain options, validated by its Config."""
        return cls(typing.cast(ConfigT, cls.Config(**options)))  # Config is ConfigT: see __init__

    def start_run(self, context: RunContext) -> None:
        """Called once at the start of every run, before anything moves. Stages that draw random
        numbers use context.rng, so that schedule.seed fixes the run; override to check what the
        stage needs (call super())."""
        self.context = context


def _declaration_with_config(cls) -> str:
    """How to declare `cls` with its own Config: as its base's generic parameter, or, for a base
    that fixed its Config (a concrete plugin), as that of the generic class it derives from."""
    base = next((b for b in cls.__bases__ if issubclass(b, Stage)), Stage)
    config = f"{cls.__name__}Config"
    if base.__dict__.get("__parameters__"):
        return f"`class {cls.__name__}({base.__name__}[{config}])`"
    generic = next(b for b in base.__mro__ if b.__dict__.get("__parameters__"))
    return (f"`class {cls.__name__}({base.__name__}, {generic.__name__}[{config}])` ({base.__name__} fixes its "
            f"Config; the generic {generic.__name__} it derives from takes yours)")


def _config_parameter(cls) -> type[StageConfig] | None:
    """The StageConfig class given as the generic parameter in cls's own bases, if any; for a
    TypeVar (a stage that stays generic), its bound."""
    for base in cls.__dict__.get("__orig_bases__", ()):
        for arg in typing.get_args(base):
            if isinstance(arg, TypeVar):
                arg = arg.__bound__
            if isinstance(arg, type) and issubclass(arg, StageConfig):
                return arg
    return None


class Driver(Stage[ConfigT]):
    """A stage that owns a device: explicit connect/close lifecycle, usable as a context manager.

    `connect(resources)` receives the pipeline's shared resources (e.g. one simulated world used
    by both the arm and the camera). `close()` must be safe to call twice and after a failed
    connect.
    """

    def __init__(self, config: ConfigT | None = None):
        super().__init__(config)
        self._connected = False

    @property
    def is_connected(self) -> bool:
        return self._connected

    @property
    def device_label(self) -> str:
        """How this driver's errors name its device (default: the plugin name)."""
        return self.name

    def _require_connected(self, handle: HandleT | None) -> HandleT:
        """`handle` (what connect() opened: a world, a serial link, a frame grabber), or, when it
        is None, the DeviceError every driver raises for a call that needs connect() first."""
        if handle is None:
            raise DeviceError(f"{self.device_label}: not connected; call connect() first")
        return handle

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


class CameraDriver(Driver[ConfigT]):
    """Produces image frames."""

    kind = "camera"

    @abstractmethod
    def read(self) -> Frame:
        """Return the next frame, blocking until it is available.

        Raises uvs_core.errors.DeviceError naming the device when no frame arrives in time.
        """


class ArmDriver(Driver[ConfigT]):
    """Takes joint velocity commands, reports joint state."""

    kind = "arm"

    @property
    @abstractmethod
    def n_joints(self) -> int: ...

    @classmethod
    def joint_count(cls, config: StageConfig) -> int | None:
        """The number of joints an arm with `config` has when that is known without connecting
        (from a URDF), so that `uvs validate` can check joint vectors; None (the default) when only
        the connected device tells (checked then, before the arm moves)."""
        return None

    @property
    @abstractmethod
    def velocity_limits(self) -> np.ndarray:
        """Per-joint speed limits, shape (n,), rad/s."""

    @property
    @abstractmethod
    def position_limits(self) -> np.ndarray:
        """Per-joint position range, shape (n, 2), rad: [lower, upper] (+-inf for a joint
        without one)."""

    @abstractmethod
    def read_state(self) -> JointState:
        """Latest joint state."""

    @abstractmethod
    def send_velocity(self, u: np.ndarray) -> np.ndarray:
        """Command joint velocities u (n,), rad/s; return the command actually sent (clamped)."""

    def stop(self) -> None:
        """Command zero velocity. Must work in any connected state; drivers may do more."""
        self.send_velocity(np.zeros(self.n_joints))


class FeatureExtractor(Stage[ConfigT]):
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


class JacobianEstimator(Stage[ConfigT]):
    """Estimates the joint-image Jacobian online from feature and joint increments."""

    kind = "estimator"

    def probe_moves(self, n_joints: int) -> list[np.ndarray]:
        """Joint increments (n,), rad, the schedule should execute before servoing, one at a
        time, reporting each measured increment to `initialize`. Empty when none are needed."""
        return []

    @abstractmethod
    def initialize(self, m: int, n: int, probes: list[Increment]) -> JacobianEstimate:
        """Start a new estimate for m features and n joints from the executed probes (each an
        Increment from rest to rest). Raise ValueError, leaving any current estimate unchanged,
        when the probes are insufficient."""

    @abstractmethod
    def update(self, increment: Increment) -> JacobianEstimate:
        """Take one increment (dq (n,) rad, df (m,) px, both ends, times, gap flag); return the
        new estimate. Raise ValueError for an increment of the wrong shape."""


class Controller(Stage[ConfigT]):
    """Computes joint velocity commands from the feature error and the Jacobian estimate."""

    kind = "controller"

    @property
    def uses_goal_jacobian(self) -> bool:
        """True when the controller wants J* probed at the taught goal pose (given to it as
        ControlInput.goal_jacobian)."""
        return False

    @abstractmethod
    def command(self, inputs: ControlInput) -> np.ndarray:
        """Joint velocity command u (n,), rad/s, respecting inputs.velocity_limits."""

    def error_norm(self, f: np.ndarray, f_star: np.ndarray) -> float:
        """The number compared with the task tolerance: ||f* - f||_2 over the whole vector, px,
        as in the paper's stop test."""
        return float(np.linalg.norm(np.asarray(f_star) - np.asarray(f)))


STAGE_BASES: dict[str, type[Stage]] = {
    base.kind: base
    for base in (ArmDriver, CameraDriver, FeatureExtractor, JacobianEstimator, Controller)
}

S = TypeVar("S", bound=Stage)


def as_kind(stage: Stage, kind: type[S]) -> S:
    """`stage` typed as the base class of its kind (the registry files each class under its kind,
    so a mismatch is a bug, not a user error)."""
    if not isinstance(stage, kind):
        raise TypeError(f"{type(stage).__qualname__} is not a {kind.__name__}")
    return stage
