"""The pipeline skeleton: one block per stage plus task, schedule and record sections.

Stage blocks are `{type: <plugin name>, ...options}`; their options are checked in a second
phase against the plugin's own Config (see load.py).
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..faults.config import CameraFaultsConfig

STAGE_BLOCKS = ("arm", "camera", "features", "estimator", "controller")


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)  # NaN or inf in a file is a mistake


class StageBlock(BaseModel):
    """`type` picks the plugin; the other keys are that plugin's options."""

    model_config = ConfigDict(extra="allow", frozen=True)
    type: str = Field(description="name of an installed plugin for this stage (see `uvs plugins`)")


class DesiredFeatures(Strict):
    """The goal f*: taught from the image at joint positions (simulation or a hardware move) or given."""

    from_joints: list[float] | None = Field(default=None,
                                            description="joint positions, rad, where the goal image is taken")
    features: list[float] | None = Field(default=None, description="f* given directly, [u1, v1, ...] px")

    @model_validator(mode="after")
    def _exactly_one(self):
        if (self.from_joints is None) == (self.features is None):
            raise ValueError("give exactly one of from_joints or features")
        return self


class StartPose(Strict):
    joints: list[float] | None = Field(default=None, description="joint positions, rad, to start from; "
                                                                 "omit to start where the arm is")


class TrackingConfig(Strict):
    """A tracking task (a moving target): servo for duration_s, then stop; scored after the error
    first settles (uvs_core/runtime/tracking_score.py, docs/tracking.md)."""

    duration_s: float = Field(gt=0, description="servo this long from the first control step, s, whatever the "
                                                "error; tolerance_px, hold_steps and max_steps do not apply")
    settle_px: float = Field(default=2.0, gt=0, description="settled: the error ||f* - f|| below this, px, ...")
    settle_hold_s: float = Field(default=0.5, ge=0, description="... for this long, s")
    lost_px: float = Field(default=20.0, gt=0, description="after settling, the error rising above this (or the "
                                                           "features lost) is a lost-track event, px")

    @model_validator(mode="after")
    def _lost_beyond_settled(self):
        if self.lost_px <= self.settle_px:
            raise ValueError(f"lost_px ({self.lost_px}) must exceed settle_px ({self.settle_px})")
        return self


class JointLimitsConfig(Strict):
    """What to do when a joint at its limit blocks the way (docs/limits.md)."""

    blocked_after_s: float | None = Field(default=2.0, gt=0,
                                          description="blocked: for this long the guard held the same joint at its "
                                          "limit and the error fell by less than schedule.stall_ratio; then unwind "
                                          "it or end the run (exit 3); null: never judge it")
    unwind: bool = Field(default=False, description="turn a blocked revolute joint whose range spans more than "
                         "2 pi by 2 pi away from its limit (the same pose), features held, then go on")
    unwind_speed_rad_s: float = Field(default=1.0, gt=0,
                                      description="joint speed of the turn (the arm's limit bounds it)")
    max_unwinds: int = Field(default=2, ge=0, description="at most this many unwinds per run")


class ImagePathConfig(Strict):
    """Intermediate image goals along a rotation of the features about their centroid, with scale,
    for large rotations about the optical axis (docs/limits.md)."""

    max_rotation_deg: float = Field(default=30.0, gt=0, le=90, description="largest rotation between goals, deg")
    switch_px: float = Field(default=10.0, gt=0, description="move to the next goal once the error to this one "
                             "is below this, px (the last goal is f*, judged with tolerance_px)")


class TaskConfig(Strict):
    desired: DesiredFeatures
    start: StartPose = StartPose()
    track: TrackingConfig | None = Field(default=None, description="a tracking task instead of regulation: run "
                                         "for a duration and score the error after settling (null: stop at "
                                         "convergence)")
    tolerance_px: float = Field(default=0.1, gt=0,
                                description="stop when ||f* - f||_2 over all coordinates is below this, px")
    hold_steps: int = Field(default=3, ge=1,
                            description="consecutive control steps the error must stay below tolerance")
    max_steps: int = Field(default=4000, ge=1, description="control steps before giving up")
    goal_probe_step_rad: float = Field(default=0.02, gt=0, le=0.2,
                                       description="when the controller uses the goal Jacobian "
                                       "J*: the move of each joint, each way, that probes it at "
                                       "task.desired.from_joints (central differences), rad")
    limits: JointLimitsConfig = JointLimitsConfig()
    path: ImagePathConfig | None = Field(default=None, description="plan intermediate image goals from the first "
                                         "image (null: servo straight to f*)")


