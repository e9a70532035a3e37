"""replay node: republishes a recorded bag, with its /clock, at a rate factor."""
from __future__ import annotations

import argparse
import sys
import threading
import time
from typing import Iterator

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock

from pdf_planner.bag import bag_metadata, BagError, iter_raw_messages, message_class, \
    RawBagMessage, TopicInfo
from pdf_planner.msgs.time import stamp_of_ns
from pdf_planner.nodes.executors import run_nodes
from pdf_planner.nodes.topics import (CLOCK, CURRENT_MODEL, GOAL_PDF, LATCHED, OBSTACLES,
                                      SNAPSHOTS, STEPPED)

LATCHED_TOPICS = frozenset({GOAL_PDF, OBSTACLES, CURRENT_MODEL})
REPLAY_DEPTH = 1000     # deep keep-last history: --rate 0 bursts must not overwrite unacked data
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'


def replay_qos(name: str, topic: TopicInfo | None) -> QoSProfile:
    """Latched QoS for our latched topics (depth 1; the goal PDF's topics.SNAPSHOTS); any
    other topic REPLAY_DEPTH deep with the durability its publishers offered (the stepped topics
    are transient-local too, see topics.STEPPED), best effort only if all its recorded
    publishers were."""
    offered = topic.offered_qos if topic is not None else ()
    latched = (topic is not None and topic.latched) or (not offered and name in LATCHED_TOPICS)
    if latched and name in LATCHED_TOPICS:
        return SNAPSHOTS if name == GOAL_PDF else LATCHED
    best_effort = bool(offered) and all(qos.get('reliability') == 'best_effort'
                                        for qos in offered)
    return QoSProfile(
        depth=max(STEPPED.depth, REPLAY_DEPTH),
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else STEPPED.reliability)


def with_clock(messages: Iterator[RawBagMessage], *, has_clock: bool
               ) -> Iterator[RawBagMessage]:
    """The messages, preceded by a synthesized /clock wherever log time advances when the bag
    recorded none (log times are simulated time, see pdf_planner.bag)."""
    last_ns = None
    for message in messages:
        if not has_clock and message.log_time_ns != last_ns:
            data = serialize_message(Clock(clock=stamp_of_ns(message.log_time_ns)))
            yield RawBagMessage(CLOCK, CLOCK_TYPE, message.log_time_ns, message.log_time_ns,
                                data)
            last_ns = message.log_time_ns
        yield message


