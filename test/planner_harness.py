"""A harness that plays the simulator, the optimizer and the current_field around a planner."""
from __future__ import annotations

import numpy as np
from rclpy.node import Node

from interface_samples import fleet_state
from pdf_planner.core.scenario import default_scenario_path, load_scenario
from pdf_planner.nodes import topics
from pdf_planner_msgs.msg import (FleetState, GaussianMixture as GaussianMixtureMsg,
                                  HeadingCommand, ObstacleMap)
from pdf_planner_msgs.srv import CurrentVelocity

CURRENT_MPS = (0.3, -0.1)
"""The constant current the harness's service answers [m/s]."""
SCENARIO = load_scenario(default_scenario_path())
POSITIONS = np.array(SCENARIO.settings.fleet.initial_positions_m, dtype=float)


class Harness(Node):
    """Plays the simulator, the optimizer and the current_field around one planner."""

    def __init__(self, context) -> None:
        super().__init__('planner_harness', context=context)
        self.fleet = self.create_publisher(FleetState, topics.FLEET_STATE, topics.STEPPED)
        self.pdf = self.create_publisher(GaussianMixtureMsg, topics.GOAL_PDF, topics.LATCHED)
        self.obstacles = self.create_publisher(ObstacleMap, topics.OBSTACLES, topics.LATCHED)
        self.headings: list[HeadingCommand] = []
        self.create_subscription(HeadingCommand, topics.auv_namespace(0) + '/'
                                 + topics.HEADING_COMMAND, self.headings.append, topics.STEPPED)
        self.queries = 0
        self.create_service(CurrentVelocity, topics.CURRENT_VELOCITY, self.on_query)

    def on_query(self, request, response):
        """A constant current everywhere."""
        self.queries += 1
        response.u = [CURRENT_MPS[0]] * len(request.x)
        response.v = [CURRENT_MPS[1]] * len(request.x)
        response.success = True
        return response

    def publish_step(self, step: int, *, obstacles_known: int, own=None, extra=()) -> None:
        """The fleet at its initial positions, AUV 0 at own (default: moving east), plus the
        (auv_id, x, y) rows of extra."""
        rows = [(auv_id, *(own if own is not None else (8000.0 + 2.0 * step, 8000.0)))
                if auv_id == 0 else (auv_id, x, y) for auv_id, (x, y) in enumerate(POSITIONS)]
        self.fleet.publish(fleet_state(step, rows + list(extra),
                                       obstacles_known=obstacles_known))
