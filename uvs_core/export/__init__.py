"""`uvs export RUN_DIR --format mcap|rosbag2`: a run directory as ROS 2 messages, in an MCAP file
(Foxglove, `ros2 bag` with the mcap plugin) or a rosbag2 directory (sqlite3 storage), written
without ROS: rosbags' type store builds and CDR-serialises the messages. Needs the `export`
extra. Topics and types: messages.py and docs/view-export-gym.md."""

from __future__ import annotations

from ..errors import DependencyNotInstalled

INSTALL_HINT = "pip install 'uvs[export]' (in the uvs checkout: pip install -e '.[export]')"


def require(module: str) -> None:
    """Import `module` or raise DependencyNotInstalled naming the extra."""
    try:
        __import__(module)
    except ImportError as exc:
        raise DependencyNotInstalled(f"uvs export needs rosbags and mcap, the `export` extra: {INSTALL_HINT} "
                                     f"({exc})") from None
