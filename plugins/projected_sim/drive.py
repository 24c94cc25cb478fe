"""The joint drives of sapien_arm as a model: how far the joints lag the commanded motion.

sapien_arm drives each joint with a stiff PD toward a float64-integrated reference r
(r_k = r_{k-1} + u_k dt, clipped to the joint range) plus velocity feed-forward. Measured on
velocity steps (benchmarks/sapien_step_response.py, which writes drive_model.json), the tracking
error e = q - r follows, per physics step,

    e_{k+1} = a1 e_k + a2 e_{k-1} + B (v_k - v_{k-1}) dt

with v the velocity feed-forward (the command, zero on a joint held at its limit) and B (n, n)
the jolt a change of command gives every joint through the arm's inertia. Positions are held in
float32, as PhysX holds them.
"""

from __future__ import annotations

import json
from array import array
from pathlib import Path

import numpy as np

from uvs_core.errors import ConfigError

MODEL_FILE = Path(__file__).resolve().parent / "drive_model.json"


def load_drive_model(world_config, options_key: str = "arm.world") -> dict:
    """The fitted model, after checking that `world_config` (a WorldConfig) has the physics it
    was measured with; ConfigError naming the option otherwise."""
    model = json.loads(MODEL_FILE.read_text())
    for key, measured in model["measured_with"].items():
        value = getattr(world_config, key)
        if value != measured:
            raise ConfigError.at(f"{options_key}.{key}", f"projected_arm reproduces sapien_arm's drives as measured "
                                 f"with {key} = {measured!r}, got {value!r} (measure the drives again with "
                                 "benchmarks/sapien_step_response.py)")
    return model


class DriveModel:
    """Joint positions q (n,) (float32 values) following commands, one physics step at a time."""

    def __init__(self, model: dict, lower: np.ndarray, upper: np.ndarray, dt: float):
        self.a1, self.a2, self.B = (np.asarray(model[key], float) for key in ("a1", "a2", "B"))
        n = len(self.a1)
        if self.a2.shape != (n,) or self.B.shape != (n, n):
            raise ValueError(f"drive model: a1, a2 (n,) and B (n, n) expected, got {self.a2.shape}, {self.B.shape}")
        self.lower, self.upper, self.dt = lower, upper, dt
        self.place(np.clip(np.zeros(n), lower, upper))

    @property
    def n(self) -> int:
        return len(self.a1)

    def place(self, q: np.ndarray) -> None:
        """At rest at q (n,): the reference is what the joints hold (float32)."""
        self.q = as_float32(np.asarray(q, np.float64))
        self.q_dot = np.zeros(self.n)
        self.reference = self.q.copy()
        self.error, self.error_before = np.zeros(self.n), np.zeros(self.n)
        self.feed_forward = np.zeros(self.n)

    def step(self, command: np.ndarray, count: int = 1) -> None:
        """`count` physics steps under joint velocity command (n,), rad/s: the reference advances
        by command dt and is clipped to the joint range, the feed-forward is the command but on a
        joint the clipping holds, and the error follows the fitted recursion, the joints rounding
        to float32 each step. Computed in Python floats: ten steps of six joints cost less so than
        as numpy calls, with the same IEEE operations in the same order (the same values)."""
        if count < 1:
            return
        dt, commanded = self.dt, command.tolist()
        increment = (command * dt).tolist()
        lower, upper, a1, a2 = self.lower.tolist(), self.upper.tolist(), self.a1.tolist(), self.a2.tolist()
        reference = self.reference.tolist()
        feed_forward = self.feed_forward.tolist()
        q, error, error_before = self.q.tolist(), self.error.tolist(), self.error_before.tolist()
        for _ in range(count):
            q_before, before, before_feed = q, reference, feed_forward
            reference = [min(max(r + i, lo), up) for r, i, lo, up in zip(before, increment, lower, upper, strict=True)]
            feed_forward = [c if r == b + i else 0.0  # a joint at its limit stops
                            for c, r, b, i in zip(commanded, reference, before, increment, strict=True)]
            new_error = [c1 * e + c2 * eb for c1, e, c2, eb in zip(a1, error, a2, error_before, strict=True)]
            jolt = [f - b for f, b in zip(feed_forward, before_feed, strict=True)]
            if any(jolt):  # within a control period the command holds: no jolt
                new_error = [e + j for e, j in zip(new_error, (self.B @ np.array(jolt) * dt).tolist(), strict=True)]
            q = array("f", [r + e for r, e in zip(reference, new_error, strict=True)]).tolist()
            error_before, error = error, [value - r for value, r in zip(q, reference, strict=True)]
        self.q_dot = as_float32((np.array(q) - np.array(q_before)) / dt)
        self.q, self.error, self.error_before = np.array(q), np.array(error), np.array(error_before)
        self.reference, self.feed_forward = np.array(reference), np.array(feed_forward)


def as_float32(values: np.ndarray) -> np.ndarray:
    """float64 values rounded to float32, as an articulation holds its joint state."""
    return values.astype(np.float32).astype(np.float64)
