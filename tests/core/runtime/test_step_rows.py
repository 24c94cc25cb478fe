"""A step row on its own, from StepRecorder.record with stand-ins for the recorder, the progress
line and the controller: the estimated target velocity is a column of its own only where the
estimator estimates one. (Every other field against a closed loop: test_recorder.py.)"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from uvs_core.records import JacobianEstimate, JointState
from uvs_core.runtime.step_rows import StepRecorder


def recorded_row(estimate: JacobianEstimate) -> dict:
    rows: list[dict] = []
    steps = StepRecorder(SimpleNamespace(step=rows.append), SimpleNamespace(update=lambda *a: None),  # type: ignore[arg-type]
                         SimpleNamespace(error_norm=lambda f, f_star: float(np.linalg.norm(f_star - f))),
                         SimpleNamespace(f_star=np.ones(8), truth=None), None, None)  # type: ignore[arg-type]
    steps.record(0.02, None, JointState(np.zeros(6), np.zeros(6), 0.02, 1), np.zeros(6), "features lost",
                 estimate, None, [])
    (row,) = rows
    assert steps.last_row is row
    return row


def test_the_target_velocity_column_is_there_only_for_an_estimator_of_target_motion():
    J = np.arange(48.0).reshape(8, 6)
    assert "target_velocity_hat" not in recorded_row(JacobianEstimate(J, 0.0, 1))
    d_hat = np.linspace(-2.0, 2.0, 8)
    row = recorded_row(JacobianEstimate(J, 0.0, 1, target_velocity=d_hat))
    np.testing.assert_array_equal(row["target_velocity_hat"], d_hat)
