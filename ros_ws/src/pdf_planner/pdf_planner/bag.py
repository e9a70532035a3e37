"""Run recordings: rosbag2-compatible MCAP bags (write, read, recover) carrying their scenario."""
from __future__ import annotations

import hashlib
import importlib
import io
import json
import os
import re
import shutil
import struct
import zlib
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, NamedTuple, Sequence

import numpy as np
import yaml
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk, MAGIC_SIZE
from mcap.writer import CompressionType, Writer
from rclpy.duration import Infinite
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message, serialize_message

from pdf_planner.core.scenario import as_points, load_scenario, require, Scenario, ScenarioError
from pdf_planner.files import write_text_atomically

METADATA_FILE = 'metadata.yaml'
ROSBAG2_VERSION = 9                      # what rosbag2 on Jazzy writes
ROS_DISTRO = 'jazzy'
SCENARIO_ATTACHMENT = 'scenario.yaml'    # the scenario file, verbatim, as an MCAP attachment
PDF_PLANNER_METADATA = 'pdf_planner'     # MCAP metadata record: scenario identity, ground truth
ROSBAG2_METADATA = 'rosbag2'             # MCAP metadata record rosbag2 writes on close
DEFAULT_CHUNK_SIZE_BYTES = 1024 * 1024
MESSAGE_RECORD_OVERHEAD_BYTES = 31       # opcode, length, channel, sequence, two times
DEFINITION_DELIMITER = '=' * 80 + '\n'
MCAP_MAGIC = b'\x89MCAP0\r\n'
COMPRESSIONS = {'none': CompressionType.NONE, 'lz4': CompressionType.LZ4}
TIME_MAPPING = ('log_time: the recorder clock (simulated /clock time under use_sim_time) when '
                'the message was received; publish_time: the stamp the message carries in its '
                'first field (builtin_interfaces/Time or std_msgs/Header), else log_time')

_PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string', 'wstring'})
_TYPE_NAME = re.compile(r'^([A-Za-z0-9_]+)/(?:msg/)?([A-Za-z0-9_]+)$')
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_STAMP_TYPES = frozenset({'builtin_interfaces/Time', 'std_msgs/Header'})


class BagError(ValueError):
    """A bag that cannot be written or read; the message names the bag and the problem."""


class BagMessage(NamedTuple):
    """One deserialized message of a bag."""

    topic: str
    type_name: str          # e.g. pdf_planner_msgs/msg/FleetState
    log_time_ns: int
    message: Any


