"""FourDotsEnv: the paper's task as a Gymnasium environment. The SAPIEN UR5-like arm with its
eye-in-hand camera (sapien_sim) and the white_blobs features, stepped in lockstep.

- observation: {"features": f (8,) px, the 4 dots' [u1, v1, ..., u4, v4]; "joints": q (6,) rad}
- action: joint velocities (6,) rad/s, a Box within the arm's velocity limits (held for one
  control period; actions outside the Box are clipped to it)
- reward: -||f* - f||_2, px, with f* taught at the paper's desired joints
- terminated: converged (error < tolerance_px), or a dot lost (it left the image or was
  hidden); on a loss the reward is the last error times the steps left, as if it had stayed,
  so losing the dots never pays
- truncated: after max_steps steps
- reset(seed=...): the start is drawn from the benchmarks' start distribution with the env's
  generator, so the same seed gives the same start and the same observation;
  reset(options={"start_joints": q}) starts at q instead

info: error_px, true_error_px (ground truth), converged, lost (why a dot was lost, or None).
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from uvs_core.records import Features, Frame
from uvs_core.resources import Resources

from ..sapien_sim import SapienArm, SapienCamera
from ..sapien_sim.arm import SapienArmConfig
from ..sapien_sim.camera import SapienCameraConfig
from ..sapien_sim.geometry.scenario import (
    PAPER_DESIRED_JOINTS,
    StartDistribution,
    random_start,
    scenario_truth,
)
from ..white_blobs import WhiteBlobs
from ..white_blobs.config import WhiteBlobsConfig

# supersample 1: ~4x cheaper renders than the examples' 2, centroids still within ~0.04 px
DEFAULT_CAMERA: dict[str, Any] = {"supersample": 1}


class FourDotsEnv(gymnasium.Env[dict[str, Any], np.ndarray]):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, render_mode: str | None = None, max_steps: int = 500, tolerance_px: float = 0.5,
                 control_period_s: float = 0.02, starts: dict | None = None, arm: dict | None = None,
                 camera: dict | None = None, features: dict | None = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: {render_mode!r} is not one of {self.metadata['render_modes']}")
        if max_steps < 1 or tolerance_px <= 0 or control_period_s <= 0:
            raise ValueError(f"max_steps >= 1, tolerance_px > 0 and control_period_s > 0, got {max_steps}, "
                             f"{tolerance_px}, {control_period_s}")
        self.render_mode, self.max_steps = render_mode, max_steps
        self.tolerance_px, self.control_period_s = tolerance_px, control_period_s
        self.starts = StartDistribution(**(starts or {}))
        arm_config = SapienArmConfig(**(arm or {}))
        camera_config = SapienCameraConfig(**(DEFAULT_CAMERA | (camera or {})))
        self._geometry, self._truth = scenario_truth(arm_config.world, camera_config.intrinsics)
        self._resources = Resources()
        self.arm, self.camera = SapienArm(arm_config), SapienCamera(camera_config)
        self.features = WhiteBlobs(WhiteBlobsConfig(**(features or {})))
        try:
            self.arm.connect(self._resources)  # creates the SAPIEN world, closed with the resources
            self.camera.connect(self._resources)
            self.f_star = self._teach_goal()
        except BaseException:
            self.close()
            raise
        n, m = self.arm.n_joints, self.f_star.size
        limits = self.arm.velocity_limits.astype(np.float32)
        self.action_space = spaces.Box(-limits, limits, shape=(n,), dtype=np.float32)
        image_max = np.tile([camera_config.width, camera_config.height], m // 2).astype(np.float32)
        joint_range = self.arm.position_limits.astype(np.float32)
        self.observation_space = spaces.Dict({
            "features": spaces.Box(np.zeros(m, np.float32), image_max, shape=(m,), dtype=np.float32),
            "joints": spaces.Box(joint_range[:, 0], joint_range[:, 1], shape=(n,), dtype=np.float32),
        })
        self._f = self.f_star.copy()
        self._q = np.zeros(n)
        self._frame: Frame | None = None
        self._steps = 0

    def _teach_goal(self) -> np.ndarray:
        self.arm.place(PAPER_DESIRED_JOINTS)
        self.features.reset()
        features = self._measure()
        if not features.all_valid:
            raise RuntimeError(f"FourDotsEnv: the goal image at the desired joints lacks a dot: {features.lost_reason}")
        self._goal_truth = self.arm.ground_truth().features
        return features.f.copy()

    def _measure(self) -> Features:
        self._frame = self.camera.read()
        return self.features.extract(self._frame)

    def _observation(self) -> dict[str, np.ndarray]:
        space = self.observation_space
        assert isinstance(space, spaces.Dict)
        features, joints = space["features"], space["joints"]
        assert isinstance(features, spaces.Box) and isinstance(joints, spaces.Box)
        return {"features": np.clip(self._f, features.low, features.high).astype(np.float32),
                "joints": np.clip(self._q, joints.low, joints.high).astype(np.float32)}

    def _observe(self) -> Features:
        features = self._measure()
        valid = np.repeat(features.valid, 2)
        self._f = np.where(valid, features.f, self._f)  # a lost dot keeps its last seen position
        self._q = self.arm.read_state().q
        return features

    def _info(self, features: Features) -> dict[str, Any]:
        error = float(np.linalg.norm(self.f_star - self._f))
        truth = self.arm.ground_truth()
        return {"error_px": error, "converged": features.all_valid and error < self.tolerance_px,
                "lost": None if features.all_valid else (features.lost_reason or "a dot was not found"),
                "true_error_px": float(np.linalg.norm(self._goal_truth - truth.features))}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "start_joints" in options:
            start = np.asarray(options["start_joints"], dtype=float)
        else:
            start = random_start(self._geometry, self._truth, self.np_random, PAPER_DESIRED_JOINTS, self.starts)
        self.arm.place(start)
        self.features.reset()
        self._f = self.f_star.copy()
        self._steps = 0
        features = self._observe()
        return self._observation(), self._info(features)

    def step(self, action: np.ndarray):
        bounds = self.action_space
        assert isinstance(bounds, spaces.Box)
        self.arm.send_velocity(np.clip(np.asarray(action, dtype=float), bounds.low, bounds.high))
        self.arm.advance(self.control_period_s)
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
        """Stop the arm and close the SAPIEN world."""
        for stage in (self.camera, self.arm):
            if stage.is_connected:
                stage.close()
        self._resources.close()
