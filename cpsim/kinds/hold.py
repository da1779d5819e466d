"""``hold``: the hand held in place (seed Fig. 2), by a weld to a mocap anchor."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from cpsim.fields import Field
from cpsim.kinds.base import Checks, Kind

if TYPE_CHECKING:
    import mujoco

    from cpsim.sim.context import HookContext

#: solref of the hold constraints: time constant [s] and damping ratio. Stiffer than MuJoCo's
#: default (0.02 s) so a held body barely yields to the servo; 4 steps of 1 ms stay stable.
HOLD_SOLREF = (0.004, 1.0)


class Hold(Kind):
    """Weld a hand site to where it is at onset.

    A site-to-site weld welds the two site frames (relpose is not used), so putting the mocap
    anchor's site on the hand site's current pose holds the hand exactly where it is.
    """

    kind = "hold"
    summary = "The hand held where it is at onset (a weld to a mocap anchor)."
    fields = {
        "site": Field("str", "right_hand", doc="Site (on the hand) welded in place at onset "
                      "(seed Fig. 2)."),
    }
    colour = "tab:red"
    overlay = "site"

    @classmethod
    def resource(cls, params: dict[str, Any]) -> str | None:
        return f"hold:{params['site']}"

    @classmethod
    def check(cls, checks: Checks, key: str, params: dict[str, Any]) -> None:
        checks.name(f"{key}.site", params["site"], "site")

    def build(self, spec: mujoco.MjSpec) -> None:
        import mujoco

        anchor = spec.worldbody.add_body(name=f"{self.prefix}_anchor", mocap=True)
        anchor.add_site(name=f"{self.prefix}_site", size=[0.01, 0.01, 0.01])
        eq = spec.add_equality(name=f"{self.prefix}_weld", type=mujoco.mjtEq.mjEQ_WELD,
                               objtype=mujoco.mjtObj.mjOBJ_SITE)
        eq.name1, eq.name2 = f"{self.prefix}_site", self.p.params["site"]
        eq.active = False
        eq.solref = HOLD_SOLREF

    def bind(self, model: mujoco.MjModel) -> None:
        self.site = model.site(self.p.params["site"]).id
        self.body_name = model.body(model.site_bodyid[self.site]).name
        self.mocap = int(model.body(f"{self.prefix}_anchor").mocapid[0])
        self.eq = model.equality(f"{self.prefix}_weld").id

    def start(self, ctx: HookContext) -> None:
        import mujoco

        d = ctx.data
        # site_xpos is from the last step's forward pass (the state before it): bring the
        # kinematics to the current state first, or the anchor lags the hand by one step.
        mujoco.mj_kinematics(ctx.model, d)
        d.mocap_pos[self.mocap] = d.site_xpos[self.site]
        mujoco.mju_mat2Quat(d.mocap_quat[self.mocap], d.site_xmat[self.site])
        d.eq_active[self.eq] = 1

    def stop(self, ctx: HookContext) -> None:
        ctx.data.eq_active[self.eq] = 0

    def info(self) -> dict[str, Any]:
        return {**self.p.as_dict(), "body": self.body_name}
