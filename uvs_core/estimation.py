"""The estimator kit: a `JacobianEstimator` that does the bookkeeping, so that an estimator is the
one update rule that makes it different.

    class MyConfig(EstimatorConfig):
        alpha: float = Field(0.5, gt=0, description="update gain")

    class MyEstimator(Estimator[MyConfig]):
        "Broyden's update (its docstring is what `uvs plugins` shows)."
        name = "my_estimator"

        def correct(self, increment):
            dq = increment.dq
            self.J = self.J + self.config.alpha * np.outer(increment.df - self.J @ dq, dq) / (dq @ dq)
            return True

What the kit does: the exploratory moves and J0 (`init: explore`, least squares over the probes,
or `init: identity`), the shape and finiteness checks of every increment, the skip of increments
with ||dq|| < min_dq_rad (nothing changes, `info["skipped"]` counts them), the undo of an update
that makes J or the covariance non-finite (every attribute the estimator set, then
FloatingPointError), the count of updates, and the JacobianEstimate. The core stamps `seq` and
`timestamp` on every estimate it passes on.

The hooks, all optional but `correct`:

    reset(J0, probes)    a new estimate starts (self.J is J0, self.m and self.n are set): reset
                         your own state here, never in __init__ only
    correct(increment)   update self.J (and your state) from one increment that passed the
                         checks; True: the estimate changed, False: you kept it as it was
    covariance()         per-row covariance (m, n, n), (px/rad)^2, or None
    diagnostics()        small numbers the record keeps per step, next to "skipped"
    target_velocity()    the estimated image velocity of the target (m,), px/s, or None (a static
                         target: every built-in but the tracking estimators)

A stage whose initial estimate or skip rule is not the kit's (the oracle reads the true Jacobian)
overrides `probe_moves`, `initial_jacobian` and `skips`; its Config then need not be an
EstimatorConfig.
"""

from __future__ import annotations

import collections
import copy
from typing import Literal, TypeVar

import numpy as np
from pydantic import Field

from .jacobian import least_squares_jacobian
from .records import Increment, JacobianEstimate, as_vector
from .stages import JacobianEstimator, StageConfig

__all__ = ["Estimator", "EstimatorConfig"]

_POLICIES = ("probe_moves", "initial_jacobian", "skips")  # what reads EstimatorConfig's options


class EstimatorConfig(StageConfig):
    """Options of the initial estimate and the small-move skip (every kit estimator has them)."""

    init: Literal["identity", "explore"] = Field(default="explore", description="identity: J0 = I (m x n); explore: J0 "
                                                                                "from one small move per joint")
    explore_step_rad: float = Field(default=0.01, gt=0, le=0.2,
                                    description="amplitude of each exploratory joint move, rad")
    min_dq_rad: float = Field(default=2e-4, gt=0,
                              description="skip increments whose ||dq|| is below this, rad: the feature "
                                          "change would be mostly noise (and dq = 0 carries no information at all)")


ConfigT = TypeVar("ConfigT", bound=StageConfig)


