"""recorder node: records every topic of a run, serialized, into a self-contained MCAP bag."""
from __future__ import annotations

import errno
import threading
import time
from functools import partial
from pathlib import Path
from typing import Callable, Sequence

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMessage

from pdf_planner.bag import BagError, BagWriter, COMPRESSIONS, DEFAULT_CHUNK_SIZE_BYTES, \
    message_class, message_type_name
from pdf_planner.core.scenario import default_scenario_path
from pdf_planner.support.files import DISK_FULL_EXIT
from pdf_planner.nodes.executors import run_nodes, spin_in_bursts
from pdf_planner.msgs.heading import decode_command_batch
from pdf_planner.bag.feed import FeedReceiver
from pdf_planner.nodes.topics import (CLOCK, CLOCK_PUBLISHER, FLEET_STATE, GOAL_PDF,
                                      HEADING_COMMAND, HEADING_COMMANDS, SCENE,
                                      STEP_FEED_TOPICS, STEPPED_PUBLISHER, auv_namespace)
from pdf_planner_msgs.msg import FleetState, HeadingCommand, HeadingCommandBatch
from pdf_planner.nodes.visualizer import VisualizerNode

EXCLUDED_TOPICS = frozenset({'/rosout', '/parameter_events'})
"""Topics never recorded: ROS's own log and parameter traffic."""

FEED_PERIOD_S = 0.005
"""[s] How often the step feed is read (what arrived since is recorded in one go)."""

FED_TYPES = {CLOCK: (message_type_name(ClockMessage()), CLOCK_PUBLISHER),
             FLEET_STATE: (message_type_name(FleetState()), STEPPED_PUBLISHER)}
"""Type and publisher QoS of the topics the step feed carries as they are (the batches are
recorded on their AUVs' topics)."""

HEADING_COMMAND_TYPE = message_type_name(HeadingCommand())
"""The type of the per-AUV topics the commands of a HeadingCommandBatch are recorded on."""

LOG_PERIOD_S = 10.0
"""Wall seconds between the recorder's progress log lines."""

STAMP_LEAD_LIMIT_NS = 3600 * 10**9   # a stamp this far ahead of the recorder's clock is wrong

PUBLISHED_AHEAD = frozenset({GOAL_PDF})
"""Topics whose stamp is the time a message is for, published well before it (the goal PDF's
snapshots, topics.SNAPSHOTS_AHEAD periods ahead): logged at the recorder's clock, when they
came, as rosbag2 logs every message, so that a player hands them over ahead too, in the order
they were recorded in (at its stamp, a snapshot lay minutes of log time after the fleet states
written behind it, and a player paced by log time held them all back until then)."""

BURST_PERIOD_S = 0.01
"""Messages are taken in bursts this far apart [s] (nodes.executors.spin_in_bursts)."""

DRAIN_QUIET_S = 0.3
"""After SIGINT / SIGTERM, messages are still taken until none arrived for this long [s]..."""

DRAIN_LIMIT_S = 5.0
"""... or for at most this long [s]: a recorder behind its publishers catches up first."""