class RawBagMessage(NamedTuple):
    """One message of a bag, still CDR-serialized."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


@dataclass(frozen=True)
class TopicInfo:
    """A recorded topic: its type, message count and the QoS its publishers offered."""

    name: str
    type_name: str
    message_count: int
    offered_qos: tuple[Mapping[str, Any], ...]
    definition: str

    @property
    def latched(self) -> bool:
        """True when a publisher offered transient-local durability (a latched topic)."""
        return any(qos.get('durability') == 'transient_local' for qos in self.offered_qos)


@dataclass(frozen=True)
class BagInfo:
    """What a bag holds besides its messages: topics, times, the scenario and the ground truth."""

    path: Path
    mcap_path: Path
    finalized: bool                       # the MCAP has its footer and metadata.yaml exists
    topics: dict[str, TopicInfo]
    message_count: int
    start_time_ns: int
    end_time_ns: int
    scenario_text: str | None
    scenario_name: str
    obstacles_m: list[np.ndarray]         # ground-truth polygons, (N, 2) arrays [m]
    metadata: dict[str, dict[str, str]]   # every MCAP metadata record by name
    attachments: dict[str, bytes] = field(default_factory=dict)


@dataclass(frozen=True)
class RecoveryReport:
    """What recover_bag kept of a bag whose writer died."""

    path: Path
    was_finalized: bool       # nothing to do: the bag was already complete
    message_count: int        # messages in the recovered bag
    discarded_bytes: int      # tail of the MCAP that was not a complete record or chunk


def scenario_obstacles_m(scenario: Scenario) -> list[np.ndarray]:
    """The ground-truth obstacle polygons [m] of a scenario (obstacles.polygons_m), [] if none."""
    if 'obstacles' not in scenario.raw:
        return []
    polygons = require(scenario.section('obstacles'), 'polygons_m', 'obstacles')
    if not isinstance(polygons, list):
        raise ScenarioError(f'obstacles.polygons_m: expected a list, got {polygons!r}')
    return [as_points(polygon, f'obstacles.polygons_m[{index}]')
            for index, polygon in enumerate(polygons)]


def message_class(type_name: str) -> type:
    """Import the Python class of a ROS message type such as pdf_planner_msgs/msg/FleetState."""
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise BagError(f'message type {type_name!r}: expected pkg/msg/Type')
    package, name = match.groups()
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError):
        raise BagError(f'message type {type_name!r}: not installed') from None


def _package_share(package: str) -> Path:
    from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
    try:
        return Path(get_package_share_directory(package))
    except PackageNotFoundError:
        raise BagError(f'package {package!r}: not in the ament index') from None


@lru_cache(maxsize=None)
def _msg_text(type_name: str) -> str:
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise BagError(f'message type {type_name!r}: expected pkg/msg/Type')
    package, name = match.groups()
    path = _package_share(package) / 'msg' / f'{name}.msg'
    try:
        return path.read_text(encoding='utf-8')
    except OSError:
        raise BagError(f'message type {type_name!r}: no definition at {path}') from None


def _msg_dependencies(text: str, package: str) -> list[str]:
    """Non-primitive field types of a .msg text, sorted, as rosbag2's definition source does."""
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in _PRIMITIVE_TYPES:
            continue
        found.add(name if '/' in name else f'{package}/{name}')
    return sorted(found)


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """The full ros2msg definition of a type, nested types appended as rosbag2 writes them.

    The root .msg text comes first; each dependency, depth first and once, follows a line of 80
    '=' and a `MSG: pkg/Type` line (rosbag2_cpp LocalMessageDefinitionSource).
    """
    seen: set[str] = set()

    def append(name: str) -> str:
        package = _TYPE_NAME.match(name).group(1)
        text = _msg_text(name)
        result = text
        for dependency in _msg_dependencies(text, package):
            if dependency not in seen:
                seen.add(dependency)
                result += f'\n{DEFINITION_DELIMITER}MSG: {dependency}\n' + append(dependency)
        return result

    return append(type_name)


def type_description_hash(type_name: str) -> str:
    """The RIHS01 type hash from the type's installed .json description, '' if there is none."""
    package, name = _TYPE_NAME.match(type_name).groups()
    path = _package_share(package) / 'msg' / f'{name}.json'
    try:
        hashes = json.loads(path.read_text(encoding='utf-8'))['type_hashes']
    except (OSError, ValueError, KeyError):
        return ''
    full_name = f'{package}/msg/{name}'
    return next((item['hash_string'] for item in hashes if item['type_name'] == full_name), '')


def _first_field_type(definition: str, package: str) -> str | None:
    root = definition.split(DEFINITION_DELIMITER, 1)[0]
    for line in root.splitlines():
        words = line.split('#', 1)[0].split()
        if len(words) >= 2 and '=' not in line.split('#', 1)[0]:
            name = words[0].split('[', 1)[0]
            return name if '/' in name or name in _PRIMITIVE_TYPES else f'{package}/{name}'
    return None


def stamp_ns_from_cdr(data: bytes) -> int:
    """The builtin_interfaces/Time that leads a CDR payload, in ns (sec int32, nanosec uint32)."""
    if len(data) < 12:
        raise BagError(f'CDR payload of {len(data)} bytes is too short for a leading stamp')
    endian = '<' if data[1] & 1 else '>'
    seconds, nanoseconds = struct.unpack_from(f'{endian}iI', data, 4)
    return seconds * 1_000_000_000 + nanoseconds


