"""The realtime threads' bodies, one tick at a time on a ticker of the test's (no thread, no wall
clock): the arm thread samples the joints into the history and the joints signal; the features
thread publishes each sample stamped with its frame's capture time and counts a frame that gave
none as idle; the estimator thread feeds each new sample once; the controller thread commands
from the latest of everything and hands the step over; a frame newer than every joint sample
waits for the next one; a frame with no joint state to pair is an error."""

from __future__ import annotations

import contextlib
from types import SimpleNamespace

import numpy as np
import pytest

from uvs_core.errors import DeviceError
from uvs_core.records import JointState
from uvs_core.runtime.joint_history import JointHistory
from uvs_core.runtime.realtime import workers
from uvs_core.runtime.realtime.metrics import RealtimeMetrics
from uvs_core.runtime.realtime.shared_state import SharedState
from uvs_core.runtime.realtime.workers import (
    JointPairing,
    arm_worker,
    controller_worker,
    estimator_worker,
    features_worker,
)


class Ticker:
    """Ticks at the given start times; keeps what each body reported."""

    def __init__(self, *starts: float):
        self.starts, self.worked, self.waited = starts, [], []
        self.stats = SimpleNamespace(name="test", os_priority="normal")

    def __iter__(self):
        return iter(self.starts)

    def ticks(self, while_waiting=None):
        for started in self.starts:
            if while_waiting is not None:
                self.waited.append(started)
                while_waiting(started)  # the relay's wait for this release
            yield started

    def done(self, started, worked=True):
        self.worked.append((started, worked))


def joints(t: float, q: float = 0.0, seq: int = 0) -> JointState:
    return JointState(q=np.array([q, 2 * q]), q_dot=np.zeros(2), timestamp=t, seq=seq)


def metrics() -> RealtimeMetrics:
    return RealtimeMetrics({name: 0.02 for name in ("arm", "features", "estimator", "controller")}, 1.0, 0.001)


class Clock:
    def __init__(self, t: float):
        self.t = t

    def now(self) -> float:
        return self.t


def test_the_arm_thread_samples_the_joints_at_every_tick(monkeypatch):
    readings = iter([joints(1.0, 0.1, 1), joints(1.5, 0.2, 2)])
    forwarded = []
    commands = SimpleNamespace(read_state=lambda: next(readings))
    history, state, ticker = JointHistory(), SharedState(), Ticker(10.0, 10.5)
    relay = SimpleNamespace(forward_until=forwarded.append)
    made = []
    monkeypatch.setattr(workers, "CommandRelay", lambda *args: made.append(args) or relay)
    m = metrics()
    arm_worker(commands, history, state, ticker, 0.1, m, None)  # type: ignore[arg-type]
    assert made == [(commands, state, 0.1, m)]
    assert forwarded == [10.0, 10.5]  # the relay forwards commands until each tick
    assert len(history) == 2 and history.state_at(1.5).seq == 2
    latest = state.joints.latest()
    assert latest is not None and latest.value.seq == 2 and latest.timestamp == 1.5
    assert ticker.worked == [(10.0, True), (10.5, True)]


class FakeRun:
    """The parts of a ServoRun the threads call."""

    def __init__(self, frames=(), samples=(), estimates=(), command=None):
        self.frames, self.samples, self.estimates = list(frames), list(samples), list(estimates)
        self.sampled_with, self.offered, self.commanded = [], [], []
        self.sampler = SimpleNamespace(sample=self._sample)
        self.feed = SimpleNamespace(offer=self._offer)
        self.sections: list[str] = []
        self.timer = SimpleNamespace(section=self._section)
        self.next_command = command

    def _section(self, name):
        self.sections.append(name)
        return contextlib.nullcontext()

    def read_frame(self, camera):
        assert camera == "the camera"
        return self.frames.pop(0)

    def _sample(self, frame, joints_at, estimate):
        assert joints_at == "the pairing's joints_at"
        self.sampled_with.append((frame, estimate))
        return self.samples.pop(0)

    def _offer(self, sample):
        self.offered.append(sample)
        return self.estimates.pop(0)

    def command(self, sample, estimate, joints, now):
        self.commanded.append((sample, estimate, joints, now))
        return self.next_command


