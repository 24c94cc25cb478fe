"""RenderedImageConfig: the options of a simulated camera's image, and the CameraSpec they give."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from uvs_core.stages import StageConfig

from .geometry.camera_spec import DEFAULT_INTRINSICS, CameraSpec, Intrinsics


class RenderedImageConfig(StageConfig):
    """The image a simulated camera renders (shared by sapien_camera and sapien_mirror_camera)."""

    width: int = Field(default=DEFAULT_INTRINSICS.width, ge=16, le=4096, description="image width, px")
    height: int = Field(default=DEFAULT_INTRINSICS.height, ge=16, le=4096, description="image height, px")
    focal_px: float = Field(default=DEFAULT_INTRINSICS.fx, gt=0, description="focal length fx = fy, px")
    supersample: int = Field(default=2, ge=1, le=4, description="render k*W x k*H and box-filter down: anti-aliasing "
                             "(2: ~0.016 px centroid noise at ~40 ms a frame on a CPU; 1: ~0.04 px, ~8 ms)")
    near_m: float = Field(default=0.01, gt=0, description="near clipping distance, m")
    far_m: float = Field(default=10.0, gt=0, description="far clipping distance, m")
    render_process: Literal["auto", "always", "never"] = Field(default=
        "auto", description="render in a child process: 'auto' in the realtime schedule (SAPIEN keeps the GIL "
        "for a whole render, 10-45 ms, which would stall the controller thread), 'always', or 'never'")

    @model_validator(mode="after")
    def _near_before_far(self):
        if self.near_m >= self.far_m:
            raise ValueError(f"near_m ({self.near_m}) must be less than far_m ({self.far_m})")
        return self

    @property
    def intrinsics(self) -> Intrinsics:
        return Intrinsics(self.width, self.height, self.focal_px, self.focal_px)

    @property
    def camera_spec(self) -> CameraSpec:
        return CameraSpec(self.intrinsics, self.supersample, self.near_m, self.far_m)

    def mount_on(self, world) -> None:
        """Mount this camera on a SimWorld's optical-frame link."""
        world.mount_camera(self.camera_spec)
        if self.render_process == "always":
            world.offload_rendering()

    def offload_on(self, world) -> None:
        """The schedule asks for renders that do not hold this process's GIL (see OffloadableRendering)."""
        if self.render_process != "never":
            world.offload_rendering()
