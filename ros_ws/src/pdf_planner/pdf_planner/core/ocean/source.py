"""The ground-truth ocean a scenario names: the synthetic shelf flow or HF-radar totals."""
from __future__ import annotations

from pdf_planner.core.geometry.geodesy import GeoFrame
from pdf_planner.core.ocean.field import OceanField
from pdf_planner.core.ocean.hfradar import load_hfradar
from pdf_planner.core.ocean.synthetic import SyntheticShelfOcean
from pdf_planner.core.scenario import Scenario, ScenarioError


def ocean_from_scenario(scenario: Scenario) -> OceanField:
    """The ground-truth ocean named by the scenario's `current` section.

    """
    current = scenario.settings.current
    if current.source == 'synthetic':
        return SyntheticShelfOcean(
            length_x_m=scenario.roi.length_x_m, length_y_m=scenario.roi.length_y_m,
            seed=scenario.seed, params=current.synthetic)
    settings = current.hfradar
    try:
        return load_hfradar(
            settings.path, frame=GeoFrame.from_roi(scenario.settings.roi), roi=scenario.roi,
            gdop_max=settings.gdop_max, max_uncertainty=settings.max_uncertainty,
            start_time=scenario.time.start_utc, max_fill_m=settings.max_fill_m,
            min_known_fraction=settings.min_known_fraction,
            mission_s=(scenario.time.start_s, scenario.time.end_s),
            max_time_gap_s=settings.max_time_gap_s,
            base_dir=None if scenario.source_path is None else scenario.source_path.parent)
    except ValueError as error:
        if isinstance(error, ScenarioError):
            raise
        raise ScenarioError(f'current.hfradar.path: {error}') from None