PAIRING = SimpleNamespace(joints_at="the pairing's joints_at")


def test_the_features_thread_publishes_each_sample_at_its_frames_capture_time():
    frames = [SimpleNamespace(timestamp=4.9), SimpleNamespace(timestamp=4.95)]
    sample = SimpleNamespace(name="sample")
    run, state, ticker, m = FakeRun(frames, [sample, None]), SharedState(), Ticker(1.0, 2.0), metrics()
    state.estimate.publish("J_hat", 4.0)
    features_worker(run, "the camera", PAIRING, state, ticker, Clock(5.0), m)  # type: ignore[arg-type]
    assert run.sampled_with == [(frames[0], "J_hat"), (frames[1], "J_hat")]  # with the outlier gate's estimate
    published = state.features.latest()
    assert published is not None and published.value is sample and published.timestamp == 4.9
    assert published.seq == 1  # the frame that gave no sample published nothing
    assert list(m.feature_pipeline) == [pytest.approx(0.1)]  # capture to published, on the data clock
    assert ticker.worked == [(1.0, True), (2.0, False)]


def test_a_frame_that_gave_no_sample_does_not_end_the_features_thread():
    frames = [SimpleNamespace(timestamp=1.0), SimpleNamespace(timestamp=2.0)]
    run, state, ticker = FakeRun(frames, [None, "sample"]), SharedState(), Ticker(1.0, 2.0)
    features_worker(run, "the camera", PAIRING, state, ticker, Clock(2.0), metrics())  # type: ignore[arg-type]
    assert ticker.worked == [(1.0, False), (2.0, True)]
    published = state.features.latest()
    assert published is not None and published.value == "sample"


def test_the_features_thread_samples_without_an_estimate_before_the_first():
    run, state = FakeRun([SimpleNamespace(timestamp=1.0)], [None]), SharedState()
    features_worker(run, "the camera", PAIRING, state, Ticker(1.0), Clock(1.0), metrics())  # type: ignore[arg-type]
    assert run.sampled_with[0][1] is None


def test_the_estimator_thread_feeds_each_new_sample_once_and_publishes_estimates():
    state = SharedState()
    state.features.publish("before the re-probe", 0.5)  # seen at the start: no increment across it
    estimate = SimpleNamespace(timestamp=2.0)
    run = FakeRun(estimates=[estimate, None])
    ticks = iter([lambda: None, lambda: state.features.publish("s1", 1.0), lambda: None,
                  lambda: state.features.publish("s2", 1.1)])

    class PublishingTicker(Ticker):
        def __iter__(self):
            for started in self.starts:
                next(ticks)()
                yield started

    ticker = PublishingTicker(1, 2, 3, 4)
    estimator_worker(run, state, ticker)  # type: ignore[arg-type]
    assert run.offered == ["s1", "s2"]
    assert ticker.worked == [(1, False), (2, True), (3, False), (4, True)]
    published = state.estimate.latest()
    assert published is not None and published.value is estimate and published.timestamp == 2.0
    assert published.seq == 1  # the offer that gave no estimate published nothing


def test_the_controller_thread_commands_from_the_latest_of_everything():
    state, m = SharedState(), metrics()
    features = SimpleNamespace(features=SimpleNamespace(timestamp=9.9))
    state.features.publish(features, 9.9)
    state.estimate.publish("J_hat", 9.0)
    state.joints.publish(joints(9.95, 0.3, 7), 9.95)
    command = SimpleNamespace(u=np.array([0.1, 0.2]), reason=None, position_limited=(1,))
    run, steps = FakeRun(command=command), []
    controller_worker(run, state, Ticker(50.0), Clock(10.0), SimpleNamespace(put=steps.append), m,  # type: ignore[arg-type]
                      None)
    sample, estimate, joint_state, now = run.commanded[0]
    assert sample is features and estimate == "J_hat" and joint_state.seq == 7 and now == 10.0
    published = state.command.latest()
    assert published is not None and published.value is command and published.timestamp == 10.0
    step, = steps
    assert (step.now, step.sample, step.joints.seq, step.reason, step.estimate, step.command_seq,
            step.position_limited) == (10.0, features, 7, None, "J_hat", published.seq, (1,))
    np.testing.assert_array_equal(step.u, [0.1, 0.2])
    assert list(m.feature_use) == [pytest.approx(0.1)]  # the features' age when used
    assert run.sections == ["controller"]  # the law's time is the controller's in the timing report


