"""The realtime schedule's shared memory: the latest value of each signal, with its timestamp and
sequence number, safe to read and write from any thread.

A writer publishes a new immutable `Published` record and swaps one reference to it under the
signal's lock; a reader takes that reference and keeps using the record it got. No reader ever
sees a half-written value, because nothing it can reach is written again: numpy arrays inside a
published value are copied and made read-only first (a camera may reuse its image buffer, an
estimator its J; a reader holding the old record must not see them change).

Stages never call each other: each thread reads the signals it needs and publishes its own.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np

T = TypeVar("T")


def frozen(value: Any) -> Any:  # the same structure, with lists as tuples
    """`value` with every numpy array in it replaced by a read-only copy.

    Walks frozen dataclasses (the records of uvs_core.records, FeatureSample), tuples, lists and
    dicts (copied); other objects are shared as they are (they must be immutable already).
    """
    if isinstance(value, np.ndarray):
        copy = np.array(value, copy=True)
        copy.flags.writeable = False
        return copy
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        changes = {f.name: frozen(getattr(value, f.name)) for f in dataclasses.fields(value) if f.init}
        return dataclasses.replace(value, **changes)
    if isinstance(value, tuple):
        return tuple(frozen(v) for v in value)
    if isinstance(value, list):
        return tuple(frozen(v) for v in value)
    if isinstance(value, dict):  # e.g. JacobianEstimate.info: a copy, so the estimator's own dict is never shared
        return {key: frozen(v) for key, v in value.items()}
    return value


@dataclass(frozen=True)
class Published(Generic[T]):
    """One published value.

    timestamp : when the value is valid, s on the pipeline's data clock (capture time of a frame,
        sample time of a joint state, the controller tick of a command)
    seq : 1, 2, ... per signal, in publishing order
    published_at : time.perf_counter() when it was published (wall clock, for latency reports)
    """

    value: T
    timestamp: float
    seq: int
    published_at: float


class Signal(Generic[T]):
    """The latest value of one signal, and a way to wait for a newer one."""

    def __init__(self, name: str):
        self.name = name
        self._changed = threading.Condition(threading.Lock())
        self._latest: Published[T] | None = None

    def publish(self, value: T, timestamp: float) -> Published[T]:
        """Make `value` (frozen first) the latest; wake every thread waiting for a newer one."""
        value = frozen(value)
        with self._changed:
            seq = 1 if self._latest is None else self._latest.seq + 1
            record = Published(value, float(timestamp), seq, time.perf_counter())
            self._latest = record
            self._changed.notify_all()
        return record

    def latest(self) -> Published[T] | None:
        """The latest record, None before the first publish. Reading one attribute that holds a
        reference to an immutable record is atomic, so readers need not take the lock."""
        return self._latest

    def latest_seq(self) -> int:
        """The seq of the latest record, 0 before the first."""
        latest = self._latest
        return latest.seq if latest is not None else 0

    def wait_newer(self, seq: int, timeout_s: float) -> Published[T] | None:
        """The latest record once its seq is above `seq`; None if none came within timeout_s."""
        deadline = time.perf_counter() + timeout_s
        with self._changed:
            while self._latest is None or self._latest.seq <= seq:
                remaining = deadline - time.perf_counter()
                if remaining <= 0:
                    return None
                self._changed.wait(remaining)
            return self._latest


class SharedState:
    """Every signal the realtime threads exchange."""

    def __init__(self):
        self.features: Signal = Signal("features")       # servo.FeatureSample (features + joints at capture)
        self.joints: Signal = Signal("joints")           # uvs_core.records.JointState
        self.estimate: Signal = Signal("estimate")       # uvs_core.records.JacobianEstimate
        self.command: Signal = Signal("command")         # uvs_core.runtime.commands.GuardedCommand
        self.sent: Signal = Signal("sent")               # int: seq of the last command the driver accepted
