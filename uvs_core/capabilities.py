"""Optional abilities of drivers, checked with isinstance by the schedules.

A simulator arm is Steppable (the lockstep schedule advances its clock), can be placed at joint
positions instantly (to teach the goal and set the start) and is a GroundTruthSource.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from .records import GroundTruth


@runtime_checkable
class Steppable(Protocol):
    @property
    def sim_time(self) -> float:
        """Simulated seconds since connect."""
        ...

    def advance(self, duration_s: float) -> None:
        """Advance the simulated world by duration_s (a whole number of physics steps)."""


@runtime_checkable
class Placeable(Protocol):
    def place(self, q: np.ndarray) -> None:
        """Set joint positions q (n,), rad, instantly and at rest (simulation only)."""


@runtime_checkable
class GroundTruthSource(Protocol):
    def ground_truth(self) -> GroundTruth:
        """The true camera pose, feature projections and joint-image Jacobian now."""
        ...

    def true_jacobian(self, q: np.ndarray) -> np.ndarray:
        """The true joint-image Jacobian (m, n), px/rad, at joint positions q (n,), rad."""
        ...


@runtime_checkable
class RandomStarts(Protocol):
    """An arm stage class (a simulator) that can draw random start joint positions for its world,
    for benchmark scenarios. `StartDistribution` is the pydantic model of the distribution's
    options (a suite's `start: {random: {...}}` block is validated against it)."""

    StartDistribution: type

    @classmethod
    def random_start(cls, configs: dict, desired_joints: np.ndarray, rng: np.random.Generator,
                     distribution, max_draws: int = 1000) -> np.ndarray:
        """A start q (n,), rad, for a trial that servos to desired_joints; `configs` holds the
        pipeline's validated stage configs by block ("arm", "camera", ...). Raises RuntimeError,
        saying why, when none of max_draws draws is acceptable (a suite's load draws a few)."""
        ...


@runtime_checkable
class RealtimeSimulation(Protocol):
    def start_realtime(self, rate_factor: float = 1.0) -> None:
        """Advance the world with the wall clock in a thread of its own, until close()."""


@runtime_checkable
class OffloadableRendering(Protocol):
    def offload_rendering(self) -> None:
        """A camera that renders (a simulator) moves its rendering out of this process's GIL,
        so that reads from the realtime schedule's camera thread do not stall the others."""


def has_capability(cls: type, capability: type) -> bool:
    """Whether instances of stage class `cls` will have `capability` (one of the protocols above),
    judged from the class alone, before anything is built (issubclass refuses protocols with
    properties; isinstance on the class checks the same attribute names)."""
    return isinstance(cls, capability)
