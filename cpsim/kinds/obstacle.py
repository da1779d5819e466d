"""``obstacle``: a static body in the arm's path, solid only inside its window."""

from __future__ import annotations

from typing import TYPE_CHECKING

from cpsim.constants import PROP_CONAFFINITY, PROP_CONTYPE
from cpsim.fields import REQUIRED, Field
from cpsim.kinds.base import Kind

if TYPE_CHECKING:
    import mujoco

    from cpsim.sim.context import HookContext

#: MuJoCo geom type of each allowed shape.
SHAPES = ("box", "sphere", "capsule")


class Obstacle(Kind):
    """A static body whose contact is switched with contype/conaffinity (see DESIGN.md)."""

    kind = "obstacle"
    summary = "A static body in the arm's path, solid only inside its window."
    fields = {
        "shape": Field("str", "box", doc="Geom type.", choices=SHAPES),
        "pos_m": Field("floats", REQUIRED, "m", "Centre, world frame.", length=3),
        "size_m": Field("floats", [0.05, 0.05, 0.05], "m", "MuJoCo geom size (half-extents).",
                        min=0.0, exclusive_min=True),
        "solid": Field("bool", True, doc="Collide with the arm inside the window; false: a "
                       "marker the arm passes through (its penetration shows in "
                       "min_clearance_m, with an [avoid] table)."),
    }
    colour = "tab:brown"

    def build(self, spec: mujoco.MjSpec) -> None:
        import mujoco

        shape = getattr(mujoco.mjtGeom, f"mjGEOM_{self.p.params['shape'].upper()}")
        body = spec.worldbody.add_body(name=f"{self.prefix}_body", pos=self.p.params["pos_m"])
        size = list(self.p.params["size_m"]) + [0.0] * (3 - len(self.p.params["size_m"]))
        body.add_geom(name=f"{self.prefix}_geom", type=shape, size=size[:3],
                      rgba=[0.8, 0.3, 0.2, 0.35], contype=0, conaffinity=0)

    def bind(self, model: mujoco.MjModel) -> None:
        self.geom = model.geom(f"{self.prefix}_geom").id
        self.body = model.body(f"{self.prefix}_body").id

    def _solid(self, model: mujoco.MjModel, on: bool) -> None:
        # The broad phase filters on the body's bits (OR of its geoms', set at compile time),
        # so both the geom's and the body's bits must be switched.
        model.geom_contype[self.geom] = model.body_contype[self.body] = (
            PROP_CONTYPE if on else 0)
        model.geom_conaffinity[self.geom] = model.body_conaffinity[self.body] = (
            PROP_CONAFFINITY if on else 0)
        model.geom_rgba[self.geom, 3] = 0.9 if on else 0.35

    #: Inside its window (the [avoid] coupling repels only from obstacles that are there).
    present = False

    def start(self, ctx: HookContext) -> None:
        self.present = True
        if self.p.params["solid"]:
            self._solid(ctx.model, True)
        else:
            ctx.model.geom_rgba[self.geom, 3] = 0.6

    def stop(self, ctx: HookContext) -> None:
        self.present = False
        self._solid(ctx.model, False)
