"""CDR payloads of simple messages packed and unpacked without a Python message object.

rclpy builds a Python message object per publish and per reception, which costs more than the
planner's math for the lockstep's small messages (a HeadingCommand per AUV through the simulator
and a FleetState into every planner, each step; figures in docs/performance.md). A MessageLayout
derives the layout of a message of primitives and sequences of primitives from the message
class itself (rosidl's SLOT_TYPES), so the .msg file stays the one definition of the layout;
a CdrWriter writes, field by field, the messages it cannot lay out (strings, sequences of
messages: msgs.tf, msgs.scene).
Encoding: CDR (XCDR1) as rmw_fastrtps_cpp writes it, a 4-byte encapsulation header, every
primitive aligned to its size from the end of the header, a sequence as a uint32 count then its
items, the payload padded to a multiple of 4 bytes.
"""
from __future__ import annotations

import importlib
import struct
from typing import Any, Iterator, NamedTuple, Sequence

import numpy as np
from rosidl_parser.definition import BasicType, NamespacedType, UnboundedSequence

PRIMITIVES = {'boolean': '?', 'octet': 'B', 'uint8': 'B', 'int8': 'b', 'char': 'B',
              'uint16': 'H', 'int16': 'h', 'uint32': 'I', 'int32': 'i', 'uint64': 'Q',
              'int64': 'q', 'float': 'f', 'double': 'd'}
"""rosidl primitive type -> struct code (its size is its CDR alignment)."""

HEADER_BYTES = 4
LITTLE_ENDIAN_HEADER = b'\x00\x01\x00\x00'   # CDR_LE, options 0


MAX_CACHED_SHAPES = 64
"""Sequence shapes a MessageLayout remembers (by byte order and payload size; to encode, by the
sequences' counts)."""


class _SequenceShape(NamedTuple):
    """Where a payload's sequences lie, remembered for the next payload of its size: a
    payload whose count words read the same counts has its items at the same offsets."""

    counts: tuple[int, ...]
    count_words: struct.Struct                  # unpacks the count words from the payload
    arrays: list[tuple[np.dtype, int, int]]     # (item dtype, count, byte offset) each


class _EncodePlan(NamedTuple):
    """A payload's bytes but its values, for the sequence counts it was made for: encoding
    joins the fixed fields, each gap and each sequence's items, in one copy."""

    gaps: list[bytes]                   # before each sequence (padding, count word), then the end
    arrays: list[tuple[np.dtype, int]]  # (item dtype, bytes of its items) of each sequence


def _message_class(namespaced: NamespacedType) -> type:
    """The Python class of a nested message type, e.g. builtin_interfaces/msg/Time."""
    return getattr(importlib.import_module('.'.join(namespaced.namespaces)), namespaced.name)


def _fields(message_class: type, prefix: str = '') -> Iterator[tuple[str, str, bool]]:
    """(dotted field name, struct code, is a sequence) of every primitive and every sequence of
    primitives, in serialization order."""
    names = message_class.get_fields_and_field_types()
    for name, slot in zip(names, message_class.SLOT_TYPES):
        if isinstance(slot, BasicType):
            yield prefix + name, PRIMITIVES[slot.typename], False
        elif isinstance(slot, NamespacedType):
            yield from _fields(_message_class(slot), f'{prefix}{name}.')
        elif isinstance(slot, UnboundedSequence) and isinstance(slot.value_type, BasicType):
            yield prefix + name, PRIMITIVES[slot.value_type.typename], True
        else:
            raise TypeError(f'{message_class.__name__}.{prefix}{name}: {type(slot).__name__} '
                            f'is not a primitive or a sequence of primitives')


