"""The realtime arm thread's relay on its own, on a clock of the test's: each new command
forwarded once, commands published while a driver call ran counted as superseded, and the
watchdog: a zero through the command path after hold_s of silence while moving (once, counted),
none while the arm was told zero or before hold_s, and the controller's next command ramped from
rest after it."""

import numpy as np
import pytest

from uvs_core.runtime.commands import ArmCommands
from uvs_core.runtime.realtime.metrics import RealtimeMetrics
from uvs_core.runtime.realtime.shared_state import SharedState
from uvs_core.runtime.realtime.workers import CommandRelay
from uvs_core.runtime.safety import CommandGuard

HOLD_S = 0.06


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


class Arm:
    is_connected = True

    def __init__(self):
        self.sent: list[list[float]] = []

    def send_velocity(self, u):
        self.sent.append(np.asarray(u, float).tolist())
        return np.asarray(u, float)

    def stop(self):
        self.send_velocity(np.zeros(2))


def relay(a_max=None):
    arm, clock, state = Arm(), Clock(), SharedState()
    guard = CommandGuard(np.ones(2), np.array([[-10.0, 10.0]] * 2), 0.02, 0.0, a_max)
    commands = ArmCommands(arm, guard)  # type: ignore[arg-type]
    metrics = RealtimeMetrics({name: 0.02 for name in ("arm", "features", "estimator", "controller")}, 1.0, 0.001)
    return CommandRelay(commands, state, HOLD_S, metrics, clock), commands, state, arm, clock, metrics


def publish(state, commands, u, t=0.0):
    return state.command.publish(commands.limit(np.asarray(u, float), np.zeros(2)), t)


def test_each_new_command_is_forwarded_once_and_its_send_published():
    r, commands, state, arm, clock, metrics = relay()
    published = publish(state, commands, [0.5, 0.0], t=1.0)
    r.forward_until(clock())
    r.forward_until(clock())  # nothing newer: nothing sent again
    assert arm.sent == [[0.5, 0.0]]
    sent = state.sent.latest()
    assert sent is not None and sent.value == published.seq and sent.timestamp == 1.0
    assert len(metrics.command_latency) == 1


def test_commands_published_while_the_arm_thread_was_busy_count_as_superseded():
    r, commands, state, arm, clock, metrics = relay()
    for u in ([0.1, 0.0], [0.2, 0.0], [0.3, 0.0]):
        publish(state, commands, u)
    r.forward_until(clock())
    assert arm.sent == [[0.3, 0.0]] and metrics.commands_superseded == 2


def test_silence_past_hold_s_while_moving_stops_the_arm_once():
    r, commands, state, arm, clock, metrics = relay()
    publish(state, commands, [0.5, 0.0])
    r.forward_until(clock())
    clock.t += HOLD_S * 0.9
    r.forward_until(clock())
    assert arm.sent == [[0.5, 0.0]] and metrics.watchdog_stops == 0  # not yet
    clock.t += HOLD_S * 0.2
    r.forward_until(clock())
    assert arm.sent == [[0.5, 0.0], [0.0, 0.0]] and metrics.watchdog_stops == 1
    clock.t += 10 * HOLD_S
    r.forward_until(clock())
    assert metrics.watchdog_stops == 1 and len(arm.sent) == 2  # the arm is at rest: nothing more
    assert commands.take_received()[-1]["cause"] == "watchdog"


def test_no_watchdog_while_the_arm_was_told_zero():
    r, commands, state, arm, clock, metrics = relay()
    publish(state, commands, [0.0, 0.0])
    r.forward_until(clock())
    clock.t += 10 * HOLD_S
    r.forward_until(clock())
    assert metrics.watchdog_stops == 0 and arm.sent == [[0.0, 0.0]]


def test_after_the_watchdog_the_controllers_commands_ramp_from_rest():
    r, commands, state, arm, clock, metrics = relay(a_max=10.0)  # 0.2 rad/s per 20 ms period
    for _ in range(4):
        publish(state, commands, [1.0, 0.0])
        r.forward_until(clock())
    assert arm.sent[-1] == [0.8, 0.0]
    late = commands.limit(np.array([1.0, 0.0]), np.zeros(2))  # limited from 0.8 before the silence ended
    clock.t += 2 * HOLD_S
    r.forward_until(clock())
    assert arm.sent[-1] == [0.0, 0.0]
    state.command.publish(late, 0.0)
    r.forward_until(clock())
    np.testing.assert_allclose(arm.sent[-1], [0.2, 0.0])  # from rest, not 1.0
    publish(state, commands, [1.0, 0.0])
    r.forward_until(clock())
    np.testing.assert_allclose(arm.sent[-1], [0.4, 0.0])


def test_superseded_commands_add_up_over_forwards():
    r, commands, state, arm, clock, metrics = relay()
    for _ in range(2):
        for u in ([0.1, 0.0], [0.2, 0.0], [0.3, 0.0]):
            publish(state, commands, u)
        r.forward_until(clock())
    assert metrics.commands_superseded == 4 and len(arm.sent) == 2


def test_the_command_latency_is_the_relay_clock_since_its_publication():
    r, commands, state, arm, clock, metrics = relay()
    published = publish(state, commands, [0.5, 0.0])
    clock.t = published.published_at + 0.004
    r.forward_until(clock.t)
    assert list(metrics.command_latency) == [pytest.approx(0.004)]


def test_a_relay_that_never_forwarded_a_command_never_stops_the_arm():
    r, commands, state, arm, clock, metrics = relay()
    clock.t += 10 * HOLD_S
    r.forward_until(clock())
    assert arm.sent == [] and metrics.watchdog_stops == 0


def test_the_watchdog_waits_for_more_than_hold_s_and_names_the_silence():
    r, commands, state, arm, clock, metrics = relay()
    r.hold_s = 0.25  # 100.25 - 100.0 is exactly 0.25 in floating point
    publish(state, commands, [0.5, 0.0])
    r.forward_until(clock())
    clock.t += 0.25
    r.forward_until(clock())
    assert metrics.watchdog_stops == 0  # silent for hold_s, not more
    clock.t += 0.5
    r.forward_until(clock())
    assert metrics.watchdog_stops == 1
    stop = commands.take_received()[-1]
    assert (stop["cause"], stop["reason"]) == ("watchdog", "no command for 750 ms")


def test_each_silence_while_moving_counts_one_watchdog_stop():
    r, commands, state, arm, clock, metrics = relay()
    for _ in range(2):
        publish(state, commands, [0.5, 0.0])
        r.forward_until(clock())
        clock.t += 2 * HOLD_S
        r.forward_until(clock())
    assert metrics.watchdog_stops == 2 and arm.sent[-1] == [0.0, 0.0]
