"""CDR payloads of fixed-size messages packed and unpacked with one struct call.

rclpy builds a Python message object per publish and per reception (about 11 us to build and
serialize a HeadingCommand, 12 us to deserialize one); the lockstep moves 12 of them per
step through the simulator. A FixedLayout derives the struct format of a message made only of
primitives and nested such messages from the message class itself (rosidl's SLOT_TYPES), so the
.msg file stays the one definition of the layout. Encoding: CDR (XCDR1) as rmw_fastrtps_cpp
writes it, a 4-byte encapsulation header, every primitive aligned to its size from the end of
the header, the payload padded to a multiple of 4 bytes.
"""
from __future__ import annotations

import importlib
import struct
from typing import Any, Iterator

from rosidl_parser.definition import BasicType, NamespacedType

PRIMITIVES = {'boolean': '?', 'octet': 'B', 'uint8': 'B', 'int8': 'b', 'char': 'B',
              'uint16': 'H', 'int16': 'h', 'uint32': 'I', 'int32': 'i', 'uint64': 'Q',
              'int64': 'q', 'float': 'f', 'double': 'd'}
"""rosidl primitive type -> struct code (its size is its CDR alignment)."""

HEADER_BYTES = 4
LITTLE_ENDIAN_HEADER = b'\x00\x01\x00\x00'   # CDR_LE, options 0


def _message_class(namespaced: NamespacedType) -> type:
    """The Python class of a nested message type, e.g. builtin_interfaces/msg/Time."""
    return getattr(importlib.import_module('.'.join(namespaced.namespaces)), namespaced.name)


def _primitives(message_class: type, prefix: str = '') -> Iterator[tuple[str, str]]:
    """(dotted field name, struct code) of every primitive, in serialization order."""
    names = message_class.get_fields_and_field_types()
    for name, slot in zip(names, message_class.SLOT_TYPES):
        if isinstance(slot, BasicType):
            yield prefix + name, PRIMITIVES[slot.typename]
        elif isinstance(slot, NamespacedType):
            yield from _primitives(_message_class(slot), f'{prefix}{name}.')
        else:
            raise TypeError(f'{message_class.__name__}.{prefix}{name}: {type(slot).__name__} '
                            f'is not of fixed size')


class FixedLayout:
    """The CDR layout of one fixed-size message type.

    values are tuples in `names` order (nested fields dotted: 'stamp.sec').
    """

    def __init__(self, message_class: type) -> None:
        """Derive the layout; TypeError if the message has a string or sequence field."""
        self.message_class = message_class
        fields = list(_primitives(message_class))
        self.names = tuple(name for name, _ in fields)
        body, offset = '', 0
        for _, code in fields:
            size = struct.calcsize(code)
            padding = -offset % size
            body += 'x' * padding + code
            offset += padding + size
        self._little = struct.Struct('<' + body)
        self._big = struct.Struct('>' + body)
        self._end_padding = bytes(-offset % 4)
        self.payload_bytes = HEADER_BYTES + self._little.size

    def index(self, name: str) -> int:
        """Position of a field in the value tuples."""
        return self.names.index(name)

    def encode(self, values: tuple[Any, ...]) -> bytes:
        """A little-endian CDR payload of values; struct.error if one does not fit its type."""
        return LITTLE_ENDIAN_HEADER + self._little.pack(*values) + self._end_padding

    def decode(self, data: bytes) -> tuple[Any, ...]:
        """The values of a CDR payload of either byte order (its end padding optional: an
        intra-process delivery has none); ValueError if it is malformed."""
        if len(data) < self.payload_bytes or data[0] != 0 or data[1] > 1:
            raise ValueError(f'{self.message_class.__name__}: not a CDR payload of at least '
                             f'{self.payload_bytes} bytes (got {len(data)}: '
                             f'{bytes(data[:4]).hex()}...)')
        layout = self._little if data[1] == 1 else self._big
        return layout.unpack_from(data, HEADER_BYTES)