class MessageLayout:
    """The CDR layout of a message of primitives (also in nested messages) followed by
    unbounded sequences of primitives, like FleetState's struct of arrays.

    Values are tuples in `names` order (nested fields dotted: 'stamp.sec'); a sequence's value
    is a numpy array (decoded: a read-only view of the payload).
    """

    def __init__(self, message_class: type) -> None:
        """Derive the layout; TypeError for a string, a fixed array, a sequence of messages or
        a primitive after a sequence."""
        self.message_class = message_class
        fields = list(_fields(message_class))
        self.names = tuple(name for name, _, _ in fields)
        body, offset = '', 0
        self._sequences: list[tuple[str, int]] = []
        for name, code, is_sequence in fields:
            if is_sequence:
                self._sequences.append((code, struct.calcsize(code)))
                continue
            if self._sequences:
                raise TypeError(f'{message_class.__name__}.{name}: a primitive after a sequence')
            size = struct.calcsize(code)
            padding = -offset % size
            body += 'x' * padding + code
            offset += padding + size
        self._little = struct.Struct('<' + body)
        self._big = struct.Struct('>' + body)
        self._body = body
        self.payload_bytes = HEADER_BYTES + self._little.size
        self._shapes: dict[tuple[bool, int], _SequenceShape] = {}
        self._plans: dict[tuple[int, ...], _EncodePlan] = {}
        self._packers: dict[tuple, struct.Struct] = {}
        self._fixed_count = len(self.names) - len(self._sequences)
        self._whole = struct.Struct('<4s' + body + 'x' * (-self._little.size % 4))
        """A payload without sequences: header, values, end padding."""
        self.padded_bytes = self._whole.size
        """The size of encode's payload of a message without sequences."""
        self._fixed = struct.Struct('<4s' + body)
        """The header and the fields before the sequences."""

    def index(self, name: str) -> int:
        """Position of a field in the value tuples."""
        return self.names.index(name)

    def encode(self, values: tuple[Any, ...]) -> bytes:
        """A little-endian CDR payload of values; struct.error if one does not fit its type
        (a sequence: numpy's error), ValueError for a sequence that is not 1-D."""
        if not self._sequences:
            return self._whole.pack(LITTLE_ENDIAN_HEADER, *values)
        sequences = values[self._fixed_count:]
        counts = tuple(len(value) for value in sequences)
        plan = self._plans.get(counts)
        if plan is None:
            plan = self._encode_plan(counts)
        parts = [self._fixed.pack(LITTLE_ENDIAN_HEADER, *values[:self._fixed_count])]
        for (dtype, size), gap, value in zip(plan.arrays, plan.gaps, sequences):
            parts.append(gap)
            if size:
                items = np.asarray(value, dtype).tobytes()
                if len(items) != size:
                    raise ValueError(f'{self.message_class.__name__}: a sequence of shape '
                                     f'{np.shape(value)}, not 1-D')
                parts.append(items)
        parts.append(plan.gaps[-1])
        return b''.join(parts)

    def encode_items(self, values: tuple[Any, ...]) -> bytes:
        """encode's payload for sequences of Python numbers (a uint8 one as bytes) in one
        struct call: quicker than encode's numpy copies for a few items a sequence (a command
        batch), slower for arrays (each item is boxed). A uint8 sequence is packed as bytes."""
        sequences = values[self._fixed_count:]
        counts = tuple(map(len, sequences))
        packer = self._packers.get(counts)
        if packer is None:
            packer = self._items_packer(counts)
        return packer.pack(*self._items(values, counts))

    def _items(self, values: tuple[Any, ...], counts: tuple[int, ...]) -> list[Any]:
        """The header, the fixed values and each sequence's count and items (a uint8 one's as
        bytes), as encode_items' struct takes them."""
        items = [LITTLE_ENDIAN_HEADER, *values[:self._fixed_count]]
        for (code, _), count, value in zip(self._sequences, counts,
                                           values[self._fixed_count:]):
            items.append(count)
            if code == 'B':
                if count:
                    items.append(value if isinstance(value, bytes) else bytes(value))
            else:
                items.extend(value)
        return items

    def encode_nested(self, values: tuple[Any, ...], nested: MessageLayout,
                      records: Sequence[tuple[Any, ...]]) -> bytes:
        """encode_items' payload of values and, as its last sequence (uint8, not in values),
        the payloads of records of the message `nested` (one without sequences) back to back:
        a command batch packed in the one struct call, without a payload per command."""
        sequences = values[self._fixed_count:]
        counts = (*map(len, sequences), len(records))
        key = (counts, id(nested))
        packer = self._packers.get(key)
        if packer is None:
            packer = self._items_packer(counts, nested=nested)
        items = self._items(values, counts)
        items.append(len(records) * nested.padded_bytes)
        for record in records:
            items.append(LITTLE_ENDIAN_HEADER)
            items.extend(record)
        return packer.pack(*items)

    def _items_packer(self, counts: tuple[int, ...], *,
                      nested: MessageLayout | None = None) -> struct.Struct:
        """encode_items' struct for sequences of these counts (remembered), laid out as
        _encode_plan lays them out; with nested, encode_nested's (the last count: records)."""
        body, offset = self._body, self._little.size
        for index, ((code, size), count) in enumerate(zip(self._sequences, counts)):
            padding = -offset % 4
            body += 'x' * padding + 'I'
            offset += padding + 4
            if nested is not None and index == len(counts) - 1:
                if code != 'B':
                    raise TypeError(f'{self.message_class.__name__}: the last sequence is not '
                                    f'of uint8, no place for nested payloads')
                body += nested._whole.format.lstrip('<') * count
                offset += count * nested.padded_bytes
            elif count:
                padding = -offset % size
                body += 'x' * padding + (f'{count}s' if code == 'B' else f'{count}{code}')
                offset += padding + count * size
        packer = struct.Struct('<4s' + body + 'x' * (-offset % 4))
        if len(self._packers) >= MAX_CACHED_SHAPES:
            self._packers.clear()
        self._packers[counts if nested is None else (counts, id(nested))] = packer
        return packer

    def _encode_plan(self, counts: tuple[int, ...]) -> _EncodePlan:
        """The count words and padding of a payload whose sequences have these counts, and the
        size of their items (remembered for the next payload of these counts)."""
        offset = self._little.size          # from the end of the header
        gaps: list[bytes] = []
        arrays: list[tuple[np.dtype, int]] = []
        for (code, size), count in zip(self._sequences, counts):
            gap = bytes(-offset % 4) + struct.pack('<I', count)
            offset += len(gap)
            if count:
                padding = -offset % size
                gap += bytes(padding)
                offset += padding
            gaps.append(gap)
            arrays.append((np.dtype('<' + code), count * size))
            offset += count * size
        gaps.append(bytes(-offset % 4))
        plan = _EncodePlan(gaps, arrays)
        if len(self._plans) >= MAX_CACHED_SHAPES:
            self._plans.clear()
        self._plans[counts] = plan
        return plan

    def decode(self, data: bytes) -> tuple[Any, ...]:
        """The values of a CDR payload of either byte order (its end padding optional: an
        intra-process delivery has none); ValueError if it is malformed."""
        if len(data) < self.payload_bytes or data[0] != 0 or data[1] > 1:
            raise ValueError(f'{self.message_class.__name__}: not a CDR payload of at least '
                             f'{self.payload_bytes} bytes (got {len(data)}: '
                             f'{bytes(data[:4]).hex()}...)')
        little = data[1] == 1
        values = (self._little if little else self._big).unpack_from(data, HEADER_BYTES)
        if not self._sequences:
            return values
        shape = self._shapes.get((little, len(data)))
        if shape is None or shape.count_words.unpack_from(data) != shape.counts:
            shape = self._sequence_shape(data, '<' if little else '>')
            if len(self._shapes) >= MAX_CACHED_SHAPES:
                self._shapes.clear()
            self._shapes[(little, len(data))] = shape
        return values + tuple(np.frombuffer(data, dtype, count, offset)
                              for dtype, count, offset in shape.arrays)

    def _sequence_shape(self, data: bytes, order: str) -> _SequenceShape:
        """Walk the sequences of a payload: their counts and where their items start."""
        arrays: list[tuple[np.dtype, int, int]] = []
        count_offsets: list[int] = []
        offset = self._little.size
        for code, size in self._sequences:
            offset += -offset % 4
            if HEADER_BYTES + offset + 4 > len(data):
                raise ValueError(f'{self.message_class.__name__}: payload of {len(data)} bytes '
                                 f'ends before sequence {len(arrays) + 1}')
            count_offsets.append(HEADER_BYTES + offset)
            count, = struct.unpack_from(order + 'I', data, HEADER_BYTES + offset)
            offset += 4
            if count:
                offset += -offset % size
            if HEADER_BYTES + offset + count * size > len(data):
                raise ValueError(f'{self.message_class.__name__}: payload of {len(data)} bytes '
                                 f'ends inside sequence {len(arrays) + 1} of {count} items')
            arrays.append((np.dtype(order + code), count, HEADER_BYTES + offset))
            offset += count * size
        gaps = [start - end for start, end in zip(count_offsets, [0] + [
            position + 4 for position in count_offsets])]
        count_words = struct.Struct(order + ''.join(f'{gap}xI' for gap in gaps))
        return _SequenceShape(tuple(count for _, count, _ in arrays), count_words, arrays)


