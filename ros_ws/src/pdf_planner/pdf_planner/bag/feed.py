"""The step feed: the simulator's messages of every step (/clock, /fleet_state, the batched
commands) handed to the recorder's process through a local stream socket instead of DDS.

Each DDS reader in another process costs the simulator's stepping thread about 25 us per
message, three messages a step; one send on a socket costs a few. The stream is reliable and
ordered, and a recorder that reads slower than the simulator steps holds the simulator back
(the socket's buffer full) instead of losing a step. The socket lives in Linux's abstract
namespace under a name the mission runner chooses (no file, no path length limit). Frames: the
topic's index in the agreed topics, the payload's length, the CDR payload.
"""
from __future__ import annotations

import socket
import struct
from typing import Sequence

FRAME_HEADER = struct.Struct('<BI')
"""(topic index, payload bytes) before each payload."""

SEND_BUFFER_BYTES = 4 << 20
"""The sender's socket buffer: steps of a large fleet (200 kB each at n = 1000) queue there
while the recorder writes."""

RECEIVE_BYTES = 1 << 20
"""Bytes taken from the socket at a time."""

SEND_TIMEOUT_S = 30.0
"""[s] How long a send may wait for a recorder that reads nothing before the feed is given up
(a hung recorder must not stop the mission; the loss is logged, not silent)."""


def _address(name: str) -> str:
    """The abstract-namespace address of a feed name."""
    if not name or '\0' in name:
        raise ValueError(f'step feed: {name!r} is not a socket name')
    return '\0' + name


class FeedSender:
    """The simulator's end: frames added go out in one send (flush), a step's or several's."""

    def __init__(self, name: str, topics: Sequence[str], *,
                 send_timeout_s: float = SEND_TIMEOUT_S) -> None:
        """Not connected yet (connect); topics: the topics a frame may carry, in the order the
        receiver agrees on; send_timeout_s: how long a flush waits for a full feed to drain."""
        self.address = _address(name)
        self.send_timeout_s = send_timeout_s
        self.index = {topic: index for index, topic in enumerate(topics)}
        self.socket: socket.socket | None = None
        self.pending: list[bytes] = []
        self.pending_bytes = 0
        """Bytes of the frames added since the last flush."""
        self.closed_because = ''
        """Why the feed broke (the recorder went away), '' while it works."""

    @property
    def connected(self) -> bool:
        return self.socket is not None

    def connect(self) -> bool:
        """Connect to the receiver if it listens; whether connected (False: try again later)."""
        if self.socket is not None:
            return True
        sender = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        sender.settimeout(self.send_timeout_s)
        try:
            sender.connect(self.address)
        except (ConnectionRefusedError, FileNotFoundError):
            sender.close()
            return False
        sender.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SEND_BUFFER_BYTES)
        self.socket = sender
        return True

    def add(self, topic: str, payload: bytes) -> None:
        """Queue one message of topic (one of the agreed topics) for the next flush."""
        self.pending.append(FRAME_HEADER.pack(self.index[topic], len(payload)))
        self.pending.append(payload)
        self.pending_bytes += FRAME_HEADER.size + len(payload)

    def flush(self) -> str:
        """Send what was added (blocking while the receiver's side is full, send_timeout_s at
        most); the reason, once, if the feed breaks (later frames are dropped), else ''."""
        if not self.pending:
            return ''
        data, self.pending, self.pending_bytes = b''.join(self.pending), [], 0
        if self.socket is None:
            return ''
        try:
            self.socket.sendall(data)
        except TimeoutError:
            self.close()
            self.closed_because = f'the recorder read nothing for {self.send_timeout_s:g} s'
            return self.closed_because
        except OSError as error:
            self.close()
            self.closed_because = f'{error.strerror or error}'
            return self.closed_because
        return ''

    def close(self) -> None:
        """Close the socket: the receiver reads to the end of what was sent."""
        if self.socket is not None:
            self.socket.close()
            self.socket = None


class FeedReceiver:
    """The recorder's end: listens for one sender and returns its messages as they come."""

    def __init__(self, name: str, topics: Sequence[str]) -> None:
        """Listen under name; topics: what each frame's index stands for.

        Raises:
            ValueError: for a bad name or one another process listens under.
        """
        self.topics = tuple(topics)
        self.listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            self.listener.bind(_address(name))
        except OSError as error:
            self.listener.close()
            raise ValueError(f'step feed {name!r}: cannot listen ({error.strerror})') from None
        self.listener.listen(1)
        self.listener.setblocking(False)
        self.connection: socket.socket | None = None
        self.buffer = bytearray()
        self.ended = False
        """Whether the sender has closed its end and everything it sent was returned."""
        self.error = ''
        """Why the feed ended badly (a frame not understood or cut short), '' if it did not."""

    @property
    def open(self) -> bool:
        """Whether a sender is connected that has not closed its end yet."""
        return self.connection is not None and not self.ended

    def receive(self) -> list[tuple[str, bytes]]:
        """(topic, payload) of every whole message that arrived since the last call, without
        waiting. A frame of an unknown topic ends the feed (error says why); the messages
        before it are returned."""
        if self.ended:
            return []
        if self.connection is None:
            try:
                self.connection, _ = self.listener.accept()
            except BlockingIOError:
                return []
            self.connection.setblocking(False)
            self.listener.close()       # one sender: another one's connect is refused
        while True:
            try:
                chunk = self.connection.recv(RECEIVE_BYTES)
            except BlockingIOError:
                break
            except ConnectionResetError:
                chunk = b''
            if not chunk:
                self.ended = True
                break
            self.buffer += chunk
        return self._frames()

    def _frames(self) -> list[tuple[str, bytes]]:
        """The whole frames at the start of the buffer, taken out of it."""
        messages = []
        offset = 0
        buffer = self.buffer
        while len(buffer) - offset >= FRAME_HEADER.size:
            index, length = FRAME_HEADER.unpack_from(buffer, offset)
            if index >= len(self.topics):
                self.error = (f'step feed: a frame of topic {index}, not one of '
                              f'{len(self.topics)}: the feed is closed')
                self.close()
                return messages
            end = offset + FRAME_HEADER.size + length
            if end > len(buffer):
                break
            messages.append((self.topics[index], bytes(buffer[offset + FRAME_HEADER.size:end])))
            offset = end
        del buffer[:offset]
        if self.ended and buffer:
            self.error = f'step feed: its end cut a frame short ({len(buffer)} bytes)'
        return messages

    def close(self) -> None:
        """Stop listening and reading."""
        self.listener.close()
        if self.connection is not None:
            self.connection.close()
            self.connection = None
        self.ended = True
