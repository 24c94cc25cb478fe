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
        """`count` physics steps under joint velocity command (n,), rad/s. The reference and the
        feed-forward of all the steps are computed at once (a command holds across them, so the
        clipped running sum is the step-by-step clipping); the error goes step by step, as the
        joints round to float32 each step."""
        if count < 1:
            return
        dt, n = self.dt, self.n
        increment = command * dt
        running = np.cumsum(np.vstack([self.reference, np.broadcast_to(increment, (count, n))]), axis=0)[1:]
        reference = np.minimum(np.maximum(running, self.lower), self.upper)
        wanted = np.vstack([self.reference, reference[:-1]]) + increment
        feed_forward = np.where(reference == wanted, command, 0.0)  # a joint at its limit stops
        jolts = np.diff(np.vstack([self.feed_forward, feed_forward]), axis=0)
        jolted = (jolts != 0).any(axis=1)  # within a control period the command holds: no jolt
        q, error, error_before = self.q, self.error, self.error_before
        for k in range(count):
            q_before, new_error = q, self.a1 * error + self.a2 * error_before
            if jolted[k]:
                new_error += self.B @ jolts[k] * dt
            q = as_float32(reference[k] + new_error)
            error_before, error = error, q - reference[k]
        self.q_dot = as_float32((q - q_before) / dt)
        self.q, self.error, self.error_before = q, error, error_before
        self.reference, self.feed_forward = reference[-1], feed_forward[-1]


def as_float32(values: np.ndarray) -> np.ndarray:
    """float64 values rounded to float32, as an articulation holds its joint state."""
    return values.astype(np.float32).astype(np.float64)
