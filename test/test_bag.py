"""Bag writer: rosbags and mcap read what it writes; a killed writer's bag is recovered."""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk, StreamReader
from mcap_ros2.decoder import DecoderFactory
from pdf_planner_msgs.msg import (FleetState, GaussianMixture, HeadingCommand, ObstacleDetection,
                                  ObstacleMap)
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header
from visualization_msgs.msg import Marker, MarkerArray

from pdf_planner.bag import (bag_metadata, BagError, BagWriter, message_definition, read_bag,
                             recover_bag)
from pdf_planner.bag.definitions import (DEFINITION_DELIMITER, MESSAGE_RECORD_OVERHEAD_BYTES,
                                         stamp_offset)
from pdf_planner.core.scenario import default_scenario_path, load_scenario
from pdf_planner.msgs.tf import TF_MESSAGE_TYPE, TF_TOPIC, encode_tf_message, tf_message_definition

PACKAGE_ROOT = Path(__file__).resolve().parents[1] / 'ros_ws' / 'src' / 'pdf_planner'
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
STEPPED_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
TOPICS = {'/clock': 'rosgraph_msgs/msg/Clock', '/fleet_state': 'pdf_planner_msgs/msg/FleetState',
          '/goal_pdf': 'pdf_planner_msgs/msg/GaussianMixture',
          '/obstacles': 'pdf_planner_msgs/msg/ObstacleMap',
          '/auv_1/heading_command': 'pdf_planner_msgs/msg/HeadingCommand'}


def stamp(step: int) -> Time:
    return Time(sec=step, nanosec=250_000_000)


def fleet(step: int) -> FleetState:
    """Three AUVs at one step, every field set, AUV 2 inactive."""
    return FleetState(
        stamp=stamp(step), step=step, obstacles_known=1, auv_id=[0, 1, 2],
        x=[100.0 * step + auv for auv in range(3)], y=[-2.5 * auv for auv in range(3)],
        ground_velocity_x=[1.5] * 3, ground_velocity_y=[-0.25] * 3, surge_velocity=[1.75] * 3,
        sway_velocity=[0.125] * 3, heading_rad=[0.1 * auv for auv in range(3)],
        yaw_rate=[-0.01] * 3, energy=[3.0 * step] * 3, active=[True, True, False],
        stale=[False, step % 2 == 0, False])


def run_messages(steps: int) -> list[tuple[str, object, int]]:
    """(topic, message, log time ns) of a small run: latched inputs, then clock/state/command."""
    messages: list[tuple[str, object, int]] = [
        ('/goal_pdf', GaussianMixture(
            stamp=stamp(0), time_s=0.0, collocation_index=0, roi_x_max=90000.0,
            roi_y_max=82510.0, mean_x=[1.0e4, 5.0e4], mean_y=[2.0e4, 6.0e4],
            cov_xx=[4.0e7, 3.0e7], cov_xy=[1.0e6, -2.0e6], cov_yy=[5.0e7, 2.0e7],
            weights=[0.25, 0.75], track_detection_probability=0.4,
            uniform_track_detection_probability=0.3), 0),
        ('/obstacles', ObstacleMap(stamp=stamp(0), obstacles=[ObstacleDetection(
            stamp=stamp(0), obstacle_id=4, detected_by_auv_id=1,
            vertices_x=[0.0, 4.0, 4.0, 0.0], vertices_y=[0.0, 0.0, 4.0, 4.0])]), 0)]
    for step in range(1, steps + 1):
        time_ns = step * 1_000_000_000 + 250_000_000
        messages.append(('/clock', Clock(clock=stamp(step)), time_ns))
        messages.append(('/fleet_state', fleet(step), time_ns))
        messages.append(('/auv_1/heading_command', HeadingCommand(
            stamp=stamp(step), auv_id=1, step=step, heading_rad=0.01 * step, speed_mps=2.0,
            gradient_x=0.1, gradient_y=-0.2, escaping=step % 2 == 0), time_ns))
    return messages


def add_topics(writer: BagWriter) -> None:
    for topic, type_name in TOPICS.items():
        latched = topic in ('/goal_pdf', '/obstacles')
        writer.add_topic(topic, type_name,
                         offered_qos=[LATCHED_QOS if latched else STEPPED_QOS])


