"""Subgoal sequences (seed §5, point 3): the [sequence] addon feeds [[subgoal]] entries to the
policy one after the other.

- mode "timing": subgoal i is fed at its ``at_s``, whatever the arm is doing; the policy
  reshapes its plan and skips the subgoals it can no longer reach.
- mode "reached": subgoal i is fed at its ``at_s`` or once subgoal i - 1 is reached within the
  tolerance, whichever is later; a perturbation delays every subgoal after it.

Feeding a subgoal restarts the policy's movement from where its plan is (``Policy.restart``)
unless ``restart = false`` (then only g changes, as a goal_switch). The addon logs, per tick,
the distance of the arm to every subgoal (``subgoal_error``: the right fingertip's for a
target [m], the largest driven-joint error for a joint goal [rad]); the metrics
(``subgoals_reached``, ``subgoal_errors``, ``subgoal_times_s``) are made from it and the
schedule kept in the metadata (:mod:`cpsim.sim.metrics_extra`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from cpsim.policy_setup import resolve_goal
from cpsim.sim.addons import ADDONS, Addon

if TYPE_CHECKING:
    from cpsim.sim.loop import Simulation


class Sequence(Addon):
    """Feeds the subgoals of ``table["subgoal"]`` (see the module docstring)."""

    def bind(self, sim: Simulation) -> None:
        t = self.table
        self.items = t["subgoal"]
        self.mode, self.restart = t["mode"], t["restart"]
        goals, xyz, tol = [], [], []
        for i, sg in enumerate(self.items):
            goal, target = resolve_goal(sg, sim.scenario, sim.robot, sim.goal,
                                        key=f"subgoal[{i}]")
            is_target = sg["goal"] is None
            goals.append(np.asarray(goal, float))
            xyz.append(np.asarray(target, float) if is_target else np.full(3, np.nan))
            tol.append(t["tolerance_m"] if is_target else t["tolerance_rad"])
        self.goals, self.xyz, self.tol = np.array(goals), np.array(xyz), np.array(tol)
        self.is_target = ~np.isnan(self.xyz[:, 0])
        self.at_k = [int(round(sg["at_s"] / sim.dt)) for sg in self.items]
        self.fed_k: list[int | None] = [None] * len(self.items)
        self.reached_k: list[int | None] = [None] * len(self.items)
        self.current = -1
        self.dt = sim.dt
        self.err = np.full((sim.n_ticks, len(self.items)), np.nan)
        self.scratch = mujoco.MjData(sim.model)
        self.site = sim.hand_site_id()
        # The nominal plan replays the goal schedule the same way (restart or set_goal).
        sim.goal_restarts = self.restart

    def _errors(self, sim: Simulation, k: int) -> np.ndarray:
        """Distance of the arm at tick k to every subgoal (fingertip [m] or joints [rad])."""
        q = sim.log_q[k]
        err = np.max(np.abs(q[sim.driven_idx][None, :] - self.goals), axis=1)
        if self.is_target.any():
            d = self.scratch
            d.qpos[sim.robot.qpos_adr] = q
            mujoco.mj_kinematics(sim.model, d)
            tip = d.site_xpos[self.site]
            dist = np.linalg.norm(self.xyz - tip[None, :], axis=1)
            err = np.where(self.is_target, dist, err)
        return err

    def tick(self, sim: Simulation, k: int) -> None:
        err = self.err[k] = self._errors(sim, k)
        for i, fed in enumerate(self.fed_k):
            if fed is not None and self.reached_k[i] is None and err[i] <= self.tol[i]:
                self.reached_k[i] = k
        nxt = self.current + 1
        if nxt >= len(self.items) or k < self.at_k[nxt]:
            return
        if self.mode == "reached" and self.current >= 0 and self.reached_k[self.current] is None:
            return
        self.current = nxt
        self.fed_k[nxt] = k
        goal = self.goals[nxt].copy()
        sim.goal = goal
        if self.restart:
            sim.policy.restart(goal)
        else:
            sim.policy.set_goal(goal)
        if err[nxt] <= self.tol[nxt]:
            self.reached_k[nxt] = k

    def log(self, sim: Simulation, n: int) -> dict[str, np.ndarray]:
        return {"subgoal_error": self.err}

    def info(self) -> dict[str, Any]:
        t = self.table
        return {"sequence": {
            "mode": self.mode, "restart": self.restart,
            "tolerance_rad": t["tolerance_rad"], "tolerance_m": t["tolerance_m"],
            "subgoals": [{
                "label": sg["label"], "at_s": sg["at_s"],
                "kind": "target" if self.is_target[i] else "goal",
                "tolerance": float(self.tol[i]),
                "goal": [float(x) for x in self.goals[i]],
                "target_xyz": [float(x) for x in self.xyz[i]] if self.is_target[i] else None,
                "fed_at_s": None if self.fed_k[i] is None else self.fed_k[i] * self.dt,
            } for i, sg in enumerate(self.items)]}}


ADDONS["sequence"] = Sequence
