"""The render child: `python -m uvs_plugins.sapien_sim.render_child`, started by RenderProcess
(render_process.py, which describes the protocol). It builds a kinematic copy of the parent's
world (physics never steps) and renders it at each joint vector the parent sends."""

from __future__ import annotations

import argparse
import os
import signal
from multiprocessing.connection import Connection

import numpy as np

from .geometry.camera_spec import CameraSpec
from .geometry.world_config import WorldConfig
from .render_process import ERROR, IMAGE, READY, RENDER_NICENESS, STOP, parse_scene_request
from .world import SimWorld


def serve(conn: Connection, world_config: WorldConfig, camera: CameraSpec) -> None:
    """The child's loop. Ctrl-C reaches the whole process group: the parent decides when to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.nice(RENDER_NICENESS)
    try:  # a kinematic copy of the parent's world: physics never steps, the robot is put at each q
        world = SimWorld(world_config)
        world.mount_camera(camera)
    except Exception as exc:  # noqa: BLE001 - reported to the parent, which raises
        conn.send_bytes(ERROR + f"cannot build the scene: {exc}".encode())
        return
    conn.send_bytes(READY)
    while True:
        try:
            request = conn.recv_bytes()
        except EOFError:  # the parent is gone
            return
        if request == STOP:
            return
        try:
            world.place_as_held(np.frombuffer(request, dtype=np.float32))
            grey, _ = world.render()
        except Exception as exc:  # noqa: BLE001
            conn.send_bytes(ERROR + f"{type(exc).__name__}: {exc}".encode())
            continue
        conn.send_bytes(IMAGE + np.ascontiguousarray(grey).tobytes())


def main() -> None:
    parser = argparse.ArgumentParser(description="uvs: render a SAPIEN scene for a parent process (internal)")
    parser.add_argument("--fd", type=int, required=True, help="the socket to the parent")
    parser.add_argument("--scene", required=True, help="JSON: world options and camera spec")
    args = parser.parse_args()
    serve(Connection(args.fd), *parse_scene_request(args.scene))


if __name__ == "__main__":
    main()
