"""``goal_switch``: the target moves at start_s and the policy's goal g changes on line."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from cpsim.fields import Field
from cpsim.kinds.base import Checks, Kind

if TYPE_CHECKING:
    from cpsim.sim.context import HookContext

#: Reaching-grid coordinates [cm] a target may name.
GRID_CM = (-40, -20, 0, 20, 40)


def check_goal_table(checks: Checks, key: str, table: dict[str, Any], what: str) -> None:
    """A table that names one new goal (a goal switch, a subgoal): exactly one of ``goal``
    (one angle per driven joint), ``target`` (grid coordinates) or ``target_xyz``."""
    given = [k for k in ("goal", "target", "target_xyz") if table[k] is not None]
    if len(given) != 1:
        raise checks.problem(key, f"{what} with " + (" and ".join(given) or "no goal"),
                             "exactly one of goal, target, target_xyz")
    n_dof = len(checks.driven)
    if table["goal"] is not None and len(table["goal"]) != n_dof:
        raise checks.fail(f"{key}.goal", table["goal"], f"{n_dof} angles, one per driven joint")
    if table["target"] is not None and any(h not in GRID_CM for h in table["target"]):
        raise checks.fail(f"{key}.target", table["target"], "two grid coordinates from "
                          "-40, -20, 0, 20, 40 (cm)")


class GoalSwitch(Kind):
    """A new goal at ``start_s``; its angles are resolved once before the run (IK of a
    target), so the switch itself is a plain set_goal."""

    kind = "goal_switch"
    summary = "A new goal at start_s: the policy's g changes on line."
    fields = {
        "goal": Field("floats", None, "rad", "New goal joint angles, one per driven joint."),
        "target": Field("floats", None, "cm", "New reaching-grid target (h, v).", length=2,
                        min=-40, max=40),
        "target_xyz": Field("floats", None, "m", "New Cartesian target (IK).", length=3),
    }
    instantaneous = True
    colour = "tab:green"

    @classmethod
    def check(cls, checks: Checks, key: str, params: dict[str, Any]) -> None:
        check_goal_table(checks, key, params, "a goal_switch")

    def prepare(self, ctx: HookContext) -> None:
        self.goal, self.target_xyz = ctx.resolve_goal(self.p.params,
                                                      key=f"perturbation[{self.p.index}]")

    def start(self, ctx: HookContext) -> None:
        ctx.set_goal(self.goal)

    def info(self) -> dict[str, Any]:
        xyz = getattr(self, "target_xyz", None)
        return {**self.p.as_dict(), "resolved_target_xyz": None if xyz is None else list(xyz)}
