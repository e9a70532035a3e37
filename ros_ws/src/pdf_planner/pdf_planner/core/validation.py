"""Whole-scenario validation: every section parsed by its owner before any node starts."""
from __future__ import annotations

from pdf_planner.core.coverage import parse_track_detection
from pdf_planner.core.current_model import CurrentSettings
from pdf_planner.core.deployment import Deployment
from pdf_planner.core.geodesy import GeoFrame
from pdf_planner.core.mission import MissionSetup
from pdf_planner.core.mixture import MixtureSchedule
from pdf_planner.core.optimizer import OptimizerSettings
from pdf_planner.core.planner import AuvPlanner
from pdf_planner.core.scenario import (Scenario, ScenarioError, default_scenario_path,
                                       load_scenario, unknown_fields)
from pdf_planner.core.vehicle import VehicleParameters

SECTIONS = ('roi', 'time', 'fleet', 'obstacles', 'track_detection', 'mixture', 'optimizer',
            'current', 'planner', 'vehicle')
"""Top-level sections every node set needs (roi and time are parsed with the Scenario)."""

OPTIONAL_FIELDS = frozenset({'mixture.weights'})
"""Fields a scenario may have that the packaged one (the reference of every other) does not."""


def validate_mission(scenario: Scenario) -> None:
    """Raise ScenarioError naming the first bad field of any section of the scenario.

    Each section is checked by the module that uses it (one place for each rule), with the
    cheap parse where building the object is expensive (track_detection: the FFT kernels are
    not built); errors that a module raises as plain ValueError are re-raised as ScenarioError.
    A field the packaged scenario does not have is refused with the closest that it has (a
    misspelt field would otherwise be ignored for its default). A sampled deployment is tried on
    the scenario's own mixture at t_0 (the optimized weights are not known yet), so a fleet that
    cannot be placed clear of the obstacles is refused.
    """
    reference = load_scenario(default_scenario_path()).raw
    problems = unknown_fields(scenario.raw, reference, optional=OPTIONAL_FIELDS)
    if problems:
        raise ScenarioError('; '.join(problems[:5]) + (
            f' (and {len(problems) - 5} more)' if len(problems) > 5 else ''))
    try:
        for name in SECTIONS:
            scenario.section(name)
        GeoFrame.from_roi(scenario.section('roi'), scenario.roi)
        schedule = MixtureSchedule.from_scenario(scenario)
        goal_pdf = (schedule.at(scenario.time.start_s)
                    if Deployment.from_scenario(scenario).needs_goal_pdf else None)
        MissionSetup.from_scenario(scenario, goal_pdf=goal_pdf)
        VehicleParameters.from_scenario(scenario)
        parse_track_detection(scenario)
        OptimizerSettings.from_scenario(scenario)
        CurrentSettings.from_scenario(scenario)
        AuvPlanner.from_scenario(scenario, auv_id=0)
    except ScenarioError:
        raise
    except ValueError as error:
        raise ScenarioError(str(error)) from None
