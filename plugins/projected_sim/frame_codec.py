"""A projected frame's content: the measured points written into the image's bytes.

The core passes frames through the camera-fault wrapper (which builds new Frames from the image
alone) and compares consecutive images bit for bit to spot a frozen sensor, so the points travel
in the image: two frames are equal exactly when their measurements are (an arm at rest gives
the same image, as a renderer's does), and a dropped, frozen or late frame carries the points
of the frame it repeats. The image has the camera's size (the core reads the image size from it).
"""

from __future__ import annotations

import numpy as np

MAGIC = b"UVSP"
HEADER = np.dtype([("magic", "S4"), ("points", "<u2"), ("reason_bytes", "<u2")])


def encode(f: np.ndarray, valid: np.ndarray, reason: str | None, width: int, height: int) -> np.ndarray:
    """A (height, width) uint8 image holding f (2N,) px, valid (N,) and the reason (cut to fit)."""
    room = width * height - HEADER.itemsize - f.size * 8 - valid.size
    text = (reason or "").encode()[:max(0, min(room, 65535))]
    header = np.array([(MAGIC, valid.size, len(text))], HEADER).tobytes()
    payload = header + np.asarray(f, "<f8").tobytes() + np.asarray(valid, np.uint8).tobytes() + text
    if len(payload) > width * height:
        raise ValueError(f"a {width}x{height} image cannot hold {valid.size} points")
    image = np.zeros((height, width), np.uint8)
    image.reshape(-1)[:len(payload)] = np.frombuffer(payload, np.uint8)
    return image


def decode(image: np.ndarray) -> tuple[np.ndarray, np.ndarray, str | None]:
    """(f (2N,), valid (N,), reason) from an encoded image; ValueError if it holds none."""
    flat = np.ascontiguousarray(image).reshape(-1)
    if image.dtype != np.uint8 or flat.size < HEADER.itemsize:
        raise ValueError("not a projected frame")
    header = np.frombuffer(flat[:HEADER.itemsize].tobytes(), HEADER)[0]
    if header["magic"] != MAGIC:
        raise ValueError("not a projected frame (its pixels were changed, or it was not made by projected_camera)")
    n, text = int(header["points"]), int(header["reason_bytes"])
    start = HEADER.itemsize
    f = np.frombuffer(flat[start:start + 16 * n].tobytes(), "<f8").astype(np.float64)
    valid = flat[start + 16 * n:start + 17 * n].astype(bool)
    reason = flat[start + 17 * n:start + 17 * n + text].tobytes().decode(errors="replace") or None
    return f, valid, reason
