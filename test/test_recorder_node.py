"""recorder node: discovers topics (latched ones published before it too), stamps them with
simulated time, and leaves a finalized bag on destroy, SIGINT and SIGTERM."""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterator

import pytest
from builtin_interfaces.msg import Time
from pdf_planner_msgs.msg import FleetState, GaussianMixture, ObstacleMap
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from pdf_planner.bag import bag_metadata, BagError, iter_raw_messages, read_bag
from pdf_planner.bag.feed import FeedSender
from interface_samples import fleet_state
from pdf_planner.msgs.heading import ZERO_GRADIENT, command_values, encode_command_batch
from pdf_planner.msgs.time import encode_clock
from pdf_planner.core.scenario import default_scenario_path
from pdf_planner.nodes.recorder import DRAIN_QUIET_S, Recorder, create_recording
from pdf_planner.nodes.topics import (CLOCK, FLEET_STATE, GOAL_PDF, HEADING_COMMANDS, LATCHED,
                                      OBSTACLES, SCENE, STEP_FEED_TOPICS, STEPPED,
                                      STEPPED_PUBLISHER, VIZ_FLEET, VIZ_MAP)
from ros_helpers import ros_context, spin_until, spinning

ROOT = Path(__file__).resolve().parents[1]
RECORDER = ROOT / 'ros_ws' / 'install' / 'pdf_planner' / 'lib' / 'pdf_planner' / 'recorder'


def test_recorder_records_latched_topics_from_before_it_started_at_simulated_time(tmp_path):
    bag = tmp_path / 'run'
    with ros_context() as context:
        source = Node('source', context=context)
        goal = source.create_publisher(GaussianMixture, GOAL_PDF, LATCHED)
        obstacles = source.create_publisher(ObstacleMap, OBSTACLES, LATCHED)
        clock = source.create_publisher(Clock, CLOCK, STEPPED)
        states = source.create_publisher(FleetState, FLEET_STATE, STEPPED)
        goal.publish(GaussianMixture(time_s=0.0, weights=[0.5, 0.5]))
        obstacles.publish(ObstacleMap(stamp=Time(sec=1)))
        recorder = Recorder(context=context, parameter_overrides=[
            Parameter('output_dir', value=str(bag)), Parameter('discovery_period_s', value=0.05),
            Parameter('use_sim_time', value=True)])
        tapped: list[str] = []

        def broken_viewer(topic: str, data: bytes) -> None:
            raise RuntimeError('a bug in a viewer')

        recorder.taps.extend([broken_viewer, lambda topic, data: tapped.append(topic)])
        with spinning(context, source, recorder) as executor:
            assert spin_until(executor, lambda: {GOAL_PDF, OBSTACLES, CLOCK, FLEET_STATE}
                              <= set(recorder.writer.topics), 10.0)
            assert spin_until(executor, lambda: recorder.message_count == 2, 10.0)
            clock.publish(Clock(clock=Time(sec=5, nanosec=7)))
            assert spin_until(executor, lambda: recorder.get_clock().now().nanoseconds
                              == 5_000_000_007, 10.0)
            states.publish(FleetState(stamp=Time(sec=7), step=7))         # ahead of /clock
            states.publish(FleetState(stamp=Time(sec=10**6), step=8))     # far ahead: wrong
            states.publish(b'\x00\x01\x00\x00\x05')                     # too short a stamp
            goal.publish(GaussianMixture(stamp=Time(sec=60), time_s=60.0, weights=[1.0]))
            assert spin_until(executor, lambda: recorder.message_count == 7, 10.0)
    assert (bag / 'metadata.yaml').is_file()
    assert sorted(tapped) == sorted([GOAL_PDF, OBSTACLES, CLOCK] + [FLEET_STATE] * 3
                                    + [GOAL_PDF])
    assert broken_viewer not in recorder.taps                # dropped; the recording went on
    snapshots = list(read_bag(bag, topics=[GOAL_PDF]))
    assert [snapshot.message.weights.tolist() for snapshot in snapshots] == [[0.5, 0.5], [1.0]]
    assert [snapshot.log_time_ns for snapshot in snapshots] == [
        0, 5_000_000_007]          # before the first /clock; published ahead: at the clock
    recorded = {message.topic: message for message in read_bag(bag, topics=[OBSTACLES])}
    assert recorded[OBSTACLES].message.stamp.sec == 1
    assert recorded[OBSTACLES].log_time_ns == 1_000_000_000   # its stamp, not the clock's 0
    assert [raw.log_time_ns for raw in iter_raw_messages(bag) if raw.topic == FLEET_STATE] == [
        7_000_000_000, 5_000_000_007, 5_000_000_007]    # stamp; clock for the wrong and short
    info = bag_metadata(bag)
    assert info.topics[GOAL_PDF].latched and info.topics[OBSTACLES].latched
    assert info.topics[FLEET_STATE].offered_qos[0]['reliability'] == 'reliable'
    assert '/rosout' not in info.topics and info.scenario_text
    with Reader(bag) as reader:
        assert reader.message_count == 7