def _duration_dict(nanoseconds: int) -> dict[str, int]:
    return {'sec': nanoseconds // 1_000_000_000, 'nsec': nanoseconds % 1_000_000_000}


def qos_to_dict(profile: QoSProfile) -> dict[str, Any]:
    """A QoS profile as rosbag2 (metadata version 9) serializes it in offered_qos_profiles."""
    def policy(value: Any) -> str:
        return value.name.lower()

    def duration(value: Any) -> dict[str, int]:
        nanoseconds = value.nanoseconds
        return _duration_dict(Infinite.nanoseconds if nanoseconds < 0 else nanoseconds)

    return {
        'history': policy(profile.history),
        'depth': int(profile.depth),
        'reliability': policy(profile.reliability),
        'durability': policy(profile.durability),
        'deadline': duration(profile.deadline),
        'lifespan': duration(profile.lifespan),
        'liveliness': policy(profile.liveliness),
        'liveliness_lease_duration': duration(profile.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions),
    }


@dataclass
class _Topic:
    name: str
    type_name: str
    channel_id: int
    offered_qos: tuple[Mapping[str, Any], ...]
    definition: str
    type_hash: str
    leading_stamp: bool
    message_count: int = 0


class BagWriter:
    """Writes a rosbag2-compatible bag directory: `<name>_0.mcap` and metadata.yaml.

    The MCAP has profile ros2, ros2msg schemas, CDR payloads and chunks of about
    chunk_size_bytes; a finished chunk is handed to the OS at once, so a writer killed with
    SIGKILL loses at most the open chunk (recover_bag rebuilds the rest). The scenario file is an
    attachment and the ground-truth obstacles a metadata record, both written first. Not
    thread-safe: call it from one thread. close() (or leaving the `with` block) finalizes.
    """

    def __init__(self, path: str | Path, *, scenario_path: str | Path | None = None,
                 chunk_size_bytes: int = DEFAULT_CHUNK_SIZE_BYTES, compression: str = 'none',
                 mcap_name: str | None = None):
        """Create the bag directory (it must not exist or be empty) and start the MCAP.

        Args:
            path: the bag directory.
            scenario_path: a scenario YAML to embed with its ground-truth obstacles.
            chunk_size_bytes: a chunk is closed once its messages reach this size.
            compression: chunk compression, none (as rosbag2 by default) or lz4.
            mcap_name: the MCAP file name, `<directory name>_0.mcap` by default.
        """
        scenario = load_scenario(scenario_path) if scenario_path is not None else None
        self.path = Path(path)
        if chunk_size_bytes <= 0:
            raise BagError(f'chunk_size_bytes: must be > 0, got {chunk_size_bytes}')
        if compression not in COMPRESSIONS:
            raise BagError(f'compression: expected one of {sorted(COMPRESSIONS)}, '
                           f'got {compression!r}')
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagError(f'{self.path}: already exists and is not an empty directory')
        self.path.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.path / (mcap_name or f'{self.path.name}_0.mcap')
        self._chunk_size_bytes = chunk_size_bytes
        self._compression = compression
        self._stream = open(self.mcap_path, 'wb')
        self._mcap = Writer(self._stream, chunk_size=2 * chunk_size_bytes + 1,
                            compression=COMPRESSIONS[compression])
        self._mcap.start(profile='ros2', library='pdf_planner.bag (mcap-python)')
        self._schemas: dict[tuple[str, str], int] = {}
        self._topics: dict[str, _Topic] = {}
        self._open_chunk_bytes = 0
        self._start_ns: int | None = None
        self._end_ns = 0
        self.durable_end_ns: int | None = None
        """log_time of the last message handed to the OS (a later failure keeps it)."""
        self.custom_data: dict[str, str] = {}
        """Written to metadata.yaml custom_data on close (string values)."""
        self._closed = False
        if scenario is not None:
            self.add_scenario(Path(scenario_path).read_text(encoding='utf-8'), name=scenario.name,
                              obstacles_m=scenario_obstacles_m(scenario))

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(topic.message_count for topic in self._topics.values())

    @property
    def topics(self) -> list[str]:
        """Names of the topics added so far."""
        return list(self._topics)

    def add_scenario(self, text: str, *, name: str = '',
                     obstacles_m: Sequence[np.ndarray] = ()) -> None:
        """Embed the scenario file (attachment) and the ground-truth obstacle polygons [m]."""
        digest = hashlib.sha256(text.encode('utf-8')).hexdigest()
        self.add_attachment(SCENARIO_ATTACHMENT, 'application/yaml', text.encode('utf-8'))
        polygons = [np.asarray(polygon, dtype=float).tolist() for polygon in obstacles_m]
        self.add_metadata(PDF_PLANNER_METADATA, {
            'scenario_name': name, 'scenario_sha256': digest,
            'obstacles_m': json.dumps(polygons), 'time_mapping': TIME_MAPPING})
        self.custom_data.update({'pdf_planner.scenario_name': name,
                                 'pdf_planner.scenario_sha256': digest})

    def add_attachment(self, name: str, media_type: str, data: bytes, *,
                       log_time_ns: int = 0) -> None:
        """Write an MCAP attachment now (outside chunks, so a killed writer keeps it)."""
        self._check_open()
        self._mcap.add_attachment(create_time=log_time_ns, log_time=log_time_ns, name=name,
                                  media_type=media_type, data=data)
        self._stream.flush()

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP metadata record now (outside chunks)."""
        self._check_open()
        self._mcap.add_metadata(name, dict(data))
        self._stream.flush()

    def add_topic(self, name: str, type_name: str, *,
                  offered_qos: Iterable[Mapping[str, Any] | QoSProfile] = (),
                  definition: str | None = None) -> None:
        """Add a topic (an MCAP channel with its schema); a topic already added is left as is.

        Args:
            name: topic name, e.g. /fleet_state.
            type_name: pkg/msg/Type.
            offered_qos: the publishers' QoS (rclpy profiles or rosbag2 dicts), kept for replay.
            definition: the ros2msg text; generated from the installed .msg files by default.
        """
        self._check_open()
        if name in self._topics:
            return
        if definition is None:
            definition = message_definition(type_name)
        qos = tuple(qos_to_dict(item) if isinstance(item, QoSProfile) else dict(item)
                    for item in offered_qos)
        key = (type_name, definition)
        if key not in self._schemas:
            self._schemas[key] = self._mcap.register_schema(
                name=type_name, encoding='ros2msg', data=definition.encode('utf-8'))
        package = _TYPE_NAME.match(type_name).group(1) if _TYPE_NAME.match(type_name) else ''
        type_hash = type_description_hash(type_name) if package else ''
        channel_id = self._mcap.register_channel(
            topic=name, message_encoding='cdr', schema_id=self._schemas[key],
            metadata={'offered_qos_profiles': yaml.safe_dump(list(qos), sort_keys=False),
                      'topic_type_hash': type_hash})
        self._topics[name] = _Topic(
            name=name, type_name=type_name, channel_id=channel_id, offered_qos=qos,
            definition=definition, type_hash=type_hash,
            leading_stamp=_first_field_type(definition, package) in _STAMP_TYPES)

    def write(self, topic: str, data: bytes, *, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Write one CDR-serialized message of an added topic.

        Args:
            topic: a topic added with add_topic.
            data: the CDR payload (what rclpy.serialization.serialize_message returns).
            log_time_ns: [ns] reception time on the recorder's (simulated) clock.
            publish_time_ns: [ns] send time; by default the message's leading stamp if its type
                starts with one, else log_time_ns.
        """
        self._check_open()
        if topic not in self._topics:
            raise BagError(f'{self.path}: topic {topic!r} was not added')
        if log_time_ns < 0:
            raise BagError(f'log_time_ns: must be >= 0, got {log_time_ns}')
        entry = self._topics[topic]
        if publish_time_ns is None:
            publish_time_ns = stamp_ns_from_cdr(data) if entry.leading_stamp else log_time_ns
        self._mcap.add_message(channel_id=entry.channel_id, log_time=log_time_ns, data=data,
                               publish_time=max(publish_time_ns, 0))
        entry.message_count += 1
        if self._start_ns is None or log_time_ns < self._start_ns:
            self._start_ns = log_time_ns
        self._end_ns = max(self._end_ns, log_time_ns)
        self._open_chunk_bytes += len(data) + MESSAGE_RECORD_OVERHEAD_BYTES
        if self._open_chunk_bytes >= self._chunk_size_bytes:
            self.flush()

    def write_message(self, topic: str, message: Any, *, log_time_ns: int,
                      publish_time_ns: int | None = None) -> None:
        """Serialize a ROS message and write it (see write)."""
        self.write(topic, serialize_message(message), log_time_ns=log_time_ns,
                   publish_time_ns=publish_time_ns)

    def flush(self) -> None:
        """Close the open chunk, if it holds messages, and hand everything to the OS."""
        self._check_open()
        self._mcap.flush()
        self._stream.flush()
        self._open_chunk_bytes = 0
        if self._start_ns is not None:
            self.durable_end_ns = self._end_ns

    def close(self) -> None:
        """Write the last chunk, the MCAP summary and footer, then metadata.yaml. Idempotent."""
        if self._closed:
            return
        self._closed = True
        metadata = self._bag_metadata()
        self._mcap.add_metadata(ROSBAG2_METADATA, {
            'serialized_metadata': yaml.safe_dump(metadata, sort_keys=False)})
        self._mcap.finish()
        self._stream.close()
        write_text_atomically(self.path / METADATA_FILE, yaml.safe_dump(
            {'rosbag2_bagfile_information': metadata}, sort_keys=False))

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f'{self.path}: the bag writer is closed')

    def _bag_metadata(self) -> dict[str, Any]:
        start = self._start_ns or 0
        duration = self._end_ns - start if self._start_ns is not None else 0
        count = self.message_count
        return {
            'version': ROSBAG2_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': [
                {'topic_metadata': {
                    'name': topic.name, 'type': topic.type_name, 'serialization_format': 'cdr',
                    'offered_qos_profiles': [dict(qos) for qos in topic.offered_qos],
                    'type_description_hash': topic.type_hash},
                 'message_count': topic.message_count}
                for topic in self._topics.values()],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [self.mcap_path.name],
            'files': [{'path': self.mcap_path.name,
                       'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration},
                       'message_count': count}],
            'custom_data': dict(self.custom_data),
            'ros_distro': ROS_DISTRO,
        }


