"""Perturbation kinds: one module per kind, one class per module (see :mod:`.base`).

:data:`KINDS` is the registry, the one list of kinds: the scenario schema takes its fields and
choices from it, the reference (scenarios/README.md), plots and overlays read it. To add a
kind, write its module and list its class here (docs/extending.md).
"""

from __future__ import annotations

from cpsim.kinds.actuator import ActuatorFault
from cpsim.kinds.base import Checks, Kind
from cpsim.kinds.goal_switch import GoalSwitch
from cpsim.kinds.hold import Hold
from cpsim.kinds.joint_hold import JointHold
from cpsim.kinds.obstacle import Obstacle
from cpsim.kinds.push import Push
from cpsim.kinds.sensor import SensorFault
from cpsim.kinds.vibration import Vibration

#: Perturbation kinds by the name used in scenario files, in the reference's order.
KINDS: dict[str, type[Kind]] = {k.kind: k for k in (
    Hold, JointHold, Push, Obstacle, GoalSwitch, SensorFault, ActuatorFault, Vibration)}


def make(p) -> Kind:  # noqa: ANN001 - a validated cpsim.scenario.types.Perturbation
    """The perturbation object of a validated perturbation."""
    return KINDS[p.kind](p)


__all__ = ["KINDS", "ActuatorFault", "Checks", "GoalSwitch", "Hold", "JointHold", "Kind",
           "Obstacle", "Push", "SensorFault", "Vibration", "make"]
