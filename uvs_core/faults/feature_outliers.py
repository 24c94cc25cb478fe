"""Faults injected on purpose while servoing (tests, benchmarks of robust estimators), drawn from
the run's seeded generator so that a run with faults is as reproducible as one without.

Only the servo loop's feature samples are affected, not the goal image or the exploratory moves
(those are measured at rest and would need their own fault model)."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..config.model import FaultsConfig
from ..records import Features


class FeatureFaults:
    def __init__(self, config: FaultsConfig, rng: np.random.Generator):
        self.outliers, self.rng = config.feature_outliers, rng
        self.injected = 0

    @property
    def active(self) -> bool:
        return self.outliers.rate > 0

    def apply(self, features: Features) -> Features:
        """`features`, or a copy with one point displaced by U(min_px, max_px) in a random
        direction (with probability `rate`). The random draws happen for every frame, so the
        sequence of faults does not depend on what the features were."""
        hit, point = self.rng.random() < self.outliers.rate, self.rng.integers(features.valid.size)
        size, angle = self.rng.uniform(self.outliers.min_px, self.outliers.max_px), self.rng.uniform(0, 2 * np.pi)
        if not hit or not features.all_valid:
            return features
        f = features.f.copy()
        f[2 * point:2 * point + 2] += size * np.array([np.cos(angle), np.sin(angle)])
        self.injected += 1
        return dataclasses.replace(features, f=f)
