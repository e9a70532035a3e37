"""Writing a bag: a rosbag2-compatible MCAP with its scenario, chunk by chunk."""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, KeysView, Mapping, Sequence

import numpy as np
import yaml
from mcap.writer import Writer
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message

from pdf_planner.bag.definitions import (COMPRESSIONS, DEFAULT_CHUNK_SIZE_BYTES, METADATA_FILE,
                                         MESSAGE_RECORD_OVERHEAD_BYTES, PDF_PLANNER_METADATA,
                                         ROS_DISTRO, ROSBAG2_METADATA, ROSBAG2_VERSION,
                                         SCENARIO_ATTACHMENT, TIME_MAPPING, TYPE_NAME, BagError,
                                         stamp_offset, message_definition, qos_to_dict,
                                         stamp_ns_from_cdr, type_description_hash)
from pdf_planner.core.geometry.geodesy import scenario_anchoring
from pdf_planner.core.scenario import load_scenario
from pdf_planner.core.vehicle.sensing import scenario_obstacles_m
from pdf_planner.support.files import write_text_atomically


@dataclass
class _Topic:
    name: str
    type_name: str
    channel_id: int
    offered_qos: tuple[Mapping[str, Any], ...]
    definition: str
    type_hash: str
    stamp_offset: int | None          # where its stamp lies in a payload (definitions)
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
                              obstacles_m=scenario_obstacles_m(scenario),
                              anchoring=scenario_anchoring(scenario))

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(topic.message_count for topic in self._topics.values())

    @property
    def topics(self) -> KeysView[str]:
        """Names of the topics added so far (a live view: `in` is a lookup, not a search)."""
        return self._topics.keys()

    def add_scenario(self, text: str, *, name: str = '',
                     obstacles_m: Sequence[np.ndarray] = (),
                     anchoring: Mapping[str, str] | None = None) -> None:
        """Embed the scenario file (attachment), the ground-truth obstacle polygons [m] and
        where W lies on the Earth (core.geodesy.scenario_anchoring: origin, datum, projection,
        UTC start; also in metadata.yaml's custom_data)."""
        digest = hashlib.sha256(text.encode('utf-8')).hexdigest()
        self.add_attachment(SCENARIO_ATTACHMENT, 'application/yaml', text.encode('utf-8'))
        polygons = [np.asarray(polygon, dtype=float).tolist() for polygon in obstacles_m]
        anchoring = dict(anchoring or {})
        self.add_metadata(PDF_PLANNER_METADATA, {
            'scenario_name': name, 'scenario_sha256': digest,
            'obstacles_m': json.dumps(polygons), 'time_mapping': TIME_MAPPING, **anchoring})
        self.custom_data.update({'pdf_planner.scenario_name': name,
                                 'pdf_planner.scenario_sha256': digest,
                                 **{f'pdf_planner.{key}': value
                                    for key, value in anchoring.items()}})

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
        package = TYPE_NAME.match(type_name).group(1) if TYPE_NAME.match(type_name) else ''
        type_hash = type_description_hash(type_name) if package else ''
        channel_id = self._mcap.register_channel(
            topic=name, message_encoding='cdr', schema_id=self._schemas[key],
            metadata={'offered_qos_profiles': yaml.safe_dump(list(qos), sort_keys=False),
                      'topic_type_hash': type_hash})
        self._topics[name] = _Topic(
            name=name, type_name=type_name, channel_id=channel_id, offered_qos=qos,
            definition=definition, type_hash=type_hash,
            stamp_offset=stamp_offset(definition, package))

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
            stamp_ns = self.stamp_ns(topic, data)
            publish_time_ns = log_time_ns if stamp_ns is None else stamp_ns
        self._mcap.add_message(channel_id=entry.channel_id, log_time=log_time_ns, data=data,
                               publish_time=max(publish_time_ns, 0))
        entry.message_count += 1
        if self._start_ns is None or log_time_ns < self._start_ns:
            self._start_ns = log_time_ns
        self._end_ns = max(self._end_ns, log_time_ns)
        self._open_chunk_bytes += len(data) + MESSAGE_RECORD_OVERHEAD_BYTES
        if self._open_chunk_bytes >= self._chunk_size_bytes:
            self.flush()

    def stamp_ns(self, topic: str, data: bytes) -> int | None:
        """[ns] The stamp a message of an added topic leads with; None if its type has none or
        the payload is too short to hold one (a malformed message is still recorded)."""
        offset = self._topics[topic].stamp_offset
        if offset is None:
            return None
        try:
            return stamp_ns_from_cdr(data, offset)
        except BagError:
            return None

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
