"""Metrics of a run, computed from its log (``metrics.json``).

Top-level values are over the driven joints; ``per_joint`` repeats them per joint. Tracking
error is plan minus actual at the same tick, both sampled before the physics step.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

if TYPE_CHECKING:
    from cpsim.runner import RunResult, Simulation

#: Progress r at which a movement counts as done, for phase_delay_s.
PHASE_DONE = 0.95
#: Window after the end of the last perturbation over which post-release tracking is measured [s].
POST_RELEASE_S = 0.5


def _first_settled(ok: np.ndarray) -> int | None:
    """First index from which ``ok`` stays true to the end, or None."""
    if not ok.size or not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return 0 if bad.size == 0 else int(bad[-1]) + 1


def _f(x: Any) -> float | None:
    return None if x is None else float(x)


def joint_measures(t: np.ndarray, q: np.ndarray, plan: np.ndarray, goal: np.ndarray,
                   tau: np.ndarray, sat: np.ndarray, tol: float) -> dict[str, Any]:
    """Measures of one joint (1-D arrays) or of all driven joints together (2-D arrays)."""
    err = plan - q
    at_goal = np.abs(q - goal) < tol
    settled = _first_settled(at_goal.all(axis=1) if at_goal.ndim == 2 else at_goal)
    return {
        "tracking_rms_rad": float(np.sqrt(np.mean(err ** 2))),
        "tracking_max_rad": float(np.abs(err).max()),
        "goal_error_rad": float(np.abs(q[-1] - goal[-1]).max()),
        "time_to_goal_s": None if settled is None else float(t[settled]),
        "peak_torque_nm": float(np.abs(tau).max()),
        "torque_rms_nm": float(np.sqrt(np.mean(tau ** 2))),
        "saturation_fraction": float(np.mean(sat)),
    }


def compute_metrics(result: RunResult, sim: Simulation) -> dict[str, Any]:
    """The metrics dict of a run (deterministic values; timing kept apart under ``timing``)."""
    log, meta = result.log, result.meta
    didx = sim.driven_idx
    t, q = log["t"], log["q"][:, didx]
    plan, goal = log["plan_y"], log["goal"]
    tau, sat = log["tau"][:, didx], log["saturated"][:, didx]
    tol = sim.scenario.metrics["goal_tol_rad"]
    top = joint_measures(t, q, plan, goal, tau, sat, tol)

    # After the last windowed perturbation ends (e.g. a release): the overshoot past the final
    # goal, in the direction of the remaining movement, and how far plan and arm are apart.
    ends = [k.p.stop_s for k in sim.kinds if k.p.stop_s > k.p.start_s
            and k.p.stop_s < t[-1]]
    k_end = int(np.searchsorted(t, max(ends))) if ends else 0
    direction = np.sign(goal[-1] - q[k_end])
    top["overshoot_rad"] = float(np.clip((q[k_end:] - goal[-1]) * direction, 0, None).max())
    if ends:
        sel = slice(k_end, int(np.searchsorted(t, max(ends) + POST_RELEASE_S)))
        top["post_release_tracking_max_rad"] = float(np.abs(plan[sel] - q[sel]).max())
        # The jump on release: the fastest joint speed just after it.
        qd = log["qd"][sel, didx]
        top["post_release_peak_speed_rad_s"] = float(np.abs(qd).max())
    else:
        top["post_release_tracking_max_rad"] = None
        top["post_release_peak_speed_rad_s"] = None

    top["phase_delay_s"] = _phase_delay(result, sim)
    top["hand_final_error_m"] = _hand_error(result, sim)
    top["diverged"] = bool(meta["diverged"])
    top["diverged_at_s"] = meta["diverged_at_s"]
    top["coupling"] = bool(meta["coupling"])
    top["scenario"] = meta["name"]
    top["seed"] = int(meta["seed"])
    top["per_joint"] = {
        name: joint_measures(t, q[:, i], plan[:, i], goal[:, i], tau[:, i], sat[:, i], tol)
        for i, name in enumerate(sim.driven)
    }
    wall = meta.get("wall_time_s")
    top["timing"] = {"wall_time_s": wall, "real_time_factor":
                     None if not wall else float(t[-1] / wall)}
    return top


def _phase_delay(result: RunResult, sim: Simulation) -> float | None:
    """Time lost against the unperturbed policy: when mean progress r reaches PHASE_DONE."""
    r = result.log["phase_r"].mean(axis=1)
    t = result.log["t"]
    done = np.flatnonzero(r >= PHASE_DONE)
    if not done.size:
        return None
    ro = sim.policy.rollout(dt=sim.dt, duration=float(t[-1]) + 5.0,
                            goal=result.log["goal"][0], start=result.log["q"][0, sim.driven_idx])
    nominal = np.flatnonzero(ro.r.mean(axis=1) >= PHASE_DONE)
    if not nominal.size:
        return None
    return float(t[done[0]] - ro.t[nominal[0]])


def _hand_error(result: RunResult, sim: Simulation) -> float | None:
    """Distance from the right fingertip to the final Cartesian target [m], if one is set."""
    target = sim.target_xyz
    for p in sim.scenario.perturbations:
        if p.kind == "goal_switch":
            target = sim.switch_targets.get(p.index)
    if target is None:
        return None
    from cpsim import constants

    m, d = sim.model, mujoco.MjData(sim.model)
    d.qpos[sim.robot.qpos_adr] = result.log["q"][-1]
    mujoco.mj_kinematics(m, d)
    site = m.site(constants.R_FINGERTIP).id
    return float(np.linalg.norm(d.site_xpos[site] - np.asarray(target)))