def test_a_recording_reads_each_clock_and_fleet_state_once_and_takes_its_scenes_directly(
        tmp_path):
    bag = tmp_path / 'run'
    with ros_context() as context:
        source = Node('source', context=context)
        clock = source.create_publisher(Clock, CLOCK, STEPPED)
        states = source.create_publisher(FleetState, FLEET_STATE, STEPPED)
        note = source.create_publisher(String, '/note', LATCHED)
        note.publish(String(data='before any /clock'))     # a type without a stamp
        recorder, visualizer = create_recording(context, [
            Parameter('output_dir', value=str(bag)), Parameter('discovery_period_s', value=0.05),
            Parameter('recorded_clock', value=True), Parameter('visualize', value=True),
            Parameter('scenario', value=str(default_scenario_path()))])
        assert FLEET_STATE not in {sub.topic_name for sub in visualizer.subscriptions}
        recorded: list[str] = []
        recorder.taps.append(lambda topic, data: recorded.append(topic))
        with spinning(context, source, recorder, visualizer) as executor:
            assert spin_until(executor, lambda: {CLOCK, FLEET_STATE} <= set(recorder.writer.topics)
                              and recorded == ['/note'] and states.get_subscription_count() == 1,
                              10.0)
            assert clock.get_subscription_count() == 1       # the recording's: no node clock's
            clock.publish(Clock(clock=Time(sec=5, nanosec=7)))
            assert spin_until(executor, lambda: recorder.now_ns() == 5_000_000_007, 10.0)
            assert recorder.get_clock().now().nanoseconds > 10**18      # its node's: the wall's
            states.publish(fleet_state(5, [(auv_id, 1000.0 * auv_id, 2000.0)
                                           for auv_id in range(12)]))
            note.publish(String(data='after'))
            assert spin_until(executor, lambda: VIZ_FLEET in recorder.writer.topics
                              and recorded.count('/note') == 2, 10.0)
            maps: list[MarkerArray] = []
            source.create_subscription(MarkerArray, VIZ_MAP, maps.append, LATCHED)
            assert spin_until(executor, lambda: maps, 10.0)     # latched: for a late reader
        assert VIZ_FLEET in recorder.local_topics and VIZ_FLEET not in {   # taken directly
            sub.topic_name for sub in recorder.subscriptions}
    (scene,) = read_bag(bag, topics=[VIZ_FLEET])
    assert scene.log_time_ns == 5_000_000_000 and len(scene.message.poses) == 12
    info = bag_metadata(bag)
    assert [info.topics[topic].offered_qos[0]['depth'] for topic in (VIZ_MAP, VIZ_FLEET)] == [
        LATCHED.depth, SCENE.depth]         # each as its publisher offers it
    assert [raw.log_time_ns for raw in iter_raw_messages(bag) if raw.topic == '/note'] == [
        0, 5_000_000_007]           # before any /clock, and at the latest /clock recorded


def fed_step(sender: FeedSender, step: int, auv_ids: list[int]) -> None:
    """One step as the simulator feeds it: /clock, /fleet_state and the batched commands."""
    stamp = Time(sec=step)
    sender.add(CLOCK, encode_clock(stamp))
    sender.add(FLEET_STATE, serialize_message(
        fleet_state(step, [(auv_id, 10.0 * step, 0.0) for auv_id in auv_ids])))
    sender.add(HEADING_COMMANDS, encode_command_batch(
        stamp=stamp, step=step, auv_ids=auv_ids, commands=[
            command_values(stamp.sec, stamp.nanosec, auv_id, step, 0.5, 2.0, (1.0, 0.0),
                           *[ZERO_GRADIENT] * 4, False) for auv_id in auv_ids]))


