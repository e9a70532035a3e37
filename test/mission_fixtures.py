"""Small scenarios derived from the paper's, for tests that run whole nodes."""
from __future__ import annotations

from pathlib import Path

import yaml

from pdf_planner.core.scenario import default_scenario_path


def small_scenario(tmp_path: Path, *, auv_count: int = 3, end_s: float = 60.0,
                   name: str = 'small.yaml', **sections: dict) -> Path:
    """Write the paper's scenario cut to auv_count AUVs and end_s seconds; return its path.

    The current model trains for 60 epochs only, so that node tests start in seconds.

    Keyword arguments replace fields of a section, e.g. planner={'energy_weight': 2.0}.
    """
    raw = yaml.safe_load(default_scenario_path().read_text(encoding='utf-8'))
    raw['name'] = 'small_test'
    raw['time']['end_s'] = end_s
    raw['fleet']['count'] = auv_count
    raw['fleet']['initial_positions_m'] = raw['fleet']['initial_positions_m'][:auv_count]
    raw['current']['max_epochs'] = 60      # a usable current model, trained in seconds
    for section, fields in sections.items():
        raw[section].update(fields)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding='utf-8')
    return path
