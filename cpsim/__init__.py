"""cpsim: control policies learned by imitation, on a simulated 30-DOF humanoid.

The public API re-exported here is the contract; everything else may change. Every name but
the error types is imported on first use: the policy maths (``fit`` ... ``classify``) brings
numpy and numba, the robot, controller and runner MuJoCo and Pinocchio.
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

#: Names loaded on first use, and the module of each: the policy maths brings numba, the
#: robot, controller and runner MuJoCo and Pinocchio; ``import cpsim.scenario`` needs none.
_LAZY = {
    "Policy": "cpsim.policy", "Rollout": "cpsim.policy", "fit": "cpsim.policy",
    "load_policy": "cpsim.policy", "similarity": "cpsim.policy", "classify": "cpsim.policy",
    "min_jerk": "cpsim.policy",
    "load_robot": "cpsim.robot", "Robot": "cpsim.robot",
    "solve_ik": "cpsim.ik", "IkResult": "cpsim.ik",
    "ComputedTorqueController": "cpsim.controller",
    "load_scenario": "cpsim.scenario", "Scenario": "cpsim.scenario",
    "run": "cpsim.sim", "RunResult": "cpsim.sim", "load_log": "cpsim.sim",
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
    *_LAZY,
]
