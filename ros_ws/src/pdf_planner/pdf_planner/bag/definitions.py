"""What a bag is: its files and records, and the ros2msg definitions and QoS it carries of each
topic, as rosbag2 (Jazzy) writes them."""
from __future__ import annotations

import importlib
import json
import re
import struct
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping, NamedTuple

import numpy as np
from mcap.writer import CompressionType
from rclpy.duration import Infinite
from rclpy.qos import QoSProfile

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
TIME_MAPPING = ('log_time and publish_time: the simulated stamp the message carries in its '
                'first field (builtin_interfaces/Time or std_msgs/Header), or in the first item '
                'of a leading sequence of such messages (MarkerArray, TFMessage); for a message '
                'without one, the recorder clock (simulated /clock time) when it was received')

PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string', 'wstring'})
TYPE_NAME = re.compile(r'^([A-Za-z0-9_]+)/(?:msg/)?([A-Za-z0-9_]+)$')
FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
STAMP_TYPES = frozenset({'builtin_interfaces/Time', 'std_msgs/Header'})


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


def message_class(type_name: str) -> type:
    """Import the Python class of a ROS message type such as pdf_planner_msgs/msg/FleetState."""
    match = TYPE_NAME.match(type_name)
    if match is None:
        raise BagError(f'message type {type_name!r}: expected pkg/msg/Type')
    package, name = match.groups()
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError):
        raise BagError(f'message type {type_name!r}: not installed') from None


def message_type_name(message: Any) -> str:
    """The pkg/msg/Type name of a ROS message (the inverse of message_class)."""
    kind = type(message)
    return f'{kind.__module__.split(".", 1)[0]}/msg/{kind.__name__}'


def _package_share(package: str) -> Path:
    from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
    try:
        return Path(get_package_share_directory(package))
    except PackageNotFoundError:
        raise BagError(f'package {package!r}: not in the ament index') from None


@lru_cache(maxsize=None)
def _msg_text(type_name: str) -> str:
    match = TYPE_NAME.match(type_name)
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
    for match in FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in PRIMITIVE_TYPES:
            continue
        found.add(name if '/' in name else f'{package}/{name}')
    return sorted(found)


@lru_cache(maxsize=None)
def message_definition(type_name: str, root_text: str | None = None) -> str:
    """The full ros2msg definition of a type, nested types appended as rosbag2 writes them.

    The root .msg text comes first (root_text for a type whose package is not installed); each
    dependency, depth first and once, follows a line of 80 '=' and a `MSG: pkg/Type` line
    (rosbag2_cpp LocalMessageDefinitionSource).
    """
    seen: set[str] = set()

    def append(name: str) -> str:
        package = TYPE_NAME.match(name).group(1)
        text = root_text if name == type_name and root_text is not None else _msg_text(name)
        result = text
        for dependency in _msg_dependencies(text, package):
            if dependency not in seen:
                seen.add(dependency)
                result += f'\n{DEFINITION_DELIMITER}MSG: {dependency}\n' + append(dependency)
        return result

    return append(type_name)


def type_description_hash(type_name: str) -> str:
    """The RIHS01 type hash from the type's installed .json description, '' if there is none
    (or its package is not installed)."""
    package, name = TYPE_NAME.match(type_name).groups()
    try:
        path = _package_share(package) / 'msg' / f'{name}.json'
        hashes = json.loads(path.read_text(encoding='utf-8'))['type_hashes']
    except (BagError, OSError, ValueError, KeyError):
        return ''
    full_name = f'{package}/msg/{name}'
    return next((item['hash_string'] for item in hashes if item['type_name'] == full_name), '')


def _first_field(text: str, package: str) -> tuple[str, str] | None:
    """(type, array suffix such as '', '[]', '[<=4]' or '[3]') of a .msg text's first field."""
    for line in text.splitlines():
        code = line.split('#', 1)[0]
        words = code.split()
        if len(words) >= 2 and '=' not in code:
            name, bracket, rest = words[0].partition('[')
            full = name if '/' in name or name in PRIMITIVE_TYPES else f'{package}/{name}'
            return full, bracket + rest
    return None


def stamp_offset(definition: str, package: str) -> int | None:
    """Where a message's simulated stamp lies in its CDR payload, or None if it has none.

    A type whose first field is a builtin_interfaces/Time or a std_msgs/Header has it right
    after the encapsulation header (offset 4); one whose first field is a sequence of such
    types (visualization_msgs/MarkerArray, tf2_msgs/TFMessage) has its first item's after the
    sequence's count (offset 8, if the count is not 0).
    """
    sections = definition.split(DEFINITION_DELIMITER)
    texts = {'': sections[0]}
    for section in sections[1:]:
        head, _, body = section.partition('\n')
        texts[head.removeprefix('MSG: ').strip()] = body
    first = _first_field(texts[''], package)
    if first is None:
        return None
    name, array = first
    if name in STAMP_TYPES and not array:
        return 4
    if array.startswith('[]') or array.startswith('[<='):
        short = name.replace('/msg/', '/')
        item = _first_field(texts.get(short, ''), short.split('/', 1)[0])
        if item is not None and item[0] in STAMP_TYPES and not item[1]:
            return 8
    return None


def stamp_ns_from_cdr(data: bytes, offset: int = 4) -> int | None:
    """The builtin_interfaces/Time at offset of a CDR payload, in ns (sec int32, nanosec
    uint32); at offset 8, that of a leading sequence's first item, None if it is empty.

    Raises:
        BagError: if the payload is too short to hold it.
    """
    if len(data) < offset + 8:
        raise BagError(f'CDR payload of {len(data)} bytes is too short for a stamp at {offset}')
    endian = '<' if data[1] & 1 else '>'
    if offset == 8 and struct.unpack_from(f'{endian}I', data, 4)[0] == 0:
        return None
    seconds, nanoseconds = struct.unpack_from(f'{endian}iI', data, offset)
    return seconds * 1_000_000_000 + nanoseconds


def duration_dict(nanoseconds: int) -> dict[str, int]:
    return {'sec': nanoseconds // 1_000_000_000, 'nsec': nanoseconds % 1_000_000_000}


def qos_to_dict(profile: QoSProfile) -> dict[str, Any]:
    """A QoS profile as rosbag2 (metadata version 9) serializes it in offered_qos_profiles."""
    def policy(value: Any) -> str:
        return value.name.lower()

    def duration(value: Any) -> dict[str, int]:
        nanoseconds = value.nanoseconds
        return duration_dict(Infinite.nanoseconds if nanoseconds < 0 else nanoseconds)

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
