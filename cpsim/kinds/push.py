"""``push``: a constant world-frame force and torque on a body's centre of mass."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from cpsim.fields import Field
from cpsim.kinds.base import Checks, Kind

if TYPE_CHECKING:
    import mujoco

    from cpsim.sim.context import HookContext


class Push(Kind):
    """A constant force and torque, written to ``data.xfrc_applied`` for the window."""

    kind = "push"
    summary = "A constant world-frame force and torque on a body."
    fields = {
        "body": Field("str", "right_hand", doc="Body pushed."),
        "force_n": Field("floats", [0.0, 0.0, 0.0], "N", "World-frame force.", length=3),
        "torque_nm": Field("floats", [0.0, 0.0, 0.0], "N m", "World-frame torque.", length=3),
    }
    colour = "tab:orange"
    overlay = "arrow"

    @classmethod
    def resource(cls, params: dict[str, Any]) -> str | None:
        return f"force:{params['body']}"

    @classmethod
    def check(cls, checks: Checks, key: str, params: dict[str, Any]) -> None:
        checks.name(f"{key}.body", params["body"], "body")

    def bind(self, model: mujoco.MjModel) -> None:
        self.body = model.body(self.p.params["body"]).id
        self.wrench = np.array([*self.p.params["force_n"], *self.p.params["torque_nm"]])

    def start(self, ctx: HookContext) -> None:
        ctx.data.xfrc_applied[self.body] = self.wrench

    def stop(self, ctx: HookContext) -> None:
        ctx.data.xfrc_applied[self.body] = 0.0

    @classmethod
    def force_at(cls, info: dict[str, Any], t: float) -> np.ndarray | None:
        return np.asarray(info["force_n"], float)
