"""planner node in planner.mode static and lloyd, on a real rclpy executor."""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from rclpy.parameter import Parameter

from pdf_planner.core.evaluation.baselines import LloydCoverage
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.scenario import default_scenario_path
from pdf_planner.nodes import topics
from pdf_planner.msgs.mixture import encode_mixture
from pdf_planner.nodes.planner import PlannerNode
from pdf_planner_msgs.msg import HeadingCommand, ObstacleMap
from planner_harness import POSITIONS, SCENARIO, Harness
from ros_helpers import ros_context, spin_until, spinning

MIXTURE = MixtureSchedule.from_scenario(SCENARIO).at(0.0)


def commands(tmp_path, mode: str, steps: list[tuple[float, float]]) -> list[HeadingCommand]:
    """The planner's answers, in mode, to AUV 0 at the given positions."""
    raw = yaml.safe_load(default_scenario_path().read_text(encoding='utf-8'))
    raw['planner']['mode'] = mode
    path = tmp_path / f'{mode}.yaml'
    path.write_text(yaml.safe_dump(raw), encoding='utf-8')
    with ros_context() as context:
        harness = Harness(context)
        planner = PlannerNode(context=context, namespace=topics.auv_namespace(0),
                              parameter_overrides=[Parameter('auv_id', value=0),
                                                   Parameter('scenario', value=str(path))])
        assert not planner.needs_current
        with spinning(context, harness, planner) as executor:
            assert spin_until(executor, lambda: harness.fleet.get_subscription_count() > 0, 10.0)
            harness.pdf.publish(encode_mixture(MIXTURE, time_s=0.0, valid_until_s=600.0,
                                               stamp=Time(sec=0)))
            harness.obstacles.publish(ObstacleMap())
            for step, own in enumerate(steps):
                harness.publish_step(step, obstacles_known=0, own=own)
            assert spin_until(executor, lambda: len(harness.headings) == len(steps), 20.0)
        return list(harness.headings)


def test_static_mode_keeps_station_at_the_first_position(tmp_path):
    first, second = commands(tmp_path, 'static', [(8000.0, 8000.0), (8000.0, 8300.0)])
    assert first.speed_mps == 0.0
    assert second.heading_rad == pytest.approx(-math.pi / 2.0)
    assert second.speed_mps == pytest.approx(300.0 / 300.0)


def test_lloyd_mode_heads_for_the_density_weighted_voronoi_centroid(tmp_path):
    command, = commands(tmp_path, 'lloyd', [(8000.0, 8000.0)])
    centroid = LloydCoverage(SCENARIO.roi, cell_m=1000.0).centroid(0, POSITIONS, MIXTURE)
    offset = centroid - POSITIONS[0]
    assert command.heading_rad == pytest.approx(math.atan2(offset[1], offset[0]), abs=1e-6)
    assert command.speed_mps == pytest.approx(min(2.0, np.hypot(*offset) / 300.0))
