"""HeadingCommand payloads <-> values, without a Python message object per step (nodes.cdr)."""
from __future__ import annotations

from builtin_interfaces.msg import Time

from pdf_planner.nodes.cdr import MessageLayout
from pdf_planner_msgs.msg import HeadingCommand

LAYOUT = MessageLayout(HeadingCommand)

_COMMAND = tuple(LAYOUT.index(name) for name in ('auv_id', 'step', 'heading_rad', 'speed_mps'))


def heading_command_cdr(*, stamp: Time, auv_id: int, step: int, heading_rad: float,
                        speed_mps: float, gradient: tuple[float, float],
                        attraction_gradient: tuple[float, float] = (0.0, 0.0),
                        obstacle_gradient: tuple[float, float] = (0.0, 0.0),
                        repulsion_gradient: tuple[float, float] = (0.0, 0.0),
                        flow_gradient: tuple[float, float] = (0.0, 0.0),
                        escaping: bool = False) -> bytes:
    """The CDR payload of a HeadingCommand, for Publisher.publish (gradients as (x, y))."""
    values = {'stamp.sec': stamp.sec, 'stamp.nanosec': stamp.nanosec, 'auv_id': auv_id,
              'step': step, 'heading_rad': heading_rad, 'speed_mps': speed_mps,
              'escaping': escaping}
    for name, (x, y) in (('gradient', gradient), ('attraction_gradient', attraction_gradient),
                         ('obstacle_gradient', obstacle_gradient),
                         ('repulsion_gradient', repulsion_gradient),
                         ('flow_gradient', flow_gradient)):
        values[f'{name}_x'], values[f'{name}_y'] = float(x), float(y)
    return LAYOUT.encode(tuple(values[name] for name in LAYOUT.names))


def command_of(data: bytes) -> tuple[int, int, float, float]:
    """auv_id, step, heading_rad and speed_mps of a HeadingCommand payload.

    Raises:
        ValueError: if data is not a HeadingCommand's CDR payload.
    """
    values = LAYOUT.decode(data)
    return tuple(values[index] for index in _COMMAND)