def test_a_recorder_takes_the_steps_from_the_simulators_feed_not_from_dds(tmp_path):
    bag = tmp_path / 'run'
    name = f'pdf_planner_test_{os.getpid()}_recorder_feed'
    with ros_context() as context:
        recorder = Recorder(context=context, parameter_overrides=[
            Parameter('output_dir', value=str(bag)), Parameter('discovery_period_s', value=0.05),
            Parameter('recorded_clock', value=True), Parameter('step_feed', value=name),
            Parameter('batched_commands', value=[0, 1])])
        source = Node('source', context=context)
        dds_clock = source.create_publisher(Clock, CLOCK, STEPPED)    # what the feed replaces
        sender = FeedSender(name, STEP_FEED_TOPICS)
        assert sender.connect()
        with spinning(context, source, recorder) as executor:
            for step in range(3):
                fed_step(sender, step, [0, 1])
                assert sender.flush() == ''
            sender.add(CLOCK, encode_clock(Time(sec=3)))
            sender.flush()
            sender.close()
            assert spin_until(executor, lambda: recorder.feed.ended
                              and recorder.message_count == 13, 10.0)
            assert recorder.now_ns() == 3_000_000_000
            dds_clock.publish(Clock(clock=Time(sec=99)))
            assert not spin_until(executor, lambda: recorder.message_count > 13, 0.5)
        assert not {CLOCK, FLEET_STATE, HEADING_COMMANDS} & {
            subscription.topic_name for subscription in recorder.subscriptions}
    info = bag_metadata(bag)
    assert info.topics[CLOCK].message_count == 4 and info.topics[FLEET_STATE].message_count == 3
    assert info.topics[FLEET_STATE].offered_qos[0]['depth'] == STEPPED_PUBLISHER.depth
    assert HEADING_COMMANDS not in info.topics
    commands = [(raw.topic, raw.log_time_ns) for raw in iter_raw_messages(bag)
                if raw.topic.endswith('/heading_command')]
    assert commands == [(f'/auv_{auv_id}/heading_command', step * 1_000_000_000)
                        for step in range(3) for auv_id in (0, 1)]
    assert [message.step for _, _, _, message in read_bag(bag, topics=[FLEET_STATE])] == [0, 1, 2]


def test_a_feed_of_unknown_topics_is_refused_with_an_error_and_the_rest_recorded(tmp_path):
    bag = tmp_path / 'run'
    name = f'pdf_planner_test_{os.getpid()}_recorder_bad_feed'
    with ros_context() as context:
        recorder = Recorder(context=context, parameter_overrides=[
            Parameter('output_dir', value=str(bag)), Parameter('step_feed', value=name)])
        sender = FeedSender(name, STEP_FEED_TOPICS + ('/extra',))
        assert sender.connect()
        sender.add(CLOCK, encode_clock(Time(sec=1)))
        sender.add('/extra', b'not agreed on')
        sender.flush()
        with spinning(context, recorder) as executor:
            assert spin_until(executor, lambda: recorder.feed.ended, 10.0)
            assert recorder.message_count == 1
        sender.close()
    assert [message.clock.sec for *_, message in read_bag(bag, topics=[CLOCK])] == [1]


def test_a_stopped_recorder_reads_the_feed_to_its_end_before_it_finalizes_the_bag(tmp_path):
    bag = tmp_path / 'run'
    name = f'pdf_planner_test_{os.getpid()}_recorder_drain'
    steps = 2000
    with recorder_process(bag, '-p', f'step_feed:={name}', '-p', 'recorded_clock:=true',
                          '-p', 'batched_commands:=[0]') as process:
        sender = FeedSender(name, STEP_FEED_TOPICS)
        assert wait_for(sender.connect, 30.0)
        for step in range(steps):
            fed_step(sender, step, [0])
            assert sender.flush() == ''
        process.send_signal(signal.SIGINT)      # before the feed's end: it is still read,
        time.sleep(2 * DRAIN_QUIET_S)           # after a pause that ends a drain without one
        fed_step(sender, steps, [0])
        sender.flush()
        sender.close()
        assert process.wait(timeout=30) == 0, process.stderr.read()
    info = bag_metadata(bag)
    assert info.finalized
    assert [info.topics[topic].message_count for topic in (
        CLOCK, FLEET_STATE, '/auv_0/heading_command')] == [steps + 1] * 3


