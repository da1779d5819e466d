"""cpsim: control policies learned by imitation, on a simulated 30-DOF humanoid.

The public API re-exported here is the contract; everything else may change. The policy
maths (``fit`` ... ``classify``) needs numpy only; the robot, controller and runner import
MuJoCo and Pinocchio when first used.
"""

from __future__ import annotations

from typing import Any

from cpsim._version import __version__
from cpsim.errors import (
    CpsimError,
    FitWarning,
    InputError,
    ModelError,
    PolicyFileError,
    RenderError,
    ScenarioError,
)
from cpsim.policy import Policy, Rollout, classify, fit, load_policy, min_jerk, similarity

#: Names loaded on first use (they import MuJoCo / Pinocchio), and the module of each.
_LAZY = {
    "load_robot": "cpsim.robot", "Robot": "cpsim.robot",
    "solve_ik": "cpsim.ik", "IkResult": "cpsim.ik",
    "ComputedTorqueController": "cpsim.controller",
    "load_scenario": "cpsim.scenario", "Scenario": "cpsim.scenario",
    "run": "cpsim.runner", "RunResult": "cpsim.runner", "load_log": "cpsim.runner",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cpsim' has no attribute {name!r}")


__all__ = [
    "__version__",
    "CpsimError", "FitWarning", "InputError", "ModelError", "PolicyFileError", "RenderError",
    "ScenarioError",
    "Policy", "Rollout", "fit", "load_policy", "similarity", "classify", "min_jerk",
    *_LAZY,
]
