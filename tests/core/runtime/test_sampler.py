"""FeatureSampler's own set-up: the feature outliers it injects come from the run's "faults"
stream (seeded_rng(seed, "faults")), so a fault suite's committed rows reproduce and no other
consumer of randomness shifts them."""

from __future__ import annotations

from types import SimpleNamespace

from uvs_core.config.model import FaultsConfig
from uvs_core.context import seeded_rng
from uvs_core.runtime.sampler import FeatureSampler
from uvs_core.runtime.timing import SectionTimer


def test_the_feature_outliers_draw_from_the_runs_faults_stream():
    config = SimpleNamespace(faults=FaultsConfig.model_validate({"feature_outliers": {"rate": 0.1}}),
                             schedule=SimpleNamespace(seed=5, outlier_gate_px=None, outlier_gate_motion_ratio=None))
    sampler = FeatureSampler(features=None, config=config, timer=SectionTimer())  # type: ignore[arg-type]
    expected = seeded_rng(5, "faults")
    assert sampler.faults.active
    assert [sampler.faults.rng.random() for _ in range(4)] == [expected.random() for _ in range(4)]
    assert sampler.gate is None and sampler.outliers_gated == 0 and sampler.frames_repeated == 0
