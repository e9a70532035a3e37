"""visualizer node: the mission as standard ROS 2 messages that Foxglove, RViz and any rosbag2
reader draw, in the `map` frame (the ROI's local east-north frame, metres).

Every `period_s` of simulated time (off the lockstep: it only listens) it publishes
geometry_msgs/PoseArray of the fleet on /viz/fleet, visualization_msgs/MarkerArray on
/viz/markers (the FOV disks coloured by status, the headings, the commanded headings and, each
time they gain a point, the recent tracks: one list marker each, whatever the fleet's size) and a
sensor_msgs/NavSatFix per AUV on /auv_<id>/fix (core.geodesy: the fleet on the Earth, for a Map
panel); on /viz/map, latched, the boundary of W and the obstacles, sensed or (dimmed) not yet,
whenever that changes; each goal-PDF snapshot as nav_msgs/OccupancyGrid on /viz/goal_pdf (one
published ahead of its time when the fleet reaches that time); and
/tf, map -> auv_<id>/base_link, to its raw sinks (tf2_msgs has no wheel: msgs.tf). The recorder
runs it in its own process (`visualize:=true`, as the mission runner starts it) and hands it the
heading commands it records, so that the bag holds these topics and no other reader of every
command is added; run alone, it draws no commanded headings, and /tf reaches only its live
view.
"""
from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np
from geometry_msgs.msg import Pose, PoseArray, Quaternion
from nav_msgs.msg import MapMetaData, OccupancyGrid
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from sensor_msgs.msg import NavSatFix, NavSatStatus
from std_msgs.msg import Header
from visualization_msgs.msg import Marker, MarkerArray

from pdf_planner.bag import message_type_name
from pdf_planner.core.geometry.geodesy import GeoFrame
from pdf_planner.core.scenario import (ScenarioError, as_float, as_int, default_scenario_path,
                                       load_scenario)
from pdf_planner.core.evaluation.scene import (ACTIVE, INACTIVE, STALE, TrackHistory, auv_status,
                                               closed, density_grid, outline_segments, roi_outline,
                                               segments)
from pdf_planner.core.vehicle.sensing import scenario_polygons
from pdf_planner.msgs.fleet import check_lengths, decode_fleet_state
from pdf_planner.msgs.heading import decode_heading_command
from pdf_planner.msgs.mixture import decode_mixture
from pdf_planner.msgs.scene import (MARKER_ARRAY_TYPE, NAV_SAT_FIX_TYPE, POSE_ARRAY_TYPE,
                                    PointMarker, encode_marker_array, encode_nav_sat_fix,
                                    encode_pose_array)
from pdf_planner.msgs.tf import TF_MESSAGE_TYPE, TF_TOPIC, encode_tf_message, tf_message_definition
from pdf_planner.msgs.time import Stamp, seconds_of, stamp_fields_of, stamp_of
from pdf_planner.nodes import topics
from pdf_planner.nodes.executors import run_nodes
from pdf_planner.nodes.live_view import LiveView, is_latched
from pdf_planner_msgs.msg import FleetState, GaussianMixture as GaussianMixtureMsg, ObstacleMap

FRAME_ID = 'map'
"""The ROI's local frame: x east, y north [m] from its south-west corner."""

STATUS_COLOURS = {ACTIVE: (0.1, 0.7, 0.3, 0.25), STALE: (1.0, 0.6, 0.0, 0.35),
                  INACTIVE: (0.5, 0.5, 0.5, 0.25)}
"""FOV disk colour (r, g, b, alpha) by AUV status."""

NO_COLOUR = (0.0, 0.0, 0.0, 0.0)
"""A marker's colour where its points have their own (std_msgs/ColorRGBA's default)."""

HEADING_ARROW_M = 3000.0
"""Length of the heading arrows [m]."""


RawSink = Callable[[str, str, str, bytes, int], None]
"""(topic, type name, ros2msg definition, CDR payload, log time [ns]) of a raw scene message."""

SceneRecording = Callable[[str, str, None, bytes, int, QoSProfile], None]
"""(topic, type name, None, CDR payload, log time [ns], offered QoS) of a scene message, for
the recorder of this process (Recorder.record_local: the definition is the installed one)."""


def base_link(auv_id: int) -> str:
    """The body frame of an AUV (the child of map in /tf, the frame of its NavSatFix)."""
    return f'auv_{auv_id}/base_link'


