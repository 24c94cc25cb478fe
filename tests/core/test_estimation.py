"""The estimator kit (uvs_core.estimation) seen by an author: one `correct` hook is an estimator
that passes conformance; the kit refuses a `correct` that returns no bool and a Config it cannot
read, and the conformance checks catch a `reset` that forgets nothing."""

import numpy as np
import pytest
from pydantic import Field

from uvs_core.estimation import Estimator, EstimatorConfig
from uvs_core.records import Increment, JacobianEstimate
from uvs_core.stages import StageConfig
from uvs_core.testing import check_stage_class

M, N = 4, 2


class GainConfig(EstimatorConfig):
    alpha: float = Field(0.5, gt=0, le=1, description="update gain")


class PlainBroyden(Estimator[GainConfig]):
    """Broyden's update, nothing else: what the README's example is."""

    name = "plain_broyden"

    def correct(self, increment):
        dq = increment.dq
        self.J = self.J + self.config.alpha * np.outer(increment.df - self.J @ dq, dq) / (dq @ dq)
        return True


def step(dq, df, t1=0.04):
    return Increment.from_deltas(dq, df, t1, 0.04)


def test_one_hook_is_an_estimator_that_conforms():
    check_stage_class(PlainBroyden)
    estimator = PlainBroyden.from_options(alpha=1.0)
    assert PlainBroyden.Config is GainConfig and estimator.probe_moves(N)[1].tolist() == [0.0, 0.01]
    J_true = np.arange(M * N, dtype=float).reshape(M, N) + 1
    probes = [Increment.from_deltas(dq, J_true @ dq, 0.5 * (k + 1), 0.5) for k, dq in enumerate(np.eye(N) * 0.01)]
    start = estimator.initialize(M, N, probes)
    np.testing.assert_allclose(start.J, J_true)  # least squares over the probes, from the kit
    assert start.timestamp == 1.0  # the latest probe's end
    estimate = estimator.update(step([0.01, 0.0], [1.0, 0, 0, 0], t1=2.0))
    assert estimate.updates == 1 and estimate.seq == 1 and estimate.timestamp == 2.0
    assert estimate.info == {"skipped": 0} and estimate.covariance is None
    assert estimate.J[0, 0] == pytest.approx(100.0)  # alpha 1: J dq reproduces df along dq


def test_a_tiny_move_is_counted_skipped_and_correct_is_not_called():
    estimator = PlainBroyden.from_options(init="identity", min_dq_rad=1e-3)
    estimator.initialize(M, N, [])
    estimate = estimator.update(step([5e-4, 0.0], [9.0, 9.0, 9.0, 9.0]))
    np.testing.assert_array_equal(estimate.J, np.eye(M, N))
    assert estimate.info["skipped"] == 1 and estimate.updates == 0 and estimate.seq == 1


class KeepsNothing(PlainBroyden):
    """Returns False: the estimate was kept, and the update is not counted."""

    name = "keeps_nothing"

    def correct(self, increment):
        return False


def test_false_means_kept_and_is_not_counted():
    estimator = KeepsNothing.from_options(init="identity")
    estimator.initialize(M, N, [])
    estimate = estimator.update(step([0.01, 0.0], [1.0, 0, 0, 0]))
    assert estimate.updates == 0 and estimate.info["skipped"] == 0


class ReturnsNone(PlainBroyden):
    """Forgets to say whether it changed the estimate."""

    name = "returns_none"

    def correct(self, increment):
        super().correct(increment)


def test_a_correct_without_a_bool_is_refused_and_undone():
    estimator = ReturnsNone.from_options(init="identity")
    estimator.initialize(M, N, [])
    with pytest.raises(TypeError, match=r"returns_none: correct\(\) must return True .* or False .*got None"):
        estimator.update(step([0.01, 0.0], [1.0, 0, 0, 0]))
    np.testing.assert_array_equal(estimator.J, np.eye(M, N))
    with pytest.raises(AssertionError, match="correct must return True .* or False .*got None"):
        check_stage_class(ReturnsNone)


class RememberingConfig(EstimatorConfig):
    pass


class Remembering(Estimator[RememberingConfig]):
    """Counts its corrections in an attribute reset() does not reset."""

    name = "remembering"

    def __init__(self, config=None):
        super().__init__(config)
        self.seen = 0

    def correct(self, increment):
        self.seen += 1
        self.J = self.J * (1 + 1e-3 * self.seen)
        return True

    def diagnostics(self):
        return {"seen": self.seen}


def test_conformance_catches_a_reset_that_forgets_nothing():
    with pytest.raises(AssertionError, match=r"initialize after updates must start the estimate anew.*reset\(\)"):
        check_stage_class(Remembering)

    class Forgetting(Remembering):
        """The same, reset."""

        name = "forgetting"

        def reset(self, J0, probes):
            self.seen = 0

    check_stage_class(Forgetting)


def test_a_config_the_kit_cannot_read_is_refused_at_the_class():
    class BareConfig(StageConfig):
        pass

    with pytest.raises(TypeError, match="BareConfig is not an EstimatorConfig.*probe_moves, initial_jacobian, skips"):
        class NoPolicies(Estimator[BareConfig]):  # noqa: F841 - the definition is the test
            """Would need init, explore_step_rad and min_dq_rad."""

            name = "no_policies"

            def correct(self, increment):
                return True


def test_an_estimate_needs_no_seq_or_timestamp():
    estimate = JacobianEstimate(np.eye(2))
    assert (estimate.seq, estimate.timestamp, estimate.updates, estimate.covariance) == (0, 0.0, 0, None)


def test_an_initial_jacobian_of_the_wrong_shape_is_refused_and_changes_nothing():
    class Transposed(PlainBroyden):
        """J0 the wrong way round."""

        name = "transposed"

        def initial_jacobian(self, m, n, probes):
            return np.zeros((n, m))

    estimator = Transposed.from_options()
    with pytest.raises(ValueError, match=r"transposed: the initial Jacobian has shape \(2, 4\), expected \(4, 2\)"):
        estimator.initialize(M, N, [])
    assert estimator.J.shape == (0, 0) and (estimator.m, estimator.n) == (0, 0)
