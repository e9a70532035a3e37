"""Whole-mission validation before any node starts: the checks across sections and data."""
from __future__ import annotations

from pdf_planner.core.detection.coverage import parse_track_detection
from pdf_planner.core.vehicle.deployment import Deployment
from pdf_planner.core.geometry.geodesy import GeoFrame
from pdf_planner.core.simulation.mission import MissionSetup
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.detection.optimizer_settings import OptimizerSettings
from pdf_planner.core.planning.planner import AuvPlanner
from pdf_planner.core.scenario import Scenario, ScenarioError
from pdf_planner.core.vehicle.dynamics import VehicleParameters


def validate_mission(scenario: Scenario) -> None:
    """Raise ScenarioError naming the first bad field of the scenario beyond its settings tree
    (which load_scenario has validated field by field): what needs several sections or the
    data, each checked by the module that uses it, with the cheap parse where building the
    object is expensive (track_detection: the FFT kernels are not built); errors that a module
    raises as plain ValueError are re-raised as ScenarioError. A sampled deployment is tried on
    the scenario's own mixture at t_0 (the optimized weights are not known yet), so a fleet that
    cannot be placed clear of the obstacles is refused.
    """
    try:
        GeoFrame.from_roi(scenario.settings.roi)
        schedule = MixtureSchedule.from_scenario(scenario)
        goal_pdf = (schedule.at(scenario.time.start_s)
                    if Deployment.from_scenario(scenario).needs_goal_pdf else None)
        MissionSetup.from_scenario(scenario, goal_pdf=goal_pdf)
        VehicleParameters.from_scenario(scenario)
        parse_track_detection(scenario)
        OptimizerSettings.from_scenario(scenario)
        AuvPlanner.from_scenario(scenario, auv_id=0)
    except ScenarioError:
        raise
    except ValueError as error:
        raise ScenarioError(str(error)) from None
