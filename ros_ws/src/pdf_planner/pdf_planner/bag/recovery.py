"""Mending a bag whose writer died: a valid bag from every complete record it left."""
from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from pdf_planner.bag.definitions import (METADATA_FILE, PDF_PLANNER_METADATA, ROSBAG2_METADATA,
                                         BagError)
from pdf_planner.bag.reader import (bag_metadata, channel_qos, full_scan, iter_raw_messages,
                                    mcap_file)
from pdf_planner.bag.writer import BagWriter


@dataclass(frozen=True)
class RecoveryReport:
    """What recover_bag kept of a bag whose writer died."""

    path: Path
    was_finalized: bool       # nothing to do: the bag was already complete
    message_count: int        # messages in the recovered bag
    discarded_bytes: int      # tail of the MCAP that was not a complete record or chunk


def recover_bag(path: str | Path) -> RecoveryReport:
    """Rebuild a valid bag (MCAP with summary and footer, metadata.yaml) from a killed writer's.

    Every complete record is kept: the attachments and metadata written at the start and every
    message of every complete chunk; the unfinished tail (at most one chunk) is discarded. The
    MCAP is rewritten beside the original and moved over it, then metadata.yaml is written.
    """
    path = Path(path)
    if not path.is_dir():
        raise BagError(f'{path}: not a bag directory')
    mcap_path = mcap_file(path)
    scan = full_scan(path)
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
                             offered_qos=channel_qos(channel),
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
