"""What white_blobs would measure of the four dots, without pixels: the projected discs'
area centroids, and the visibility rules of a rendered frame (a dot cut by the image border,
behind the camera or nearer than the near clipping plane is lost, with a reason)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sapien_sim.geometry.camera_spec import CameraSpec
from ..sapien_sim.geometry.disc_image import DiscImages, disc_images
from ..sapien_sim.geometry.projection import DotTarget, TruthModel

# white_blobs' default border_margin_px: a blob with a pixel this close to the edge is clipped.
BORDER_MARGIN_PX = 2.0


def dot_images(truth: TruthModel, q: np.ndarray, target: DotTarget | None = None) -> DiscImages:
    """The four dots' images at joint positions q (n,), rad, through truth.intrinsics, of
    `target` (default: truth.target)."""
    assert truth.intrinsics is not None, "the camera mounts its intrinsics first"
    target = target if target is not None else truth.target
    if truth.fixed_camera is not None:  # eye-to-hand: the world's plate, carried by the tool
        centers = truth.points_in_camera(q)
        normal = truth.board_normal_in_camera(q)
    else:  # the board (where it was at capture, when it moves), seen from the hand
        T = truth.cam2world(q)
        R = T[:3, :3]
        centers = (target.centers_world - T[:3, 3]) @ R
        normal = R.T @ target.board_pose[:3, 2]  # the board's up, in the optical frame
    radii = target.radii
    return disc_images(centers, np.tile(normal, (len(centers), 1)), radii, truth.intrinsics)


@dataclass(frozen=True)
class Visibility:
    """valid (N,) bool and, per lost dot, the reason (None for a visible one)."""

    valid: np.ndarray
    reasons: list[str | None]

    @property
    def lost_reason(self) -> str | None:
        lines = [reason for reason in self.reasons if reason is not None]
        return "; ".join(lines) if lines else None


def visibility(images: DiscImages, camera: CameraSpec) -> Visibility:
    """Which dots a rendered frame would show whole: in front of the near plane and with their
    ellipse at least BORDER_MARGIN_PX inside the image (white_blobs' border test)."""
    K, reasons = camera.intrinsics, []
    rows = zip(images.nearest_m.tolist(), images.box.tolist(), images.centroid.tolist(), strict=True)
    for k, (nearest, box, (u, v)) in enumerate(rows):
        if nearest <= 0:
            reasons.append(f"dot {k + 1} is behind the camera")
        elif nearest < camera.near_m:
            reasons.append(f"dot {k + 1} is nearer than the near clipping plane ({camera.near_m} m)")
        elif box[2] < 0 or box[3] < 0 or box[0] > K.width or box[1] > K.height:
            reasons.append(f"dot {k + 1} is outside the image at ({u:.1f}, {v:.1f})")
        elif (box[0] < BORDER_MARGIN_PX or box[1] < BORDER_MARGIN_PX or box[2] > K.width - BORDER_MARGIN_PX
              or box[3] > K.height - BORDER_MARGIN_PX):
            reasons.append(f"dot {k + 1} touches the image border at ({u:.1f}, {v:.1f})")
        else:
            reasons.append(None)
    return Visibility(np.array([reason is None for reason in reasons]), reasons)
