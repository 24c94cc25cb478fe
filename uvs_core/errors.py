"""Errors uvs handles, and the one table of exit statuses every `uvs` command returns.

The CLI prints a handled error's message (one line per problem, no traceback unless --debug) and
exits with the error's `exit_code`; README "Exit status" is this table (a test compares them).
"""

from __future__ import annotations

import signal
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum


class ExitCode(IntEnum):
    OK = 0  # converged (uvs run), or the command did what it was asked
    NOT_CONVERGED = 1  # the run ended without converging (step or time limit); some bench trials failed
    CONFIG = 2  # invalid pipeline, suite, option or input file; a missing optional package
    ABORTED = 3  # the run stopped for a known reason: features lost too long, a probe or the goal image failed
    STAGE_FAILED = 4  # a stage or device failed: a plugin raised, a driver reported an error
    INTERRUPTED = 130  # SIGINT (Ctrl-C)
    TERMINATED = 143  # SIGTERM


STOP_SIGNALS = {signal.SIGINT: ExitCode.INTERRUPTED, signal.SIGTERM: ExitCode.TERMINATED}  # and the status of each


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a pipeline: the dotted key (`task.start.joints`, "" for the whole
    file), what is wrong and what to do, and where the key is (`file:line:col`, the `--set`
    option that set it, or "" when not known yet: the runner fills it in from the pipeline)."""

    key: str
    message: str
    where: str = ""

    def __str__(self) -> str:
        place = " at ".join(part for part in (self.key, self.where) if part)
        return f"{place}: {self.message}" if place else self.message

    @property
    def line(self) -> int:
        """The line number in `where`, 0 when it has none (for sorting problems by position)."""
        parts = self.where.rsplit(":", 2)
        return int(parts[1]) if len(parts) == 3 and parts[1].isdigit() else 0


class UvsError(Exception):
    """Base of handled errors. The message must say what went wrong and what to do."""

    exit_code: int = ExitCode.CONFIG


class ConfigError(UvsError):
    """A pipeline file, suite file, option or input is invalid: `problems` holds every problem found."""

    exit_code = ExitCode.CONFIG

    def __init__(self, problems: list[Problem], notes: Sequence[str] = ()):
        self.problems = list(problems)
        self.notes = tuple(notes)  # context printed before the problems (e.g. options an override dropped)
        super().__init__("\n".join(map(str, self.problems)))

    @classmethod
    def at(cls, key: str, message: str, where: str = "") -> "ConfigError":
        """A ConfigError with one problem."""
        return cls([Problem(key, message, where)])

    def located(self, where_of) -> "ConfigError":
        """The same problems, each without a position given one by `where_of(key) -> str`."""
        return ConfigError([p if p.where or not p.key else Problem(p.key, p.message, where_of(p.key))
                            for p in self.problems], self.notes)


class PluginError(UvsError):
    """A plugin could not be loaded or registered."""


class DeviceError(UvsError):
    """A device (arm, camera, simulator) failed: the message names the device."""

    exit_code = ExitCode.STAGE_FAILED


class DependencyNotInstalled(UvsError):
    """An optional package a plugin needs is missing; the message says what to install."""


class RunAborted(UvsError):
    """A run stopped before converging for a known reason (loss of features, signal, stage error)."""

    def __init__(self, message: str, exit_code: int = ExitCode.ABORTED):
        super().__init__(message)
        self.exit_code = exit_code


def exit_code_for(error: BaseException) -> int:
    """The exit status for an error that ended a command: a handled error's own code, 130 for
    Ctrl-C, 4 (a stage failed) for anything unexpected (a plugin bug)."""
    if isinstance(error, UvsError):
        return int(error.exit_code)
    if isinstance(error, KeyboardInterrupt):
        return ExitCode.INTERRUPTED
    return ExitCode.STAGE_FAILED