class CdrWriter:
    """A CDR payload written field by field, each primitive aligned to its size from the end of
    the encapsulation header."""

    def __init__(self) -> None:
        self.payload = bytearray(LITTLE_ENDIAN_HEADER)

    def align(self, size: int) -> None:
        """Pad to a multiple of size bytes after the header."""
        self.payload.extend(b'\0' * (-(len(self.payload) - HEADER_BYTES) % size))

    def pack(self, code: str, *values: float | int) -> None:
        """Primitives of one struct code ('d', 'i', 'B', ...), aligned to its size."""
        self.align(struct.calcsize(code))
        self.payload.extend(struct.pack(f'<{len(values)}{code}', *values))

    def string(self, text: str) -> None:
        """A string: its length with the terminating NUL, then its UTF-8 bytes and the NUL."""
        encoded = text.encode('utf-8') + b'\0'
        self.align(4)
        self.payload.extend(struct.pack('<I', len(encoded)))
        self.payload.extend(encoded)

    def array(self, values: np.ndarray) -> None:
        """A sequence of messages of one primitive type (values' rows, float64 or float32):
        its count, then the items in C order, aligned to their size."""
        self.pack('I', len(values))
        if values.size:
            self.align(values.dtype.itemsize)
            self.payload.extend(values.tobytes())

    def header(self, stamp_sec: int, stamp_nanosec: int, frame_id: str) -> None:
        """A std_msgs/Header."""
        self.pack('i', stamp_sec)
        self.pack('I', stamp_nanosec)
        self.string(frame_id)

    def done(self) -> bytes:
        """The payload as written (serialize_message pads none after the last field)."""
        return bytes(self.payload)
