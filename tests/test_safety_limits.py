"""CommandGuard: whatever a controller asks for (NaN, inf, huge, random), the commands sent keep
every joint within its velocity limit, its acceleration limit and its position range (with the
margin), on an arm that follows its commands exactly (q += u dt)."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uvs_core.runtime.recorder import read_steps
from uvs_core.runtime.runner import run_pipeline
from uvs_core.runtime.safety import CommandGuard
from uvs_core.testing import kinematic_world

N = 6
DT = 0.02
VMAX = np.array([3.15, 3.15, 3.15, 2.0, 2.0, 1.0])
LIMITS = np.array([[-2 * np.pi, 2 * np.pi], [-np.pi, 0.2], [-0.5, 0.5], [-np.inf, np.inf], [-1.0, 1.0],
                   [0.0, 0.1]])
MARGIN = 0.02
EPS = 1e-9

values = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.floats(-1e300, 1e300), st.floats(-10, 10), st.just(0.0))
commands = st.lists(st.lists(values, min_size=N, max_size=N), min_size=1, max_size=60)


def start_inside(fractions):
    lower, upper = LIMITS[:, 0] + MARGIN, LIMITS[:, 1] - MARGIN
    fractions = np.asarray(fractions)
    q = np.array([lo + f * (hi - lo) if np.isfinite(lo + hi) else 10 * f
                  for lo, hi, f in zip(lower, upper, fractions, strict=True)])
    return np.where(lower > upper, LIMITS.clip(-1e9, 1e9).mean(axis=1), q)


@settings(max_examples=150, deadline=None)
@given(commands, st.lists(st.floats(0, 1), min_size=N, max_size=N), st.sampled_from([None, 5.0, 40.0]))
def test_commands_never_exceed_velocity_acceleration_or_position_limits(requests, fractions, a_max):
    guard = CommandGuard(VMAX, LIMITS, DT, MARGIN, a_max)
    q = start_inside(fractions)
    previous = np.zeros(N)
    for request in requests:
        u = guard.limit(np.array(request), q)
        assert u.shape == (N,) and np.all(np.isfinite(u))
        assert np.all(np.abs(u) <= VMAX + EPS)
        if a_max is not None:
            assert np.all(np.abs(u - previous) <= a_max * DT + EPS)
        q = q + u * DT
        assert np.all(q >= LIMITS[:, 0] - EPS) and np.all(q <= LIMITS[:, 1] + EPS), q
        previous = u


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-10, 10), min_size=N, max_size=N), st.sampled_from([None, 40.0]))
def test_once_the_arm_has_come_to_a_stop_in_the_range_it_still_stays_inside_it(request, a_max):
    """Pushed toward the limits for a long time, every joint ends inside the shrunk range."""
    guard = CommandGuard(VMAX, LIMITS, DT, MARGIN, a_max)
    q = start_inside([0.5] * N)
    for _ in range(400):  # 8 s: long enough to reach any limit at these speeds
        q = q + guard.limit(np.array(request), q) * DT
    narrow = LIMITS[:, 0] + MARGIN > LIMITS[:, 1] - MARGIN  # kept at the middle instead
    assert np.all((q >= LIMITS[:, 0] + MARGIN - 1e-6) | narrow) and np.all((q <= LIMITS[:, 1] - MARGIN + 1e-6) | narrow)


def test_a_joint_at_its_limit_is_not_driven_further_but_the_others_still_move():
    guard = CommandGuard(VMAX, LIMITS, DT, MARGIN, None)
    q = np.zeros(N)
    q[2] = LIMITS[2, 1] - MARGIN  # joint 3 at its (shrunk) upper limit
    u = guard.limit(np.array([0.1, 0, 1.0, 0, 0, 0]), q)
    assert u[2] == 0.0 and u[0] == pytest.approx(0.1)
    away = guard.limit(np.array([0.1, 0, -1.0, 0, 0, 0]), q)
    assert away[2] == pytest.approx(-1.0)  # moving away from the limit is never held back
    q[2] = LIMITS[2, 0] + MARGIN  # and at its lower limit
    u = guard.limit(np.array([0.1, 0, -1.0, 0, 0, 0]), q)
    assert u[2] == 0.0 and u[0] == pytest.approx(0.1)


def test_a_joint_whose_range_is_narrower_than_two_margins_is_held_at_its_middle():
    # joint 1's range [1.0, 1.03] leaves nothing once shrunk by 0.02 on each side: its middle, 1.015
    guard = CommandGuard(np.ones(3), np.array([[-1.0, 1.0], [1.0, 1.03], [-np.inf, np.inf]]), DT, MARGIN)
    for q1, allowed in ((1.015, (0.0, 0.0)), (1.005, (0.0, 0.5)), (1.025, (-0.5, 0.0))):
        for request in (-1.0, 1.0):
            sent = guard.limit(np.array([0.0, request, 0.0]), np.array([0.0, q1, 0.0]))
            assert sent[1] == pytest.approx(float(np.clip(request, *allowed))), (q1, request)
    np.testing.assert_allclose(guard.lower, [-0.98, 1.015, -np.inf])
    np.testing.assert_allclose(guard.upper, [0.98, 1.015, np.inf])


def test_the_guard_keeps_its_limits_as_floats_given_integers():
    guard = CommandGuard([1, 2], [[-1, 1], [0, 3]], DT)
    limits = guard.limits()
    assert limits["velocity_rad_s"].dtype == np.float64 and limits["position_rad"].dtype == np.float64
    assert guard.previous.dtype == np.float64


def test_the_guard_computes_without_floating_point_warnings():
    """Zero components, a joint at its limit (0 / 0), joints without limits (inf) and a tiny
    component (a huge fraction) are all expected: none may warn (warnings as errors here)."""
    guard = CommandGuard(VMAX, LIMITS, DT, MARGIN, 40.0)
    q = np.zeros(N)
    q[2] = LIMITS[2, 1] - MARGIN
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for u in ([0.0] * N, [1e-310, 0, 1.0, -1.0, 0, 0], [0, 0, 0, 1.0, 0, 0], [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]):
            assert np.all(np.isfinite(guard.limit(np.array(u), q)))


def test_a_command_is_slowed_as_a_whole_near_a_limit_keeping_its_direction():
    guard = CommandGuard(VMAX, LIMITS, DT, MARGIN, None)
    q = np.zeros(N)
    q[2] = LIMITS[2, 1] - MARGIN - 0.01  # 0.01 rad of room: at most 0.5 rad/s for one period
    u = guard.limit(np.array([0.5, 0, 1.0, 0, 0, 0]), q)
    assert u[2] == pytest.approx(0.5) and u[0] == pytest.approx(0.25)
    assert guard.counts.position == 1


def test_acceleration_is_ramped_and_a_stop_resets_the_ramp():
    guard = CommandGuard(VMAX, LIMITS, DT, MARGIN, 10.0)  # 0.2 rad/s per period
    q = np.zeros(N)
    first = guard.limit(np.array([1.0, 0, 0, 0, 0, 0]), q)
    second = guard.limit(np.array([1.0, 0, 0, 0, 0, 0]), q)
    assert first[0] == pytest.approx(0.2) and second[0] == pytest.approx(0.4)
    guard.stopped()
    assert guard.limit(np.array([1.0, 0, 0, 0, 0, 0]), q)[0] == pytest.approx(0.2)


def test_a_joint_at_a_limit_moves_away_from_it_at_any_speed():
    guard = CommandGuard(VMAX, LIMITS, DT, MARGIN)
    at_lower, at_upper = LIMITS[:, 0] + MARGIN, LIMITS[:, 1] - MARGIN
    at_lower[3] = at_upper[3] = 0.0  # joint 3 has no limits
    for speed in (0.5, 1.5):
        away = np.array([speed, speed, speed, 0, speed, speed]) * np.minimum(1.0, VMAX / speed)
        np.testing.assert_allclose(guard.limit(away, at_lower), away)
        np.testing.assert_allclose(guard.limit(-away, at_upper), -away)


def test_the_acceleration_ramp_keeps_the_direction_of_the_command():
    guard = CommandGuard(VMAX, LIMITS, DT, MARGIN, 10.0)  # 0.2 rad/s per period
    first = guard.limit(np.array([1.0, 0.5, -0.25, 0, 0, 0]), start_inside(np.full(N, 0.5)))
    np.testing.assert_allclose(first, [0.2, 0.1, -0.05, 0, 0, 0])  # scaled as a whole, not clipped per joint


def test_non_finite_and_mis_shaped_requests_ramp_down_to_zero():
    guard = CommandGuard(VMAX, LIMITS, DT, MARGIN, 10.0)
    q = np.zeros(N)
    for _ in range(5):
        guard.limit(np.full(N, 1.0), q)
    nan = guard.limit(np.array([np.nan] + [1.0] * (N - 1)), q)
    assert np.all(nan < 1.0) and np.all(nan >= 0) and guard.counts.not_finite == 1
    assert np.all(guard.limit(np.ones(N + 1), q) <= nan)
    assert guard.counts.not_finite == 2


def test_a_request_that_is_not_numbers_is_a_request_to_stop():
    guard = CommandGuard(VMAX, LIMITS, DT, MARGIN, None)
    np.testing.assert_array_equal(guard.limit([None] * N, np.zeros(N)), np.zeros(N))
    np.testing.assert_array_equal(guard.limit(["1"] * N, np.zeros(N)), np.ones(N))  # numbers as text are numbers
    assert guard.counts.not_finite == 1


def test_the_guard_counts_every_command_it_changed_by_reason():
    one_joint = CommandGuard(np.array([1.0]), np.array([[-np.inf, np.inf]]), DT, 0.0, 10.0)  # 0.2 rad/s a period
    sent = [one_joint.limit([0.5], [0.0])[0] for _ in range(3)]
    assert sent == pytest.approx([0.2, 0.4, 0.5])  # ramped twice, then reached
    assert one_joint.counts.as_dict() == {"not_finite": 0, "velocity": 0, "acceleration": 2, "position": 0,
                                        "hard_brake": 0}
    for _ in range(2):
        one_joint.limit([5.0], [0.0])  # over the 1 rad/s limit, and ramped
    assert one_joint.counts.as_dict() == {"not_finite": 0, "velocity": 2, "acceleration": 4, "position": 0,
                                        "hard_brake": 0}
    # a trim counts however small it is, down to the floating-point dust of TOLERANCE (1e-12 rad/s)
    for trim in (1e-6, 1e-9):
        previous = one_joint.limit([0.5], [0.0])[0]
        counted = one_joint.counts.acceleration
        assert one_joint.limit([previous + 0.2 + trim], [0.0])[0] == pytest.approx(previous + 0.2, abs=1e-15)
        assert one_joint.counts.acceleration == counted + 1, trim
    near_a_limit = CommandGuard(np.array([1.0]), np.array([[-1.0, 1.0]]), DT)  # no a_max: room / dt
    for _ in range(2):
        assert near_a_limit.limit([0.8], [0.99])[0] == pytest.approx(0.5)  # 0.01 rad left in 0.02 s
    assert near_a_limit.counts.as_dict() == {"not_finite": 0, "velocity": 0, "acceleration": 0, "position": 2,
                                           "hard_brake": 0}
    # a command ramped down from a faster one, clipped by a position bound that moved in (the arm
    # went on): counted even when the clip is 1e-9 rad/s, though the request itself was not slowed
    braking = CommandGuard(np.array([1.0]), np.array([[-1.0, 1.0]]), DT, 0.0, 10.0)
    for request in (0.2, 0.4, 0.6, 0.8, 0.9):
        braking.limit([request], [0.0])
    v = 0.7 - 1e-9  # the speed that can still stop in the room left: v dt + v^2 / (2 a_max) = room
    room = v * DT + v * v / 20.0
    before = braking.counts.position
    assert braking.limit([0.3], [1.0 - room])[0] == pytest.approx(v, abs=1e-13)  # 0.9 - 0.2, then 1e-9 less
    assert braking.counts.position == before + 1
    assert braking.counts.hard_brake == 1  # by 1e-9 rad/s more than a_max dt
    # the arm went on far beyond its commands (a starved realtime thread): 1e-4 rad from the limit
    # the position bound wins over a_max, and the harder brake is counted apart
    assert braking.limit([0.3], [1.0 - 1e-4])[0] == pytest.approx(10 * (np.sqrt(DT * DT + 2e-5) - DT))
    assert braking.counts.hard_brake == 2


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_where_the_arm_went_further_than_commanded_the_position_bound_wins_at_either_limit(side):
    guard = CommandGuard(np.array([1.0]), np.array([[-1.0, 1.0]]), DT, 0.0, 10.0)
    for request in (0.2, 0.4, 0.6):
        guard.limit([side * request], [0.0])
    sent = guard.limit([side * 0.6], [side * (1.0 - 1e-4)])[0]  # 1e-4 rad from the limit it moves toward
    assert sent == pytest.approx(side * 10 * (np.sqrt(DT * DT + 2e-5) - DT))  # not 0.4, the ramp's floor
    assert guard.counts.hard_brake == 1


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_in_the_loop_a_controller_asking_for_1e6_rad_s_moves_the_arm_only_within_every_limit(fake_host, tmp_path,
                                                                                             mode):
    """What the arm received (the fake arm's log, not what the code meant to send) is the guarded
    command sequence: within the velocity limit, ramped at a_max per control period, and every
    joint stopped inside its range as it reached it. (In realtime the arm thread sends the
    newest command, so the arm may skip one of the sequence; and where the arm went further than
    commanded, the position bound wins: a joint may brake harder than a_max, never speed up.)"""
    pipeline = kinematic_world.fake_pipeline(
        fake_host, str(tmp_path / "runs"), name=mode, mode=mode, max_steps=200, schedule="reprobe_on_stall: false",
        controller="type: failing_proportional, gain: 1.0, fail_at_step: 5, failure: huge")
    result = run_pipeline(pipeline)
    log = kinematic_world.WORLDS[-1].commands  # (wall time, sim time, u) of each command the arm got
    received = np.array([u for _, _, u in log])
    rows = read_steps(result.run_dir)
    commanded = np.array([row["u"] for row in rows])
    a_max, dt, margin = 40.0, 0.02, 0.02  # the pipeline's defaults (safety, schedule)
    assert np.abs(received).max() <= 2.0 + 1e-9
    servo = [u for _, t, u in log if t >= rows[0]["t"] - 1e-9]  # after the probes
    known = [np.any(np.all(np.abs(commanded - u) < 1e-12, axis=1)) or not np.any(u) for u in servo]
    # the arm received nothing but the guarded commands (and stops)
    assert all(known), [(i, servo[i]) for i, k in enumerate(known) if not k][:3]
    ramping = np.abs(commanded[1:]).max(axis=1) > 0  # steps to exactly zero are stops, sent at once
    before, after = commanded[:-1][ramping], commanded[1:][ramping]
    over = np.abs(after - before) > a_max * dt + 1e-9
    if mode == "lockstep":  # the arm follows its commands exactly: a_max always holds
        assert not over.any()
    else:  # a starved thread lets the arm go further: only braking (never speeding up) beyond a_max
        braking = (np.abs(after) < np.abs(before)) & (after * before >= 0)
        assert np.all(braking[over]), (before[over.any(axis=1)], after[over.any(axis=1)])
        assert result.summary["commands_limited"]["hard_brake"] >= int(over.any(axis=1).sum())
    q = np.array([row["q"] for row in rows])
    assert q.max() <= np.pi - margin + 1e-6 and q.min() >= -np.pi + margin - 1e-6
    assert np.sum(q[-1, 1:] > np.pi - margin - 1e-3) >= 1  # joints driven to their limit are held there
    assert result.summary["commands_limited"]["position"] > 0 and result.summary["commands_limited"]["velocity"] > 0
    # the summary names the limits enforced (benchmarks check the record against them)
    limits = result.summary["safety_limits"]
    np.testing.assert_array_equal(limits["velocity_rad_s"], np.full(6, 2.0))
    np.testing.assert_array_equal(limits["position_rad"], np.tile([-np.pi, np.pi], (6, 1)))
    assert (limits["position_margin_rad"], limits["max_acceleration_rad_s2"], limits["control_period_s"]) == (
        margin, a_max, dt)


def test_a_command_outside_the_control_tick_is_guarded_at_the_arms_present_position(fake_host, tmp_path):
    """ArmCommands.send_at_present (probes, teaching, the goal Jacobian's moves): a joint at its
    limit, as the arm reports it now, is not driven further; the others still move."""
    from uvs_core.runtime.session import RunSession

    pipeline = kinematic_world.fake_pipeline(fake_host, str(tmp_path / "runs"), mode="lockstep")
    margin = 0.02  # the pipeline's default safety.position_margin_rad
    with RunSession(pipeline) as session:
        session.arm.place(np.array([np.pi - margin, 0, 0, 0, 0, 0]))  # joint 0 at its upper limit
        sent = session.commands.send_at_present(np.array([1.0, 0.1, 0, 0, 0, 0]), "probe")
        received = kinematic_world.WORLDS[-1].commands[-1][2]
    np.testing.assert_array_equal(received, sent)
    assert sent[0] == 0.0 and sent[1] > 0


def test_no_command_goes_out_before_the_arm_has_given_the_guard_its_limits(fake_host, tmp_path):
    from uvs_core.runtime.session import RunSession

    session = RunSession(kinematic_world.fake_pipeline(fake_host, str(tmp_path / "runs"), mode="lockstep"))
    with pytest.raises(RuntimeError, match="^the arm is not connected yet: the command path needs its limits$"):
        session.commands.send_at_present(np.zeros(6), "probe")


def test_near_a_limit_the_guard_leaves_room_to_coast_one_period_in_lockstep_and_three_on_the_wall_clock(fake_host,
                                                                                                         tmp_path):
    """v hold + v^2 / (2 a_max) <= room, hold = dt in lockstep and COMMAND_HOLD_PERIODS dt in
    realtime (the arm thread holds a command that long when the controller is starved). Both
    schedules in one test, as the session is only opened, never run."""
    from uvs_core.runtime.session import RunSession

    a_max, dt, margin, room = 40.0, 0.02, 0.02, 0.01  # the pipeline's defaults; 0.01 rad left
    for mode, hold in (("lockstep", dt), ("realtime", 3 * dt)):
        pipeline = kinematic_world.fake_pipeline(fake_host, str(tmp_path / mode), mode=mode)
        with RunSession(pipeline) as session:
            session.arm.place(np.array([np.pi - margin - room, 0, 0, 0, 0, 0]))
            sent = session.commands.send_at_present(np.array([1.0, 0, 0, 0, 0, 0]), "probe")
        expected = a_max * (np.sqrt(hold**2 + 2 * room / a_max) - hold)  # below the 0.8 rad/s ramp step
        assert sent[0] == pytest.approx(expected, rel=1e-9), mode