def write_run(path: Path, steps: int, **options) -> list[tuple[str, object, int]]:
    messages = run_messages(steps)
    with BagWriter(path, scenario_path=default_scenario_path(), **options) as writer:
        add_topics(writer)
        for topic, message, time_ns in messages:
            writer.write_message(topic, message, log_time_ns=time_ns)
    return messages


def assert_same(decoded, message) -> None:
    """Every field of a rosbags / mcap_ros2 decoded object equals the rclpy message's."""
    for name in message.get_fields_and_field_types():
        expected, actual = getattr(message, name), getattr(decoded, name)
        if hasattr(expected, 'get_fields_and_field_types'):
            assert_same(actual, expected)
        elif isinstance(expected, list) and expected and hasattr(expected[0], 'get_fields_and_'
                                                                 'field_types'):
            assert len(actual) == len(expected)
            for item_actual, item_expected in zip(actual, expected):
                assert_same(item_actual, item_expected)
        else:
            np.testing.assert_array_equal(np.asarray(actual), np.asarray(expected), err_msg=name)


def test_definition_appends_each_nested_type_once_as_rosbag2_does():
    definition = message_definition('pdf_planner_msgs/msg/ObstacleMap')
    blocks = definition.split(DEFINITION_DELIMITER)
    assert 'ObstacleDetection[] obstacles' in blocks[0]
    assert [block.splitlines()[0] for block in blocks[1:]] == [
        'MSG: builtin_interfaces/Time', 'MSG: pdf_planner_msgs/ObstacleDetection']


def test_rosbags_reads_every_field_and_metadata_counts(tmp_path):
    messages = write_run(tmp_path / 'run', steps=4)
    info = yaml.safe_load((tmp_path / 'run' / 'metadata.yaml').read_text())
    info = info['rosbag2_bagfile_information']
    assert (info['version'], info['storage_identifier']) == (9, 'mcap')
    assert info['message_count'] == len(messages)
    counts = {item['topic_metadata']['name']: item['message_count']
              for item in info['topics_with_message_count']}
    assert counts == {topic: sum(1 for m in messages if m[0] == topic) for topic in TOPICS}
    assert info['starting_time']['nanoseconds_since_epoch'] == 0
    assert info['duration']['nanoseconds'] == messages[-1][2]
    assert info['relative_file_paths'] == ['run_0.mcap']
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Reader(tmp_path / 'run') as reader:
        for connection in reader.connections:
            typestore.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        latched = {c.topic for c in reader.connections
                   if c.ext.offered_qos_profiles[0].durability.name == 'TRANSIENT_LOCAL'}
        assert latched == {'/goal_pdf', '/obstacles'}
        read = [(connection.topic, typestore.deserialize_cdr(raw, connection.msgtype), time_ns)
                for connection, time_ns, raw in reader.messages()]
    assert [(topic, time_ns) for topic, _, time_ns in read] == [
        (topic, time_ns) for topic, _, time_ns in messages]
    for (_, decoded, _), (_, message, _) in zip(read, messages):
        assert_same(decoded, message)