@dataclass
class _Scan:
    """Everything readable in an MCAP, in file order, and where the readable part ends."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    attachments: list[Attachment] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)
    footer: bool = False
    readable_bytes: int = 0
    total_bytes: int = 0


def _channel_qos(channel: Channel) -> list[dict[str, Any]]:
    """The offered_qos_profiles of a channel's metadata (a YAML list), [] if absent."""
    return yaml.safe_load(channel.metadata.get('offered_qos_profiles') or '[]') or []


def _mcap_file(path: Path) -> Path:
    path = Path(path)
    if path.is_file():
        return path
    metadata_file = path / METADATA_FILE
    if metadata_file.is_file():
        try:
            info = yaml.safe_load(metadata_file.read_text(encoding='utf-8'))
            relative = info['rosbag2_bagfile_information']['relative_file_paths'][0]
            if (path / relative).is_file():
                return path / relative
        except (yaml.YAMLError, KeyError, IndexError, TypeError):
            pass
    candidates = sorted(path.glob('*.mcap')) if path.is_dir() else []
    if not candidates:
        raise BagError(f'{path}: no MCAP file (not a bag directory)')
    return candidates[0]


TOP_LEVEL_RECORDS = {Opcode.HEADER: Header, Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel,
                     Opcode.ATTACHMENT: Attachment, Opcode.METADATA: Metadata,
                     Opcode.FOOTER: Footer}
