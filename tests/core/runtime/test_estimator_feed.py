"""EstimatorFeed on its own: the core stamps J0 with seq 0 and the end of the last exploratory
move, or keeps the estimator's own time when it made no move; before any initialisation there
are no probes to record."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from uvs_core.records import JacobianEstimate
from uvs_core.runtime.estimator_feed import EstimatorFeed
from uvs_core.runtime.timing import SectionTimer


class NoProbeEstimator:
    """An estimator that starts from its own J0 without exploratory moves."""

    def probe_moves(self, n: int) -> list[np.ndarray]:
        return []

    def initialize(self, m: int, n: int, probes) -> JacobianEstimate:
        return JacobianEstimate(np.ones((m, n)), timestamp=7.5, seq=3)


def test_without_exploratory_moves_j0_keeps_the_estimators_time_and_is_numbered_zero():
    feed = EstimatorFeed(NoProbeEstimator(), SectionTimer())  # type: ignore[arg-type]
    session = SimpleNamespace(arm=SimpleNamespace(n_joints=6))
    J0, probes = feed.initialize(session, sampler=None, clock=None, m=8, schedule=None)  # type: ignore[arg-type]
    assert probes == [] and J0.J.shape == (8, 6)
    assert (J0.seq, J0.timestamp) == (0, 7.5)
    assert feed.take_for_record() == ([], [])
    assert feed.take_for_record() == (None, [])  # taken once


def test_before_its_initialisation_a_feed_has_no_probes_for_the_record():
    feed = EstimatorFeed(NoProbeEstimator(), SectionTimer())  # type: ignore[arg-type]
    assert feed.take_for_record() == (None, []) and feed.samples_unchanged == 0
