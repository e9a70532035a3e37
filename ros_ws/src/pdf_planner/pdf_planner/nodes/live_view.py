"""A live view of a running mission for Foxglove: a Foxglove WebSocket server (the maintained
`foxglove-sdk`; foxglove_bridge is not available as a wheel) that carries the visualizer's
topics as they are published, CDR with their ros2msg schemas, and simulated time.

In Foxglove: Open connection, Foxglove WebSocket, ws://HOST:PORT (docs/foxglove_layout.json
arranges the panels). Run the mission at a pace a person can follow, e.g.
`scripts/run_mission.sh --live-view 8765 --max-real-time-factor 10`.
"""
from __future__ import annotations

from typing import Any

import foxglove
from rclpy.serialization import serialize_message

from pdf_planner.bag import message_definition


class LiveView:
    """The WebSocket server and one channel per topic, created on a topic's first message."""

    def __init__(self, *, host: str, port: int) -> None:
        """Serve on host:port (port 0: any free port, see `port`)."""
        self.server = foxglove.start_server(name='pdf_planner', host=host, port=port,
                                            capabilities=[foxglove.Capability.Time])
        self.channels: dict[str, foxglove.Channel] = {}

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self.server.port)

    def log(self, topic: str, type_name: str, msg: Any, time_ns: int) -> None:
        """Send msg (a ROS message of type_name, e.g. geometry_msgs/msg/PoseArray) on topic,
        logged at simulated time time_ns."""
        self.log_cdr(topic, type_name, None, serialize_message(msg), time_ns)

    def log_cdr(self, topic: str, type_name: str, definition: str | None, data: bytes,
                time_ns: int) -> None:
        """Send a CDR payload of type_name on topic (definition: its ros2msg text, by default
        the installed one's), logged at simulated time time_ns."""
        channel = self.channels.get(topic)
        if channel is None:
            text = message_definition(type_name) if definition is None else definition
            channel = foxglove.Channel(topic, message_encoding='cdr', schema=foxglove.Schema(
                name=type_name, encoding='ros2msg', data=text.encode('utf-8')))
            self.channels[topic] = channel
        channel.log(data, log_time=time_ns)

    def advance(self, time_ns: int) -> None:
        """Tell the clients the simulated time."""
        self.server.broadcast_time(time_ns)

    def close(self) -> None:
        """Stop the server."""
        self.server.stop()