"""Records a tolerant read decodes outside chunks, by opcode."""


def _records(stream: io.BufferedReader, scan: _Scan) -> Iterator[Any]:
    """Yield complete top-level records; stop quietly at a truncated or corrupt one."""
    if stream.read(MAGIC_SIZE) != MCAP_MAGIC:
        raise BagError(f'{stream.name}: not an MCAP file (bad magic)')
    scan.readable_bytes = MAGIC_SIZE
    while True:
        head = stream.read(9)
        if len(head) < 9:
            return
        opcode, length = struct.unpack('<BQ', head)
        if length > scan.total_bytes:
            return
        body = stream.read(length)
        if len(body) < length:
            return
        record_stream = ReadDataStream(io.BytesIO(body))
        try:
            if opcode == Opcode.CHUNK:
                chunk = Chunk.read(record_stream)
                if chunk.uncompressed_crc and zlib.crc32(
                        _chunk_data(chunk)) != chunk.uncompressed_crc:
                    return
                records = breakup_chunk(chunk)
            elif opcode in TOP_LEVEL_RECORDS:
                records = [TOP_LEVEL_RECORDS[opcode].read(record_stream)]
            else:
                records = []
        except (struct.error, ValueError, RuntimeError, McapError):
            return
        scan.readable_bytes = stream.tell()
        for record in records:
            if isinstance(record, Schema):
                scan.schemas[record.id] = record
            elif isinstance(record, Channel):
                scan.channels[record.id] = record
            elif isinstance(record, Attachment):
                scan.attachments.append(record)
            elif isinstance(record, Metadata):
                scan.metadata.append(record)
            elif isinstance(record, Footer):
                scan.footer = True
            yield record
        if scan.footer:
            return


