"""The simulator's progress as a stream of JSON lines, which the mission runner follows: one
record when stepping starts, one every progress period and at the end, and one once the mission
and its summary are done."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, TextIO


class ProgressWriter:
    """Appends the simulator's progress records to a file, a line each, flushed at once."""

    def __init__(self, path: Path) -> None:
        self._stream: TextIO = path.open('a', encoding='utf-8')

    def write(self, event: str, **fields: Any) -> None:
        """One record: {"event": event, **fields}."""
        self._stream.write(json.dumps({'event': event, **fields}) + '\n')
        self._stream.flush()

    def close(self) -> None:
        """Close the file."""
        self._stream.close()


class ProgressReader:
    """Follows a progress file as it grows and says what its new records report."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._position = 0
        self._partial = ''

    def new_records(self) -> list[dict[str, Any]]:
        """The records written since the last call (none while the file does not exist); a line
        still being written waits for the next call, one that is not JSON is skipped."""
        if not self.path.is_file():
            return []
        with self.path.open('r', encoding='utf-8', errors='replace') as stream:
            stream.seek(self._position)
            text = self._partial + stream.read()
            self._position = stream.tell()
        *lines, self._partial = text.split('\n')
        records = []
        for line in lines:
            try:
                record = json.loads(line)
            except ValueError:
                continue
            if isinstance(record, dict):
                records.append(record)
        return records


def progress_line(record: dict[str, Any]) -> str:
    """A progress record as the runner prints it: simulated time, wall time, real-time factor,
    collisions, stale planners."""
    return (f't_sim={record["time_s"]:.0f}/{record["end_s"]:.0f} s wall={record["wall_s"]:.1f} s '
            f'rtf={record["real_time_factor"]:.0f} collisions={record["collisions"]} '
            f'stale={record["stale"]}')
