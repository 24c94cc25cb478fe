"""IncrementTracker, what the estimator is fed: one increment between consecutive valid samples
of new images, never across a lost sample, a gap in the chain or a repeated image; the
Commander's latency compensation of a moving target (its other checks: tests/test_loop_ticks.py)."""

import numpy as np

from uvs_core.records import Features, JacobianEstimate, JointState, as_vector
from uvs_core.runtime.servo import Commander, FeatureSample, IncrementTracker


class RecordingEstimator:
    def __init__(self):
        self.increments = []

    def update(self, increment):
        self.increments.append(increment)
        return JacobianEstimate(np.zeros((2, 1)), increment.t1, 0)  # the tracker numbers estimates, not the plugin


def sample(f, q, t, same_image=False, valid=True):
    return FeatureSample(Features(f=np.array(f, float), valid=np.array([valid]), timestamp=t, seq=int(t)),
                         JointState(np.array([q], float), np.zeros(1), t, int(t)), same_image)


def test_a_sample_of_the_same_image_is_not_fed_and_the_next_pairs_with_the_last_new_one():
    estimator = RecordingEstimator()
    tracker = IncrementTracker(estimator)  # type: ignore[arg-type]
    first, frozen, fresh = (sample([10.0, 20.0], 0.0, 1), sample([10.0, 20.001], 0.1, 2, same_image=True),
                            sample([11.0, 20.5], 0.2, 3))
    assert tracker.offer(first) is None
    assert tracker.offer(frozen) is None and tracker.unchanged == 1
    assert tracker.offer(fresh) is not None
    [increment] = estimator.increments
    assert (increment.q0.tolist(), increment.q1.tolist(), increment.t0, increment.t1) == ([0.0], [0.2], 1, 3)


def test_a_still_scene_moves_the_chain_on_so_the_next_increment_spans_one_frame():
    # the arm at rest (joints within STILL_RAD) and the same image: a still scene, not a frozen
    # sensor. A target that then starts to move is seen over one frame, not over the whole pause.
    estimator = RecordingEstimator()
    tracker = IncrementTracker(estimator)  # type: ignore[arg-type]
    tracker.offer(sample([10.0, 20.0], 0.5, 1))
    for t in (2, 3, 4):
        assert tracker.offer(sample([10.0, 20.0], 0.5 + 1e-7 * t, t, same_image=True)) is None
    tracker.offer(sample([10.6, 20.0], 0.5, 5))
    [increment] = estimator.increments
    assert (increment.t0, increment.t1, increment.q0.tolist()) == (4, 5, [0.5 + 4e-7]) and tracker.unchanged == 3


def test_a_repeated_image_while_the_joints_moved_is_a_frozen_sensor_and_the_chain_stays():
    estimator = RecordingEstimator()
    tracker = IncrementTracker(estimator)  # type: ignore[arg-type]
    tracker.offer(sample([10.0, 20.0], 0.0, 1))
    tracker.offer(sample([10.0, 20.0], 1e-6, 2, same_image=True))  # STILL_RAD itself counts as moved
    tracker.offer(sample([10.6, 20.0], 2e-6, 3))
    [increment] = estimator.increments
    assert (increment.t0, increment.t1) == (1, 3)


def test_an_increment_after_a_broken_chain_is_marked_after_gap_and_only_that_one():
    estimator = RecordingEstimator()
    tracker = IncrementTracker(estimator)  # type: ignore[arg-type]
    tracker.break_chain()  # nothing before it to be cut off: no gap
    for k in range(3):
        tracker.offer(sample([10.0, 20.0], 0.1 * k, k))
    tracker.offer(sample([10.0, 20.0], 0.3, 3, valid=False))  # a lost sample breaks the chain
    tracker.offer(sample([10.0, 20.0], 0.4, 4))
    tracker.offer(sample([10.0, 20.0], 0.5, 5))
    tracker.break_chain()  # the arm moved without samples (exploratory moves)
    tracker.offer(sample([10.0, 20.0], 0.6, 6))
    tracker.offer(sample([10.0, 20.0], 0.7, 7))
    tracker.offer(sample([10.0, 20.0], 0.8, 8))
    assert [(i.t0, i.t1, i.after_gap) for i in estimator.increments] == [
        (0, 1, False), (1, 2, False), (4, 5, True), (6, 7, True), (7, 8, False)]


def test_estimates_are_numbered_by_the_increments_fed_and_a_sample_offered_twice_is_fed_once():
    estimator = RecordingEstimator()
    tracker = IncrementTracker(estimator)  # type: ignore[arg-type]
    first, second, third = (sample([10.0, 20.0], 0.1 * k, k) for k in range(3))
    assert tracker.offer(first) is None  # nothing to pair it with yet
    assert tracker.offer(second).seq == 1  # type: ignore[union-attr]
    assert tracker.offer(second) is None  # the same sample again (no new frame this period)
    assert tracker.offer(third).seq == 2  # type: ignore[union-attr]
    assert tracker.count == 2 and len(estimator.increments) == 2
    assert [i.t1 for i in tracker.take_fed()] == [1, 2] and tracker.take_fed() == []


