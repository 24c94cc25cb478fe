"""Every built-in estimator, initialised again after a run of updates (a re-probe), is the
estimator a fresh one would be: the same J, covariance, updates count and info after the same
probes and increments. Through the public interface only (start_run, probe_moves, initialize,
update): nothing of the first estimate may leak into the second."""

from __future__ import annotations

import numpy as np
import pytest

from uvs_core.context import RunContext, seeded_rng
from uvs_core.host import PluginHost
from uvs_core.records import GroundTruth, Increment

M, N = 8, 6
RNG = np.random.default_rng(7)
J0, B = RNG.normal(0, 300, (M, N)), RNG.normal(0, 1, (M, N))


def features(q: np.ndarray) -> np.ndarray:
    """A smooth, nonlinear image of the joints: the Jacobian changes along a path."""
    return J0 @ q + 40 * np.sin(B @ q)


def jacobian(q: np.ndarray) -> np.ndarray:
    return J0 + 40 * np.cos(B @ q)[:, None] * B


class Truth:
    """The ground truth the oracle reads (a calibrated baseline)."""

    q = np.zeros(N)

    def ground_truth(self) -> GroundTruth:
        return GroundTruth(np.eye(4), features(self.q), jacobian(self.q))

    def true_jacobian(self, q) -> np.ndarray:
        return jacobian(np.asarray(q, float))


def probes(estimator, q0: np.ndarray, t0: float) -> list[Increment]:
    """Each probe move from q0 and back, measured from rest to rest."""
    out, t = [], t0
    for dq in estimator.probe_moves(N):
        out.append(Increment.between(q0, features(q0), t, q0 + dq, features(q0 + dq), t + 0.1))
        t += 0.2
    return out


def path(q0: np.ndarray, steps: int, seed: int, t0: float) -> list[Increment]:
    rng, q, t, out = np.random.default_rng(seed), q0.copy(), t0, []
    for k in range(steps):
        dq = rng.normal(0, 0.01, N) * (0.0 if k == 3 else 1.0)  # one increment too small to use
        out.append(Increment.between(q, features(q), t, q + dq, features(q + dq), t + 0.02, after_gap=k == 5))
        q, t = q + dq, t + 0.02
    return out


def built(name: str, host: PluginHost):
    cls = host.registry.get("estimator", name)
    estimator = cls(cls.Config())
    estimator.start_run(RunContext(3, seeded_rng(3, "estimator"), Truth() if estimator.calibrated else None))
    return estimator


def same(a, b) -> None:
    np.testing.assert_array_equal(a.J, b.J)
    assert a.updates == b.updates
    if a.covariance is None:
        assert b.covariance is None
    else:
        np.testing.assert_array_equal(a.covariance, b.covariance)
    np.testing.assert_equal(a.info, b.info)


ESTIMATORS = sorted(PluginHost(discover="builtin", disabled=set()).registry.names("estimator"))


def test_every_built_in_estimator_is_covered():
    assert {"kalman", "adaptive_kalman", "robust_kalman", "rls", "broyden", "windowed_ls", "oracle"} <= set(ESTIMATORS)


@pytest.mark.parametrize("name", ESTIMATORS)
def test_initialised_again_after_updates_it_equals_a_fresh_one(name, uvs_host):
    used = built(name, uvs_host)
    first_start = np.zeros(N)
    used.initialize(M, N, probes(used, first_start, 0.0))
    for increment in path(first_start, 40, seed=1, t0=2.0):
        used.update(increment)
    # the re-probe: somewhere else on the path, later on the clock
    q = np.full(N, 0.3)
    again_probes, again_path = probes(used, q, 10.0), path(q, 25, seed=2, t0=12.0)
    fresh = built(name, uvs_host)
    fresh_probes = probes(fresh, q, 10.0)
    assert len(again_probes) == len(fresh_probes)
    same(used.initialize(M, N, again_probes), fresh.initialize(M, N, fresh_probes))
    for increment in again_path:
        same(used.update(increment), fresh.update(increment))
