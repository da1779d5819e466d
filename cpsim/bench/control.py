"""Benchmark: computed-torque control tick on the full model of each shipped robot.

Rows (all medians over repeats, each repeat the mean over a block of ticks):
bare ``mj_step``; ``pin.rnea``; the sum of the two (the floor of any computed-torque loop);
a control tick = ``ComputedTorqueController.compute`` + ``mj_step``, as a ratio to the bare
step and to the floor measured in the same run; the real-time factor at 1 kHz. The DB's rows
keep their names; another robot's rows carry its name in brackets (``control tick [g1]``).
"""

from __future__ import annotations

import time

import mujoco
import numpy as np
import pinocchio as pin

from cpsim.controller import ComputedTorqueController
from cpsim.ik import solve_ik
from cpsim.robot import load_robot

SECTION = "control"


def _contiguous(adr: np.ndarray) -> slice | np.ndarray:
    """A slice when the addresses are contiguous (a view, no copy), else the index array."""
    if np.array_equal(adr, np.arange(adr[0], adr[0] + len(adr))):
        return slice(int(adr[0]), int(adr[0]) + len(adr))
    return adr


def _median_us(fn, n: int, repeats: int) -> float:
    fn(max(n // 10, 1))  # warm-up
    per = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(n)
        per.append((time.perf_counter() - t0) / n * 1e6)
    return float(np.median(per))


def run(quick: bool) -> list[dict]:
    """Measure and return benchmark rows (see cpsim.bench), for every shipped robot."""
    from cpsim.robots import shipped_robots

    rows = measure("db", quick)
    for name in shipped_robots():
        if name != "db":
            rows += [{**r, "name": f"{r['name']} [{name}]",
                      **({"ratio_to": f"{r['ratio_to']} [{name}]"} if "ratio_to" in r else {})}
                     for r in measure(name, quick)]
    return rows


def measure(robot_name: str, quick: bool) -> list[dict]:
    """The rows of one robot."""
    n, repeats = (500, 3) if quick else (2000, 11)
    robot = load_robot(robot=robot_name)
    nv = len(robot.joint_names)
    reach = robot.spec.reach_joints("right")
    m, d = robot.mj_model, robot.mj_data
    qs, vs = _contiguous(robot.qpos_adr), _contiguous(robot.dof_adr)
    cs = _contiguous(robot.actuator_ids)

    idx = robot.joint_indices(reach)
    _, points = robot.reach_targets()
    goal = solve_ik(robot, robot.spec.site("right_fingertip"), points[24], reach,
                    posture_weight=1e-2).q
    # A precomputed minimum-jerk plan (1 kHz, 2 s) so that the tick measures control only.
    steps = 2000
    s = np.linspace(0.0, 1.0, steps)[:, None]
    delta = goal[idx] - robot.home_q[idx]
    plan_y = robot.home_q[idx] + delta * (10 * s**3 - 15 * s**4 + 6 * s**5)
    plan_yd = delta * (30 * s**2 - 60 * s**3 + 30 * s**4) / 2.0
    plan_ydd = delta * (60 * s - 180 * s**2 + 120 * s**3) / 4.0
    ctrl = ComputedTorqueController(robot, reach)

    robot.reset_home()
    d.ctrl[cs] = pin.computeGeneralizedGravity(robot.pin_model, robot.pin_data, robot.home_q)

    def bare(k: int) -> None:
        for _ in range(k):
            mujoco.mj_step(m, d)

    pm, pd = robot.pin_model, robot.pin_data
    q0, v0, a0 = robot.home_q.copy(), np.full(nv, 0.1), np.full(nv, 0.2)

    def rnea(k: int) -> None:
        for _ in range(k):
            pin.rnea(pm, pd, q0, v0, a0)

    def tick(k: int) -> None:
        robot.reset_home()
        for i in range(k):
            j = i % steps
            tau, _ = ctrl.compute(d.qpos[qs], d.qvel[vs], plan_y[j], plan_yd[j], plan_ydd[j])
            d.ctrl[cs] = tau
            mujoco.mj_step(m, d)

    # Interleave the three measurements so that machine load affects them alike.
    res: dict[str, list[float]] = {"step": [], "rnea": [], "tick": []}
    for _ in range(repeats):
        robot.reset_home()
        res["step"].append(_median_us(bare, n, 1))
        res["rnea"].append(_median_us(rnea, n, 1))
        res["tick"].append(_median_us(tick, min(n, steps), 1))
    step_us = float(np.median(res["step"]))
    rnea_us = float(np.median(res["rnea"]))
    tick_us = float(np.median(res["tick"]))
    floor_us = step_us + rnea_us
    dt = m.opt.timestep
    return [
        {"section": SECTION, "name": "mj_step", "value": step_us, "unit": "us",
         "note": f"bare physics step, {nv}-DOF {robot_name} scene, gravity-compensating "
                 "constant ctrl"},
        {"section": SECTION, "name": "pin.rnea", "value": rnea_us, "unit": "us",
         "note": "one call from Python"},
        {"section": SECTION, "name": "rnea+mj_step", "value": floor_us, "unit": "us",
         "note": "floor of a computed-torque loop (sum of the two rows above)"},
        {"section": SECTION, "name": "control tick", "value": tick_us, "unit": "us",
         "note": "ComputedTorqueController.compute + mj_step, 2 s min-jerk reach plan"},
        {"section": SECTION, "name": "tick / mj_step", "value": tick_us / step_us, "unit": "x",
         "ratio_to": "mj_step"},
        {"section": SECTION, "name": "tick / (rnea+mj_step)", "value": tick_us / floor_us,
         "unit": "x", "ratio_to": "rnea+mj_step", "target": 1.3, "better": "lower"},
        {"section": SECTION, "name": "real-time factor", "value": dt / (tick_us * 1e-6),
         "unit": "x", "note": f"control tick at {1 / dt:.0f} Hz", "better": "higher"},
    ]
