"""A live view of a running mission for Foxglove: a Foxglove WebSocket server (the maintained
`foxglove-sdk`; foxglove_bridge is not available as a wheel) that carries the visualizer's
topics as they are published, CDR with their ros2msg schemas, and simulated time.

A latched topic (see `is_latched`: /viz/map, published only when the map changes) is latched
here too: a client that subscribes to it gets its latest message at once, whenever it joins, so
that Foxglove opened mid-mission still draws W and the obstacles. Other topics carry only the
messages published after the subscription.

In Foxglove: Open connection, Foxglove WebSocket, ws://HOST:PORT (docs/foxglove_layout.json
arranges the panels). Run the mission at a pace a person can follow, e.g.
`scripts/run_mission.sh --live-view 8765 --max-real-time-factor 10`.
"""
from __future__ import annotations

import threading

import foxglove
from foxglove.websocket import ChannelView, Client, ServerListener
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile

from pdf_planner.bag import message_definition


def is_latched(qos: QoSProfile) -> bool:
    """Whether a publisher of qos is latched, as topics.LATCHED: transient-local keeping the last
    message only, which a late ROS subscriber gets and nothing older. Deeper transient-local
    histories are not state but backlog (topics.SCENE keeps 50 scenes for the recorder's
    discovery; /viz/goal_pdf is one, its next snapshot by default at most 60 simulated s on)."""
    return (qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
            and qos.history == HistoryPolicy.KEEP_LAST and qos.depth == 1)


class LiveView(ServerListener):
    """The WebSocket server (in a foxglove Context of its own) and one channel per topic, created
    on a topic's first message; the server's listener, which serves latched topics."""

    def __init__(self, *, host: str, port: int) -> None:
        """Serve on host:port (port 0: any free port, see `port`)."""
        self.channels: dict[str, foxglove.Channel] = {}
        self.lock = threading.Lock()
        self.latest: dict[int, tuple[foxglove.Channel, bytes, int]] = {}
        """The latest message (channel, CDR payload, log time) of each latched channel by id,
        which the server's thread reads when a client subscribes."""
        self.context = foxglove.Context()
        self.server = foxglove.start_server(name='pdf_planner', host=host, port=port,
                                            capabilities=[foxglove.Capability.Time],
                                            server_listener=self, context=self.context)

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self.server.port)

    def log_cdr(self, topic: str, type_name: str, definition: str | None, data: bytes,
                time_ns: int, *, latched: bool = False) -> None:
        """Send a CDR payload of type_name on topic (definition: its ros2msg text, by default
        the installed one's), logged at simulated time time_ns; latched: kept for the clients
        that subscribe later."""
        channel = self.channels.get(topic)
        if channel is None:
            text = message_definition(type_name) if definition is None else definition
            channel = foxglove.Channel(topic, message_encoding='cdr', schema=foxglove.Schema(
                name=type_name, encoding='ros2msg', data=text.encode('utf-8')),
                context=self.context)
            self.channels[topic] = channel
        with self.lock:     # so that a replay (on_subscribe) never follows a newer message
            if latched:
                self.latest[channel.id()] = (channel, data, time_ns)
            channel.log(data, log_time=time_ns)

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        """A client subscribed to channel (on the server's thread): send a latched channel's
        latest message. foxglove-sdk 0.30.3 gives Python no client's sink id to send it to that
        client alone, so every subscriber of the channel gets it again (a MarkerArray redrawn
        the same)."""
        with self.lock:
            latest = self.latest.get(channel.id)
            if latest is not None:
                source, data, time_ns = latest
                source.log(data, log_time=time_ns)

    def advance(self, time_ns: int) -> None:
        """Tell the clients the simulated time."""
        self.server.broadcast_time(time_ns)

    def close(self) -> None:
        """Stop the server."""
        self.server.stop()
