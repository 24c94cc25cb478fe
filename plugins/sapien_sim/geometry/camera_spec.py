"""What a simulated camera is, without SAPIEN: pinhole intrinsics, and the camera spec (intrinsics,
supersampling, clipping planes) that travels as one value from a camera's options to the renderer,
in this process or, as JSON, in the render child."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole camera with pixel-centre convention: pixel (row i, col j) is centred at
    (j + 0.5, i + 0.5), so u = fx X/Z + cx with cx = W/2, cy = H/2."""

    width: int
    height: int
    fx: float
    fy: float

    @property
    def cx(self) -> float:
        return self.width / 2

    @property
    def cy(self) -> float:
        return self.height / 2

    @property
    def matrix(self) -> np.ndarray:
        """K, shape (3, 3)."""
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    @property
    def fovy_rad(self) -> float:
        return 2 * math.atan(self.height / 2 / self.fy)


# sapien_camera's default image: 640 x 480 px, fx = fy = 600 px.
DEFAULT_INTRINSICS = Intrinsics(640, 480, 600.0, 600.0)


@dataclass(frozen=True)
class CameraSpec:
    """A camera to render: intrinsics, supersample (k: render k W x k H and box-filter down) and
    the near and far clipping distances, m."""

    intrinsics: Intrinsics
    supersample: int
    near_m: float
    far_m: float

    def as_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict) -> "CameraSpec":
        return cls(**{**data, "intrinsics": Intrinsics(**data["intrinsics"])})