def _chunk_data(chunk: Chunk) -> bytes:
    if chunk.compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(chunk.data)
    if chunk.compression:
        raise BagError(f'chunk compression {chunk.compression!r} is not supported')
    return chunk.data


def _scan_messages(path: Path, scan: _Scan) -> Iterator[Any]:
    mcap_path = _mcap_file(path)
    scan.total_bytes = mcap_path.stat().st_size
    with open(mcap_path, 'rb') as stream:
        yield from _records(stream, scan)


def _full_scan(path: Path) -> _Scan:
    scan = _Scan()
    for _ in _scan_messages(path, scan):
        pass
    return scan


def iter_raw_messages(path: str | Path, topics: Iterable[str] | None = None
                      ) -> Iterator[RawBagMessage]:
    """The CDR messages of a bag in file (recording) order; a truncated MCAP is read up to its
    last complete chunk."""
    wanted = set(topics) if topics is not None else None
    scan = _Scan()
    for record in _scan_messages(Path(path), scan):
        if not isinstance(record, Message):
            continue
        channel = scan.channels.get(record.channel_id)
        if channel is None or (wanted is not None and channel.topic not in wanted):
            continue
        schema = scan.schemas.get(channel.schema_id)
        yield RawBagMessage(channel.topic, schema.name if schema else '', record.log_time,
                            record.publish_time, bytes(record.data))


