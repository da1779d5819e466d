"""A synthetic run log (no physics): for render tests and the benchmark without a scenario.

The right arm moves along a minimum-jerk path from the ``home`` keyframe; the plan leads the
state by ``lag_s`` (a plan that runs ahead of a held arm), or equals it when ``lag_s`` is 0.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import mujoco
import numpy as np

from cpsim.robots import load_spec

#: Joint change of the synthetic reach [rad] on the DB's reaching joints (SFE, SAA, HR, EB).
REACH_DELTA_RAD = np.array([-1.2, 0.3, 0.2, 1.0])


def synthetic_result(duration_s: float = 1.0, dt: float = 0.01, lag_s: float = 0.0,
                     name: str = "synthetic", coupling: bool = True,
                     perturbations: list[dict[str, Any]] | None = None) -> Any:
    """A RunResult-like object with ``log`` and ``meta`` as the runner writes them."""
    db = load_spec("db")
    model = mujoco.MjModel.from_xml_path(str(db.scene))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(db.home_key).id)
    adr = np.array([int(model.joint(j).qposadr[0]) for j in db.joints])
    home = data.qpos[adr].copy()
    driven = list(db.reach_joints("right"))
    di = np.array([db.joints.index(j) for j in driven])
    t = np.arange(int(round(duration_s / dt)) + 1) * dt

    def minjerk(tt: np.ndarray) -> np.ndarray:
        x = np.clip(tt / max(duration_s * 0.8, dt), 0.0, 1.0)
        return 10 * x**3 - 15 * x**4 + 6 * x**5

    q = np.tile(home, (len(t), 1))
    q[:, di] += minjerk(t)[:, None] * REACH_DELTA_RAD
    plan = home[di] + minjerk(t + lag_s)[:, None] * REACH_DELTA_RAD
    perts = perturbations or []
    active = np.zeros((len(t), len(perts)), dtype=bool)
    for i, p in enumerate(perts):
        active[:, i] = (t >= p["start_s"]) & (t < max(p["stop_s"], p["start_s"] + dt))
    nd = len(driven)
    log = {"t": t, "q": q, "qd": np.gradient(q, dt, axis=0), "plan_y": plan,
           "plan_yd": np.gradient(plan, dt, axis=0), "plan_ydd": np.zeros((len(t), nd)),
           "phase_r": np.zeros((len(t), nd)), "phase_s": np.zeros((len(t), nd)),
           "goal": np.tile(REACH_DELTA_RAD, (len(t), 1)), "tau": np.zeros_like(q),
           "saturated": np.zeros_like(q, dtype=bool), "active": active,
           "contact_force": np.zeros(len(t))}
    data.qpos[adr] = q[-1]
    mujoco.mj_kinematics(model, data)
    tip = db.site("right_fingertip")
    target = data.site(tip).xpos.tolist()
    meta = {"name": name, "coupling": coupling, "joints": list(db.joints),
            "driven": driven, "dt": dt, "perturbations": perts, "target_xyz": target,
            "switch_targets": {}, "hand_site": tip, "diverged": False,
            "scene_xml": None}
    return SimpleNamespace(log=log, meta=meta, metrics={})