class ScheduleConfig(Strict):
    mode: Literal["lockstep", "realtime"] = Field(default="lockstep",
                                                  description="lockstep: simulated clock, deterministic; "
                                                              "realtime: threads on the wall clock")
    control_period_s: float = Field(default=0.02, gt=0, description="controller period T_c")
    estimator_period_s: float = Field(default=0.04, gt=0, description="Jacobian estimator period")
    feature_period_s: float = Field(default=0.02, gt=0, description="camera + feature extraction period")
    max_feature_age_s: float = Field(default=0.25, gt=0,
                                     description="older features make the controller command zero velocity")
    feature_loss_timeout_s: float = Field(default=2.0, gt=0,
                                          description="while features are lost or stale the arm holds "
                                                      "still (servoing, or at rest before a probe); after "
                                                      "this long the run ends (exit 3), s")
    probe_duration_s: float = Field(default=0.5, gt=0, description="time each exploratory move of the estimator takes")
    probe_margin_px: float = Field(default=15.0, ge=0, description="an exploratory move stops when a point comes this "
                                                                   "close to the image border")
    reprobe_on_stall: bool = Field(default=True,
                                   description="repeat the estimator's exploratory moves at the current pose "
                                               "when the error stops falling (uvs's addition to the paper's method)")
    stall_window_s: float = Field(default=2.0, gt=0, description="the error has stalled when it fell by less than "
                                                                 "stall_ratio over this time")
    stall_ratio: float = Field(default=0.8, gt=0, lt=1, description="see stall_window_s")
    max_reprobes: int = Field(default=10, ge=0, description="at most this many re-probes per run")
    rate_factor: float = Field(default=1.0, gt=0, description="realtime simulation: simulated seconds per wall second")
    latency_compensation: bool = Field(default=True, description="the controller uses the latest features moved on by "
                                       "J_hat (q_now - q_at_capture), so a frame's age does not act as a loop delay "
                                       "(uvs's addition; false: the paper's law on the features as seen)")
    os_priority: bool = Field(default=True,
                              description="realtime: run the controller and arm threads at SCHED_FIFO priority "
                              "when the OS allows it (root or CAP_SYS_NICE); the timing report says whether "
                                          "they got it")
    outlier_gate_px: float | None = Field(default=None, gt=0, description="mark a point invalid for a frame when it is "
                                          "this far (px, plus outlier_gate_motion_ratio times its predicted motion) "
                                          "from where the joint motion since the last sample puts it (null: off)")
    outlier_gate_motion_ratio: float = Field(default=0.5, ge=0,
                                             description="see outlier_gate_px: the allowance for J_hat's "
                                                         "error per px of predicted motion")
    seed: int = Field(default=0, description="seed for everything random in a run")


class ExcitationConfig(Strict):
    """A dither at right angles to the commanded joint motion, for the estimator (see
    uvs_core/runtime/excitation.py). Off by default: the paper's method has none."""

    amplitude: float = Field(default=0.0, ge=0, le=2, description="dither speed as a fraction of the commanded speed "
                                                                  "||u|| (dimensionless; 0: off)")
    period_s: float = Field(default=0.08, gt=0,
                            description="each random dither direction lasts this long, s: the first "
                                        "half one way, the second half back")
    fade_below_px: float = Field(default=5.0, ge=0, description="below this feature error the dither shrinks in "
                                                                "proportion to the error, px (0: never)")


class OutlierFaults(Strict):
    """Impulsive feature outliers: in a fraction of frames one point is displaced."""

    rate: float = Field(default=0.0, ge=0, le=1, description="fraction of frames with one displaced point (0: off)")
    min_px: float = Field(default=5.0, ge=0, description="smallest displacement, px")
    max_px: float = Field(default=20.0, ge=0, description="largest displacement, px")

    @model_validator(mode="after")
    def _ordered(self):
        if self.max_px < self.min_px:
            raise ValueError(f"max_px ({self.max_px}) must be >= min_px ({self.min_px})")
        return self


class FaultsConfig(Strict):
    """Faults injected into a run on purpose (tests, benchmarks), drawn from schedule.seed."""

    feature_outliers: OutlierFaults = OutlierFaults()
    camera: CameraFaultsConfig = CameraFaultsConfig()


class Workspace(Strict):
    """A box the camera must stay in, world frame, m (simulation: the simulator knows where the camera is)."""

    min_xyz: tuple[float, float, float] = Field(description="lowest x, y, z of the camera's position, m")
    max_xyz: tuple[float, float, float] = Field(description="highest x, y, z of the camera's position, m")

    @model_validator(mode="after")
    def _ordered(self):
        if any(low >= high for low, high in zip(self.min_xyz, self.max_xyz, strict=True)):
            raise ValueError(f"each of min_xyz {list(self.min_xyz)} must be below max_xyz {list(self.max_xyz)}")
        return self


class SafetyConfig(Strict):
    """Limits the core enforces on every command to every arm (uvs_core/runtime/safety.py), on top
    of the arm's own velocity limits."""

    position_margin_rad: float = Field(default=0.02, ge=0,
                                       description="keep every joint this far inside its range, rad; "
                                       "a joint moving toward a limit is slowed so that it can stop before it")
    max_acceleration_rad_s2: float | None = Field(default=40.0, gt=0,
                                                  description="largest change of a joint's commanded "
                                                  "velocity per second, rad/s^2 (null: none); stops for safety "
                                                              "are not ramped")
    max_run_time_s: float | None = Field(default=None, gt=0,
                                         description="end the run, not converged, this long after the "
                                         "first move at the start pose, on the run's clock, s (null: no limit)")
    workspace: Workspace | None = Field(default=None,
                                        description="simulation: abort the run (arm stopped) when the camera "
                                                    "leaves this box")


class RecordConfig(Strict):
    dir: str = Field(default="runs", description="parent folder of run directories")
    name: str | None = Field(default=None, description="run directory name; default: a timestamp")
    plots: bool = Field(default=True, description="write the paper's Fig. 5 panels as PNG")
    video: bool = Field(default=False,
                        description="also write the camera frames to camera.avi (MJPG) in the run directory")
    progress: bool = Field(default=True, description="live progress line on the terminal")
    rows: Literal["file", "memory"] = Field(default="file", description="'memory': steps.jsonl and commands.jsonl "
                                            "are not written, their rows stay in memory for the caller (uvs bench "
                                            "and uvs tune when no run directory is kept)")


class PipelineConfig(Strict):
    arm: StageBlock
    camera: StageBlock
    features: StageBlock
    estimator: StageBlock
    controller: StageBlock
    task: TaskConfig
    schedule: ScheduleConfig = ScheduleConfig()
    excitation: ExcitationConfig = ExcitationConfig()
    faults: FaultsConfig = FaultsConfig()
    safety: SafetyConfig = SafetyConfig()
    record: RecordConfig = RecordConfig()
