"""The estimator's side of a run: its (re)initialisation from the exploratory moves, then one
Increment for each new pair of valid feature samples (servo.IncrementTracker). The core numbers
and stamps every estimate: seq counts the increments taken since the estimate was initialised
(0 for J0), timestamp is the time of the latest feature sample it has seen (for J0, the end of
the last exploratory move)."""

from __future__ import annotations

import dataclasses

from ..config.model import ScheduleConfig
from ..records import Increment, JacobianEstimate
from ..stages import JacobianEstimator
from .sampler import FeatureSampler
from .servo import FeatureSample, IncrementTracker
from .session import RunSession
from .task import execute_probes
from .timing import SectionTimer


class EstimatorFeed:
    def __init__(self, estimator: JacobianEstimator, timer: SectionTimer):
        self.estimator, self.timer = estimator, timer
        self.tracker = IncrementTracker(estimator)
        self._pending_init: list[Increment] | None = None  # probes of an (re)initialisation, for the next row

    def initialize(self, session: RunSession, sampler: FeatureSampler, clock, m: int,
                   schedule: ScheduleConfig) -> tuple[JacobianEstimate, list[Increment]]:
        """Run the estimator's exploratory moves and start a new estimate from them; return it
        with the probes (the next row records them too). Raises
        ValueError, leaving the current estimate and increments as they were, when the probes
        could not excite every joint."""
        n = session.arm.n_joints
        probes = execute_probes(session, sampler, clock, self.estimator.probe_moves(n), schedule)
        J0 = self.estimator.initialize(m, n, probes)
        self.tracker = IncrementTracker(self.estimator)
        self._pending_init = probes
        stamped = dataclasses.replace(J0, seq=0, timestamp=max((probe.t1 for probe in probes), default=J0.timestamp))
        return stamped, probes

    def offer(self, sample: FeatureSample | None) -> JacobianEstimate | None:
        """The new estimate from `sample`, or None when it brought no increment."""
        with self.timer.section("estimator"):
            return self.tracker.offer(sample)

    def break_chain(self) -> None:
        """The arm moved without samples: the next increment starts from the next sample."""
        self.tracker.break_chain()

    def take_for_record(self) -> tuple[list[Increment] | None, list[Increment]]:
        """The probes of an initialisation not yet recorded (None if none), and the increments
        fed since the last call."""
        init, self._pending_init = self._pending_init, None
        return init, self.tracker.take_fed()

    @property
    def samples_unchanged(self) -> int:
        return self.tracker.unchanged
