"""Rendering in a child process, for the realtime schedule.

SAPIEN's take_picture keeps the GIL for the whole render (10-45 ms on a CPU), so a camera thread
that renders in-process stalls the controller thread of the same process by as much: far over
a 50 Hz loop's jitter budget. Here a child process builds its own copy of the scene (same
WorldConfig, so the same robot, board and dots) and renders it at the joint positions the parent
sends; the parent's camera thread waits on a socket, which releases the GIL, for the picture.

This module is the parent's end and the protocol; render_child.py is the child's end. The child
is `python -m uvs_plugins.sapien_sim.render_child` (not multiprocessing's spawn,
which re-imports the parent's __main__ and so breaks in scripts without a main guard). It talks
over a socket pair with multiprocessing's length-prefixed messages, one request at a time: the
parent sends the float32 joint positions, the child answers b"I" + the grey (H, W) uint8 image
(300 kB at 640 x 480: a fraction of a millisecond to copy) or b"E" + a UTF-8 error message, after
which the parent raises; b"R" once the scene is built. b"" from the parent (or the parent's end
closing) stops the child.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from multiprocessing.connection import Connection

import numpy as np

from uvs_core.errors import DeviceError

from .geometry.camera_spec import CameraSpec
from .geometry.world_config import WorldConfig

READY_TIMEOUT_S = 60.0  # spawn, import sapien, build the scene
RENDER_TIMEOUT_S = 10.0
STOP = b""
# On a small machine the renderer would otherwise take the CPU from the control loop's threads; a
# camera that delivers a frame a little later is the lesser harm (measured: docs/realtime.md). So
# software rendering (Mesa lavapipe: a thread per core unless LP_NUM_THREADS says) gets one thread.
RENDER_NICENESS = 19
SOFTWARE_RENDER_THREADS = "1"
READY, IMAGE, ERROR = b"R", b"I", b"E"  # tags of the child's answers
CHILD_MODULE = "uvs_plugins.sapien_sim.render_child"


class RenderProcess:
    """A child process that renders `world_config`'s scene from its `camera_link` at any q."""

    def __init__(self, world_config: WorldConfig, camera: CameraSpec):
        self.intrinsics = camera.intrinsics
        parent_end, child_end = socket.socketpair()
        command = [sys.executable, "-m", CHILD_MODULE, "--fd", str(child_end.fileno()),
                   "--scene", scene_request(world_config, camera)]
        self._process = None
        self._conn = Connection(parent_end.detach())
        try:
            env = {"LP_NUM_THREADS": SOFTWARE_RENDER_THREADS, **os.environ}  # the user's setting wins
            self._process = subprocess.Popen(command, pass_fds=[child_end.fileno()], stdin=subprocess.DEVNULL,
                                             stdout=subprocess.DEVNULL, env=env)
            child_end.close()
            self._answer(READY_TIMEOUT_S, "start", READY)
        except BaseException:
            child_end.close()
            self.close()
            raise

    @property
    def pid(self) -> int | None:
        return self._process.pid if self._process is not None else None

    def render(self, q: np.ndarray) -> np.ndarray:
        """The grey image (H, W) uint8 of the scene with the arm at q (n,), rad."""
        try:
            self._conn.send_bytes(np.asarray(q, dtype=np.float32).tobytes())
        except OSError:
            raise self._died("render") from None
        picture = self._answer(RENDER_TIMEOUT_S, "render", IMAGE)
        shape = (self.intrinsics.height, self.intrinsics.width)
        return np.frombuffer(picture, dtype=np.uint8).reshape(shape).copy()  # writable, like an inline render

    def _answer(self, timeout_s: float, what: str, expected: bytes) -> bytes:
        """The payload of the child's answer tagged `expected`; DeviceError for anything else."""
        try:
            message = self._conn.recv_bytes() if self._conn.poll(timeout_s) else None
        except (EOFError, OSError):
            raise self._died(what) from None
        if message is None:
            raise DeviceError(f"sapien_camera: the render process did not answer within {timeout_s:.0f} s ({what})")
        tag, payload = message[:1], message[1:]
        if tag == ERROR:
            raise DeviceError(f"sapien_camera: render process: {payload.decode(errors='replace')}")
        if tag != expected:
            raise DeviceError(f"sapien_camera: render process: unexpected answer {message[:20]!r} to {what}")
        return payload

    def _died(self, what: str) -> DeviceError:
        return DeviceError(f"sapien_camera: the render process died during {what} "
                           f"(exit code {self._process.poll() if self._process else None}; its stderr is above)")

    def close(self) -> None:
        """Stop the child (politely, then by force); safe to call twice."""
        if self._process is not None and self._process.poll() is None:
            try:
                self._conn.send_bytes(STOP)
                self._process.wait(5.0)
            except (OSError, subprocess.TimeoutExpired):
                self._process.kill()
                self._process.wait(5.0)
        self._conn.close()


def scene_request(world_config: WorldConfig, camera: CameraSpec) -> str:
    """The child's --scene argument: the world's options and the camera spec, as JSON."""
    return json.dumps({"world": world_config.model_dump(mode="json"), "camera": camera.as_json()})


def parse_scene_request(text: str) -> tuple[WorldConfig, CameraSpec]:
    scene = json.loads(text)
    return WorldConfig(**scene["world"]), CameraSpec.from_json(scene["camera"])
