"""What ArmCommands keeps of each command for commands.jsonl and the summary, counted and shaped
exactly: a command limited again after a stop says so in its entry (and only it), every zero it
logs has one entry per joint, each count counts every event (not just the first), the command
of the law is a control command by default, and what was asked for is kept as floats at the
positions it was limited at, so that limiting it again after a stop brakes it for the limit
where the arm was then. (The command path's behaviour itself: test_commands.py.)"""

import numpy as np

from uvs_core.records import JointState
from uvs_core.runtime.commands import ArmCommands
from uvs_core.runtime.safety import CommandGuard


class ClampingArm:
    """Sends at most `limit` rad/s per joint and remembers what it sent."""

    is_connected = True

    def __init__(self, limit: float = 1.0):
        self.limit, self.sent = limit, []

    def read_state(self):
        return JointState(np.zeros(2), np.zeros(2), 0.0, 0)

    def send_velocity(self, u):
        self.sent.append(np.clip(u, -self.limit, self.limit))
        return self.sent[-1]

    def stop(self):
        self.sent.append(np.zeros(2))


def commands_for(arm, a_max=None, position_limits=((-10.0, 10.0), (-10.0, 10.0))) -> ArmCommands:
    guard = CommandGuard(np.full(2, 1.0), np.array(position_limits), 0.02, 0.0, a_max)
    return ArmCommands(arm, guard)  # type: ignore[arg-type]


def moving(commands: ArmCommands, speed: float = 1.0, periods: int = 4) -> None:
    for _ in range(periods):
        commands.send(np.full(2, speed), np.zeros(2))


def test_only_the_entry_of_a_command_limited_again_after_a_stop_says_so():
    commands = commands_for(ClampingArm(), a_max=10.0)
    moving(commands)
    late = commands.limit(np.ones(2), np.zeros(2))
    commands.stop()
    commands.forward(late)
    commands.send(np.ones(2), np.zeros(2))
    commands.halt()
    entries = commands.take_received()
    assert [entry["cause"] for entry in entries[-4:]] == ["stop", "control", "control", "halt"]
    assert [entry.get("relimited_after_stop") for entry in entries] == [None] * 5 + [True] + [None] * 2


def test_every_zero_logged_has_one_entry_per_joint():
    commands = commands_for(ClampingArm())
    commands.stop()
    commands.halt()
    for entry in commands.take_received():
        np.testing.assert_array_equal(entry["u"], np.zeros(2), strict=True)


def test_every_relimited_and_every_clamped_command_is_counted():
    arm = ClampingArm(limit=0.5)
    commands = commands_for(arm, a_max=10.0)
    for _ in range(2):
        moving(commands, speed=0.4)
        late = commands.limit(np.full(2, 0.4), np.zeros(2))
        commands.stop()
        commands.forward(late)
    assert commands.counts.relimited_after_stop == 2
    assert commands.counts.driver_clamped == 0  # every command within the driver's 0.5 rad/s
    moving(commands, speed=1.0, periods=8)  # from 0.2, by 0.2 a period: 0.4, then 0.6 to 1.0 clamped to 0.5
    assert commands.counts.driver_clamped == 7


def test_a_command_is_limited_as_a_control_command_with_what_was_asked_for_kept_as_floats():
    commands = commands_for(ClampingArm())
    q = np.array([0.5, -0.5])
    limited = commands.limit([1, -1], q)
    assert limited.cause == "control" and limited.epoch == 0 and commands.halted is False
    np.testing.assert_array_equal(limited.requested, np.array([1.0, -1.0]), strict=True)
    np.testing.assert_array_equal(limited.q, q, strict=True)


def test_a_command_limited_again_after_a_stop_is_braked_for_the_limit_at_its_own_positions():
    """No acceleration limit: the room to the joint limits at the command's positions is all that
    bounds it (9.99 rad/s needs 0.2 rad to stop in one 20 ms period; 0.01 rad is left)."""
    commands = commands_for(ClampingArm(), position_limits=((-1.0, 1.0), (-1.0, 1.0)))
    near_the_limit = np.array([0.99, 0.0])
    late = commands.limit(np.array([0.9, 0.0]), near_the_limit)
    commands.stop()
    sent = commands.forward(late)
    assert sent is not None
    np.testing.assert_allclose(sent, [0.5, 0.0])  # 0.01 rad in 0.02 s
