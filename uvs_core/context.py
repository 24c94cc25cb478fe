"""The run context: what every stage is handed at the start of a run (Stage.start_run)."""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from .capabilities import GroundTruthSource
from .errors import ConfigError


def seeded_rng(seed: int, stream: str) -> np.random.Generator:
    """A generator for one named consumer of randomness (a stage block, the excitation, the fault
    injector), fixed by the run's seed and independent of the others: adding randomness to one
    consumer never shifts the numbers another one draws."""
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, zlib.crc32(stream.encode())])


@dataclass(frozen=True)
class RunContext:
    """seed : schedule.seed; rng : this stage's own generator drawn from it (see seeded_rng);
    truth : the simulator's ground truth, given only to calibrated baselines (stages with
    `calibrated = True`) in simulation; None on hardware and for every uncalibrated stage."""

    seed: int
    rng: np.random.Generator
    truth: GroundTruthSource | None = None

    def require_truth(self, who: str) -> GroundTruthSource:
        """The ground truth, or a ConfigError saying that `who` needs a simulated arm."""
        if self.truth is None:
            raise ConfigError.at("", f"{who} needs the simulator's ground truth (a calibrated baseline): it runs only "
                                 "with a simulated arm such as sapien_arm, not on hardware")
        return self.truth


def context_for(stream: str, seed: int = 0, truth: GroundTruthSource | None = None) -> RunContext:
    return RunContext(seed, seeded_rng(seed, stream), truth)
