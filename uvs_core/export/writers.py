"""The two containers: an MCAP file (ROS 2 profile: ros2msg schemas, CDR messages) and a rosbag2
directory (sqlite3 storage, metadata version 8)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any, Literal

from .messages import TOPICS, Message

ROSBAG2_VERSION: Literal[8] = 8  # the older of the two rosbags writes


def write_mcap(path: Path, messages: Iterable[Message], typestore: Any) -> int:
    from mcap.writer import Writer
    written = 0
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="uvs")
        schemas: dict[str, int] = {}
        channels: dict[str, int] = {}
        for message in messages:
            msgtype = TOPICS[message.topic]
            if msgtype not in schemas:
                text, _ = typestore.generate_msgdef(msgtype, ros_version=2)
                schemas[msgtype] = writer.register_schema(name=msgtype, encoding="ros2msg", data=text.encode())
            if message.topic not in channels:
                channels[message.topic] = writer.register_channel(message.topic, "cdr", schemas[msgtype])
            data = bytes(typestore.serialize_cdr(message.message, msgtype))
            writer.add_message(channels[message.topic], log_time=message.time_ns, data=data,
                               publish_time=message.time_ns)
            written += 1
        writer.finish()
    return written


def write_rosbag2(path: Path, messages: Iterable[Message], typestore: Any) -> int:
    from rosbags.rosbag2 import Writer
    written = 0
    with Writer(path, version=ROSBAG2_VERSION) as writer:
        connections: dict[str, Any] = {}
        for message in messages:
            msgtype = TOPICS[message.topic]
            if message.topic not in connections:
                connections[message.topic] = writer.add_connection(message.topic, msgtype, typestore=typestore)
            writer.write(connections[message.topic], message.time_ns, typestore.serialize_cdr(message.message, msgtype))
            written += 1
    return written


WRITERS = {"mcap": write_mcap, "rosbag2": write_rosbag2}
