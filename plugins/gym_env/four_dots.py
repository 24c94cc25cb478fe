"""FourDotsEnv: a uvs pipeline's arm, camera and features as a Gymnasium environment, stepped in
lockstep (whatever schedule.mode says). The stages come from the pipeline file through the
plugin host, so any simulated arm (Steppable and Placeable) and any camera and feature plugin
work in it, with the pipeline's faults.camera; by default the paper's task (four_dots.yaml next
to this module: the SAPIEN UR5-like arm with its eye-in-hand camera and the white_blobs
features). The estimator and controller blocks are validated, as in any pipeline, but unused:
the agent is the controller.

- observation: {"features": f (m,) px, the points' [u1, v1, ..., um/2, vm/2] (the paper's 4 dots:
  m = 8); "joints": q (n,) rad}
- action: joint velocities (n,) rad/s, a Box within the arm's velocity limits (held for one
  control period, schedule.control_period_s; actions outside the Box are clipped to it)
- reward: -||f* - f||_2, px, with f* taught at task.desired.from_joints (or given as
  task.desired.features)
- terminated: converged (error < task.tolerance_px), or a point lost (it left the image or was
  hidden); on a loss the reward is the last error times the steps left, as if it had stayed,
  so losing the points never pays
- truncated: after task.max_steps steps
- reset(seed=...): for an arm that draws random starts (RandomStarts, as sapien_arm) the start
  is drawn from the benchmarks' start distribution with the env's generator, so the same seed
  gives the same start and the same observation; for another arm the start is
  task.start.joints; reset(options={"start_joints": q}) starts at q instead

info: error_px, true_error_px (ground truth; None for an arm without it or a goal given as
features), converged, lost (why a point was lost, or None).
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import gymnasium
import numpy as np
from gymnasium import spaces

from uvs_core.capabilities import GroundTruthSource, Placeable, RandomStarts, Steppable, has_capability
from uvs_core.config import load_pipeline
from uvs_core.context import context_for
from uvs_core.errors import ConfigError
from uvs_core.faults.camera import with_camera_faults
from uvs_core.host import PluginHost
from uvs_core.records import Features, Frame
from uvs_core.resources import Resources
from uvs_core.stages import ArmDriver, CameraDriver, FeatureExtractor, as_kind

DEFAULT_PIPELINE = Path(__file__).with_name("four_dots.yaml")


def plugin_host(plugins: Sequence[str]) -> PluginHost:
    """The installed plugins (as `uvs run` finds them) plus the modules named in `plugins`."""
    host = PluginHost()
    for module in plugins:
        host.register(importlib.import_module(module), module.rpartition(".")[2])
    return host


class FourDotsEnv(gymnasium.Env[dict[str, Any], np.ndarray]):
    """pipeline: a pipeline file; overrides: `--set`-style `KEY.PATH=VALUE` options applied to it;
    max_steps, tolerance_px, control_period_s: shorthands for the task.max_steps,
    task.tolerance_px and schedule.control_period_s overrides; starts: the arm's random start
    distribution options (sapien_arm: roll_deg, tilt_deg, ...); plugins: modules (import names)
    of plugins that are not installed, registered on top of the installed ones that `uvs run`
    finds (e.g. "uvs_core.testing.kinematic_world"). Every argument is plain data, so that
    Gymnasium can copy the env's spec to make it again (the env checker, vector envs)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, render_mode: str | None = None, pipeline: str | Path = DEFAULT_PIPELINE,
                 overrides: Sequence[str] = (), max_steps: int | None = None, tolerance_px: float | None = None,
                 control_period_s: float | None = None, starts: dict | None = None, plugins: Sequence[str] = ()):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: {render_mode!r} is not one of {self.metadata['render_modes']}")
        shorthands = {"task.max_steps": max_steps, "task.tolerance_px": tolerance_px,
                      "schedule.control_period_s": control_period_s}
        overrides = [*overrides, *(f"{key}={value}" for key, value in shorthands.items() if value is not None)]
        self.pipeline = load_pipeline(pipeline, plugin_host(plugins), overrides)
        task = self.pipeline.config.task
        self.render_mode, self.max_steps, self.tolerance_px = render_mode, task.max_steps, task.tolerance_px
        self.control_period_s = self.pipeline.config.schedule.control_period_s
        self._desired_joints = None if task.desired.from_joints is None else np.asarray(task.desired.from_joints)
        self._start_joints = None if task.start.joints is None else np.asarray(task.start.joints)
        self.starts = self._start_distribution(starts)
        stages = self.pipeline.build_stages()
        if self.pipeline.config.faults.camera.on:
            stages["camera"] = with_camera_faults(stages["camera"], self.pipeline.config.faults.camera)
        self.arm = as_kind(stages["arm"], ArmDriver)
        self.camera = as_kind(stages["camera"], CameraDriver)
        self.features = as_kind(stages["features"], FeatureExtractor)
        self._truth = cast(GroundTruthSource, self.arm) if isinstance(self.arm, GroundTruthSource) else None
        self._goal_truth: np.ndarray | None = None
        self._frame: Frame | None = None
        self._resources = Resources()
        try:
            self.arm.connect(self._resources)  # first: a simulated arm creates the world the camera renders
            self._resources.get_or_create("arm", lambda: self.arm)  # a camera may render where the arm is
            self.camera.connect(self._resources)
            seed = self.pipeline.config.schedule.seed
            for block, stage in (("camera", self.camera), ("features", self.features)):
                stage.start_run(context_for(block, seed, self._truth if stage.calibrated else None))
            self.f_star, frame = self._goal()
        except BaseException:
            self.close()
            raise
        n, m = self.arm.n_joints, self.f_star.size
        limits = self.arm.velocity_limits.astype(np.float32)
        self.action_space = spaces.Box(-limits, limits, shape=(n,), dtype=np.float32)
        height, width = frame.image.shape[:2]
        image_max = np.tile([width, height], m // 2).astype(np.float32)
        joint_range = self.arm.position_limits.astype(np.float32)
        self.observation_space = spaces.Dict({
            "features": spaces.Box(np.zeros(m, np.float32), image_max, shape=(m,), dtype=np.float32),
            "joints": spaces.Box(joint_range[:, 0], joint_range[:, 1], shape=(n,), dtype=np.float32),
        })
        self._f = self.f_star.copy()
        self._q = np.zeros(n)
        self._steps = 0

    def _start_distribution(self, starts: dict | None) -> Any:
        """The arm's random start distribution, or None where resets start at task.start.joints;
        a pipeline the env cannot step or start is refused here, before anything is connected."""
        arm_class, where = self.pipeline.stage_classes["arm"], self.pipeline.where("arm.type")
        if not (has_capability(arm_class, Steppable) and has_capability(arm_class, Placeable)):
            raise ConfigError.at("arm.type", f"the Gymnasium env steps the simulated clock and places the arm: arm "
                                 f"type {arm_class.name!r} is not a simulator (Steppable and Placeable)", where)
        if has_capability(arm_class, RandomStarts) and self._desired_joints is not None:
            return cast(RandomStarts, arm_class).StartDistribution.model_validate(starts or {})
        if starts is not None:
            raise ValueError(f"starts: arm type {arm_class.name!r} draws no random starts here (it needs the "
                             "RandomStarts capability and task.desired.from_joints); resets start at task.start.joints")
        if self._start_joints is None:
            raise ConfigError.at("task.start.joints", f"arm type {arm_class.name!r} draws no random starts: give the "
                                 "env a start (or reset it with options={'start_joints': q})",
                                 self.pipeline.where("task"))
        return None

    @property
    def _steppable(self) -> Steppable:
        return cast(Steppable, self.arm)

    @property
    def _placeable(self) -> Placeable:
        return cast(Placeable, self.arm)

    def _goal(self) -> tuple[np.ndarray, Frame]:
        """f*, taught from the image at task.desired.from_joints or as given, and a frame (the
        observation space's image size)."""
        given = self.pipeline.config.task.desired.features
        if self._desired_joints is None:
            return np.asarray(given, dtype=float), self._read()
        self._placeable.place(self._desired_joints)
        self.features.reset()
        frame = self._read()
        features = self.features.extract(frame)
        if not features.all_valid:
            raise RuntimeError(f"FourDotsEnv: the goal image at task.desired.from_joints lacks a point: "
                               f"{features.lost_reason}")
        if self._truth is not None:
            self._goal_truth = self._truth.ground_truth().features
        return features.f.copy(), frame

    def _read(self) -> Frame:
        self._frame = self.camera.read()
        return self._frame

    def _observation(self) -> dict[str, np.ndarray]:
        space = self.observation_space
        assert isinstance(space, spaces.Dict)
        features, joints = space["features"], space["joints"]
        assert isinstance(features, spaces.Box) and isinstance(joints, spaces.Box)
        return {"features": np.clip(self._f, features.low, features.high).astype(np.float32),
                "joints": np.clip(self._q, joints.low, joints.high).astype(np.float32)}

    def _observe(self) -> Features:
        features = self.features.extract(self._read())
        valid = np.repeat(features.valid, 2)
        self._f = np.where(valid, features.f, self._f)  # a lost point keeps its last seen position
        self._q = self.arm.read_state().q
        return features

    def _info(self, features: Features) -> dict[str, Any]:
        error = float(np.linalg.norm(self.f_star - self._f))
        true_error = None
        if self._truth is not None and self._goal_truth is not None:
            true_error = float(np.linalg.norm(self._goal_truth - self._truth.ground_truth().features))
        return {"error_px": error, "converged": features.all_valid and error < self.tolerance_px,
                "lost": None if features.all_valid else (features.lost_reason or "a point was not found"),
                "true_error_px": true_error}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "start_joints" in options:
            start = np.asarray(options["start_joints"], dtype=float)
        else:
            start = self._draw_start()
        self._placeable.place(start)
        self.features.reset()
        self._f = self.f_star.copy()
        self._steps = 0
        features = self._observe()
        return self._observation(), self._info(features)

    def _draw_start(self) -> np.ndarray:
        if self.starts is None:
            assert self._start_joints is not None, "_start_distribution refused a pipeline without a start"
            return self._start_joints
        assert self._desired_joints is not None, "_start_distribution gives a distribution only with desired joints"
        arm_class = cast(RandomStarts, self.pipeline.stage_classes["arm"])
        return arm_class.random_start(self.pipeline.stage_configs, self._desired_joints, self.np_random, self.starts)

    def step(self, action: np.ndarray):
        bounds = self.action_space
        assert isinstance(bounds, spaces.Box)
        self.arm.send_velocity(np.clip(np.asarray(action, dtype=float), bounds.low, bounds.high))
        self._steppable.advance(self.control_period_s)
        self._steps += 1
        features = self._observe()
        info = self._info(features)
        reward = -info["error_px"]
        if info["lost"] is not None:
            reward *= self.max_steps - self._steps + 1  # as if the error had stayed to the end: no reward in losing
        terminated = bool(info["converged"] or info["lost"] is not None)
        truncated = not terminated and self._steps >= self.max_steps
        return self._observation(), float(reward), terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """The last camera frame as RGB (H, W, 3) uint8 (render_mode "rgb_array")."""
        if self.render_mode != "rgb_array" or self._frame is None:
            return None
        image = self._frame.image
        return np.repeat(image[:, :, None], 3, axis=2) if image.ndim == 2 else image[:, :, ::-1].copy()

    def close(self) -> None:
        """Stop the arm and close the simulated world."""
        for stage in (self.camera, self.arm):
            if stage.is_connected:
                stage.close()
        self._resources.close()