def test_a_recorded_clock_needs_clock_among_the_topics(tmp_path):
    with ros_context() as context:
        with pytest.raises(ValueError, match='recorded_clock: /clock is not among'):
            Recorder(context=context, parameter_overrides=[
                Parameter('output_dir', value=str(tmp_path / 'run')),
                Parameter('recorded_clock', value=True),
                Parameter('topics', value=[FLEET_STATE])])


def test_recorder_refuses_an_existing_bag_by_name(tmp_path):
    (tmp_path / 'taken').mkdir()
    (tmp_path / 'taken' / 'metadata.yaml').write_text('')
    with ros_context() as context:
        with pytest.raises(BagError, match='already exists'):
            Recorder(context=context, parameter_overrides=[
                Parameter('output_dir', value=str(tmp_path / 'taken'))])


def wait_for(predicate, timeout_s: float) -> bool:
    """Poll predicate every 20 ms (the recorder runs in another process) until timeout_s."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def recorded_topics(bag: Path) -> set[str]:
    try:
        return {message.topic for message in iter_raw_messages(bag)}
    except BagError:
        return set()


@contextlib.contextmanager
def recorder_process(bag: Path, *parameters: str) -> Iterator[subprocess.Popen]:
    """The recorder executable writing bag, with quick discovery and flushes; killed after the
    block if it is still running."""
    process = subprocess.Popen(
        [str(RECORDER) if RECORDER.exists() else sys.executable, *(
            [] if RECORDER.exists() else ['-m', 'pdf_planner.nodes.recorder']),
         '--ros-args', '-p', f'output_dir:={bag}', '-p', 'discovery_period_s:=0.05',
         '-p', 'flush_period_s:=0.05', *parameters],
        env=dict(os.environ), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        yield process
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_signal_finalizes_the_bag_of_a_recorder_process(tmp_path, signum):
    bag = tmp_path / 'run'
    with ros_context() as context:
        source = Node('source', context=context)
        goal = source.create_publisher(GaussianMixture, GOAL_PDF, LATCHED)
        goal.publish(GaussianMixture(time_s=3.0, weights=[1.0]))
        with recorder_process(bag) as process:
            assert wait_for(lambda: GOAL_PDF in recorded_topics(bag), 20.0)
            process.send_signal(signum)
            assert process.wait(timeout=20) == 0, process.stderr.read()
        source.destroy_node()
    assert (bag / 'metadata.yaml').is_file()
    info = bag_metadata(bag)
    assert info.finalized and info.topics[GOAL_PDF].message_count == 1
    with Reader(bag) as reader:
        assert GOAL_PDF in {connection.topic for connection in reader.connections}


def test_a_recorder_stopped_right_after_a_burst_keeps_every_delivered_message(tmp_path):
    bag = tmp_path / 'run'
    burst = 3000
    with ros_context() as context:
        source = Node('source', context=context)
        deep = QoSProfile(depth=burst, reliability=ReliabilityPolicy.RELIABLE)
        clock = source.create_publisher(Clock, CLOCK, deep)
        with recorder_process(bag, '-p', f'queue_depth:={burst}') as process:
            def recording() -> bool:                     # the recorder itself, not a stale peer
                clock.publish(Clock(clock=Time(sec=-1)))
                return CLOCK in recorded_topics(bag)

            assert wait_for(recording, 30.0)
            for second in range(burst):
                clock.publish(Clock(clock=Time(sec=second)))
            # delivered (a burst overflows the shared-memory port and the reliable protocol
            # repairs it later; the drain's quiet period is no promise to wait for repairs):
            assert clock.wait_for_all_acked(Duration(seconds=20))
            process.send_signal(signal.SIGINT)           # none may be lost by the stop
            assert process.wait(timeout=30) == 0, process.stderr.read()
        source.destroy_node()
    seconds = [message.clock.sec for _, _, _, message in read_bag(bag, topics=[CLOCK])]
    assert [second for second in seconds if second >= 0] == list(range(burst))
