"""The values passed between stages. Each carries a timestamp (seconds on the pipeline clock)
and a sequence number, so readers can tell fresh data from stale data.

Units everywhere: joint angles in rad, joint velocities in rad/s, image coordinates in px with
the origin at the top-left corner of the top-left pixel (pixel (row i, col j) is centred at
(j + 0.5, i + 0.5)).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def as_vector(value, size: int, what: str) -> np.ndarray:
    """Return `value` as a finite float64 vector of shape (size,) or raise ValueError saying why."""
    array = np.asarray(value, dtype=float)
    if array.shape != (size,):
        raise ValueError(f"{what}: expected shape ({size},), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{what}: contains non-finite values {array.tolist()}")
    return array


def clamp_preserving_direction(u: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """Scale u (n,) down as a whole so that every |u_i| <= limits_i: the motion keeps its
    direction in joint space (and so its straight image path), only slower, unlike per-joint
    clipping. Shared by the controller and the arm drivers."""
    worst = float(np.max(np.abs(u) / limits, initial=0.0))
    return u / worst if worst > 1.0 else u


@dataclass(frozen=True)
class Frame:
    """One camera image.

    image : ndarray, shape (H, W) or (H, W, 3), uint8 (grey or BGR)
    """

    image: np.ndarray
    timestamp: float
    seq: int


@dataclass(frozen=True)
class Features:
    """Image features of N labelled points.

    f : ndarray, shape (m,), m = 2N, ordered [u1, v1, u2, v2, ...] in px
    valid : ndarray, shape (N,), bool; a point that is not valid has undefined coordinates
    lost_reason : why points are missing or unreliable, None when all are valid
    """

    f: np.ndarray
    valid: np.ndarray
    timestamp: float
    seq: int
    frame_seq: int = -1
    lost_reason: str | None = None

    @property
    def all_valid(self) -> bool:
        return bool(np.all(self.valid))

    @property
    def points(self) -> np.ndarray:
        """The points as an array of shape (N, 2)."""
        return self.f.reshape(-1, 2)


@dataclass(frozen=True)
class JointState:
    """Joint positions q (n,) in rad and velocities q_dot (n,) in rad/s."""

    q: np.ndarray
    q_dot: np.ndarray
    timestamp: float
    seq: int


@dataclass(frozen=True)
class Increment:
    """One step of joint and image motion between two feature samples: what an estimator learns
    from. The schedules build them with `Increment.between`, which checks shapes and finiteness.

    q0, q1 : ndarray, shape (n,), rad, joint positions when the two frames were captured
    f0, f1 : ndarray, shape (m,), px, the features of the two frames
    t0, t1 : float, s, capture times on the pipeline clock
    after_gap : True when samples were lost since the previous increment: time passed that the
        estimator did not see (after a re-probe the estimator starts afresh, with no gap)
    dq, df, dt : q1 - q0 (rad), f1 - f0 (px), t1 - t0 (s)
    """

    q0: np.ndarray
    q1: np.ndarray
    f0: np.ndarray
    f1: np.ndarray
    t0: float
    t1: float
    after_gap: bool = False
    dq: np.ndarray = field(init=False, repr=False)
    df: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "dq", self.q1 - self.q0)
        object.__setattr__(self, "df", self.f1 - self.f0)

    @classmethod
    def between(cls, q0, f0, t0: float, q1, f1, t1: float, after_gap: bool = False) -> "Increment":
        """The increment from sample (q0, f0, t0) to sample (q1, f1, t1); ValueError naming the
        field when a shape differs or a value is not finite."""
        q0 = as_vector(q0, np.size(q0), "increment q0")
        f0 = as_vector(f0, np.size(f0), "increment f0")
        return cls(q0, as_vector(q1, q0.size, "increment q1"), f0, as_vector(f1, f0.size, "increment f1"),
                   float(t0), float(t1), bool(after_gap))

    @classmethod
    def from_deltas(cls, dq, df, t1: float = 0.0, dt: float = 0.0) -> "Increment":
        """An increment from the origin: q0 = 0, f0 = 0 (for tests and offline use, where only
        dq and df are known)."""
        dq, df = np.asarray(dq, float), np.asarray(df, float)
        return cls.between(np.zeros(dq.size), np.zeros(df.size), t1 - dt, dq, df, t1)

    @property
    def dt(self) -> float:
        return self.t1 - self.t0


@dataclass(frozen=True)
class JacobianEstimate:
    """Estimated joint-image Jacobian J_hat, shape (m, n), px/rad: df ~= J_hat dq.

    timestamp, seq : an estimator need not fill them: the core stamps both on every estimate it
        passes on (timestamp: the capture time t1 of the increment it came from, at
        initialisation the latest probe's t1; seq: the number of increments taken since the
        estimate was initialised)
    updates : increments that changed the estimate (the others were skipped, e.g. too small)
    covariance : optional, shape (m, n, n), (px/rad)^2: the covariance of each row of J_hat
        (rows taken as uncorrelated, as in every built-in filter); None for estimators without one
    info : small diagnostics (scalars or short lists) that the record keeps per step, e.g. the
        innovation size or an adapted noise level
    target_velocity : optional, shape (m,), px/s: the estimated image velocity of the target at
        fixed joints (df ~= J_hat dq + target_velocity dt), from estimators that tell target motion
        from arm motion; None for the others (a static target)
    """

    J: np.ndarray
    timestamp: float = 0.0
    seq: int = 0
    updates: int = 0
    covariance: np.ndarray | None = None
    info: dict = field(default_factory=dict)
    target_velocity: np.ndarray | None = None


@dataclass(frozen=True)
class ControlInput:
    """Everything a controller may use for one command.

    f, f_star : ndarray, shape (m,), px: features (moved on to the present when the schedule
        compensates latency) and the goal
    estimate : the current JacobianEstimate (J_hat with its covariance and info)
    goal_jacobian : ndarray, shape (m, n), px/rad, or None: J* probed at the taught goal pose,
        when the controller asked for one (Controller.uses_goal_jacobian)
    joints : the joint state now
    velocity_limits : ndarray, shape (n,), rad/s
    position_limits : ndarray, shape (n, 2), rad: [lower, upper] per joint
    dt : the control period, s
    image_size : (width, height) px of the goal image when the goal was taught from a pose
        (task.desired.from_joints), else None
    """

    f: np.ndarray
    f_star: np.ndarray
    estimate: JacobianEstimate
    joints: JointState
    velocity_limits: np.ndarray
    position_limits: np.ndarray
    dt: float
    goal_jacobian: np.ndarray | None = None
    image_size: tuple[int, int] | None = None

    @property
    def error(self) -> np.ndarray:
        """e = f* - f, shape (m,), px."""
        return self.f_star - self.f


@dataclass(frozen=True)
class GroundTruth:
    """What only a simulator knows; recorded for scoring, never given to uncalibrated stages.

    cam2world : ndarray, shape (4, 4), pose of the OpenCV optical frame (z forward, x right, y down)
    features : ndarray, shape (m,), true projections of the target points in px
    jacobian : ndarray, shape (m, n), true joint-image Jacobian in px/rad
    """

    cam2world: np.ndarray
    features: np.ndarray
    jacobian: np.ndarray
    extra: dict = field(default_factory=dict)