class Replay(Node):
    """Publishes a bag's messages in recording order, serialized as recorded, and its /clock.

    rate > 0 paces them by their log times (simulated time) scaled by 1/rate in wall time;
    rate 0 publishes as fast as possible. Run play() after construction.
    """

    def __init__(self, **kwargs) -> None:
        super().__init__('replay', **kwargs)
        self.declare_parameter('bag', '', ParameterDescriptor(
            description='bag directory (or .mcap file) to replay'))
        self.declare_parameter('rate', 1.0, ParameterDescriptor(
            description='replay speed factor over simulated time; 0 for as fast as possible'))
        topics = self.declare_parameter('topics', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description='topics to replay; unset for all (/clock is always published)'))
        self.declare_parameter('wait_for_subscribers', 0, ParameterDescriptor(
            description='before playing, wait until every topic replayed (/clock only if '
                        'asked for) has this many subscribers'))
        self.declare_parameter('wait_timeout_s', 10.0, ParameterDescriptor(
            description='[s] wall time to wait for subscribers before playing anyway'))
        bag = self.get_parameter('bag').value
        if not bag:
            raise BagError('bag: a bag directory is required')
        self.rate = float(self.get_parameter('rate').value)
        if self.rate < 0.0:
            raise ValueError(f'rate: must be >= 0, got {self.rate:g}')
        self._min_subscribers = int(self.get_parameter('wait_for_subscribers').value)
        self._wait_timeout_s = float(self.get_parameter('wait_timeout_s').value)
        self.bag = bag
        info = bag_metadata(bag)
        wanted = topics.value
        unknown = sorted(set(wanted or []) - set(info.topics))
        if unknown:
            raise BagError(f'topics: not in {bag}: {", ".join(unknown)}')
        classes = {}
        for name in sorted(set(wanted) if wanted else set(info.topics)):
            try:
                classes[name] = message_class(info.topics[name].type_name)
            except BagError:
                if wanted:
                    raise
                self.get_logger().warning(f'not replaying {name}: its type '
                                          f'{info.topics[name].type_name} is not installed')
        self.topics = sorted(classes)
        self._has_clock = CLOCK in info.topics
        self._topic_publishers = {
            name: self.create_publisher(kind, name, replay_qos(name, info.topics[name]))
            for name, kind in classes.items()}
        if CLOCK not in self._topic_publishers:
            self._topic_publishers[CLOCK] = self.create_publisher(
                Clock, CLOCK, replay_qos(CLOCK, info.topics.get(CLOCK)))
        self.published = 0
        self.stop = threading.Event()
        """Set it (e.g. from a signal handler) to end play() early."""

    def wait_for_subscribers(self) -> bool:
        """Wait (wall time, wait_timeout_s at most) until each topic replayed has enough
        subscribers: /clock only if it was asked for (or all the bag's topics were); the replay
        publishes it in any case, for nodes on simulated time, which need not be there."""
        deadline = time.monotonic() + self._wait_timeout_s
        awaited = [self._topic_publishers[topic] for topic in self.topics]
        while any(publisher.get_subscription_count() < self._min_subscribers
                  for publisher in awaited):
            if time.monotonic() >= deadline or self.stop.is_set():
                return False
            self.stop.wait(0.01)
        return True

    def play(self) -> int:
        """Publish the bag once, paced by rate; return the number of messages published."""
        if self._min_subscribers > 0 and not self.wait_for_subscribers():
            self.get_logger().warning('playing before every topic has its subscribers')
        selected = iter_raw_messages(self.bag, set(self.topics) | {CLOCK})
        start_wall, start_log = time.monotonic(), None
        for message in with_clock(selected, has_clock=self._has_clock):
            if self.stop.is_set():
                break
            if start_log is None:
                start_log = message.log_time_ns
            if self.rate > 0.0:
                due = start_wall + (message.log_time_ns - start_log) * 1e-9 / self.rate
                if self.stop.wait(max(0.0, due - time.monotonic())):
                    break
            self._topic_publishers[message.topic].publish(message.data)
            self.published += 1
        for publisher in self._topic_publishers.values():
            publisher.wait_for_all_acked(Duration(seconds=self._wait_timeout_s))
        self.get_logger().info(f'replayed {self.published} messages from {self.bag}')
        return self.published


def parse_arguments(argv: list[str]) -> list[Parameter]:
    """Command-line flags (BAG [--rate X] [--topics T ...]) as parameter overrides."""
    parser = argparse.ArgumentParser(prog='replay', description='Replay a pdf_planner bag.')
    parser.add_argument('bag', nargs='?', help='bag directory')
    parser.add_argument('--rate', type=float, help='speed factor, 0 for as fast as possible')
    parser.add_argument('--topics', nargs='+', help='topics to replay')
    parser.add_argument('--wait-for-subscribers', type=int,
                        help='subscribers every topic needs before playing')
    options = parser.parse_args(argv)
    overrides = [('bag', options.bag), ('rate', options.rate), ('topics', options.topics),
                 ('wait_for_subscribers', options.wait_for_subscribers)]
    return [Parameter(name, value=value) for name, value in overrides if value is not None]


def main(args: list[str] | None = None) -> None:
    """Replay the bag once and exit (early on SIGINT / SIGTERM)."""
    argv = sys.argv if args is None else args
    overrides = parse_arguments(remove_ros_args(argv)[1:])

    def play(nodes: list[Replay], stopped: threading.Event) -> None:
        nodes[0].stop = stopped
        nodes[0].play()

    run_nodes('replay', lambda: [Replay(parameter_overrides=overrides)], args=argv, run=play)


if __name__ == '__main__':
    main()
