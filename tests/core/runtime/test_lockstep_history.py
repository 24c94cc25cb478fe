"""The lockstep schedule keeps the joint states long enough to pair every frame with the joints at
its capture: a frame delivered as late as the fault camera's longest latency (5 s) still finds
them, whatever the feature and control periods. (The pairing itself: test_joint_history.py.)"""

from __future__ import annotations

import numpy as np
import pytest

from uvs_core.records import JointState
from uvs_core.runtime.lockstep import joint_history
from uvs_core.testing.kinematic_world import fake_pipeline

LATENCY = "faults: {camera: {latency: {rate: 1.0, delay_s: %s, duration_s: 1000}}}\n"


def states_at_lockstep_ticks(history, feature_period_s: float, control_period_s: float, until_s: float):
    """One state at each feature and each control tick, as run_lockstep adds them."""
    ticks = sorted({round(k * p, 9) for p in (feature_period_s, control_period_s)
                    for k in range(int(until_s / p) + 1)})
    for t in ticks:
        history.add(JointState(np.full(6, t), np.zeros(6), t, 0))


@pytest.mark.parametrize("delay_s", [None, 1.0, 5.0])
def test_a_frame_as_late_as_the_latency_finds_the_joints_at_its_capture(fake_host, tmp_path, delay_s):
    extra = LATENCY % delay_s if delay_s is not None else ""
    config = fake_pipeline(fake_host, str(tmp_path), mode="lockstep", extra=extra).config
    config = config.model_copy(update={"schedule": config.schedule.model_copy(update={"feature_period_s": 0.033})})
    history = joint_history(config)
    states_at_lockstep_ticks(history, 0.033, 0.02, until_s=20.0)
    age = (delay_s or 0.0) + 1.0  # delivered `age` after its capture: the latency and a second more
    captured = 20.0 - age
    paired = history.at(captured)
    assert paired is not None and paired.how in ("interpolated", "exact")  # not "before_oldest"
    np.testing.assert_allclose(paired.state.q, captured)
