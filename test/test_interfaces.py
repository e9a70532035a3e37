"""The custom interfaces: CDR round trips, and every message and the service across two nodes."""
from __future__ import annotations

import pytest
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message, serialize_message

from interface_samples import all_messages
from pdf_planner_msgs.srv import CurrentVelocity
from ros_helpers import ros_context, spin_until, spinning

MESSAGES = all_messages()


@pytest.mark.parametrize('name', sorted(MESSAGES))
def test_serialization_round_trip(name):
    message = MESSAGES[name]
    data = serialize_message(message)
    assert len(data) > 4
    assert deserialize_message(data, type(message)) == message


def test_defaults_differ_from_samples():
    """The samples exercise the fields: a message equal to its default would prove nothing."""
    for message in MESSAGES.values():
        assert message != type(message)()


def test_every_message_and_the_service_cross_between_two_nodes():
    with ros_context() as context:
        import rclpy
        sender = rclpy.create_node('interface_sender', context=context)
        receiver = rclpy.create_node('interface_receiver', context=context)
        received: dict[str, object] = {}
        publishers = {}
        for name, message in MESSAGES.items():
            topic = f'/interface_test/{name}'
            publishers[name] = sender.create_publisher(type(message), topic, QoSProfile(depth=10))
            receiver.create_subscription(
                type(message), topic, lambda msg, name=name: received.__setitem__(name, msg),
                QoSProfile(depth=10))

        def serve(request, response):
            response.success = True
            response.u = [2.0 * x for x in request.x]
            response.v = [y + t for y, t in zip(request.y, request.t)]
            response.model_id = 'doubling'
            response.model_version = 3
            return response

        receiver.create_service(CurrentVelocity, '/interface_test/current', serve)
        client = sender.create_client(CurrentVelocity, '/interface_test/current')
        with spinning(context, sender, receiver) as executor:
            def publish_missing() -> bool:
                for name, publisher in publishers.items():
                    if name not in received:
                        publisher.publish(MESSAGES[name])
                return len(received) == len(MESSAGES)

            assert spin_until(executor, publish_missing, timeout_s=20.0), sorted(received)
            for name, message in MESSAGES.items():
                assert received[name] == message, name

            assert client.wait_for_service(timeout_sec=10.0)
            future = client.call_async(
                CurrentVelocity.Request(x=[1.0, 2.5], y=[3.0, 4.0], t=[10.0, 20.0]))
            executor.spin_until_future_complete(future, timeout_sec=10.0)
            response = future.result()
            assert response is not None
            assert response.success
            assert list(response.u) == [2.0, 5.0]
            assert list(response.v) == [13.0, 24.0]
            assert (response.model_id, response.model_version) == ('doubling', 3)