@pytest.mark.parametrize("body", ["arm", "controller"])
def test_a_thread_given_a_priority_raises_its_own_with_its_ticker_stats(monkeypatch, body):
    raised = []
    monkeypatch.setattr(workers, "raise_thread_priority", lambda stats, priority: raised.append((stats, priority)))
    ticker, state = Ticker(), SharedState()
    if body == "arm":
        arm_worker(None, JointHistory(), state, ticker, 0.1, metrics(), 42)  # type: ignore[arg-type]
    else:
        controller_worker(FakeRun(), state, ticker, Clock(0.0), None, metrics(), 42)  # type: ignore[arg-type]
    assert raised == [(ticker.stats, 42)]


def test_each_controller_tick_reports_its_own_start():
    state = SharedState()
    state.estimate.publish("J_hat", 9.0)
    state.joints.publish(joints(9.95), 9.95)
    run, ticker = FakeRun(command=SimpleNamespace(u=np.zeros(2), reason=None, position_limited=())), Ticker(3.0, 4.0)
    controller_worker(run, state, ticker, Clock(10.0), SimpleNamespace(put=lambda step: None), metrics(),  # type: ignore[arg-type]
                      None)
    assert ticker.worked == [(3.0, True), (4.0, True)]



def test_the_controller_thread_without_features_commands_with_none_and_measures_no_age():
    state, m = SharedState(), metrics()
    state.estimate.publish("J_hat", 9.0)
    state.joints.publish(joints(9.95), 9.95)
    run, steps = FakeRun(command=SimpleNamespace(u=np.zeros(2), reason="no features", position_limited=())), []
    controller_worker(run, state, Ticker(1.0), Clock(10.0), SimpleNamespace(put=steps.append), m,  # type: ignore[arg-type]
                      None)
    assert run.commanded[0][0] is None and steps[0].sample is None and steps[0].reason == "no features"
    assert list(m.feature_use) == []


def test_a_frame_between_joint_samples_is_paired_with_their_interpolation():
    history, state, counts = JointHistory(), SharedState(), {}
    history.add(joints(1.0, 0.0))
    history.add(joints(2.0, 1.0))
    paired = JointPairing(history, state.joints, 0.05, counts).joints_at(1.25)
    np.testing.assert_allclose(paired.q, [0.25, 0.5])
    assert counts == {"interpolated": 1}


def test_a_frame_newer_than_every_joint_sample_waits_for_the_next():
    history, state, counts = JointHistory(), SharedState(), {}
    history.add(joints(1.0, 0.0))
    waited = []

    def next_sample(seq, timeout_s):
        waited.append((seq, timeout_s))
        history.add(joints(2.0, 1.0))  # the arm thread's next sample arrives meanwhile
        return None

    state.joints.wait_newer = next_sample  # type: ignore[method-assign]
    paired = JointPairing(history, state.joints, 0.05, counts).joints_at(1.5)
    np.testing.assert_allclose(paired.q, [0.5, 1.0])
    assert waited == [(state.joints.latest_seq(), 0.05)] and counts == {"interpolated": 1}
    assert JointPairing(history, state.joints, 0.05, counts).joints_at(1.0).timestamp == 1.0
    assert counts == {"interpolated": 1, "exact": 1}
    JointPairing(history, state.joints, 0.05, counts).joints_at(1.75)
    assert counts == {"interpolated": 2, "exact": 1}


def test_a_frame_with_no_joint_state_to_pair_is_an_error():
    with pytest.raises(DeviceError, match="^realtime: no joint state to pair with a frame$"):
        JointPairing(JointHistory(), SharedState().joints, 0.0, {}).joints_at(1.0)
