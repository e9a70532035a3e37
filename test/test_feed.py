"""The step feed (pdf_planner.bag.feed): frames cross whole and in order, one sender only, a
broken or bad feed says so instead of losing data silently."""
from __future__ import annotations

import os
import time

import pytest

from pdf_planner.bag.feed import FRAME_HEADER, FeedReceiver, FeedSender

TOPICS = ('/clock', '/fleet_state', '/heading_commands')


def feed_name(label: str) -> str:
    return f'pdf_planner_test_{os.getpid()}_{label}'


def receive_until(receiver: FeedReceiver, count: int, timeout_s: float = 5.0) -> list:
    """What the receiver returns until count messages or the sender's end."""
    messages: list = []
    deadline = time.monotonic() + timeout_s
    while len(messages) < count and not receiver.ended and time.monotonic() < deadline:
        messages.extend(receiver.receive())
    return messages


def test_each_steps_frames_arrive_whole_and_in_order_then_the_end():
    name = feed_name('order')
    sender = FeedSender(name, TOPICS)
    assert not sender.connect()                        # nobody listens yet: try again later
    receiver = FeedReceiver(name, TOPICS)
    assert receiver.receive() == [] and not receiver.open      # no sender yet
    assert sender.connect() and sender.connected
    assert receiver.receive() == [] and receiver.open          # accepted, nothing sent yet
    large = bytes(range(256)) * 4096                   # 1 MiB: split over many reads
    sent = []
    gathered = 0
    for step in range(50):
        for topic in TOPICS:
            payload = large if step == 7 and topic == '/fleet_state' else f'{step}'.encode()
            sender.add(topic, payload)
            sent.append((topic, payload))
            gathered += FRAME_HEADER.size + len(payload)
        assert sender.pending_bytes == gathered
        if step % 3 == 2 or step == 49:                # several steps in one send, too
            assert sender.flush() == '' and sender.pending_bytes == 0
            gathered = 0
    assert sender.flush() == ''                        # nothing added: nothing sent
    sender.close()
    assert receive_until(receiver, len(sent) + 1) == sent
    assert receiver.ended and not receiver.open and receiver.receive() == []
    receiver.close()


def test_a_second_sender_is_refused_and_a_name_in_use_cannot_be_listened_under():
    name = feed_name('one')
    receiver = FeedReceiver(name, TOPICS)
    with pytest.raises(ValueError, match='cannot listen'):
        FeedReceiver(name, TOPICS)
    first, second = FeedSender(name, TOPICS), FeedSender(name, TOPICS)
    assert first.connect()
    first.add('/clock', b'a')
    first.flush()
    assert receive_until(receiver, 1) == [('/clock', b'a')]
    assert not second.connect()                        # the receiver took its one sender
    first.close()
    receiver.close()
    for bad in ('', 'a\0b'):
        with pytest.raises(ValueError, match='not a socket name'):
            FeedSender(bad, TOPICS)


def test_a_receiver_gone_breaks_the_feed_once_with_a_reason():
    name = feed_name('gone')
    receiver = FeedReceiver(name, TOPICS)
    sender = FeedSender(name, TOPICS)
    assert sender.connect()
    receiver.receive()                                 # accepts
    receiver.close()
    reasons = []
    for _ in range(3):
        sender.add('/fleet_state', b'x' * 1000)
        reasons.append(sender.flush())
    assert reasons[0] and reasons[1:] == ['', ''] and sender.closed_because == reasons[0]
    assert not sender.connected


def test_a_receiver_that_reads_nothing_breaks_the_feed_after_the_send_timeout():
    name = feed_name('hung')
    receiver = FeedReceiver(name, TOPICS)
    sender = FeedSender(name, TOPICS, send_timeout_s=0.2)
    assert sender.connect()
    receiver.receive()                                 # accepts, then reads no more
    began_s = time.monotonic()
    reasons = []
    while not any(reasons) and time.monotonic() - began_s < 10.0:
        sender.add('/fleet_state', bytes(1 << 20))
        reasons.append(sender.flush())
    assert reasons[-1] == 'the recorder read nothing for 0.2 s'
    assert not sender.connected and sender.closed_because == reasons[-1]
    receiver.close()


def test_a_frame_of_an_unknown_topic_ends_the_feed_with_an_error_after_what_came_before():
    name = feed_name('unknown')
    receiver = FeedReceiver(name, TOPICS)
    sender = FeedSender(name, TOPICS + ('/extra',))   # disagrees on the topics
    assert sender.connect()
    sender.add('/clock', b'fine')
    sender.add('/extra', b'not agreed')
    sender.flush()
    assert receive_until(receiver, 2) == [('/clock', b'fine')]     # what came before it
    assert receiver.ended and receiver.receive() == []
    assert receiver.error == 'step feed: a frame of topic 3, not one of 3: the feed is closed'
    sender.close()


def test_a_frame_cut_short_by_the_senders_end_is_not_returned():
    name = feed_name('cut')
    receiver = FeedReceiver(name, TOPICS)
    sender = FeedSender(name, TOPICS)
    assert sender.connect()
    sender.add('/clock', b'whole')
    sender.pending.append(FRAME_HEADER.pack(1, 100) + b'only part')
    sender.flush()
    sender.close()
    assert receive_until(receiver, 2) == [('/clock', b'whole')]
    assert receiver.ended and receiver.error == 'step feed: its end cut a frame short (14 bytes)'
    receiver.close()