def subscription_qos(offered: Sequence[QoSProfile], *, depth: int) -> QoSProfile:
    """A subscription QoS compatible with every offered one, as rosbag2 adapts to offers.

    Transient-local only if every publisher is (so latched topics deliver their last message
    to the late recorder); reliable only if every publisher is; keep-last depth deep.
    """
    latched = bool(offered) and all(
        profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for profile in offered)
    reliable = all(profile.reliability == ReliabilityPolicy.RELIABLE for profile in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class Recorder(Node):
    """Subscribes (raw, no deserialization) to every topic it discovers and writes a bag.

    log_time of a message is its stamp where its type leads with one, else the recorder's clock
    on reception: simulated time with recorded_clock:=true (as the mission runner starts it) or
    use_sim_time:=true. The bag is finalized by close(), which destroy_node() and main() (on
    SIGINT / SIGTERM) call.
    """

    def __init__(self, **kwargs) -> None:
        super().__init__('recorder', **kwargs)
        self.declare_parameter('scenario', str(default_scenario_path()), ParameterDescriptor(
            description='path of the scenario YAML, embedded in the bag with its obstacles'))
        self.declare_parameter('output_dir', '', ParameterDescriptor(
            description="bag directory to create; '' for rosbag2_<date>-<time> here"))
        topics = self.declare_parameter('topics', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description='topics to record; unset for every topic discovered'))
        self.declare_parameter('discovery_period_s', 0.5, ParameterDescriptor(
            description='[s] wall time between topic discoveries'))
        self.declare_parameter('flush_period_s', 1.0, ParameterDescriptor(
            description='[s] wall time after which an open chunk is written out (crash loss)'))
        self.declare_parameter('chunk_size_bytes', DEFAULT_CHUNK_SIZE_BYTES, ParameterDescriptor(
            description='[B] a chunk is written out once its messages reach this size'))
        self.declare_parameter('compression', 'none', ParameterDescriptor(
            description=f'chunk compression: {" or ".join(sorted(COMPRESSIONS))}'))
        self.declare_parameter('queue_depth', 1000, ParameterDescriptor(
            description='keep-last depth of every subscription'))
        batched = self.declare_parameter(
            'batched_commands', Parameter.Type.INTEGER_ARRAY, ParameterDescriptor(
                description=f'AUVs whose heading commands come in {HEADING_COMMANDS} '
                            "batches (from the planners in the simulator's process): recorded "
                            'from there on their /auv_<id>/heading_command topics, which are '
                            'then not subscribed to; unset: none')).value
        self.recorded_clock = self.declare_parameter('recorded_clock', False, ParameterDescriptor(
            description=f'run on simulated time taken from the {CLOCK} messages recorded: '
                        'use_sim_time:=true without a second reader of every /clock')).value
        feed_name = self.declare_parameter('step_feed', '', ParameterDescriptor(
            description=f'take {", ".join(STEP_FEED_TOPICS)} from the simulator through the '
                        'step feed of this name (pdf_planner.bag.feed), not from DDS; empty: '
                        'no feed')).value
        self.visualize = self.declare_parameter('visualize', False, ParameterDescriptor(
            description='also run the visualizer node in this process (its standard-type scene '
                        'topics are recorded; no other process reads every fleet state)')).value
        output = self.get_parameter('output_dir').value or time.strftime(
            'rosbag2_%Y_%m_%d-%H_%M_%S')
        self._wanted = set(topics.value or [])
        if self.recorded_clock and not self.records(CLOCK):
            raise ValueError(f'recorded_clock: {CLOCK} is not among the topics recorded')
        self._clock_ns = 0
        """[ns] The latest /clock recorded: the recorder's clock with recorded_clock."""
        self._batched = {f'{auv_namespace(auv_id)}/{HEADING_COMMAND}' for auv_id in batched or []}
        self._depth = int(self.get_parameter('queue_depth').value)
        if self._depth < 1:
            raise ValueError(f'queue_depth: must be >= 1, got {self._depth}')
        discovery_period_s = self._positive('discovery_period_s')
        flush_period_s = self._positive('flush_period_s')
        self.writer = BagWriter(
            Path(output), scenario_path=self.get_parameter('scenario').value,
            chunk_size_bytes=int(self.get_parameter('chunk_size_bytes').value),
            compression=self.get_parameter('compression').value)
        self._ignored: set[str] = set()
        self._batch_topics: set[str] = set()
        self._bag_closed = False
        self.failure: OSError | None = None
        self._last_record_s = time.monotonic()
        self._logged_count = 0
        self.local_topics: set[str] = set()
        """Topics a node of this process hands to record_local: not subscribed to."""
        self.taps: list[Callable[[str, bytes], None]] = []
        """Called with (topic, CDR payload) of every message recorded: another node of this
        process reads them without a DDS reader of its own (the visualizer, the commands)."""
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.feed = FeedReceiver(feed_name, STEP_FEED_TOPICS) if feed_name else None
        """The simulator's step feed, whose topics are not subscribed to."""
        self._feed_error_logged = False
        if self.feed is not None:
            self.local_topics.update(STEP_FEED_TOPICS)
            self.create_timer(FEED_PERIOD_S, self._take_feed, clock=steady)
        self.create_timer(discovery_period_s, self.discover, clock=steady)
        self.create_timer(flush_period_s, self._flush, clock=steady)
        self.create_timer(LOG_PERIOD_S, self._log_progress, clock=steady)
        self.get_logger().info(f'recording into {self.writer.path}')
        self.discover()

    def records(self, topic: str) -> bool:
        """Whether topic is recorded once it has a publisher (a tap then gets every message)."""
        return topic not in EXCLUDED_TOPICS and (not self._wanted or topic in self._wanted)

    def now_ns(self) -> int:
        """[ns] The recorder's clock: the latest /clock recorded with recorded_clock (0 before
        the first, as a node's simulated clock), else the node's."""
        if self.recorded_clock:
            return self._clock_ns
        return self.get_clock().now().nanoseconds

    def _positive(self, name: str) -> float:
        value = float(self.get_parameter(name).value)
        if value <= 0.0:
            raise ValueError(f'{name}: must be > 0, got {value:g}')
        return value

    @property
    def message_count(self) -> int:
        """Messages recorded so far."""
        return self.writer.message_count

    def discover(self) -> None:
        """Subscribe to every new topic that has a publisher, with a QoS matching its offers."""
        if self._bag_closed:
            return
        for topic, types in self.get_topic_names_and_types():
            if (topic in self._ignored or topic in self.writer.topics or not self.records(topic)
                    or topic in self._batched or topic in self._batch_topics
                    or topic in self.local_topics):
                continue
            if self._batched and topic == HEADING_COMMANDS:
                self._batch_topics.add(topic)
                self.create_subscription(HeadingCommandBatch, topic, self._record_batch,
                                         subscription_qos(
                                             [info.qos_profile for info in
                                              self.get_publishers_info_by_topic(topic)],
                                             depth=self._depth), raw=True)
                self.get_logger().info(f'recording the heading commands in {topic}')
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            if len(types) != 1:
                self._ignore(topic, f'has {len(types)} types {types}')
                continue
            try:
                message_type = message_class(types[0])
                offered = [info.qos_profile for info in publishers]
                self.writer.add_topic(topic, types[0], offered_qos=offered)
            except BagError as error:
                self._ignore(topic, str(error))
                continue
            self.create_subscription(
                message_type, topic, partial(self._record, topic),
                subscription_qos(offered, depth=self._depth), raw=True)
            self.get_logger().info(f'recording {topic} ({types[0]})')

    def _ignore(self, topic: str, reason: str) -> None:
        self._ignored.add(topic)
        self.get_logger().warning(f'not recording {topic}: {reason}')

    def quiet_for(self, seconds: float) -> bool:
        """True if no message was recorded in the last `seconds` of wall time."""
        return time.monotonic() - self._last_record_s >= seconds

    def log_time_ns(self, stamp_ns: int | None, now_ns: int | None = None) -> int:
        """The message's own simulated stamp where it has one (not for PUBLISHED_AHEAD), else
        the recorder's clock (now_ns: its reading, if the caller took one for several messages).

        The recorder's /clock runs behind the simulator's (seconds of simulated time in a fast
        mission), so a stamped message is logged at its stamp, where a player puts it. A stamp
        below 0 or more than STAMP_LEAD_LIMIT_NS ahead of the clock is not trusted.
        """
        if now_ns is None:
            now_ns = self.now_ns()
        if stamp_ns is None or not 0 <= stamp_ns <= now_ns + STAMP_LEAD_LIMIT_NS:
            return now_ns
        return stamp_ns

    def _take_feed(self) -> None:
        """Record what came through the step feed since the last call, in order."""
        messages = self.feed.receive()
        for topic, data in messages:
            if topic == HEADING_COMMANDS:
                self._record_batch(data)
            elif self.records(topic) and self._fed_topic_added(topic):
                self._record(topic, data)
        if self.feed.error and not self._feed_error_logged:
            self._feed_error_logged = True
            self.get_logger().error(f'{self.feed.error}; what came after is not recorded')

    def _fed_topic_added(self, topic: str) -> bool:
        """Whether a topic of the step feed is in the bag (added on its first message)."""
        if topic in self.writer.topics:
            return True
        if self._bag_closed:
            return False
        type_name, offered = FED_TYPES[topic]
        self.writer.add_topic(topic, type_name, offered_qos=[offered])
        self.get_logger().info(f'recording {topic} ({type_name}) from the step feed')
        return True

    def _record_batch(self, data: bytes) -> None:
        """Record each command of a HeadingCommandBatch on its AUV's topic, as its planner
        published it there."""
        try:
            commands = decode_command_batch(data)
        except ValueError as error:
            self.get_logger().warning(f'dropped a {HEADING_COMMANDS} batch: {error}')
            return
        now_ns = self.now_ns()       # one reading for the batch
        for auv_id, payload in commands:
            topic = f'{auv_namespace(auv_id)}/{HEADING_COMMAND}'
            if topic not in self._batched:
                self.get_logger().warning(f'dropped a batched command of AUV {auv_id}: not in '
                                          'batched_commands', throttle_duration_sec=10.0)
                continue
            if topic not in self.writer.topics and not self._bag_closed:
                try:
                    self.writer.add_topic(topic, HEADING_COMMAND_TYPE,
                                          offered_qos=[STEPPED_PUBLISHER])
                except BagError as error:
                    self._ignore(topic, str(error))
                    continue
            self._record(topic, payload, now_ns)

    def _record(self, topic: str, data: bytes, now_ns: int | None = None) -> None:
        self._last_record_s = time.monotonic()
        if not self._bag_closed:
            try:
                stamp_ns = self.writer.stamp_ns(topic, data)     # parsed once per message
                if topic == CLOCK and stamp_ns is not None:
                    self._clock_ns = stamp_ns
                logged_ns = self.log_time_ns(
                    None if topic in PUBLISHED_AHEAD else stamp_ns, now_ns)
                self.writer.write(topic, data, log_time_ns=logged_ns, publish_time_ns=stamp_ns)
            except OSError as error:
                self._write_failed(error)
        for tap in list(self.taps):
            try:
                tap(topic, data)
            except Exception as error:     # noqa: BLE001  (a viewer's fault must not stop the bag)
                self.taps.remove(tap)
                self.get_logger().error(f'{tap.__qualname__} failed on {topic} and is dropped, '
                                        f'the recording goes on: {error!r}')

    def record_local(self, topic: str, type_name: str, definition: str | None, data: bytes,
                     time_ns: int, offered_qos: QoSProfile = SCENE) -> None:
        """Record a CDR payload that a node of this process made (a type rclpy lacks here,
        tf2_msgs; a visualizer's scene), on topic at log time time_ns; definition None: the
        installed one; offered_qos: its publisher's, if it has one."""
        if self._bag_closed or topic in self._ignored:
            return
        try:
            self.writer.add_topic(topic, type_name, offered_qos=[offered_qos],
                                  definition=definition)
            self.writer.write(topic, data, log_time_ns=time_ns)
        except BagError as error:
            self._ignore(topic, str(error))
        except OSError as error:
            self._write_failed(error)

    def _flush(self) -> None:
        if not self._bag_closed:
            try:
                self.writer.flush()
            except OSError as error:
                self._write_failed(error)

    def _write_failed(self, error: OSError) -> None:
        """The bag cannot grow (a full disk, most often): stop recording, say up to when the bag
        holds the run, and let main() exit with DISK_FULL_EXIT for the runner to stop at once.
        What reached the disk stays readable (pdf_planner.bag.recover_bag)."""
        self._bag_closed = True
        self.failure = error
        kept_ns = self.writer.durable_end_ns
        kept = 'nothing' if kept_ns is None else f'up to t = {kept_ns * 1e-9:.0f} s'
        reason = 'disk full' if error.errno == errno.ENOSPC else f'cannot write ({error})'
        self.get_logger().error(f'{reason}: bag kept {kept} in {self.writer.path}; recording '
                                'stopped')

    def _log_progress(self) -> None:
        count = self.message_count
        self.get_logger().info(
            f'recorded {count} messages on {len(self.writer.topics)} topics '
            f'(+{count - self._logged_count} in {LOG_PERIOD_S:g} s)')
        self._logged_count = count

    def close(self) -> None:
        """Finalize the bag (summary, footer, metadata.yaml); later messages are dropped. After a
        failed write only what fits is tried: the bag is then for recover_bag to mend."""
        if self._bag_closed and self.failure is None:
            return
        self._bag_closed = True
        try:
            self.writer.close()
        except OSError as error:
            self.get_logger().error(f'bag not finalized ({error}): the mission runner mends it '
                                    '(pdf_planner.bag.recover_bag)')
            return
        self.get_logger().info(f'bag finalized: {self.message_count} messages in '
                               f'{self.writer.path}')

    def destroy_node(self) -> None:
        """Finalize the bag, close the step feed, then destroy the node."""
        self.close()
        if self.feed is not None:
            self.feed.close()
        super().destroy_node()