class Estimator(JacobianEstimator[ConfigT]):
    """Base of the kit's estimators (not registered itself): subclass it with your Config as the
    generic parameter and write `correct`."""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if issubclass(cls.Config, EstimatorConfig):
            return
        kept = [policy for policy in _POLICIES if getattr(cls, policy) is getattr(Estimator, policy)]
        if kept:
            raise TypeError(f"{cls.__qualname__}: its Config {cls.Config.__qualname__} is not an EstimatorConfig, "
                            f"which the kit's {', '.join(kept)} read: derive the Config from "
                            "uvs_core.estimation.EstimatorConfig (Estimator[EstimatorConfig] when you have no "
                            "options of your own), or override them")

    def __init__(self, config: ConfigT | None = None):
        super().__init__(config)
        self.J = np.zeros((0, 0))
        self.m = self.n = 0
        self.updates = self.skipped = 0
        self.timestamp = 0.0

    # --- the hooks ---------------------------------------------------------------------------

    def reset(self, J0: np.ndarray, probes: list[Increment]) -> None:
        """Reset the estimator's own state for a new estimate J0 (self.J is already a copy of it)."""

    def correct(self, increment: Increment) -> bool:
        """Update self.J (and the estimator's own state) from one increment; return True when the
        estimate changed, False when the estimator kept it as it was (it then does not count in
        `updates`)."""
        raise NotImplementedError(f"{type(self).__qualname__} must implement correct(increment)")

    def covariance(self) -> np.ndarray | None:
        """Per-row covariance (m, n, n), (px/rad)^2, or None."""
        return None

    def diagnostics(self) -> dict:
        """Small diagnostics (scalars or short lists) the record keeps per step in estimator_info."""
        return {}

    def target_velocity(self) -> np.ndarray | None:
        """The estimated image velocity of the target (m,), px/s, or None for an estimator that
        takes the target as still."""
        return None

    # --- the policies EstimatorConfig sets -----------------------------------------------------

    def probe_moves(self, n_joints: int) -> list[np.ndarray]:
        options = self._options()
        if options.init == "identity":
            return []
        return [options.explore_step_rad * np.eye(n_joints)[i] for i in range(n_joints)]

    def initial_jacobian(self, m: int, n: int, probes: list[Increment]) -> np.ndarray:
        """J0 (m, n), px/rad: I with `init: identity`, else least squares over the probes
        (ValueError when they do not move every joint)."""
        if self._options().init == "identity":
            return np.eye(m, n)
        return least_squares_jacobian(m, n, probes, self.name)

    def skips(self, dq: np.ndarray) -> bool:
        """True for a joint move too small to learn from (||dq|| < min_dq_rad)."""
        return bool(np.linalg.norm(dq) < self._options().min_dq_rad)

    def _options(self) -> EstimatorConfig:
        if not isinstance(self.config, EstimatorConfig):  # __init_subclass__ refuses such a class
            raise TypeError(f"{self.name}: Config {type(self.config).__qualname__} is not an EstimatorConfig")
        return self.config

    # --- the JacobianEstimator interface -------------------------------------------------------

    def initialize(self, m: int, n: int, probes: list[Increment]) -> JacobianEstimate:
        # J0 first: insufficient probes raise ValueError and leave the current estimate intact.
        J0 = np.asarray(self.initial_jacobian(m, n, probes), dtype=float)
        if J0.shape != (m, n):
            raise ValueError(f"{self.name}: the initial Jacobian has shape {J0.shape}, expected ({m}, {n})")
        self.m, self.n = m, n
        self.J = J0.copy()
        self.updates = self.skipped = 0
        self.timestamp = max((probe.t1 for probe in probes), default=0.0)
        self.reset(J0, probes)
        return self.estimate()

    def update(self, increment: Increment) -> JacobianEstimate:
        dq = as_vector(increment.dq, self.n, f"{self.name}: dq")
        as_vector(increment.df, self.m, f"{self.name}: df")
        self.timestamp = increment.t1
        if self.skips(dq):
            self.skipped += 1  # nothing else either: see the kalman module on why no predict
        else:
            before = self._state()
            try:
                changed = self.correct(increment)
                covariance = self.covariance()
                finite = bool(np.all(np.isfinite(self.J)) and (covariance is None or np.all(np.isfinite(covariance))))
            except (FloatingPointError, np.linalg.LinAlgError):
                changed, finite = False, False
            if not isinstance(changed, bool):
                vars(self).update(before)
                raise TypeError(f"{self.name}: correct() must return True (the estimate changed) or False "
                                f"(kept), got {changed!r}")
            if not finite:
                vars(self).update(before)  # all of it: a covariance left non-finite would poison every later update
                raise FloatingPointError(f"{self.name}: the increment with dq={dq.tolist()} "
                                         "made the estimate non-finite")
            self.updates += changed
        return self.estimate()

    def estimate(self) -> JacobianEstimate:
        """The current estimate (seq and timestamp as the kit counts them; the core stamps its own)."""
        velocity = self.target_velocity()
        return JacobianEstimate(self.J.copy(), timestamp=self.timestamp, seq=self.updates + self.skipped,
                                updates=self.updates, covariance=self.covariance(),
                                info={"skipped": self.skipped, **self.diagnostics()},
                                target_velocity=None if velocity is None else np.array(velocity, dtype=float))

    def _state(self) -> dict:
        """A copy of everything the estimator learned (not its config or run context): arrays and
        containers copied, their elements (increments, numbers) are immutable. Cheap, as it runs
        on every update."""
        return {key: value.copy() if isinstance(value, np.ndarray) else copy.copy(value)
                if isinstance(value, (list, dict, set, collections.deque)) else value
                for key, value in vars(self).items() if key not in ("config", "context")}
