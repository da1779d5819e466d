"""Addons: parts of a run beside the policy and the perturbations (e.g. vision that sets goals).

An addon is registered in :data:`ADDONS` under the name of its scenario table; one is made for
each such table present in the scenario (``scenario.extra[name]``). Its table's fields
register through a light schema module (listed in :data:`cpsim.addons.ADDON_SCHEMAS`), so that
validating a scenario does not import the addon's run-time code; the runner imports
:data:`ADDON_MODULES` when a scenario uses the table.

Hooks, all optional: ``build(spec)`` before compile, ``bind(sim)`` after the policy exists,
``tick(sim, k)`` every control tick after sensing and before the policy steps, ``log(sim, n)`` ->
extra log arrays, ``metrics(sim, result)`` -> extra top-level metrics, ``info()`` -> extra meta.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import mujoco

    from cpsim.scenario.types import Scenario
    from cpsim.sim.log import RunResult
    from cpsim.sim.loop import Simulation

#: Modules that register each addon's run-time class in ADDONS (imported by the runner).
ADDON_MODULES: dict[str, str] = {"vision": "cpsim.vision.addon",
                                 "sequence": "cpsim.sim.sequence",
                                 "avoid": "cpsim.sim.avoid"}


class Addon:
    """Base class of addons; ``table`` is the validated scenario table."""

    def __init__(self, table: dict[str, Any], scenario: Scenario):
        self.table, self.scenario = table, scenario

    def build(self, spec: mujoco.MjSpec) -> None: ...

    def bind(self, sim: Simulation) -> None: ...

    def tick(self, sim: Simulation, k: int) -> None: ...

    def log(self, sim: Simulation, n: int) -> dict[str, np.ndarray]:
        return {}

    def metrics(self, sim: Simulation, result: RunResult) -> dict[str, Any]:
        return {}

    def info(self) -> dict[str, Any]:
        return {}


#: Addon classes by scenario table name; modules register themselves on import.
ADDONS: dict[str, type[Addon]] = {}


def addon_class(name: str) -> type[Addon]:
    """The run-time class of the addon of table ``name`` (importing its module once)."""
    if name not in ADDONS:
        importlib.import_module(ADDON_MODULES[name])
    return ADDONS[name]