def record_until_drained(recorder: Recorder, stopped: threading.Event, *others: Node) -> None:
    """Take messages in bursts (for the recorder and the other nodes of its process) until a
    stop signal and what is still queued then: until the step feed's sender (if one connected)
    has closed its end and none arrived for DRAIN_QUIET_S, at most DRAIN_LIMIT_S after the
    signal (a recorder that fell behind its publishers catches up); at once if the bag cannot
    be written."""
    stopped_at_s: list[float] = []

    def drained() -> bool:
        if recorder.failure is not None:
            return True
        if not stopped.is_set():
            return False
        if not stopped_at_s:
            stopped_at_s.append(time.monotonic())
        fed = recorder.feed is None or not recorder.feed.open
        return ((fed and recorder.quiet_for(DRAIN_QUIET_S))
                or time.monotonic() - stopped_at_s[0] > DRAIN_LIMIT_S)

    spin_in_bursts(recorder, *others, until=drained, period_s=BURST_PERIOD_S)


def create_recording(context: Context | None = None,
                     parameter_overrides: list[Parameter] | None = None) -> list[Node]:
    """The recorder, and with visualize the visualizer it feeds: the visualizer draws the
    fleet states and commands the recorder taps (no reader of its own for /fleet_state unless
    it is not recorded), and its scenes go into the bag directly, not through a reader."""
    recorder = Recorder(context=context, parameter_overrides=parameter_overrides)
    if not recorder.visualize:
        return [recorder]
    visualizer = VisualizerNode(context=context, parameter_overrides=parameter_overrides,
                                fleet_topic=not recorder.records(FLEET_STATE))
    visualizer.raw_sinks.append(recorder.record_local)
    scene_topics = [topic for topic in visualizer.scene_topics if recorder.records(topic)]
    if len(scene_topics) == len(visualizer.scene_topics):
        visualizer.recording = recorder.record_local
        recorder.local_topics.update(scene_topics)
    recorder.taps.append(visualizer.on_recorded)
    return [recorder, visualizer]


def main(args: list[str] | None = None) -> None:
    """Record until SIGINT or SIGTERM and what is still queued then, then finalize the bag
    (also on any other exit); exit DISK_FULL_EXIT if the bag could not be written."""
    nodes: list[Node] = []

    def make_nodes() -> list[Node]:
        nodes.extend(create_recording())
        return nodes

    run_nodes('recorder', make_nodes, args=args,
              run=lambda built, stopped: record_until_drained(built[0], stopped, *built[1:]),
              exit_code=lambda: DISK_FULL_EXIT if nodes and nodes[0].failure else 0)


if __name__ == '__main__':
    main()