def test_mcap_reader_decodes_with_mcap_ros2_and_times_are_simulated(tmp_path):
    messages = write_run(tmp_path / 'run', steps=3)
    with open(tmp_path / 'run' / 'run_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        decoded = list(reader.iter_decoded_messages())
    assert len(decoded) == len(messages)
    for (schema, channel, record, value), (topic, message, time_ns) in zip(decoded, messages):
        assert channel.topic == topic and schema.encoding == 'ros2msg'
        assert channel.message_encoding == 'cdr'
        assert 'offered_qos_profiles' in channel.metadata
        stamp_of = message.clock if topic == '/clock' else message.stamp
        assert record.log_time == time_ns
        assert record.publish_time == 1_000_000_000 * stamp_of.sec + stamp_of.nanosec
        assert_same(value, message)


def test_read_bag_round_trips_messages_and_carries_the_scenario(tmp_path):
    messages = write_run(tmp_path / 'run', steps=3)
    read = list(read_bag(tmp_path / 'run'))
    assert [(m.topic, m.message, m.log_time_ns) for m in read] == messages
    assert [m.topic for m in read_bag(tmp_path / 'run', topics=['/clock'])] == ['/clock'] * 3
    info = bag_metadata(tmp_path / 'run')
    scenario = load_scenario(default_scenario_path())
    assert info.finalized and info.message_count == len(messages)
    assert info.scenario_text == default_scenario_path().read_text(encoding='utf-8')
    assert info.scenario_name == scenario.name
    polygons = scenario.settings.obstacles.polygons_m
    assert len(info.obstacles_m) == len(polygons)
    for actual, expected in zip(info.obstacles_m, polygons):
        np.testing.assert_array_equal(actual, np.asarray(expected))
    assert info.topics['/goal_pdf'].latched and not info.topics['/fleet_state'].latched


def test_lz4_chunks_open_with_rosbags(tmp_path):
    messages = write_run(tmp_path / 'run', steps=20, compression='lz4', chunk_size_bytes=2048)
    with Reader(tmp_path / 'run') as reader:
        assert reader.message_count == len(messages)
    assert [m.message for m in read_bag(tmp_path / 'run')] == [m[1] for m in messages]


def chunk_spans_and_counts(mcap_path: Path) -> list[tuple[int, int, int]]:
    """(start offset, end offset, message count) of every chunk of a finalized MCAP."""
    with open(mcap_path, 'rb') as stream:
        indexes = make_reader(stream).get_summary().chunk_indexes
    with open(mcap_path, 'rb') as stream:
        counts = [sum(isinstance(item, Message) for item in breakup_chunk(record))
                  for record in StreamReader(stream, emit_chunks=True).records
                  if isinstance(record, Chunk)]
    return [(index.chunk_start_offset, index.chunk_start_offset + index.chunk_length, count)
            for index, count in zip(indexes, counts, strict=True)]


def test_truncated_bag_is_read_and_recovered_up_to_its_last_complete_chunk(tmp_path):
    messages = write_run(tmp_path / 'full', steps=60, chunk_size_bytes=4096)
    source = tmp_path / 'full' / 'full_0.mcap'
    chunks = chunk_spans_and_counts(source)
    assert len(chunks) >= 5
    cut = (chunks[3][0] + chunks[3][1]) // 2            # in the middle of the fourth chunk
    bag = tmp_path / 'killed'
    bag.mkdir()
    (bag / 'killed_0.mcap').write_bytes(source.read_bytes()[:cut])
    expected = messages[:sum(count for _, _, count in chunks[:3])]
    assert [(m.topic, m.message, m.log_time_ns) for m in read_bag(bag)] == expected
    assert not bag_metadata(bag).finalized
    report = recover_bag(bag)
    assert not report.was_finalized and report.message_count == len(expected)
    assert report.discarded_bytes == cut - chunks[3][0]
    info = bag_metadata(bag)
    assert info.finalized and info.scenario_name == load_scenario(default_scenario_path()).name
    with Reader(bag) as reader:
        assert reader.message_count == len(expected)
        assert {c.topic for c in reader.connections} == set(TOPICS)
    assert recover_bag(bag).was_finalized


WRITER_SCRIPT = textwrap.dedent('''
    import sys
    from pdf_planner.bag import BagWriter
    from rosgraph_msgs.msg import Clock
    from builtin_interfaces.msg import Time
    writer = BagWriter(sys.argv[1], chunk_size_bytes=1024)
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    for step in range(1, 1001):
        writer.write_message('/clock', Clock(clock=Time(sec=step)), log_time_ns=step * 10**9)
    print(writer.message_count, flush=True)
    sys.stdin.readline()
''')


def test_writer_killed_with_sigkill_loses_at_most_its_open_chunk(tmp_path):
    bag = tmp_path / 'killed'
    environment = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(PACKAGE_ROOT), os.environ.get('PYTHONPATH', '')]))
    process = subprocess.Popen([sys.executable, '-c', WRITER_SCRIPT, str(bag)], env=environment,
                               stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    written = int(process.stdout.readline())
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=10)
    assert process.returncode == -signal.SIGKILL and not (bag / 'metadata.yaml').exists()
    report = recover_bag(bag)
    clock_record_bytes = 12 + MESSAGE_RECORD_OVERHEAD_BYTES   # CDR Clock: header, sec, nanosec
    per_chunk = -(-1024 // clock_record_bytes)                # at most this many in one chunk
    assert written - per_chunk <= report.message_count < written
    times = [m.log_time_ns for m in read_bag(bag)]
    assert times == [step * 10**9 for step in range(1, report.message_count + 1)]
    with Reader(bag) as reader:
        assert reader.message_count == report.message_count


def test_bad_use_is_refused_by_name(tmp_path):
    (tmp_path / 'full').mkdir()
    (tmp_path / 'full' / 'x').write_text('')
    with pytest.raises(BagError, match='not an empty directory'):
        BagWriter(tmp_path / 'full')
    with pytest.raises(BagError, match='compression'):
        BagWriter(tmp_path / 'other', compression='zip')
    with BagWriter(tmp_path / 'bag') as writer:
        with pytest.raises(BagError, match="topic '/nowhere' was not added"):
            writer.write('/nowhere', b'\0\1\0\0', log_time_ns=0)
        with pytest.raises(BagError, match='no definition'):
            writer.add_topic('/x', 'pdf_planner_msgs/msg/NoSuchType')
    with pytest.raises(BagError, match='closed'):
        writer.flush()
    with pytest.raises(BagError, match='no MCAP file'):
        list(read_bag(tmp_path / 'full'))


def test_a_topic_of_a_type_not_installed_is_recorded_and_left_out_of_read_bag(tmp_path):
    transforms = encode_tf_message(stamp_ns=2_500_000_000, parent_frame='map',
                                   child_frames=['auv_0/base_link', 'auv_7/base_link'],
                                   positions_m=[[10.0, 20.0], [30.0, 40.0]],
                                   yaws_rad=[0.5, -3.0])
    with BagWriter(tmp_path / 'run') as writer:
        writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
        writer.add_topic(TF_TOPIC, TF_MESSAGE_TYPE, definition=tf_message_definition())
        writer.write(TF_TOPIC, transforms, log_time_ns=2_500_000_000)
        writer.write_message('/clock', Clock(clock=Time(sec=2)), log_time_ns=2 * 10**9)
    assert [m.topic for m in read_bag(tmp_path / 'run')] == ['/clock']
    with pytest.raises(BagError, match='not installed'):
        list(read_bag(tmp_path / 'run', topics=[TF_TOPIC]))
    typestore = get_typestore(Stores.ROS2_JAZZY)      # rosbags' own tf2_msgs, its serializer
    with Reader(tmp_path / 'run') as reader:
        (connection, log_time_ns, raw), = [item for item in reader.messages()
                                           if item[0].topic == TF_TOPIC]
        assert connection.msgtype == TF_MESSAGE_TYPE and log_time_ns == 2_500_000_000
        message = typestore.deserialize_cdr(raw, TF_MESSAGE_TYPE)
        assert bytes(typestore.serialize_cdr(message, TF_MESSAGE_TYPE)) == transforms
    second = message.transforms[1]
    assert (second.header.frame_id, second.child_frame_id) == ('map', 'auv_7/base_link')
    assert (second.transform.translation.x, second.transform.translation.y) == (30.0, 40.0)
    assert (second.transform.rotation.z, second.transform.rotation.w) == pytest.approx(
        (math.sin(-1.5), math.cos(-1.5)))


@pytest.mark.parametrize(('type_name', 'offset'), [
    ('pdf_planner_msgs/msg/FleetState', 4), ('geometry_msgs/msg/PoseArray', 4),
    ('rosgraph_msgs/msg/Clock', 4), ('visualization_msgs/msg/MarkerArray', 8),
    ('std_msgs/msg/String', None), ('pdf_planner_msgs/msg/CurrentModelInfo', None)])
def test_the_stamp_is_found_first_or_in_a_leading_sequences_first_item(type_name, offset):
    assert stamp_offset(message_definition(type_name), type_name.split('/')[0]) == offset


def test_a_marker_array_is_logged_at_its_first_markers_stamp_and_an_empty_one_has_none(tmp_path):
    with BagWriter(tmp_path / 'run') as writer:
        writer.add_topic('/viz', 'visualization_msgs/msg/MarkerArray')
        stamped = serialize_message(MarkerArray(markers=[Marker(header=Header(
            stamp=Time(sec=3, nanosec=4)))]))
        assert writer.stamp_ns('/viz', stamped) == 3_000_000_004
        assert writer.stamp_ns('/viz', serialize_message(MarkerArray())) is None
        assert writer.stamp_ns('/viz', stamped[:10]) is None          # too short: none
