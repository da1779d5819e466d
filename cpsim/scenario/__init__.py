"""Scenario files: format (schema), validation (load) and the validated values (types)."""

from cpsim.scenario.load import (
    load_scenario,
    parse_override,
    resolve_scenario_path,
    scenario_from_dict,
    scenarios_dir,
)
from cpsim.scenario.types import Perturbation, Scenario

__all__ = ["Perturbation", "Scenario", "load_scenario", "parse_override",
           "resolve_scenario_path", "scenario_from_dict", "scenarios_dir"]
