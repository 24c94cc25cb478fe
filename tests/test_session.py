"""RunSession: what each stage is handed at the start of a run."""

import realtime_fakes
from uvs_core.context import seeded_rng
from uvs_core.host import PluginHost
from uvs_core.runtime.session import RunSession


def test_each_stage_gets_the_seed_its_own_generator_and_the_truth_only_when_calibrated(tmp_path, monkeypatch):
    # the fake arm as a simulator that knows the ground truth
    monkeypatch.setattr(realtime_fakes.FakeArm, "ground_truth", lambda self: None, raising=False)
    monkeypatch.setattr(realtime_fakes.FakeArm, "true_jacobian", lambda self, q: None, raising=False)
    host = PluginHost(discover="builtin", disabled=set())
    host.register(realtime_fakes, "realtime_fakes")
    pipeline = realtime_fakes.fake_pipeline(host, str(tmp_path / "runs"), mode="lockstep")
    with RunSession(pipeline) as session:
        assert session.truth is session.arm
        session.estimator.calibrated = True  # a calibrated baseline, like the oracle estimator
        session.start_run(11)
        for block, stage in session.stages.items():
            assert stage.context.seed == 11, block
            assert stage.context.rng.random() == seeded_rng(11, block).random(), block  # its own stream
            assert stage.context.truth is (session.arm if block == "estimator" else None), block