def read_bag(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """The messages of a bag, deserialized with the installed classes, in recording order."""
    classes: dict[str, type] = {}
    for raw in iter_raw_messages(path, topics):
        if raw.type_name not in classes:
            classes[raw.type_name] = message_class(raw.type_name)
        yield BagMessage(raw.topic, raw.type_name, raw.log_time_ns,
                         deserialize_message(raw.data, classes[raw.type_name]))


def bag_metadata(path: str | Path) -> BagInfo:
    """Topics, counts, times, the embedded scenario and the ground-truth obstacles of a bag."""
    path = Path(path)
    scan = _Scan()
    counts: dict[int, int] = {}
    start, end = None, 0
    for record in _scan_messages(path, scan):
        if isinstance(record, Message):
            counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
            start = record.log_time if start is None else min(start, record.log_time)
            end = max(end, record.log_time)
    metadata = {record.name: dict(record.metadata) for record in scan.metadata}
    attachments = {record.name: bytes(record.data) for record in scan.attachments}
    topics = {}
    for channel in scan.channels.values():
        schema = scan.schemas.get(channel.schema_id)
        topics[channel.topic] = TopicInfo(
            name=channel.topic, type_name=schema.name if schema else '',
            message_count=counts.get(channel.id, 0), offered_qos=tuple(_channel_qos(channel)),
            definition=schema.data.decode('utf-8') if schema else '')
    ours = metadata.get(PDF_PLANNER_METADATA, {})
    scenario = attachments.get(SCENARIO_ATTACHMENT)
    return BagInfo(
        path=path, mcap_path=_mcap_file(path),
        finalized=scan.footer and (path.is_file() or (path / METADATA_FILE).is_file()),
        topics=topics, message_count=sum(counts.values()), start_time_ns=start or 0,
        end_time_ns=end, scenario_text=scenario.decode('utf-8') if scenario else None,
        scenario_name=ours.get('scenario_name', ''),
        obstacles_m=[np.asarray(polygon, dtype=float)
                     for polygon in json.loads(ours.get('obstacles_m', '[]'))],
        metadata=metadata, attachments=attachments)


def recover_bag(path: str | Path) -> RecoveryReport:
    """Rebuild a valid bag (MCAP with summary and footer, metadata.yaml) from a killed writer's.

    Every complete record is kept: the attachments and metadata written at the start and every
    message of every complete chunk; the unfinished tail (at most one chunk) is discarded. The
    MCAP is rewritten beside the original and moved over it, then metadata.yaml is written.
    """
    path = Path(path)
    if not path.is_dir():
        raise BagError(f'{path}: not a bag directory')
    mcap_path = _mcap_file(path)
    scan = _full_scan(path)
    if scan.footer and (path / METADATA_FILE).is_file():
        return RecoveryReport(path=path, was_finalized=True,
                              message_count=bag_metadata(path).message_count, discarded_bytes=0)
    staging = path.with_name(f'.{path.name}.recovering')
    if staging.exists():
        shutil.rmtree(staging)
    with BagWriter(staging, mcap_name=mcap_path.name) as writer:
        for attachment in scan.attachments:
            writer.add_attachment(attachment.name, attachment.media_type, attachment.data,
                                  log_time_ns=attachment.log_time)
        for record in scan.metadata:
            if record.name != ROSBAG2_METADATA:
                writer.add_metadata(record.name, record.metadata)
        custom = next((dict(record.metadata) for record in scan.metadata
                       if record.name == PDF_PLANNER_METADATA), {})
        if custom:
            writer.custom_data.update({
                'pdf_planner.scenario_name': custom.get('scenario_name', ''),
                'pdf_planner.scenario_sha256': custom.get('scenario_sha256', '')})
        for channel in scan.channels.values():
            schema = scan.schemas.get(channel.schema_id)
            writer.add_topic(channel.topic, schema.name if schema else '',
                             offered_qos=_channel_qos(channel),
                             definition=schema.data.decode('utf-8') if schema else '')
        for raw in iter_raw_messages(path):
            writer.write(raw.topic, raw.data, log_time_ns=raw.log_time_ns,
                         publish_time_ns=raw.publish_time_ns)
        count = writer.message_count
    os.replace(staging / mcap_path.name, mcap_path)
    os.replace(staging / METADATA_FILE, path / METADATA_FILE)
    shutil.rmtree(staging)
    return RecoveryReport(path=path, was_finalized=False, message_count=count,
                          discarded_bytes=scan.total_bytes - scan.readable_bytes)
