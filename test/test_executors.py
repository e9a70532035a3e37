"""run_nodes, the main() of every node program: what is an interruption, what is an error."""
from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

PROGRAM = textwrap.dedent('''
    import sys
    import rclpy
    from rclpy.node import Node
    from std_msgs.msg import Empty
    from pdf_planner.nodes.executors import run_nodes

    class Failing(Node):
        """Its first timer callback fails in a publish; shut_down first if asked."""

        def __init__(self):
            super().__init__('failing')
            self.publisher = self.create_publisher(Empty, 'run_nodes_probe', 1)
            self.create_timer(0.01, self.tick)

        def tick(self):
            if sys.argv[1] == 'busy':
                print('spinning', flush=True)
                sum(range(2_000_000))         # Python work in every callback, as a planner's
                return
            if sys.argv[1] == 'shut_down':
                rclpy.shutdown()              # as rclpy's SIGINT handler thread does
                self.publisher.publish(Empty())
            raise RuntimeError('a genuine bug')

    run_nodes('probe', lambda: [Failing()], on_interrupt=lambda: print('on_interrupt called'))
    print('exited normally')
''')


def run_probe(mode: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-c', PROGRAM, mode], capture_output=True, text=True,
                          timeout=60)


def test_an_rclpy_failure_after_shutdown_is_an_interruption():
    result = run_probe('shut_down')
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == ['on_interrupt called', 'exited normally'], result.stderr


def test_an_error_while_the_context_is_up_is_raised():
    result = run_probe('keep_up')
    assert result.returncode == 1
    assert 'RuntimeError: a genuine bug' in result.stderr
    assert 'on_interrupt called' not in result.stdout


def test_a_stop_signal_lets_the_busy_callback_finish_then_stops_in_order():
    """SIGINT/SIGTERM during Python work in a callback: no exception inside the callback (rclpy's
    own handler raised KeyboardInterrupt there), on_interrupt, a normal exit."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        probe = subprocess.Popen([sys.executable, '-c', PROGRAM, 'busy'], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
        assert probe.stdout is not None
        assert probe.stdout.readline() == 'spinning\n'
        probe.send_signal(signum)
        out, errors = probe.communicate(timeout=30)
        assert probe.returncode == 0, errors
        assert out.splitlines()[-2:] == ['on_interrupt called', 'exited normally'], errors
        assert 'Traceback' not in errors and 'Exception in' not in errors, errors


def test_bursts_deliver_every_message_in_order_and_return_once_until_holds():
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import UInt32

    from pdf_planner.nodes.executors import spin_in_bursts
    from ros_helpers import spin_until

    count = 500
    rclpy.init()            # the default context, which spin_in_bursts spins on, as run_nodes
    try:
        receiver, sender = Node('burst_receiver'), Node('burst_sender')
        received: list[int] = []
        receiver.create_subscription(UInt32, 'burst_probe', lambda msg: received.append(msg.data),
                                     count)
        publisher = sender.create_publisher(UInt32, 'burst_probe', count)
        matcher = SingleThreadedExecutor()
        matcher.add_node(sender)
        assert spin_until(matcher, lambda: publisher.get_subscription_count() == 1)
        matcher.shutdown()
        for value in range(count):
            publisher.publish(UInt32(data=value))
        spin_in_bursts(receiver, until=lambda: len(received) == count, period_s=0.01)
        assert received == list(range(count))
        sender.destroy_node()
        receiver.destroy_node()
    finally:
        rclpy.try_shutdown()
