"""Run recordings: rosbag2-compatible MCAP bags carrying their scenario (rooms: definitions,
writer, reader, recovery)."""
from pdf_planner.bag.definitions import (COMPRESSIONS, DEFAULT_CHUNK_SIZE_BYTES, METADATA_FILE,
                                         BagError, BagInfo, BagMessage, RawBagMessage, TopicInfo,
                                         message_class, message_definition, message_type_name,
                                         qos_to_dict, stamp_ns_from_cdr, type_description_hash)
from pdf_planner.bag.reader import bag_metadata, iter_raw_messages, read_bag
from pdf_planner.bag.recovery import RecoveryReport, recover_bag
from pdf_planner.bag.writer import BagWriter

__all__ = ['COMPRESSIONS', 'DEFAULT_CHUNK_SIZE_BYTES', 'METADATA_FILE', 'BagError', 'BagInfo',
           'BagMessage', 'BagWriter', 'RawBagMessage', 'RecoveryReport', 'TopicInfo',
           'bag_metadata', 'iter_raw_messages', 'message_class', 'message_definition',
           'message_type_name',
           'qos_to_dict', 'read_bag', 'recover_bag', 'stamp_ns_from_cdr',
           'type_description_hash']
