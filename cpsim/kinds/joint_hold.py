"""``joint_hold``: one joint locked at its angle at onset (a joint equality)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from cpsim.fields import REQUIRED, Field
from cpsim.kinds.base import Checks, Kind
from cpsim.kinds.hold import HOLD_SOLREF

if TYPE_CHECKING:
    import mujoco

    from cpsim.sim.context import HookContext


class JointHold(Kind):
    """Lock a joint at its angle at onset (a joint equality with a constant polynomial)."""

    kind = "joint_hold"
    summary = "One joint locked at its angle at onset."
    fields = {
        "joint": Field("str", REQUIRED, doc="Joint locked at its angle at onset."),
    }
    colour = "tab:purple"
    overlay = "joint"

    @classmethod
    def resource(cls, params: dict[str, Any]) -> str | None:
        return f"joint_hold:{params['joint']}"

    @classmethod
    def check(cls, checks: Checks, key: str, params: dict[str, Any]) -> None:
        checks.name(f"{key}.joint", params["joint"], "joint")

    def build(self, spec: mujoco.MjSpec) -> None:
        import mujoco

        eq = spec.add_equality(name=f"{self.prefix}_lock", type=mujoco.mjtEq.mjEQ_JOINT,
                               objtype=mujoco.mjtObj.mjOBJ_JOINT)
        eq.name1 = self.p.params["joint"]
        eq.active = False
        eq.solref = HOLD_SOLREF

    def bind(self, model: mujoco.MjModel) -> None:
        self.eq = model.equality(f"{self.prefix}_lock").id
        self.qadr = int(model.joint(self.p.params["joint"]).qposadr[0])

    def start(self, ctx: HookContext) -> None:
        # joint equality: q1 = polycoef[0] when joint2 is absent.
        ctx.model.eq_data[self.eq, :5] = [ctx.data.qpos[self.qadr], 0, 0, 0, 0]
        ctx.data.eq_active[self.eq] = 1

    def stop(self, ctx: HookContext) -> None:
        ctx.data.eq_active[self.eq] = 0
