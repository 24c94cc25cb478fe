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
from ..errors import STOP_SIGNALS, RunAborted
from ..faults.camera import with_camera_faults
from ..resources import Resources
from ..stages import ArmDriver, CameraDriver, Controller, FeatureExtractor, JacobianEstimator, as_kind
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
        self.last_image: np.ndarray | None = None  # the image runtime.task measured last (a frozen camera repeats it)
        self.stop_failures: list[str] = []
        self.guard: CommandGuard | None = None  # set once the arm is connected (it needs the arm's limits)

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
            self.guard = CommandGuard(self.arm.velocity_limits, self.arm.position_limits, schedule.control_period_s,
                                      safety.position_margin_rad, safety.max_acceleration_rad_s2, hold_s)
            # A simulated camera may render wherever the arm really is (hardware-in-the-loop).
            self.resources.get_or_create("arm", lambda: self.arm)
            self.camera.connect(self.resources)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc_info) -> None:
        self.stop_arm()
        for driver in (self.camera, self.arm):
            try:
                driver.close()
            except Exception as exc:
                log.error("closing %s failed: %s", driver.name, exc)
        self.resources.close()

    def _guard(self) -> CommandGuard:
        if self.guard is None:
            raise RuntimeError("the arm is not connected yet: the command guard needs its limits")
        return self.guard

    def send_velocity(self, u: np.ndarray) -> np.ndarray:
        """Command u through the guard (safety.py) at the arm's present joint positions; return
        what the driver sent. The way every command but the control tick's reaches the arm."""
        return self.arm.send_velocity(self._guard().limit(u, self.arm.read_state().q))

    def stop(self) -> None:
        """Command zero velocity at once (raises if the driver fails: for use while running)."""
        self.arm.stop()
        self._guard().stopped()

    def stop_arm(self) -> None:
        """Command zero velocity on an exit path: never raises (failures go to stop_failures)."""
        stop_safely(self.arm, self.stop_failures)
        if self.guard is not None:
            self.guard.stopped()


def stop_safely(arm: ArmDriver, failures: list[str]) -> None:
    """Command zero velocity; never raises (it runs on error paths): a failure is logged and
    appended to `failures`."""
    if not arm.is_connected:
        return
    try:
        arm.stop()
    except Exception as exc:
        failures.append(str(exc))
        log.error("could not command the arm to stop: %s", exc)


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
