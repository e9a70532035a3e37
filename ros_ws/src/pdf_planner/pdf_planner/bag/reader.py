"""Reading a bag, in recording order, also one whose writer died: every complete record is read
(mcap's stream reader, its CRCs checked) up to the first incomplete or corrupt one."""
from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, Iterable, Iterator

import numpy as np
import yaml
from mcap.exceptions import EndOfFile, McapError
from mcap.records import Attachment, Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import MAGIC_SIZE, StreamReader
from rclpy.serialization import deserialize_message

from pdf_planner.bag.definitions import (MCAP_MAGIC, METADATA_FILE, PDF_PLANNER_METADATA,
                                         SCENARIO_ATTACHMENT, BagError, BagInfo, BagMessage,
                                         RawBagMessage, TopicInfo, message_class)


@dataclass
class Scan:
    """Everything readable in an MCAP, in file order, and where the readable part ends."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    attachments: list[Attachment] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)
    footer: bool = False
    readable_bytes: int = 0
    total_bytes: int = 0


def channel_qos(channel: Channel) -> list[dict[str, Any]]:
    """The offered_qos_profiles of a channel's metadata (a YAML list), [] if absent."""
    return yaml.safe_load(channel.metadata.get('offered_qos_profiles') or '[]') or []


def mcap_file(path: Path) -> Path:
    """The MCAP file of a bag (directory or file): metadata.yaml's, else the first *.mcap."""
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


def _records(stream: BinaryIO, scan: Scan) -> Iterator[Any]:
    """Yield the complete records of an MCAP in file order, a chunk's once all of it is read and
    its CRC checked (mcap's StreamReader); stop quietly at the first incomplete or corrupt one,
    with scan.readable_bytes where it begins."""
    if stream.read(MAGIC_SIZE) != MCAP_MAGIC:
        raise BagError(f'{stream.name}: not an MCAP file (bad magic)')
    scan.readable_bytes = MAGIC_SIZE
    records = StreamReader(stream, skip_magic=True, validate_crcs=True,
                           record_size_limit=scan.total_bytes).records
    while True:
        try:
            record = next(records)
        except StopIteration:
            return
        except (EndOfFile, McapError, struct.error, ValueError):
            return
        scan.readable_bytes = stream.tell()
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


def scan_messages(path: Path, scan: Scan) -> Iterator[Any]:
    """The readable records of a bag's MCAP, noted in scan as they go by."""
    mcap_path = mcap_file(path)
    scan.total_bytes = mcap_path.stat().st_size
    with open(mcap_path, 'rb') as stream:
        yield from _records(stream, scan)


def full_scan(path: Path) -> Scan:
    """Everything readable in a bag's MCAP."""
    scan = Scan()
    for _ in scan_messages(path, scan):
        pass
    return scan


def iter_raw_messages(path: str | Path, topics: Iterable[str] | None = None
                      ) -> Iterator[RawBagMessage]:
    """The CDR messages of a bag in file (recording) order; a truncated MCAP is read up to its
    last complete chunk."""
    wanted = set(topics) if topics is not None else None
    scan = Scan()
    for record in scan_messages(Path(path), scan):
        if not isinstance(record, Message):
            continue
        channel = scan.channels.get(record.channel_id)
        if channel is None or (wanted is not None and channel.topic not in wanted):
            continue
        schema = scan.schemas.get(channel.schema_id)
        yield RawBagMessage(channel.topic, schema.name if schema else '', record.log_time,
                            record.publish_time, bytes(record.data))


def read_bag(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """The messages of a bag, deserialized with the installed classes, in recording order.

    Without topics, those of a type not installed here (tf2_msgs in a wheel install) are left
    out (iter_raw_messages has them); a topic asked for by name must have its type installed.
    """
    classes: dict[str, type | None] = {}
    for raw in iter_raw_messages(path, topics):
        if raw.type_name not in classes:
            try:
                classes[raw.type_name] = message_class(raw.type_name)
            except BagError:
                if topics is not None:
                    raise
                classes[raw.type_name] = None
        message_type = classes[raw.type_name]
        if message_type is not None:
            yield BagMessage(raw.topic, raw.type_name, raw.log_time_ns,
                             deserialize_message(raw.data, message_type))


def bag_metadata(path: str | Path) -> BagInfo:
    """Topics, counts, times, the embedded scenario and the ground-truth obstacles of a bag."""
    path = Path(path)
    scan = Scan()
    counts: dict[int, int] = {}
    start, end = None, 0
    for record in scan_messages(path, scan):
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
            message_count=counts.get(channel.id, 0), offered_qos=tuple(channel_qos(channel)),
            definition=schema.data.decode('utf-8') if schema else '')
    ours = metadata.get(PDF_PLANNER_METADATA, {})
    scenario = attachments.get(SCENARIO_ATTACHMENT)
    return BagInfo(
        path=path, mcap_path=mcap_file(path),
        finalized=scan.footer and (path.is_file() or (path / METADATA_FILE).is_file()),
        topics=topics, message_count=sum(counts.values()), start_time_ns=start or 0,
        end_time_ns=end, scenario_text=scenario.decode('utf-8') if scenario else None,
        scenario_name=ours.get('scenario_name', ''),
        obstacles_m=[np.asarray(polygon, dtype=float)
                     for polygon in json.loads(ours.get('obstacles_m', '[]'))],
        metadata=metadata, attachments=attachments)
