"""``sensor``: noise, delay or dropout on the measured positions of the driven joints."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from cpsim.fields import Field
from cpsim.kinds.base import Checks, Kind

if TYPE_CHECKING:
    from cpsim.sim.context import HookContext


def delay_margin_s(omega_n: float, zeta: float) -> float:
    """The largest feedback delay [s] the servo e'' + 2 zeta omega_n e' + omega_n^2 e = 0 stays
    stable under: its phase margin over its crossover frequency.

    The loop (2 zeta omega_n s + omega_n^2) / s^2 crosses |L| = 1 at
    w_c^2 = omega_n^2 (2 zeta^2 + sqrt(4 zeta^4 + 1)), with phase margin atan(2 zeta w_c /
    omega_n). For omega_n = 50 rad/s, zeta = 1: 12.9 ms (measured: 10 ms stable, 20 ms not).
    """
    wc = omega_n * math.sqrt(2 * zeta ** 2 + math.sqrt(4 * zeta ** 4 + 1))
    return math.atan(2 * zeta * wc / omega_n) / wc


class SensorFault(Kind):
    """A faulty position sensor.

    ``affects`` says who reads it: the policy's coupling (``policy``), the servo
    (``controller``), or both as on a robot (``both``, the default). The servo reads the faulty
    angles and, under a delay, the velocities of the same (delayed) instant. The reading is drawn
    whoever reads it, so the random stream does not depend on ``affects``.
    """

    kind = "sensor"
    summary = "Noise, delay or dropout on the measured positions (policy, servo or both)."
    fields = {
        "noise_rad": Field("float", 0.0, "rad", "Std. dev. of Gaussian noise on the fed-back "
                           "positions.", min=0.0),
        "delay_s": Field("float", 0.0, "s", "Delay of the fed-back positions.", min=0.0,
                         max=1.0),
        "dropout": Field("float", 0.0, doc="Probability per tick that the reading is lost "
                         "(the last one is held).", min=0.0, max=1.0),
        "joints": Field("strs", None, doc="Affected driven joints (default: all driven)."),
        "affects": Field("str", "both", doc="Who reads the faulty sensor: the policy's "
                         "coupling, the servo, or both (as on a robot).",
                         choices=("both", "policy", "controller")),
    }
    colour = "tab:gray"

    def __init__(self, p: Any):
        super().__init__(p)
        self.to_policy = p.params["affects"] in ("both", "policy")
        #: The fused loop cannot hand the servo another reading: the runner takes its
        #: reference path when this is true.
        self.reaches_controller = p.params["affects"] in ("both", "controller")
        self.delay_ticks = 0
        self.reading: np.ndarray | None = None

    @classmethod
    def resource(cls, params: dict[str, Any]) -> str | None:
        return "sensor"

    @classmethod
    def check(cls, checks: Checks, key: str, params: dict[str, Any]) -> None:
        for j, name in enumerate(params["joints"] or ()):
            if name not in checks.driven:
                raise checks.fail(f"{key}.joints[{j}]", name, "a driven joint: "
                                  + ", ".join(checks.driven))
        if params["noise_rad"] == 0 and params["delay_s"] == 0 and params["dropout"] == 0:
            raise checks.problem(key, "a sensor fault with no effect",
                                 "noise_rad, delay_s or dropout above 0")
        wn, zeta = checks.control.get("omega_n"), checks.control.get("zeta")
        if params["affects"] != "policy" and wn and zeta:
            margin = delay_margin_s(wn, zeta)
            if params["delay_s"] > margin:
                raise checks.fail(f"{key}.delay_s", params["delay_s"], "a delay the servo "
                                  f"survives: at most {margin * 1e3:.1f} ms for control.omega_n "
                                  f"= {wn:g} rad/s, zeta = {zeta:g} (its delay margin), or "
                                  'affects = "policy"')

    def start(self, ctx: HookContext) -> None:
        prm = self.p.params
        sel = prm["joints"] or ctx.driven
        self.mask = np.array([j in sel for j in ctx.driven])
        self.delay_ticks = round(prm["delay_s"] / ctx.dt)
        self.reading = None  # the last faulty reading (dropout holds it)
        ctx.sensor = self

    def stop(self, ctx: HookContext) -> None:
        ctx.sensor = None

    def read(self, ctx: HookContext, k: int, y_true: np.ndarray) -> np.ndarray:
        """The value fed back to the policy at tick k: the faulty reading, or the true
        positions when the fault does not reach the policy."""
        self.reading = self._reading(ctx, k, y_true)
        return self.reading if self.to_policy else y_true

    def controller_reading(self, ctx: HookContext, k: int, q: np.ndarray, qd: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
        """The (n_joints,) angles and speeds the servo reads at tick k."""
        if not self.reaches_controller:
            return q, qd
        q, qd = q.copy(), qd.copy()
        didx = ctx.driven_idx
        q[didx] = self.reading
        if self.delay_ticks:
            k_seen = max(k - self.delay_ticks, 0)
            qd[didx] = np.where(self.mask, ctx.history_qd[k_seen, didx], qd[didx])
        return q, qd

    def _reading(self, ctx: HookContext, k: int, y_true: np.ndarray) -> np.ndarray:
        """The faulty reading at tick k from the logged history of true positions."""
        prm = self.p.params
        y = y_true
        if self.delay_ticks:
            # The true driven positions are logged before this call, so the history is there.
            y = ctx.history_q[max(k - self.delay_ticks, 0), ctx.driven_idx]
        if prm["noise_rad"] > 0:
            y = y + ctx.rng.normal(0.0, prm["noise_rad"], y.shape)
        held = self.reading if self.reading is not None else ctx.last_fed
        if prm["dropout"] > 0 and held is not None:
            lost = ctx.rng.random(y.shape) < prm["dropout"]
            y = np.where(lost, held, y)
        return np.where(self.mask, y, y_true)
