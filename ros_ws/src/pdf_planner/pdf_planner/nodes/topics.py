"""Topic and service names and their QoS, shared by every node (one place for the wiring)."""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

CLOCK = '/clock'                        # rosgraph_msgs/Clock, owned by the simulator
FLEET_STATE = '/fleet_state'            # FleetState, one per simulation step
HEADING_COMMAND = 'heading_command'     # HeadingCommand, relative: /auv_<id>/heading_command
HEADING_COMMANDS = '/heading_commands'  # HeadingCommandBatch: those of the simulator's planners
GOAL_PDF = '/goal_pdf'                  # GaussianMixture snapshots, latched (SNAPSHOTS)
OBSTACLES = '/obstacles'                # ObstacleMap of every obstacle sensed so far, latched
COLLISIONS = '/collisions'              # CollisionEvent
CURRENT_MODEL = '/current_model'        # CurrentModelInfo, latched
CURRENT_VELOCITY = '/current_velocity'  # CurrentVelocity service
VIZ_FLEET = '/viz/fleet'                # geometry_msgs/PoseArray, the visualizer's
VIZ_MARKERS = '/viz/markers'            # visualization_msgs/MarkerArray: FOVs, headings, tracks
VIZ_MAP = '/viz/map'                    # visualization_msgs/MarkerArray: W, obstacles, latched
VIZ_GOAL_PDF = '/viz/goal_pdf'          # nav_msgs/OccupancyGrid of f*, one per snapshot
FIX = 'fix'                             # sensor_msgs/NavSatFix, relative: /auv_<id>/fix

LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Late joiners get the last message (the obstacle map, the current model; the goal PDF's snapshots
are SNAPSHOTS)."""

SNAPSHOTS_AHEAD = 16
"""Goal-PDF snapshot periods the mixture optimizer publishes ahead of the latest /clock's.

The planners of the simulator's process take a snapshot only at their executor's turn, between
two bursts of steps (simulator.HAND_OVER_BURST_S, 0.2 s of wall time: about 8 periods of the
paper's mission). With one period ahead, their steps stopped at every period's start for the
executor to bring its snapshot: 540 stops in the paper's 9 h, 0.6-0.9 s of waiting a mission
(docs/performance.md). Sixteen periods cover a burst and the time a /clock takes to reach the
optimizer."""

SNAPSHOTS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=SNAPSHOTS_AHEAD + 1,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""The goal PDF's publisher: latched, keeping the snapshot of the current period and of the
SNAPSHOTS_AHEAD next, so that a late joiner gets them all."""

SNAPSHOT_INPUT = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=2 * SNAPSHOTS.depth,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Subscriptions to the goal PDF: matches SNAPSHOTS and holds twice what it keeps, so that
neither the first snapshots, which come all at once, nor a second burst (a /clock from
elsewhere) evicts one before it is taken."""

LATCHED_INPUT = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Subscriptions to latched topics that must not lose a message: matches LATCHED, but a burst
(e.g. a second, malformed publisher) cannot evict the good message before it is taken."""

STEPPED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Lockstep traffic (fleet states, heading commands): reliable, deep enough to drop no step.

Transient-local: DDS can match a writer to a reader before the reader has matched the writer,
and a volatile reader loses what was sent in between (seen: a recorder missing step 0). The
writer's last 100 messages close that gap; a late joiner's old steps are refused by step number.
"""

STEPPED_PUBLISHER = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""The publishers' side of STEPPED, with a deeper history: a sample a reader lost (a shared-memory
queue overflowing while its process waits for a core) is repaired from it on the next heartbeat,
at the next heartbeat of config/fastdds_lockstep.xml, when a fast mission of a few AUVs may
already be 100 samples on. Readers keep 100: a late joiner takes the last 100 only."""

CLOCK_PUBLISHER = QoSProfile(depth=STEPPED_PUBLISHER.depth)
"""The simulator's /clock: reliable and volatile, as rosgraph's users take it, as deep as the
stepped topics' history."""

STEP_FEED_TOPICS = (CLOCK, FLEET_STATE, HEADING_COMMANDS)
"""What the simulator hands a recorder through the step feed (pdf_planner.bag.feed), in the
order both ends agree on."""

SCENE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=50,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""The visualizer's scenes: the recorder discovers a new topic only at its next discovery
(0.5 s of wall time, up to ~100 simulated s in a fast mission), so the first scenes wait in
the publisher's history for it (depth 50: 500 simulated s at the default period)."""


SERVICE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
"""Service requests and responses: deep, since every planner may ask at the same step (the
default depth of 10 drops requests from a fleet of 12)."""


def auv_namespace(auv_id: int) -> str:
    """The namespace of AUV auv_id's planner, e.g. /auv_3."""
    return f'/auv_{auv_id}'
