"""Control steps, from the controller thread to the main thread, which records and judges them.

The main thread records because recording is slow (ground truth, JSON) and because signals are
delivered there. The verdict that ends the run (or asks for a re-probe) is kept here; steps the
controller computed after it are not recorded.
"""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass, replace

import numpy as np

from ...errors import RunAborted
from ...records import JacobianEstimate, JointState
from ..servo import FeatureSample
from ..servo_run import ServoRun
from ..verdict import CONTINUE, Verdict
from .metrics import RealtimeMetrics

POLL_S = 0.05


@dataclass(frozen=True)
class ControlStep:
    """What the controller thread hands the main thread after each tick."""

    now: float
    sample: FeatureSample | None
    joints: JointState
    u: np.ndarray
    reason: str | None
    estimate: JacobianEstimate
    command_seq: int
    position_limited: tuple[int, ...] = ()  # the joints the guard held back by their position bound


class ControlSteps:
    def __init__(self, run: ServoRun, metrics: RealtimeMetrics):
        self.run, self.metrics = run, metrics
        self.verdict: Verdict = CONTINUE  # the last verdict that was not CONTINUE
        self._queue: queue.Queue[ControlStep] = queue.Queue()

    def put(self, step: ControlStep) -> None:
        self._queue.put(step)

    def record_until(self, stop: threading.Event) -> None:
        """Record each step as it comes; set `stop` once the run is over or asks for a re-probe."""
        self.verdict = CONTINUE
        while not stop.is_set():
            try:
                step = self._queue.get(timeout=POLL_S)
            except queue.Empty:
                continue
            self._record(step)
            if self.verdict is not CONTINUE:
                stop.set()

    def drain(self, last_sent_seq: int, unsent_reason: str) -> None:
        """After the joins: the steps computed but not yet recorded. A command that never reached
        the arm (seq above `last_sent_seq`: the run was halted, or the arm thread stopped
        first) is recorded as the zero it was in effect, with `unsent_reason`."""
        while True:
            try:
                step = self._queue.get_nowait()
            except queue.Empty:
                return
            if step.command_seq > last_sent_seq:
                step = replace(step, u=np.zeros_like(step.u), reason=unsent_reason)
            try:
                self._record(step)
            except RunAborted:
                return  # already stopping; the reason that stopped the run is the one reported

    def _record(self, step: ControlStep) -> None:
        if self.verdict.ends_run:
            self.metrics.steps_after_stop_decision += 1  # computed before the stop decision reached the controller
            return
        verdict = self.run.end_step(step.now, step.sample, step.joints, step.u, step.reason, step.estimate,
                                    step.position_limited)
        if verdict.ends_run:
            self.run.end(verdict)
        if verdict is not CONTINUE:
            self.verdict = verdict
