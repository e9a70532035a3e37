"""A full disk: refused before the start when the bag cannot fit; mid-run, the mission stops at
once with a summary saying why and a bag that rosbags reads (tmpfs mounts: needs root, as the
two-host test does)."""
from __future__ import annotations

import contextlib
import errno
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Iterator

from rosbags.rosbag2 import Reader

from mission_fixtures import small_scenario
from test_faults import progress_times


@contextlib.contextmanager
def small_disk(path: Path, size_mb: int) -> Iterator[Path]:
    """A tmpfs of size_mb mounted at path while the block runs."""
    path.mkdir()
    subprocess.run(['mount', '-t', 'tmpfs', '-o', f'size={size_mb}m', 'tmpfs', str(path)],
                   check=True)
    try:
        yield path
    finally:
        subprocess.run(['umount', '-l', str(path)], check=False)


def runner(scenario: Path, out: Path, cache: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, '-m', 'pdf_planner.runner', '--scenario', str(scenario),
         '--out', str(out), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env={**os.environ, 'XDG_CACHE_HOME': str(cache)})


def fill(directory: Path) -> None:
    """Write into directory until the file system is full (unbuffered: a buffered file would
    raise ENOSPC once more when it is closed, flushing what the full disk refused)."""
    with (directory / 'filler').open('wb', buffering=0) as filler:
        try:
            while True:
                filler.write(bytes(1 << 16))
        except OSError as error:
            assert error.errno == errno.ENOSPC


def test_a_run_whose_bag_cannot_fit_is_refused_before_any_node_starts(tmp_path):
    with small_disk(tmp_path / 'disk', 4) as disk:
        process = runner(Path('ros_ws/src/pdf_planner/config/paper_mission.yaml').resolve(),
                         disk / 'run', tmp_path / 'cache')
        output, _ = process.communicate(timeout=60)
        assert process.returncode == 2, output
        assert 'MB free on its file system, the run needs about' in output
        assert not (disk / 'run').exists()


def test_a_disk_that_fills_up_stops_the_mission_with_its_summary_and_a_readable_bag(tmp_path):
    scenario = small_scenario(tmp_path, auv_count=3, end_s=3600.0,
                              track_detection={'grid_cells': [32, 32]})
    with small_disk(tmp_path / 'disk', 24) as disk:
        out = disk / 'run'
        process = runner(scenario, out, tmp_path / 'cache', '--max-real-time-factor', '20')
        lines: list[str] = []
        try:
            for t_sim in progress_times(process, lines):
                if t_sim > 0.0:
                    fill(disk)
                    break
            code = process.wait(timeout=60)
            assert process.stdout is not None
            lines.extend(process.stdout)
        finally:
            if process.poll() is None:
                process.kill()
        output = ''.join(lines)
        assert code == 1, output
        assert 'disk full: bag kept up to t = ' in output, output
        assert 'Traceback' not in output
        summary = json.loads((out / 'summary.json').read_text(encoding='utf-8'))
        assert summary['completed'] is False and summary['simulated_s'] < 3600.0
        assert 'disk full' in summary['stopped_because']
        with Reader(out / 'bag') as reader:
            assert reader.message_count > 0
            assert '/fleet_state' in {connection.topic for connection in reader.connections}