def test_vectors_from_a_stage_are_float64_whatever_numbers_they_came_as():
    for value in ([1, 2], ["1", "2.5"], np.array([1, 2], dtype=np.int32)):
        vector = as_vector(value, 2, "probe dq")
        assert vector.dtype == np.float64 and vector.tolist() == [float(v) for v in value]


class UnstampedEstimator:
    """An estimator that leaves timestamp and seq at their defaults, as an author may."""

    def update(self, increment):
        return JacobianEstimate(np.zeros((2, 1)))


def test_the_tracker_stamps_each_estimate_with_its_increments_capture_time():
    tracker = IncrementTracker(UnstampedEstimator())  # type: ignore[arg-type]
    tracker.offer(sample([10.0, 20.0], 0.0, 1))
    estimate = tracker.offer(sample([11.0, 20.5], 0.1, 2))
    assert estimate is not None and (estimate.timestamp, estimate.seq) == (2, 1)


class InputsController:
    """Commands nothing and keeps what it was given."""

    name = "inputs"

    def __init__(self):
        self.inputs = []

    def command(self, inputs):
        self.inputs.append(inputs)
        return np.zeros(1)

    def error_norm(self, f, f_star):
        return float(np.linalg.norm(f - f_star))


def test_latency_compensation_moves_the_features_on_by_the_estimated_target_motion_too():
    d_hat = np.array([10.0, -20.0])  # px/s: the target's image velocity at fixed joints
    estimate = JacobianEstimate(np.array([[1.0], [2.0]]), 0.0, 1, target_velocity=d_hat)
    captured = sample([1.0, 2.0], 0.0, 1.0)  # 0.2 s before now, the joint 0.1 rad behind
    now_joints = JointState(np.array([0.1]), np.zeros(1), 1.2, 2)
    for compensate, f_expected in ((False, [1.0, 2.0]), (True, [1.1 + 2.0, 2.2 - 4.0])):
        controller = InputsController()
        commander = Commander(controller, f_star=np.zeros(2), velocity_limits=np.ones(1),  # type: ignore[arg-type]
                              position_limits=np.array([[-3.0, 3.0]]), dt=0.02, max_feature_age_s=0.25,
                              compensate_latency=compensate)
        commander.command(captured, estimate, now_joints, now=1.2)
        np.testing.assert_allclose(controller.inputs[0].f, f_expected, rtol=1e-12)


def test_on_a_planned_path_the_law_gets_j_hat_at_an_intermediate_goal_and_j_star_at_the_last():
    from uvs_core.config.model import ImagePathConfig
    square = np.array([100.0, 100.0, 200.0, 100.0, 200.0, 200.0, 100.0, 200.0])
    turned = (300.0 - square.reshape(4, 2)).ravel()  # the same square turned 180 deg about its centre
    J_hat, J_star = np.full((8, 1), 1.0), np.full((8, 1), 2.0)
    estimate = JacobianEstimate(J_hat, 0.0, 1)
    joints = JointState(np.zeros(1), np.zeros(1), 0.0, 0)
    for f, expected in ((turned, J_hat), (square + 0.01, J_star)):
        controller = InputsController()
        commander = Commander(controller, f_star=square, velocity_limits=np.ones(1),  # type: ignore[arg-type]
                              position_limits=np.array([[-3.0, 3.0]]), dt=0.02, max_feature_age_s=0.25,
                              goal_jacobian=J_star, path=ImagePathConfig(max_rotation_deg=30.0))
        captured = FeatureSample(Features(f=f, valid=np.ones(4, bool), timestamp=0.0, seq=1),
                                 JointState(np.zeros(1), np.zeros(1), 0.0, 0))
        commander.command(captured, estimate, joints, now=0.0)
        assert commander.planned is not None and commander.planned.at_last == (expected is J_star)
        assert controller.inputs[0].goal_jacobian is expected



def test_the_commander_hands_the_goal_images_size_to_the_law():
    estimate = JacobianEstimate(np.array([[1.0], [2.0]]), 0.0, 1)
    joints = JointState(np.zeros(1), np.zeros(1), 0.0, 0)
    for size in ((640, 480), None):
        controller = InputsController()
        commander = Commander(controller, f_star=np.zeros(2), velocity_limits=np.ones(1),  # type: ignore[arg-type]
                              position_limits=np.array([[-3.0, 3.0]]), dt=0.02, max_feature_age_s=0.25,
                              image_size=size)
        commander.command(sample([1.0, 2.0], 0.0, 0.0), estimate, joints, now=0.0)
        assert controller.inputs[0].image_size == size
