"""replay node: republishes a bag per topic in order with /clock, paced, filtered, latched."""
from __future__ import annotations

import os
import subprocess
import threading
import time
from pathlib import Path

import pytest
from builtin_interfaces.msg import Time
from pdf_planner_msgs.msg import FleetState, GaussianMixture, HeadingCommand
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock

from pdf_planner.bag import BagError, BagWriter
from pdf_planner.msgs.tf import TF_MESSAGE_TYPE, TF_TOPIC, encode_tf_message, tf_message_definition
from pdf_planner.nodes.replay import Replay
from pdf_planner.nodes.topics import CLOCK, FLEET_STATE, GOAL_PDF, LATCHED, STEPPED
from ros_helpers import ros_context, spin_until, spinning

ROOT = Path(__file__).resolve().parents[1]
COMMAND = '/auv_0/heading_command'
STEPS = 30


def write_bag(path: Path, *, with_clock: bool) -> dict[str, list]:
    """A small run bag: one latched goal, then per step /clock, a fleet state and a command."""
    recorded: dict[str, list] = {GOAL_PDF: [], CLOCK: [], FLEET_STATE: [], COMMAND: []}
    with BagWriter(path) as writer:
        writer.add_topic(GOAL_PDF, 'pdf_planner_msgs/msg/GaussianMixture', offered_qos=[LATCHED])
        writer.add_topic(FLEET_STATE, 'pdf_planner_msgs/msg/FleetState', offered_qos=[STEPPED])
        writer.add_topic(COMMAND, 'pdf_planner_msgs/msg/HeadingCommand', offered_qos=[STEPPED])
        if with_clock:
            writer.add_topic(CLOCK, 'rosgraph_msgs/msg/Clock', offered_qos=[CLOCK_QOS])
        writer.add_topic(TF_TOPIC, TF_MESSAGE_TYPE, definition=tf_message_definition())
        writer.write(TF_TOPIC, encode_tf_message(stamp_ns=0, parent_frame='map',     # a type
                                                 child_frames=['auv_0/base_link'],  # not
                                                 positions_m=[[0.0, 0.0]],          # installed
                                                 yaws_rad=[0.0]), log_time_ns=0)

        def write(topic: str, message, time_ns: int) -> None:
            writer.write_message(topic, message, log_time_ns=time_ns)
            recorded[topic].append(message)

        write(GOAL_PDF, GaussianMixture(time_s=0.0, weights=[0.25, 0.75]), 0)
        for step in range(1, STEPS + 1):
            stamp = Time(sec=step // 10, nanosec=(step % 10) * 100_000_000)   # 0.1 s steps
            time_ns = step * 100_000_000
            if with_clock:
                write(CLOCK, Clock(clock=stamp), time_ns)
            write(FLEET_STATE, FleetState(stamp=stamp, step=step), time_ns)
            write(COMMAND, HeadingCommand(stamp=stamp, step=step, heading_rad=0.1 * step),
                  time_ns)
    return recorded


class Listener(Node):
    """Collects what arrives on each replayed topic, in arrival order."""

    def __init__(self, context, topics: dict[str, type]) -> None:
        super().__init__('listener', context=context)
        self.received: dict[str, list] = {topic: [] for topic in topics}
        for topic, message_type in topics.items():
            qos = {GOAL_PDF: LATCHED, CLOCK: CLOCK_QOS}.get(topic, STEPPED)
            self.create_subscription(message_type, topic, self.received[topic].append, qos)

    def count(self) -> int:
        return sum(len(messages) for messages in self.received.values())


CLOCK_QOS = QoSProfile(depth=1000)
"""/clock as its consumers take it: reliable and volatile (the simulator's is volatile too)."""

ALL_TOPICS = {GOAL_PDF: GaussianMixture, CLOCK: Clock, FLEET_STATE: FleetState,
              COMMAND: HeadingCommand}


def replay_into_listener(bag: Path, *overrides: Parameter) -> tuple[Listener, float]:
    """Play bag in a thread to a listener spun here; return it and the play() wall time."""
    with ros_context() as context:
        listener = Listener(context, ALL_TOPICS)
        replay = Replay(context=context, parameter_overrides=[
            Parameter('bag', value=str(bag)), Parameter('wait_for_subscribers', value=1),
            *overrides])
        durations: list[float] = []

        def play() -> None:
            start = time.monotonic()
            replay.play()
            durations.append(time.monotonic() - start)

        with spinning(context, listener, replay) as executor:
            thread = threading.Thread(target=play)
            thread.start()
            assert spin_until(executor, lambda: bool(durations)
                              and listener.count() >= replay.published, 30.0)
            thread.join(timeout=10.0)
    return listener, durations[0]


def test_replay_republishes_every_topic_in_order_with_the_recorded_clock(tmp_path):
    recorded = write_bag(tmp_path / 'run', with_clock=True)
    listener, _ = replay_into_listener(tmp_path / 'run', Parameter('rate', value=0.0))
    assert listener.received == recorded


def test_replay_synthesizes_clock_from_log_times_and_paces_by_rate(tmp_path):
    recorded = write_bag(tmp_path / 'run', with_clock=False)
    listener, duration_s = replay_into_listener(tmp_path / 'run', Parameter('rate', value=2.0))
    assert {topic: listener.received[topic] for topic in recorded if topic != CLOCK} == {
        topic: messages for topic, messages in recorded.items() if topic != CLOCK}
    clock_ns = [1_000_000_000 * m.clock.sec + m.clock.nanosec for m in listener.received[CLOCK]]
    assert clock_ns == [0] + [step * 100_000_000 for step in range(1, STEPS + 1)]
    assert duration_s >= 0.95 * STEPS * 0.1 / 2.0       # 3 s of simulated time at rate 2


def test_waiting_for_subscribers_does_not_wait_for_a_clock_nobody_asked_for(tmp_path):
    recorded = write_bag(tmp_path / 'run', with_clock=True)
    with ros_context() as context:
        listener = Listener(context, {GOAL_PDF: GaussianMixture})
        replay = Replay(context=context, parameter_overrides=[
            Parameter('bag', value=str(tmp_path / 'run')), Parameter('rate', value=0.0),
            Parameter('topics', value=[GOAL_PDF]), Parameter('wait_for_subscribers', value=1),
            Parameter('wait_timeout_s', value=60.0)])
        with spinning(context, listener, replay) as executor:
            assert spin_until(executor, replay.wait_for_subscribers, timeout_s=30.0)
            replay.play()
            assert spin_until(executor, lambda: listener.count() == len(recorded[GOAL_PDF]),
                              timeout_s=10.0)
    assert listener.received[GOAL_PDF] == recorded[GOAL_PDF]


def test_late_subscriber_gets_the_latched_goal_after_replay(tmp_path):
    recorded = write_bag(tmp_path / 'run', with_clock=True)
    with ros_context() as context:
        replay = Replay(context=context, parameter_overrides=[
            Parameter('bag', value=str(tmp_path / 'run')), Parameter('rate', value=0.0),
            Parameter('topics', value=[GOAL_PDF])])
        assert replay.play() == 1 + STEPS                  # the goal and the recorded clock
        listener = Listener(context, {GOAL_PDF: GaussianMixture})
        with spinning(context, listener, replay) as executor:
            assert spin_until(executor, lambda: listener.count() == 1, 10.0)
    assert listener.received[GOAL_PDF] == recorded[GOAL_PDF]


def test_replay_refuses_topics_not_in_the_bag_or_of_a_type_not_installed(tmp_path):
    write_bag(tmp_path / 'run', with_clock=False)
    with ros_context() as context:
        for topic, message in (('/nowhere', '/nowhere'), (TF_TOPIC, 'TFMessage.*not installed')):
            with pytest.raises(BagError, match=message):
                Replay(context=context, parameter_overrides=[
                    Parameter('bag', value=str(tmp_path / 'run')),
                    Parameter('topics', value=[topic])])


def test_replay_script_filters_topics(tmp_path):
    recorded = write_bag(tmp_path / 'run', with_clock=True)
    with ros_context() as context:
        listener = Listener(context, ALL_TOPICS)
        with spinning(context, listener) as executor:
            process = subprocess.Popen(
                [str(ROOT / 'scripts' / 'replay.sh'), str(tmp_path / 'run'), '--rate', '0',
                 '--topics', FLEET_STATE, '--wait-for-subscribers', '1'],
                env=dict(os.environ), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                text=True)
            try:
                assert spin_until(executor, lambda: process.poll() is not None, 30.0)
                assert process.returncode == 0, process.stderr.read()
                assert spin_until(executor, lambda: listener.count() == 2 * STEPS, 10.0)
            finally:
                if process.poll() is None:
                    process.kill()
                    process.wait()
    assert listener.received[FLEET_STATE] == recorded[FLEET_STATE]
    assert listener.received[CLOCK] == recorded[CLOCK]
    assert listener.received[COMMAND] == [] and listener.received[GOAL_PDF] == []
