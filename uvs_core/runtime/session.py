"""One run's connected stages, with the guarantee that the arm is commanded to zero velocity on
every exit path (normal end, error, KeyboardInterrupt, SIGTERM turned into an exception)."""

from __future__ import annotations

import logging
import signal
from contextlib import contextmanager

import numpy as np

from ..capabilities import GroundTruthSource
from ..config.load import ValidatedPipeline
from ..context import RunContext, seeded_rng
from ..errors import STOP_SIGNALS, DeviceError, RunAborted
from ..faults.camera import with_camera_faults
from ..resources import Resources
from ..stages import ArmDriver, CameraDriver, Controller, FeatureExtractor, JacobianEstimator, as_kind
from .commands import ArmCommands, stop_safely
from .safety import COMMAND_HOLD_PERIODS, CommandGuard

log = logging.getLogger("uvs")


class RunSession:
    def __init__(self, pipeline: ValidatedPipeline):
        stages = pipeline.build_stages()
        if pipeline.config.faults.camera.on:
            stages["camera"] = with_camera_faults(stages["camera"], pipeline.config.faults.camera)
        self.pipeline = pipeline
        self.stages = stages
        self.arm = as_kind(stages["arm"], ArmDriver)
        self.camera = as_kind(stages["camera"], CameraDriver)
        self.features = as_kind(stages["features"], FeatureExtractor)
        self.estimator = as_kind(stages["estimator"], JacobianEstimator)
        self.controller = as_kind(stages["controller"], Controller)
        self.resources = Resources()
        self.stop_failures: list[str] = []  # stops on exit paths that the driver failed
        self._commands: ArmCommands | None = None

    @property
    def truth(self) -> GroundTruthSource | None:
        """The simulator's ground truth: for the record, and for calibrated baselines only."""
        return self.arm if isinstance(self.arm, GroundTruthSource) else None

    def start_run(self, seed: int) -> None:
        """Hand every stage its run context: its own generator drawn from `seed` and, for a
        calibrated baseline (a stage with `calibrated = True`, such as the oracle estimator) with a
        simulated arm, the ground truth. Uncalibrated stages never get it."""
        for block, stage in self.stages.items():
            stage.start_run(RunContext(seed, seeded_rng(seed, block), self.truth if stage.calibrated else None))

    def __enter__(self) -> "RunSession":
        try:
            self.arm.connect(self.resources)  # first: a simulated arm creates the shared world
            safety, schedule = self.pipeline.config.safety, self.pipeline.config.schedule
            hold_s = schedule.control_period_s * (COMMAND_HOLD_PERIODS if schedule.mode == "realtime" else 1)
            guard = CommandGuard(*checked_limits(self.arm), schedule.control_period_s,
                                 safety.position_margin_rad, safety.max_acceleration_rad_s2, hold_s)
            self._commands = ArmCommands(self.arm, guard, self.stop_failures)
            # A simulated camera may render wherever the arm really is (hardware-in-the-loop).
            self.resources.get_or_create("arm", lambda: self.arm)
            self.camera.connect(self.resources)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc_info) -> None:
        if self._commands is not None:
            self._commands.halt()
        else:
            stop_safely(self.arm, self.stop_failures)
        for driver in (self.camera, self.arm):
            try:
                driver.close()
            except Exception as exc:
                log.error("closing %s failed: %s", driver.name, exc)
        self.resources.close()

    @property
    def commands(self) -> ArmCommands:
        """The one command path to the arm (commands.py); there once the arm is connected."""
        if self._commands is None:
            raise RuntimeError("the arm is not connected yet: the command path needs its limits")
        return self._commands


def checked_limits(arm: ArmDriver) -> tuple[np.ndarray, np.ndarray]:
    """The connected arm's velocity and position limits, or a DeviceError naming the driver when
    they are not what the guard needs (a driver's bug: the guard cannot keep such an arm safe)."""
    n = arm.n_joints
    velocity = _as_floats(arm, "velocity_limits", arm.velocity_limits)
    position = _as_floats(arm, "position_limits", arm.position_limits)
    if velocity.shape != (n,) or not np.all(velocity > 0):
        raise DeviceError(f"{arm.name}: velocity_limits must be {n} speeds above 0 rad/s, one per joint; "
                          f"the driver reports {velocity.tolist()}")
    if position.shape != (n, 2) or not np.all(position[:, 0] < position[:, 1]):
        raise DeviceError(f"{arm.name}: position_limits must be {n} ranges [lower, upper] rad with lower < upper, "
                          f"one per joint; the driver reports {position.tolist()}")
    return velocity, position


def _as_floats(arm: ArmDriver, name: str, limits) -> np.ndarray:
    try:
        return np.asarray(limits, float)
    except (TypeError, ValueError):
        raise DeviceError(f"{arm.name}: {name} must be numbers, rad/s or rad; the driver reports {limits!r}") from None


class TerminationSignals:
    """Turn SIGTERM (and SIGINT) into RunAborted in the main thread while a run is active, so the
    same cleanup path runs as for any error. Inside `deferred()` a signal waits for the block's
    end, so that a step is written to the record and counted, or neither."""

    # Signal handlers belong to the process, so the deferral does too.
    _deferring = False
    _pending: int | None = None

    @classmethod
    @contextmanager
    def deferred(cls):
        cls._deferring = True
        try:
            yield
        finally:
            cls._deferring = False
            signum, cls._pending = cls._pending, None
        if signum is not None:  # only when the block ended normally: an error in it stops the run already
            raise stop_by(signum)

    def __enter__(self):
        self._previous = {}
        for signum in STOP_SIGNALS:
            try:
                self._previous[signum] = signal.signal(signum, self._handle)
            except ValueError:  # not the main thread: leave handlers alone
                pass
        return self

    def _handle(self, signum, frame):
        if TerminationSignals._deferring:
            TerminationSignals._pending = signum
            return
        raise stop_by(signum)

    def __exit__(self, *exc_info):
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)


def stop_by(signum: int) -> RunAborted:
    stopped_by = signal.Signals(signum)
    return RunAborted(f"stopped by {stopped_by.name}", exit_code=STOP_SIGNALS[stopped_by])
