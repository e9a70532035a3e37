"""Files every program of the project writes: atomically, so that none is left half written."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

DISK_FULL_EXIT = 28
"""The recorder's exit status when the disk is full (errno ENOSPC): the runner stops at once."""


def write_text_atomically(path: Path, text: str) -> None:
    """Write text to path through a temporary file renamed over it: a reader sees the old file
    or the new one, never a part; if the write fails (a full disk), path is left as it was."""
    path = Path(path)
    temporary = path.with_name(f'.{path.name}.tmp')
    try:
        with temporary.open('w', encoding='utf-8') as stream:
            stream.write(text)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


def write_json_atomically(path: Path, data: Any) -> None:
    """write_text_atomically of data as indented JSON."""
    write_text_atomically(path, json.dumps(data, indent=2))
