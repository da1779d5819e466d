"""``actuator``: weakness (a fraction of the commanded torque) or a lower torque limit."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from cpsim.fields import REQUIRED, Field
from cpsim.kinds.base import Checks, Kind

if TYPE_CHECKING:
    from cpsim.sim.context import HookContext


class ActuatorFault(Kind):
    """Scales the delivered torque and/or lowers the servo's torque limits on some joints."""

    kind = "actuator"
    summary = "Weakness or a lower torque limit on some joints."
    fields = {
        "joints": Field("strs", REQUIRED, doc="Affected joints."),
        "strength": Field("float", 1.0, doc="Fraction of the commanded torque delivered.",
                          min=0.0, max=1.0),
        "torque_limit_nm": Field("float", None, "N m", "Lowered torque limit.", min=0.0),
        "torque_limit_fraction": Field("float", None, doc="Lowered torque limit as a fraction "
                                       "of each joint's own (the same weakness on any robot).",
                                       min=0.0, max=1.0),
    }
    colour = "tab:pink"

    @classmethod
    def check(cls, checks: Checks, key: str, params: dict[str, Any]) -> None:
        for j, name in enumerate(params["joints"]):
            checks.name(f"{key}.joints[{j}]", name, "joint")
        if params["torque_limit_nm"] is not None and params["torque_limit_fraction"] is not None:
            raise checks.problem(key, "torque_limit_nm and torque_limit_fraction",
                                 "at most one of them")
        if params["strength"] == 1.0 and params["torque_limit_nm"] is None and \
                params["torque_limit_fraction"] is None:
            raise checks.problem(key, "an actuator fault with no effect",
                                 "strength below 1, a torque_limit_nm or a "
                                 "torque_limit_fraction")

    def start(self, ctx: HookContext) -> None:
        prm = self.p.params
        idx = [ctx.joint_index(j) for j in prm["joints"]]
        self.saved = ctx.torque_limits.copy()
        limits = self.saved.copy()
        if prm["torque_limit_nm"] is not None:
            limits[idx] = np.minimum(limits[idx], prm["torque_limit_nm"])
        if prm["torque_limit_fraction"] is not None:
            limits[idx] = limits[idx] * prm["torque_limit_fraction"]
        ctx.torque_limits = limits
        strength = ctx.strength.copy()
        strength[idx] *= prm["strength"]
        ctx.strength = strength

    def stop(self, ctx: HookContext) -> None:
        prm = self.p.params
        ctx.torque_limits = self.saved
        idx = [ctx.joint_index(j) for j in prm["joints"]]
        strength = ctx.strength.copy()
        strength[idx] /= prm["strength"] if prm["strength"] > 0 else 1.0
        if prm["strength"] == 0:
            strength[idx] = 1.0
        ctx.strength = strength
