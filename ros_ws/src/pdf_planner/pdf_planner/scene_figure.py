"""The visualizer's scene, drawn from a bag with matplotlib: what Foxglove's 3D panel shows of
the same topics (/viz/goal_pdf, /viz/map, /viz/markers, /viz/fleet), as a PNG.

Usage: scripts/scene.sh BAG [--time-h H] [--out scene.png]
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

from pdf_planner.bag import BagError, bag_metadata, read_bag
from pdf_planner.msgs.time import seconds_of

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (after selecting the Agg backend)
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

SCENE_TOPICS = ('/viz/goal_pdf', '/viz/map', '/viz/markers', '/viz/fleet')
KM = 1000.0


@dataclass(frozen=True)
class Scene:
    """The messages of one scene: the last of each topic at or before its time."""

    time_s: float
    grid: Any | None            # nav_msgs/OccupancyGrid
    map_markers: list[Any]      # visualization_msgs/Marker of /viz/map
    markers: list[Any]          # visualization_msgs/Marker of /viz/markers
    poses: list[Any]            # geometry_msgs/Pose of /viz/fleet

    def marker(self, namespace: str) -> Any | None:
        """The marker of a namespace (fov, heading, heading_command, track; roi, ...)."""
        return next((marker for marker in self.markers + self.map_markers
                     if marker.ns == namespace), None)


def message_time_s(message: Any) -> float:
    """Simulated time of a scene message (a MarkerArray's is its first marker's)."""
    if hasattr(message, 'markers'):
        return seconds_of(message.markers[0].header.stamp) if message.markers else -math.inf
    return seconds_of(message.header.stamp)


def load_scene(bag: Path, time_s: float | None = None) -> Scene:
    """The scene at time_s (default: the last one) from a bag the visualizer recorded into.

    Raises:
        BagError: if the bag holds no scene (recorded without the visualizer) or none by then.
    """
    missing = [topic for topic in ('/viz/markers', '/viz/fleet')
               if topic not in bag_metadata(bag).topics]
    if missing:
        raise BagError(f'{bag}: no {", ".join(missing)}: recorded without the visualizer')
    latest: dict[str, Any] = {}
    for message in read_bag(bag, SCENE_TOPICS):
        if time_s is None or message_time_s(message.message) <= time_s:
            latest[message.topic] = message.message
    if '/viz/markers' not in latest or '/viz/fleet' not in latest:
        raise BagError(f'{bag}: no scene at or before t = {time_s:g} s')
    grid = latest.get('/viz/goal_pdf')
    return Scene(time_s=message_time_s(latest['/viz/fleet']), grid=grid,
                 map_markers=list(getattr(latest.get('/viz/map'), 'markers', [])),
                 markers=list(latest['/viz/markers'].markers),
                 poses=list(latest['/viz/fleet'].poses))


def _segments_km(marker: Any) -> np.ndarray:
    """A LINE_LIST marker's segments (k, 2, 2) [km]."""
    points = np.array([[point.x, point.y] for point in marker.points], dtype=float)
    return points.reshape(-1, 2, 2) / KM


def _rgba(colour: Any) -> tuple[float, float, float, float]:
    return (colour.r, colour.g, colour.b, colour.a)


def draw_scene(scene: Scene, out: Path, *, title: str = '') -> None:
    """Draw the scene as Foxglove's 3D panel would, from above, into a PNG."""
    figure, axes = plt.subplots(figsize=(7.5, 7.0))
    if scene.grid is not None:
        info = scene.grid.info
        values = np.asarray(scene.grid.data, dtype=float).reshape(info.height, info.width)
        x0, y0 = info.origin.position.x / KM, info.origin.position.y / KM
        image = axes.imshow(np.ma.masked_less_equal(values, 0.0), origin='lower', cmap='Greens',
                            extent=(x0, x0 + info.width * info.resolution / KM,
                                    y0, y0 + info.height * info.resolution / KM),
                            vmin=0.0, vmax=100.0, alpha=0.8)
        figure.colorbar(image, ax=axes, shrink=0.7, label='goal PDF f* (% of its maximum)')
    styles = {'roi': '-', 'obstacles_sensed': '-', 'obstacles_unsensed': '--', 'track': '-',
              'heading': '-', 'heading_command': '-'}
    widths = {'roi': 1.5, 'obstacles_sensed': 1.8, 'obstacles_unsensed': 1.0, 'track': 0.8,
              'heading': 1.4, 'heading_command': 1.4}
    labels = {'obstacles_sensed': 'obstacles sensed', 'obstacles_unsensed': 'not sensed yet',
              'track': 'tracks (last 30 min)', 'heading': 'heading',
              'heading_command': 'commanded heading'}
    for namespace, style in styles.items():
        marker = scene.marker(namespace)
        if marker is None or not marker.points:
            continue
        axes.add_collection(LineCollection(
            _segments_km(marker), colors=[_rgba(marker.color)], linestyles=style,
            linewidths=widths[namespace], label=labels.get(namespace)))
    disks = scene.marker('fov')
    if disks is not None:
        radius_km = 0.5 * disks.scale.x / KM
        axes.add_collection(PatchCollection(
            [Circle((point.x / KM, point.y / KM), radius_km) for point in disks.points],
            facecolors=[_rgba(colour) for colour in disks.colors],
            edgecolors=[(*_rgba(colour)[:3], 1.0) for colour in disks.colors], linewidths=0.8))
    positions = np.array([[pose.position.x, pose.position.y] for pose in scene.poses]) / KM
    axes.plot(positions[:, 0], positions[:, 1], 'k.', markersize=4, label='AUVs, FOV disks')
    axes.set_aspect('equal')
    axes.autoscale_view()
    axes.set_xlabel('x east [km] (frame map)')
    axes.set_ylabel('y north [km]')
    axes.set_title(title or f't = {scene.time_s / 3600.0:.2f} h, {len(scene.poses)} AUVs')
    axes.legend(loc='upper left', fontsize=7, framealpha=0.8)
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=120)
    plt.close(figure)


def main(argv: list[str] | None = None) -> int:
    """Draw a recorded run's scene at a time into a PNG."""
    parser = argparse.ArgumentParser(
        prog='scripts/scene.sh', description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', type=Path, help='a bag directory (a run directory\'s bag/)')
    parser.add_argument('--time-h', type=float, default=None,
                        help='simulated time of the scene [h] (default: the last scene)')
    parser.add_argument('--out', type=Path, default=Path('scene.png'), help='PNG to write')
    arguments = parser.parse_args(argv)
    bag = arguments.bag / 'bag' if (arguments.bag / 'bag').is_dir() else arguments.bag
    try:
        scene = load_scene(bag, None if arguments.time_h is None else arguments.time_h * 3600.0)
    except BagError as error:
        print(f'scene: {error}', file=sys.stderr)
        return 2
    draw_scene(scene, arguments.out)
    print(f'scene: t = {scene.time_s:.0f} s, {len(scene.poses)} AUVs -> {arguments.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
