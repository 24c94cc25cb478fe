"""Where a recording goes: a viewer (`live`) and/or an .rrd file (`save`).

A live view on a machine with a display spawns rerun's viewer (the one rerun-sdk installs), or
streams to the one already listening on the port. Without a display (a robot's computer over
ssh, CI) it serves the recording over gRPC instead, keeping all of it in memory, so a viewer can
connect at any time: `rerun --connect rerun+http://localhost:PORT/proxy`. The server listens on
127.0.0.1 unless told another address (the camera images and the robot's state are for whoever
runs the cell): from another machine, through `ssh -L PORT:localhost:PORT HOST`.
"""

from __future__ import annotations

import ipaddress
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import import_rerun
from .logger import blueprint

DEFAULT_PORT = 9876  # rerun's own default
DEFAULT_BIND = "127.0.0.1"  # this machine only (rerun's own default is every interface)
SERVER_MEMORY_LIMIT = "2GiB"


def has_display() -> bool:
    return sys.platform in ("darwin", "win32") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


@dataclass
class OpenRecording:
    recording: Any
    served_at: str | None  # the URL a viewer connects to, when served
    where: list[str]  # for the user: where the recording goes

    def close(self) -> None:
        """Flush everything to the sinks; stops a served recording's server."""
        self.recording.flush()
        self.recording.disconnect()


def bind_address(text: str) -> str:
    """The IP address a served recording listens on, as given; ValueError naming it otherwise."""
    try:
        return str(ipaddress.ip_address(text))
    except ValueError:
        raise ValueError(f"not an IP address: {text!r} (e.g. 127.0.0.1, this machine only, or 0.0.0.0, every "
                         "interface)") from None


def served_hint(uri: str, bind: str, port: int) -> str:
    """How to reach a served recording from where the user is, for the line printed at start."""
    if ipaddress.ip_address(bind).is_loopback:
        return (f"served at {uri}, this machine only (no display here): connect a viewer with `rerun --connect "
                f"{uri}`; from another machine, forward the port with `ssh -L {port}:localhost:{port} HOST` and "
                f"connect to rerun+http://localhost:{port}/proxy")
    return (f"served at {uri} to every machine that can reach {bind} (no display here): connect a viewer with "
            f"`rerun --connect rerun+http://HOST:{port}/proxy`")


def open_recording(name: str, *, live: bool, save: Path | None, port: int = DEFAULT_PORT,
                   bind: str = DEFAULT_BIND) -> OpenRecording:
    if not live and save is None:
        raise ValueError("open_recording: give live=True, a save path, or both")
    rr = import_rerun()
    recording = rr.RecordingStream("uvs", recording_id=name)
    recording.set_log_time_enabled(False)  # only the run's own clocks: the same recording every time
    recording.set_log_tick_enabled(False)
    sinks: list[Any] = []
    where: list[str] = []
    served_at = None
    if save is not None:
        save.parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(str(save)))
        where.append(f"file {save}")
    if live and has_display():
        recording.spawn(port=port, connect=False)
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        sinks.append(rr.GrpcSink(url))
        where.append(f"viewer at {url}")
    elif live:
        server = rr.GrpcServerSink(bind_ip=bind_address(bind), port=port, server_memory_limit=SERVER_MEMORY_LIMIT)
        sinks.append(server)
        served_at = server.uri
        where.append(served_hint(served_at, bind, port))
    recording.set_sinks(*sinks, default_blueprint=blueprint(rr))
    return OpenRecording(recording, served_at, where)
