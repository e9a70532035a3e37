"""scene_figure: the visualizer's recorded scene at a time, read back from a bag and drawn."""
from __future__ import annotations

import matplotlib.image
import numpy as np
import pytest
from geometry_msgs.msg import Point, Pose, PoseArray
from nav_msgs.msg import MapMetaData, OccupancyGrid
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from pdf_planner.bag import BagError, BagWriter, message_type_name
from pdf_planner.msgs.time import stamp_of
from pdf_planner.scene_figure import draw_scene, load_scene, main

POSITIONS = {0.0: [(10000.0, 10000.0), (20000.0, 30000.0)],
             10.0: [(10020.0, 10000.0), (20000.0, 30020.0)]}


def scene_messages(time_s: float) -> dict[str, object]:
    header = Header(stamp=stamp_of(time_s), frame_id='map')
    points = [Point(x=x, y=y) for x, y in POSITIONS[time_s]]
    green = ColorRGBA(g=0.7, a=0.3)
    return {
        '/viz/fleet': PoseArray(header=header, poses=[Pose(position=point) for point in points]),
        '/viz/markers': MarkerArray(markers=[
            Marker(header=header, ns='fov', type=Marker.SPHERE_LIST, points=points,
                   colors=[green, green]),
            Marker(header=header, ns='heading', type=Marker.LINE_LIST,
                   points=[points[0], Point(x=13000.0, y=10000.0)], color=ColorRGBA(a=1.0))]),
    }


def write_scenes(path, *, with_scene: bool = True) -> None:
    with BagWriter(path) as writer:
        writer.add_topic('/viz/map', 'visualization_msgs/msg/MarkerArray')
        writer.add_topic('/viz/goal_pdf', 'nav_msgs/msg/OccupancyGrid')
        outline = [Point(x=x, y=y) for x, y in ((0, 0), (90000, 0), (90000, 0), (90000, 82510))]
        writer.write_message('/viz/map', MarkerArray(markers=[Marker(
            header=Header(stamp=stamp_of(0.0)), ns='roi', type=Marker.LINE_LIST,
            points=outline, color=ColorRGBA(b=0.9, a=1.0))]), log_time_ns=0)
        grid = np.zeros((83, 90), dtype=np.int8)
        grid[20:40, 30:60] = 100
        writer.write_message('/viz/goal_pdf', OccupancyGrid(
            header=Header(stamp=stamp_of(0.0), frame_id='map'),
            info=MapMetaData(resolution=1000.0, width=90, height=83),
            data=grid.ravel().tolist()), log_time_ns=0)
        if not with_scene:
            return
        for time_s in POSITIONS:
            for topic, message in scene_messages(time_s).items():
                writer.add_topic(topic, message_type_name(message))
                writer.write_message(topic, message, log_time_ns=int(time_s * 1e9))


def test_the_scene_at_a_time_is_the_last_of_each_topic_by_then_and_is_drawn(tmp_path):
    write_scenes(tmp_path / 'run')
    early = load_scene(tmp_path / 'run', 5.0)
    assert early.time_s == 0.0 and early.poses[1].position.y == 30000.0
    last = load_scene(tmp_path / 'run')
    assert last.time_s == 10.0 and last.poses[1].position.y == 30020.0
    assert len(last.marker('fov').points) == 2 and last.marker('roi') is not None
    assert last.grid.info.width == 90 and last.marker('track') is None
    draw_scene(last, tmp_path / 'scene.png')
    pixels = matplotlib.image.imread(tmp_path / 'scene.png')
    assert pixels.shape[0] > 400 and float(np.std(pixels[..., :3])) > 0.05   # not blank
    with pytest.raises(BagError, match='no scene at or before t = -1 s'):
        load_scene(tmp_path / 'run', -1.0)


def test_a_bag_without_the_visualizer_is_refused_by_name(tmp_path, capsys):
    write_scenes(tmp_path / 'plain', with_scene=False)
    with pytest.raises(BagError, match='recorded without the visualizer'):
        load_scene(tmp_path / 'plain')
    assert main([str(tmp_path / 'plain'), '--out', str(tmp_path / 'x.png')]) == 2
    assert 'no /viz/markers, /viz/fleet' in capsys.readouterr().err
    assert not (tmp_path / 'x.png').exists()