class VisualizerNode(Node):
    """Publishes the scene of the mission every period_s of simulated time."""

    def __init__(self, *, fleet_topic: bool = True, **kwargs: Any) -> None:
        """fleet_topic: whether it reads /fleet_state itself; not in the recorder's process,
        whose tap hands it every fleet state recorded (on_recorded): one reader fewer for the
        simulator to send each step to."""
        super().__init__('visualizer', **kwargs)
        scenario_path = self.declare_parameter(
            'scenario', str(default_scenario_path()),
            ParameterDescriptor(description='path of the scenario YAML')).value
        self.scenario = load_scenario(scenario_path)
        self.period_s = as_float(self.declare_parameter(
            'period_s', 10.0, ParameterDescriptor(
                description='[s] simulated time between scenes')).value,
            'period_s', strictly_positive=True)
        track_s = as_float(self.declare_parameter(
            'track_s', 1800.0, ParameterDescriptor(
                description='[s] simulated time of track each AUV trails')).value,
            'track_s', minimum=0.0)
        track_sample_s = as_float(self.declare_parameter(
            'track_sample_s', 60.0, ParameterDescriptor(
                description='[s] simulated time between the points of a track')).value,
            'track_sample_s', minimum=0.0)
        self.cell_m = as_float(self.declare_parameter(
            'grid_cell_m', 1000.0, ParameterDescriptor(
                description='[m] cell of the goal-PDF occupancy grid')).value,
            'grid_cell_m', strictly_positive=True)
        live_port = as_int(self.declare_parameter('live_port', -1, ParameterDescriptor(
            description='serve the scene live to Foxglove on this WebSocket port (0: any free '
                        'port; -1: no live view)')).value, 'live_port', minimum=-1)
        if live_port > 65535:
            raise ScenarioError(f'live_port: {live_port} is not a port (0-65535, or -1)')
        live_host = str(self.declare_parameter(
            'live_host', '127.0.0.1', ParameterDescriptor(
                description='address the live view listens on')).value)
        self.roi = self.scenario.roi
        auv_count = self.scenario.settings.fleet.count
        self.frame = GeoFrame.from_roi(self.scenario.settings.roi)
        self.fov_radius_m = self.scenario.settings.fleet.fov_radius_m
        self.obstacles = [closed(polygon) for polygon in scenario_polygons(self.scenario)]
        self.sensed: set[int] = set()
        self.tracks = TrackHistory(track_s, sample_s=track_sample_s)
        self.scene_s = math.nan          # simulated time of the last scene, and of the next
        self.next_scene_s = math.nan
        self.scenes = 0
        self.fleet_time_s = -math.inf       # simulated time of the latest fleet state
        self.grids_ahead: list[tuple[float, OccupancyGrid]] = []
        """Goal-PDF grids of snapshots published ahead of their time, until the fleet is there."""
        self.grids_drawn = 0
        self.live = LiveView(host=live_host, port=live_port) if live_port >= 0 else None
        self.raw_sinks: list[RawSink] = []
        """Where the scene's messages of types rclpy lacks here (/tf) go: the recorder of this
        process appends its bag, and the live view is one."""
        if self.live is not None:
            self.get_logger().info(f'live view for Foxglove on ws://{live_host}:{self.live.port}')
            self.raw_sinks.append(self.live.log_cdr)
        self.tf_definition = tf_message_definition()
        self.command_topics = {f'{topics.auv_namespace(auv_id)}/{topics.HEADING_COMMAND}': auv_id
                               for auv_id in range(auv_count)}
        self.commands: dict[int, bytes] = {}
        """The latest HeadingCommand payload of each AUV, as the recorder hands them over."""
        self.fleet_publisher = self.create_publisher(PoseArray, topics.VIZ_FLEET, topics.SCENE)
        self.marker_publisher = self.create_publisher(MarkerArray, topics.VIZ_MARKERS,
                                                      topics.SCENE)
        self.map_publisher = self.create_publisher(MarkerArray, topics.VIZ_MAP, topics.LATCHED)
        self.map_shown: set[int] | None = None      # the obstacles sensed when last drawn
        self.grid_publisher = self.create_publisher(OccupancyGrid, topics.VIZ_GOAL_PDF,
                                                    topics.SCENE)
        self.fix_publishers: dict[int, Any] = {}
        for auv_id in range(auv_count):
            self.fix_publisher(auv_id)      # now, so that a recorder finds them before step 0
        self.fleet_topic = fleet_topic
        self.recording: SceneRecording | None = None
        """Where the scene messages are recorded in this process (the recorder's record_local);
        they are then published only while a reader subscribes to their topic."""
        if fleet_topic:
            self.create_subscription(FleetState, topics.FLEET_STATE, self.on_fleet,
                                     topics.STEPPED_PUBLISHER, raw=True)   # as its writer's
        self.create_subscription(GaussianMixtureMsg, topics.GOAL_PDF, self.on_pdf,
                                 topics.SNAPSHOT_INPUT)
        self.create_subscription(ObstacleMap, topics.OBSTACLES, self.on_obstacles,
                                 topics.LATCHED_INPUT)

    @property
    def scene_topics(self) -> list[str]:
        """The topics of the standard-type scene messages (emit)."""
        return [self.fleet_publisher.topic_name, self.marker_publisher.topic_name,
                self.map_publisher.topic_name, self.grid_publisher.topic_name,
                *(publisher.topic_name for publisher in self.fix_publishers.values())]

    def emit(self, publisher: Any, msg: Any, time_s: float, *,
             type_name: str | None = None) -> None:
        """Publish msg (a message, or with its type_name its CDR payload: msgs.scene), record
        it where this process records (recording; then a scene is published only while its
        topic has a reader, the latched map always, for a reader that comes later: the
        recorder takes them without a DDS round trip in its own process), and send it to the
        live view if there is one, latched there if its publisher is (live_view.is_latched:
        /viz/map)."""
        latched = is_latched(publisher.qos_profile)
        if self.recording is None or latched or publisher.get_subscription_count():
            publisher.publish(msg)
        if self.recording is None and self.live is None:
            return
        data = serialize_message(msg) if type_name is None else msg
        type_name = type_name or message_type_name(msg)
        if self.recording is not None:
            self.recording(publisher.topic_name, type_name, None, data, round(time_s * 1e9),
                           publisher.qos_profile)
        if self.live is not None:
            self.live.log_cdr(publisher.topic_name, type_name, None, data,
                              round(time_s * 1e9), latched=latched)

    def on_recorded(self, topic: str, data: bytes) -> None:
        """A message the recorder of this process took: keep each AUV's latest command; draw
        a fleet state unless this node reads them itself (fleet_topic)."""
        if topic == topics.FLEET_STATE and not self.fleet_topic:
            self.on_fleet(data)
            return
        auv_id = self.command_topics.get(topic)
        if auv_id is not None:
            self.commands[auv_id] = data

    def commanded_headings(self, auv_ids: np.ndarray) -> np.ndarray:
        """[rad] The latest commanded heading of each AUV, NaN where none (or a bad one) came."""
        headings = np.full(len(auv_ids), math.nan)
        for row, auv_id in enumerate(np.asarray(auv_ids).tolist()):
            data = self.commands.get(auv_id)
            if data is None:
                continue
            try:
                commanding_id, _, heading_rad, _ = decode_heading_command(data)
            except ValueError:
                continue
            if commanding_id == auv_id:
                headings[row] = heading_rad
        return headings

    def destroy_node(self) -> None:
        """Stop the live view, then destroy the node."""
        if self.live is not None:
            self.live.close()
            self.live = None
        super().destroy_node()

    def header(self, time_s: float) -> Header:
        return Header(stamp=stamp_of(time_s), frame_id=FRAME_ID)

    def on_obstacles(self, msg: ObstacleMap) -> None:
        """Note which of the scenario's obstacles are sensed (drawn solid from the next scene)."""
        self.sensed.update(int(detection.obstacle_id) for detection in msg.obstacles
                           if detection.obstacle_id < len(self.obstacles))

    def on_pdf(self, msg: GaussianMixtureMsg) -> None:
        """Publish a snapshot f*(., t) as an occupancy grid over W (a bad one is skipped): the
        first at once, a later one once the fleet's time reaches t (the mixture optimizer
        publishes them topics.SNAPSHOTS_AHEAD periods ahead)."""
        try:
            mixture = decode_mixture(msg)
        except ValueError as error:
            self.get_logger().warning(f'skipped a goal PDF snapshot: {error}')
            return
        values, cell_m = density_grid(mixture, self.roi, cell_m=self.cell_m)
        rows, columns = values.shape
        grid = OccupancyGrid(
            header=self.header(msg.time_s),
            info=MapMetaData(map_load_time=stamp_of(msg.time_s),
                             resolution=float(cell_m), width=columns, height=rows,
                             origin=Pose(orientation=Quaternion(w=1.0))),
            data=values.ravel().tolist())
        if self.grids_drawn and msg.time_s > self.fleet_time_s:
            self.grids_ahead.append((msg.time_s, grid))
            self.grids_ahead.sort(key=lambda entry: entry[0])
        else:
            self.draw_grid(msg.time_s, grid)

    def draw_grid(self, time_s: float, grid: OccupancyGrid) -> None:
        """Emit the goal-PDF grid of the snapshot at time_s."""
        self.emit(self.grid_publisher, grid, time_s)
        self.grids_drawn += 1

    def draw_grids_reached(self, time_s: float) -> None:
        """Emit the grids held whose time the fleet has reached (time_s), in their order."""
        self.fleet_time_s = time_s
        while self.grids_ahead and self.grids_ahead[0][0] <= time_s:
            self.draw_grid(*self.grids_ahead.pop(0))

    def on_fleet(self, data: bytes) -> None:
        """Publish a scene when the step's time reaches the next period (a bad state skipped)."""
        try:
            msg = decode_fleet_state(data)
            check_lengths(msg)
        except ValueError as error:
            self.get_logger().warning(f'skipped a FleetState: {error}')
            return
        time_s = seconds_of(msg.stamp)
        self.draw_grids_reached(time_s)
        if self.scene_s <= time_s < self.next_scene_s:
            return                  # not due yet (a time before the last: a restart, drawn)
        if not (np.all(np.isfinite(msg.x)) and np.all(np.isfinite(msg.y))):
            self.get_logger().warning(f'skipped the FleetState of step {msg.step}: a position '
                                      'is not finite')
            return
        self.scene_s = time_s
        self.next_scene_s = (math.floor(time_s / self.period_s) + 1.0) * self.period_s
        positions = np.column_stack([msg.x, msg.y])
        stamp = stamp_fields_of(time_s)
        headings = np.asarray(msg.heading_rad, dtype=float)
        status = auv_status(msg.active, msg.stale)
        if self.live is not None:
            self.live.advance(round(time_s * 1e9))
        self.emit(self.fleet_publisher, encode_pose_array(
            stamp_sec=stamp.sec, stamp_nanosec=stamp.nanosec, frame_id=FRAME_ID,
            positions_m=positions, yaws_rad=headings), time_s, type_name=POSE_ARRAY_TYPE)
        self.publish_transforms(time_s, msg.auv_id, positions, headings)
        markers = self.fleet_markers(positions, headings, status,
                                     self.commanded_headings(msg.auv_id))
        if self.tracks.add(time_s, positions):
            markers.append(self.line_list('track', segments(self.tracks.tracks()),
                                          width_m=150.0, rgba=(0.1, 0.3, 0.6, 0.8)))
        self.emit_markers(self.marker_publisher, markers, time_s, stamp)
        if self.map_shown != self.sensed:
            self.emit_markers(self.map_publisher, self.map_markers(), time_s, stamp)
            self.map_shown = set(self.sensed)
        self.publish_fixes(stamp, time_s, msg.auv_id, positions, status)
        self.scenes += 1

    def emit_markers(self, publisher: Any, markers: list[PointMarker], time_s: float,
                     stamp: Stamp) -> None:
        """Emit one MarkerArray of markers, stamped stamp in the map frame."""
        self.emit(publisher, encode_marker_array(markers, stamp_sec=stamp.sec,
                                                 stamp_nanosec=stamp.nanosec,
                                                 frame_id=FRAME_ID),
                  time_s, type_name=MARKER_ARRAY_TYPE)

    def publish_transforms(self, time_s: float, auv_ids: np.ndarray, positions: np.ndarray,
                           headings: np.ndarray) -> None:
        """map -> auv_<id>/base_link of every AUV, one tf2_msgs/TFMessage on /tf, to the raw
        sinks (rclpy has no tf2_msgs here to publish it with)."""
        if not self.raw_sinks:
            return
        time_ns = round(time_s * 1e9)
        data = encode_tf_message(
            stamp_ns=time_ns, parent_frame=FRAME_ID, positions_m=positions, yaws_rad=headings,
            child_frames=[base_link(auv_id) for auv_id in np.asarray(auv_ids).tolist()])
        for sink in self.raw_sinks:
            sink(TF_TOPIC, TF_MESSAGE_TYPE, self.tf_definition, data, time_ns)

    def fleet_markers(self, positions: np.ndarray, headings: np.ndarray, status: np.ndarray,
                      commanded: np.ndarray) -> list[PointMarker]:
        """The FOV disks (one sphere list, flattened, coloured by status), the headings and the
        commanded headings where known (a line list each): three markers whatever n."""
        disks = PointMarker(
            'fov', Marker.SPHERE_LIST,
            (2.0 * self.fov_radius_m, 2.0 * self.fov_radius_m, 50.0), NO_COLOUR, positions,
            np.array([STATUS_COLOURS[int(value)] for value in status], dtype=np.float32))
        tips = positions + HEADING_ARROW_M * np.column_stack([np.cos(headings), np.sin(headings)])
        arrows = self.line_list('heading', np.stack([positions, tips], axis=1), width_m=300.0,
                                rgba=(0.1, 0.1, 0.1, 1.0))
        known = np.isfinite(commanded)
        targets = positions[known] + HEADING_ARROW_M * np.column_stack(
            [np.cos(commanded[known]), np.sin(commanded[known])])
        commands = self.line_list('heading_command',
                                  np.stack([positions[known], targets], axis=1),
                                  width_m=200.0, rgba=(0.9, 0.4, 0.0, 1.0))
        return [disks, arrows, commands]

    def map_markers(self) -> list[PointMarker]:
        """The boundary of W, the obstacles sensed and, dimmed, those not sensed yet."""
        sensed = [outline for index, outline in enumerate(self.obstacles) if index in self.sensed]
        unsensed = [outline for index, outline in enumerate(self.obstacles)
                    if index not in self.sensed]
        return [self.line_list('roi', outline_segments([roi_outline(self.roi)]),
                               width_m=300.0, rgba=(0.2, 0.4, 0.9, 1.0)),
                self.line_list('obstacles_sensed', outline_segments(sensed),
                               width_m=250.0, rgba=(0.9, 0.1, 0.1, 1.0)),
                self.line_list('obstacles_unsensed', outline_segments(unsensed),
                               width_m=250.0, rgba=(0.6, 0.6, 0.6, 0.4))]

    @staticmethod
    def line_list(namespace: str, pairs_m: np.ndarray, *, width_m: float,
                  rgba: tuple[float, float, float, float]) -> PointMarker:
        """One LINE_LIST marker of the segments pairs_m (k, 2, 2) [m]."""
        return PointMarker(namespace, Marker.LINE_LIST, (width_m, 0.0, 0.0), rgba,
                           np.asarray(pairs_m, dtype=float).reshape(-1, 2))

    def fix_publisher(self, auv_id: int) -> Any:
        """The NavSatFix publisher of auv_id, created on first use."""
        if auv_id not in self.fix_publishers:
            self.fix_publishers[auv_id] = self.create_publisher(
                NavSatFix, f'{topics.auv_namespace(auv_id)}/{topics.FIX}', topics.SCENE)
        return self.fix_publishers[auv_id]

    def publish_fixes(self, stamp: Stamp, time_s: float, auv_ids: np.ndarray,
                      positions: np.ndarray, status: np.ndarray) -> None:
        """One NavSatFix per AUV on /auv_<id>/fix, its frame auv_<id>/base_link."""
        lons, lats = self.frame.to_geodetic_deg(positions[:, 0], positions[:, 1])
        for row, auv_id in enumerate(np.asarray(auv_ids).tolist()):
            self.emit(self.fix_publisher(auv_id), encode_nav_sat_fix(
                stamp_sec=stamp.sec, stamp_nanosec=stamp.nanosec, frame_id=base_link(auv_id),
                status=NavSatStatus.STATUS_NO_FIX if status[row] == INACTIVE
                else NavSatStatus.STATUS_FIX, service=NavSatStatus.SERVICE_GPS,
                latitude_deg=float(lats[row]), longitude_deg=float(lons[row]),
                altitude_m=math.nan), time_s, type_name=NAV_SAT_FIX_TYPE)


def main(args: list[str] | None = None) -> None:
    """Run the visualizer alone (e.g. beside a mission run elsewhere) until shutdown."""
    run_nodes('visualizer', lambda: [VisualizerNode()], args=args)
