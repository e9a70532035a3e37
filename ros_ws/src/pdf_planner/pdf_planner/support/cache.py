"""Where the nodes keep what they compute once per configuration: trained currents, weights."""
from __future__ import annotations

import os
from pathlib import Path


def cache_directory(kind: str) -> Path:
    """$XDG_CACHE_HOME/pdf_planner/<kind> (~/.cache by default)."""
    base = os.environ.get('XDG_CACHE_HOME') or str(Path.home() / '.cache')
    return Path(base) / 'pdf_planner' / kind
