"""Wall-time accounting per section of the loop (render, features, estimator, ...)."""

from __future__ import annotations

import time
from collections import defaultdict
from contextlib import contextmanager

import numpy as np


class SectionTimer:
    def __init__(self):
        self.samples: dict[str, list[float]] = defaultdict(list)

    @contextmanager
    def section(self, name: str):
        start = time.perf_counter()
        try:
            yield
        finally:
            self.samples[name].append(time.perf_counter() - start)

    def summary_ms(self) -> dict[str, dict[str, float]]:
        """Per section: calls, mean, p50, p99 and total, in ms."""
        out = {}
        for name, values in self.samples.items():
            ms = np.asarray(values) * 1000.0
            out[name] = {"calls": int(ms.size), "mean_ms": float(ms.mean()), "p50_ms": float(np.percentile(ms, 50)),
                         "p99_ms": float(np.percentile(ms, 99)), "total_s": float(ms.sum() / 1000.0)}
        return out
