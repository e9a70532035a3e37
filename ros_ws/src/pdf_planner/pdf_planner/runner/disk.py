"""The run's disk: room for the bag before the run, a reserve while it runs, a bag mended after a
full disk, and an output directory that holds no earlier run."""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

from pdf_planner.core.scenario import Scenario
from pdf_planner.runner.supervision import NodeProcess
from pdf_planner.support.files import DISK_FULL_EXIT


BAG_BYTES_PER_AUV_STEP = 320
"""What the bag grows by per AUV and simulated step, with room to spare: its FleetState row,
HeadingCommand and their share of /clock and the indexes (docs/performance.md gives the size of
the paper's bag)."""

FREE_SPACE_MARGIN = 1.5
"""A run starts only with this many times its expected bag size free (plus RESERVE_BYTES)."""

RESERVE_FILE = '.space_reserve'
RESERVE_BYTES = 1 << 20
"""Space the runner keeps in the run's directory while it runs and gives up when the nodes have
stopped, so that a full disk still leaves room for summary.json and for mending the bag."""


def expected_bag_bytes(scenario: Scenario) -> int:
    """About how large the run's bag grows: BAG_BYTES_PER_AUV_STEP per AUV and step."""
    count = scenario.settings.fleet.count
    return BAG_BYTES_PER_AUV_STEP * count * (scenario.time.step_count + 1)


def check_free_space(out: Path, *, bag_bytes: int) -> None:
    """ValueError unless the file system of out has room for the bag (with FREE_SPACE_MARGIN)
    and the run's other files: a run that fills the disk stops with its bag cut short."""
    existing = next(parent for parent in [out, *out.parents] if parent.exists())
    free = shutil.disk_usage(existing).free
    needed = int(bag_bytes * FREE_SPACE_MARGIN) + RESERVE_BYTES
    if free < needed:
        raise ValueError(f'--out {out}: {free / 1e6:.1f} MB free on its file system, the run '
                         f'needs about {needed / 1e6:.1f} MB (its bag {bag_bytes / 1e6:.1f} MB); '
                         'free space, choose another --out, shorten --hours or use --no-record')


def disk_full(nodes: list[NodeProcess]) -> str:
    """'disk full: ...' with the recorder's last words if it stopped because the bag could not
    grow (pdf_planner.support.files.DISK_FULL_EXIT), else ''."""
    for node in nodes:
        if node.name == 'recorder' and node.process.poll() == DISK_FULL_EXIT:
            lines = node.log_path.read_text(encoding='utf-8', errors='replace').splitlines()
            said = next((line.split(']: ', 1)[-1] for line in reversed(lines)
                         if 'bag kept' in line), 'the recorder could not write')
            return f'{said} (the mission is stopped: it would go on unrecorded)'
    return ''


def mend_bag(bag: Path) -> None:
    """Make a bag the recorder could not finalize readable (pdf_planner.bag.recover_bag), or
    say how to once there is room."""
    if not bag.is_dir() or (bag / 'metadata.yaml').is_file():
        return
    from pdf_planner.bag import recover_bag     # here: rclpy's serialization, only if needed
    try:
        report = recover_bag(bag)
    except OSError as error:
        command = f"from pdf_planner.bag import recover_bag; recover_bag('{bag}')"
        print(f'[mission] the bag {bag} is not finalized and could not be mended ({error}); '
              f'once there is room: python -c "{command}"', file=sys.stderr, flush=True)
        return
    print(f'[mission] bag {bag} mended: {report.message_count} messages kept', flush=True)


def refuse_used_output(out: Path) -> None:
    """ValueError unless out is new or an empty directory: a run there would overwrite an
    earlier run's logs and summary, and the recorder refuses an existing bag (the mission would
    go on unrecorded, next to the old bag)."""
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        kind = 'a directory that is not empty' if out.is_dir() else 'not a directory'
        raise ValueError(f'--out {out}: {kind}; give a new directory (or remove this one)')
