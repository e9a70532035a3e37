"""One fully populated instance of every custom message, shared by the interface tests."""
from __future__ import annotations

from builtin_interfaces.msg import Time
from pdf_planner_msgs.msg import (CollisionEvent, CurrentModelInfo, FleetState, GaussianMixture,
                                  HeadingCommand, ObstacleDetection, ObstacleMap)


def fleet_state(step: int, rows: list[tuple[int, float, float]], *, obstacles_known: int = 0,
                active: bool = True, stale: tuple[int, ...] = ()) -> FleetState:
    """A FleetState of (auv_id, x, y) rows at simulated time step s, other fields zero; the
    AUVs with an id in stale are marked stale."""
    zeros = [0.0] * len(rows)
    return FleetState(
        stamp=Time(sec=step), step=step, obstacles_known=obstacles_known,
        auv_id=[row[0] for row in rows], x=[float(row[1]) for row in rows],
        y=[float(row[2]) for row in rows], ground_velocity_x=zeros, ground_velocity_y=zeros,
        surge_velocity=zeros, sway_velocity=zeros, heading_rad=zeros, yaw_rate=zeros,
        energy=zeros, active=[active] * len(rows), stale=[row[0] in stale for row in rows])


def obstacle(obstacle_id: int) -> ObstacleDetection:
    """A square obstacle detected by AUV 3."""
    return ObstacleDetection(
        stamp=Time(sec=7), obstacle_id=obstacle_id, detected_by_auv_id=3,
        vertices_x=[0.0, 4000.0, 4000.0, 0.0], vertices_y=[0.0, 0.0, 4000.0, 4000.0])


def all_messages() -> dict[str, object]:
    """Every custom message type, populated with non-default values."""
    return {
        'GaussianMixture': GaussianMixture(
            stamp=Time(sec=1800), time_s=1800.0, valid_until_s=1860.0, collocation_index=1,
            roi_x_min=0.0, roi_x_max=90000.0, roi_y_min=0.0, roi_y_max=82510.0,
            mean_x=[1.0e4, 5.0e4], mean_y=[2.0e4, 6.0e4], cov_xx=[4.0e7, 3.0e7],
            cov_xy=[1.0e6, -2.0e6],
            cov_yy=[5.0e7, 2.0e7], weights=[0.25, 0.75], track_detection_probability=0.4,
            uniform_track_detection_probability=0.3),
        'ObstacleDetection': obstacle(2),
        'ObstacleMap': ObstacleMap(stamp=Time(sec=9), obstacles=[obstacle(0), obstacle(4)]),
        'HeadingCommand': HeadingCommand(
            stamp=Time(sec=3), auv_id=5, step=3, heading_rad=1.25, speed_mps=2.0,
            gradient_x=0.1, gradient_y=-0.2, attraction_gradient_x=0.3,
            attraction_gradient_y=0.4, obstacle_gradient_x=0.5, obstacle_gradient_y=0.6,
            repulsion_gradient_x=0.7, repulsion_gradient_y=0.8, flow_gradient_x=0.9,
            flow_gradient_y=1.1, escaping=True),
        'FleetState': FleetState(
            stamp=Time(sec=12, nanosec=500), step=12, obstacles_known=2, auv_id=[0, 1],
            x=[1000.5, 1001.5], y=[2000.25, 2000.5], ground_velocity_x=[1.5, 1.25],
            ground_velocity_y=[-0.5, -0.25], surge_velocity=[1.8, 1.7], sway_velocity=[0.1, 0.2],
            heading_rad=[0.3, 0.4], yaw_rate=[-0.01, 0.02], energy=[42.0, 43.0],
            active=[True, False], stale=[False, True]),
        'CollisionEvent': CollisionEvent(
            stamp=Time(sec=20), step=20, kind=CollisionEvent.KIND_VEHICLE, auv_id=1,
            other_id=2, x=10.0, y=20.0, distance=3.5),
        'CurrentModelInfo': CurrentModelInfo(
            model_id='abc123', version=2, data_source='synthetic seed 7',
            trained_at='2026-12-13T08:00:00Z', hidden_units=20, training_rmse=0.01,
            effective_parameters=80.5, time_min_s=0.0, time_max_s=32400.0,
            w1=[0.1, 0.2, 0.3], b1=[0.4], w2=[0.5, 0.6], b2=[0.7, 0.8],
            input_min=[1.0, 2.0, 3.0], input_max=[4.0, 5.0, 6.0], target_min=[-1.0, -2.0],
            target_max=[1.0, 2.0]),
    }
