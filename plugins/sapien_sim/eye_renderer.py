"""The eye-in-hand image, supersampled only where it matters.

The trivial shader draws flat colours without anti-aliasing, so sub-pixel centroids need a
supersampled render (k x k samples per pixel, box-filtered). Rendering the whole frame at k x
costs k^2 as much (on a CPU at 640 x 480, k = 2: ~60 ms a frame on one thread against ~15 ms),
yet only the white dots have edges whose sub-pixel position anyone measures: the rest of the
image is dark, flat board, floor and robot.

So each frame is rendered at 1x, the bright regions are found in it, and each is rendered again
at k x through a small window camera: the same optical frame and focal length, its principal
point shifted so that its pixels are exactly the full k x render's pixels there (same sample
grid), then box-filtered and pasted over the 1x image. Inside the windows the image equals a
full k x render; outside them it is the 1x render, which has no bright edge (a bright region
too large or too many of them for the windows makes the frame fall back to one full k x render).
A marker target is many bright regions close together (its margin and white cells): a renderer
given `union_window_px` then tries one window over all of them, the smallest of UNION_SIDES_PX
(and `union_window_px` itself) that holds them, before the full render: a render costs about its
pixel count, and a tag far away needs a fraction of the largest window.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np

from . import scene_setup
from .geometry.camera_spec import CameraSpec, Intrinsics

BRIGHT_LEVEL = 200  # the dots are white (255); the light-grey robot links (~165) and the rest stay below
WINDOW_PX = 80  # side of a window at 1x; a dot up to ~40 px in radius fits with the margin
WINDOW_MARGIN_PX = 8  # around a bright region's box: its anti-aliased rim and a background ring
MAX_WINDOWS = 8
UNION_SIDES_PX = (120, 160)  # the smaller union windows, at 1x, tried before union_window_px


class EyeRenderer:
    """Renders the grey (H, W) uint8 image of a camera mounted on `link_entity`."""

    def __init__(self, sapien, scene, link_entity, camera: CameraSpec, union_window_px: int = 0):
        self.scene, self.camera = scene, camera
        self.intrinsics, self.k = camera.intrinsics, camera.supersample
        mount = lambda spec: scene_setup.mount_camera(sapien, scene, link_entity, spec)  # noqa: E731
        self.base = mount(replace(camera, supersample=1))
        self.full = mount(camera) if self.k > 1 else None
        self.window_size = Intrinsics(WINDOW_PX, WINDOW_PX, self.intrinsics.fx, self.intrinsics.fy)
        windowed = self.k > 1 and min(self.intrinsics.width, self.intrinsics.height) >= WINDOW_PX
        window = replace(camera, intrinsics=self.window_size)
        self.windows = [mount(window) for _ in range(MAX_WINDOWS)] if windowed else []
        fits = 0 < union_window_px <= min(self.intrinsics.width, self.intrinsics.height)
        sides = [side for side in UNION_SIDES_PX if side < union_window_px] + [union_window_px]
        self.unions = [(size, mount(replace(camera, intrinsics=size)))
                       for size in (Intrinsics(side, side, self.intrinsics.fx, self.intrinsics.fy) for side in sides)
                       ] if windowed and fits else []
        self.full_renders = 0  # frames that fell back to one full k x render
        self.last_union_px: int | None = None  # the side of the union window of the last frame (None: none)

    def render(self) -> np.ndarray:
        """The current scene, already updated by the caller's physics or set_qpos."""
        self.scene.update_render()
        image = self._picture(self.base, 1, self.intrinsics)
        if self.k == 1:
            return image
        corners = window_corners(image, self.intrinsics) if self.windows else None
        if corners is None:
            return self._render_union(image)
        # one window per bright region: with fewer regions than windows, the rest stay unused
        for camera, (x0, y0) in zip(self.windows, corners, strict=False):
            # full k x camera: cx = k W / 2; the window's pixel (0, 0) is the full one's (k x0, k y0)
            camera.set_principal_point(self.k * (self.intrinsics.cx - x0), self.k * (self.intrinsics.cy - y0))
            camera.take_picture()
        for camera, (x0, y0) in zip(self.windows, corners, strict=False):
            image[y0:y0 + WINDOW_PX, x0:x0 + WINDOW_PX] = scene_setup.picture_to_grey(
                camera.get_picture("Color"), self.k, self.window_size)
        return image

    def _render_union(self, image: np.ndarray) -> np.ndarray:
        """The smallest union window over every bright region pasted on the 1x image, else the full
        k x render."""
        self.last_union_px = None
        box = bright_box(image) if self.unions else None
        for size, camera in self.unions:
            corner = union_corner(box, self.intrinsics, size.width) if box is not None else None
            if corner is not None:
                x0, y0 = corner
                camera.set_principal_point(self.k * (self.intrinsics.cx - x0), self.k * (self.intrinsics.cy - y0))
                image[y0:y0 + size.height, x0:x0 + size.width] = self._picture(camera, self.k, size)
                self.last_union_px = size.width
                return image
        self.full_renders += 1
        return self.render_full()

    def render_full(self) -> np.ndarray:
        """The whole frame at k x, box-filtered: what the windows reproduce where they are."""
        return self._picture(self.full, self.k, self.intrinsics) if self.full is not None else self.render()

    @staticmethod
    def _picture(camera, k: int, size: Intrinsics) -> np.ndarray:
        camera.take_picture()
        return scene_setup.picture_to_grey(camera.get_picture("Color"), k, size)


def window_corners(image: np.ndarray, intrinsics: Intrinsics) -> list[tuple[int, int]] | None:
    """Top-left corners (x0, y0) of windows covering every bright region with its margin, or
    None if some region does not fit a window or there are more regions than windows."""
    count, _, stats, _ = cv2.connectedComponentsWithStats((image >= BRIGHT_LEVEL).astype(np.uint8), connectivity=8)
    if count - 1 > MAX_WINDOWS:
        return None
    corners = []
    for x, y, w, h, _ in stats[1:]:
        if max(w, h) + 2 * WINDOW_MARGIN_PX > WINDOW_PX:
            return None
        # centred on the region, kept inside the image (a window is never cut by the border)
        x0 = int(np.clip(x + w // 2 - WINDOW_PX // 2, 0, intrinsics.width - WINDOW_PX))
        y0 = int(np.clip(y + h // 2 - WINDOW_PX // 2, 0, intrinsics.height - WINDOW_PX))
        corners.append((x0, y0))
    return corners


def bright_box(image: np.ndarray) -> tuple[int, int, int, int] | None:
    """The box (x0, y0, x1, y1) around every bright pixel, or None if there is none."""
    rows, cols = np.nonzero(image >= BRIGHT_LEVEL)
    if rows.size == 0:
        return None
    return int(cols.min()), int(rows.min()), int(cols.max()) + 1, int(rows.max()) + 1


def union_corner(box: tuple[int, int, int, int], intrinsics: Intrinsics, side: int) -> tuple[int, int] | None:
    """Top-left corner (x0, y0) of one side x side window over the bright box with its margin, or
    None if it does not fit in one."""
    x, y, x1, y1 = box
    if max(x1 - x, y1 - y) + 2 * WINDOW_MARGIN_PX > side:
        return None
    x0 = int(np.clip((x + x1) // 2 - side // 2, 0, intrinsics.width - side))
    y0 = int(np.clip((y + y1) // 2 - side // 2, 0, intrinsics.height - side))
    return x0, y0
