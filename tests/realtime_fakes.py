"""The kinematic world of uvs_core.testing.kinematic_world plus stages that fail on request, for
the tests of the schedules' exit paths. Registering this module registers both:
`host.register(realtime_fakes, "realtime_fakes")`.
"""

from __future__ import annotations

import time

import numpy as np
from pydantic import Field

from uvs_core import hookimpl
from uvs_core.testing import kinematic_world
from uvs_plugins.estimators.kalman import KalmanConfig, KalmanJacobian
from uvs_plugins.proportional import Proportional, ProportionalConfig

FAILURE_TIMES: list[float] = []  # time.monotonic() of each injected controller failure
FAILURE_JOINT_TIMES: list[float] = []  # timestamp of the joint state the failing call was given


class FailingControllerConfig(ProportionalConfig):
    fail_at_step: int = 20
    failure: str = Field("raise", description="raise: RuntimeError; nan: a non-finite command; "
                         "freeze: command zero (a legitimate but useless command) for freeze_steps steps; "
                         "drift: joint 1 at its full speed for freeze_steps steps; "
                         "huge: +-1e6 rad/s (joint 1 flipping sign every step, the others always +); "
                         "stall: the law's command, after sleeping stall_s once (a controller starved of CPU)")
    freeze_steps: int = 100
    stall_s: float = 0.2


class FailingController(Proportional[FailingControllerConfig]):
    """The proportional law, until it raises (or returns NaN) at step `fail_at_step`."""

    name = "failing_proportional"

    def __init__(self, config=None):
        super().__init__(config)
        self.calls = 0

    def command(self, inputs):
        self.calls += 1
        n = len(inputs.velocity_limits)
        if self.config.failure in ("freeze", "drift") and self.calls >= self.config.fail_at_step:
            if self.calls < self.config.fail_at_step + self.config.freeze_steps:
                u = np.zeros(n)
                u[0] = inputs.velocity_limits[0] if self.config.failure == "drift" else 0.0
                return u
        elif self.config.failure == "stall":
            if self.calls == self.config.fail_at_step:
                time.sleep(self.config.stall_s)
        elif self.config.failure == "huge" and self.calls >= self.config.fail_at_step:
            u = np.full(n, 1e6)
            u[0] *= (-1) ** self.calls
            return u
        elif self.calls >= self.config.fail_at_step:
            FAILURE_TIMES.append(time.monotonic())
            FAILURE_JOINT_TIMES.append(inputs.joints.timestamp)
            if self.config.failure == "raise":
                raise RuntimeError(f"injected failure at step {self.calls}")
            return np.full(n, np.nan)
        return super().command(inputs)


class FailingKalmanConfig(KalmanConfig):
    fail_at_update: int = 10


class FailingKalman(KalmanJacobian[FailingKalmanConfig]):
    """The paper's filter, raising at its `fail_at_update`-th update (a bug in an estimator)."""

    name = "failing_kalman"

    def __init__(self, config=None):
        super().__init__(config)
        self.updates = 0

    def update(self, increment):
        self.updates += 1
        if self.updates >= self.config.fail_at_update:
            raise RuntimeError(f"failing_kalman: bug at update {self.updates}")
        return super().update(increment)


@hookimpl
def uvs_register_stages(register):
    for cls in (*kinematic_world.STAGES, FailingController, FailingKalman):
        register(cls)
