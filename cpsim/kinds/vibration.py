"""``vibration``: a sinusoidal force on a body (a shaking tool, a vibrating handle).

F(t) = amplitude_n sin(2 pi frequency_hz (t - start_s)) d / |d|, d = ``direction``, written to
``data.xfrc_applied`` every tick of the window. The worked example of docs/extending.md.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from cpsim.fields import Field
from cpsim.kinds.base import Checks, Kind

if TYPE_CHECKING:
    import mujoco

    from cpsim.sim.context import HookContext


class Vibration(Kind):
    """A sinusoidal world-frame force on a body's centre of mass."""

    kind = "vibration"
    summary = "A sinusoidal force on a body."
    fields = {
        "body": Field("str", "right_hand", doc="Body shaken."),
        "amplitude_n": Field("float", 10.0, "N", "Peak force.", min=0.0, max=1e4,
                             exclusive_min=True),
        "frequency_hz": Field("float", 5.0, "Hz", "Frequency; at most a quarter of the control "
                              "rate, so each period has four ticks or more.", min=0.0,
                              max=250.0, exclusive_min=True),
        "direction": Field("floats", [0.0, 1.0, 0.0], doc="World-frame direction of the force "
                           "(normalised).", length=3),
    }
    colour = "tab:olive"
    overlay = "arrow"
    ticks = True
    metric_directions = {"vibration_response_rms_rad": "effect"}

    @classmethod
    def resource(cls, params: dict[str, Any]) -> str | None:
        return f"force:{params['body']}"

    @classmethod
    def check(cls, checks: Checks, key: str, params: dict[str, Any]) -> None:
        checks.name(f"{key}.body", params["body"], "body")
        if params["body"] == "world":  # a force on the world moves nothing
            raise checks.fail(f"{key}.body", params["body"], "a body of the robot")
        if not np.linalg.norm(params["direction"]) > 0:
            raise checks.fail(f"{key}.direction", params["direction"], "a non-zero vector")

    def bind(self, model: mujoco.MjModel) -> None:
        self.body = model.body(self.p.params["body"]).id

    def tick(self, ctx: HookContext, k: int) -> None:
        force = self.force_at(self.info(), k * ctx.dt)
        ctx.data.xfrc_applied[self.body, :3] = force

    def stop(self, ctx: HookContext) -> None:
        ctx.data.xfrc_applied[self.body] = 0.0

    @classmethod
    def force_at(cls, info: dict[str, Any], t: float) -> np.ndarray:
        d = np.asarray(info["direction"], float)
        phase = 2.0 * math.pi * info["frequency_hz"] * (t - info["start_s"])
        return info["amplitude_n"] * math.sin(phase) * d / np.linalg.norm(d)

    @classmethod
    def metrics(cls, log: dict[str, np.ndarray], meta: dict[str, Any],
                info: dict[str, Any]) -> dict[str, Any]:
        """How much the driven joints shook: RMS of arm minus nominal plan over the window."""
        t = log["t"]
        sel = (t >= info["start_s"]) & (t < info["stop_s"])
        didx = [meta["joints"].index(j) for j in meta["driven"]]
        dev = log["q"][sel][:, didx] - log["nominal_y"][sel]
        rms = float(np.sqrt(np.mean(dev ** 2))) if dev.size else None
        return {"vibration_response_rms_rad": rms}
