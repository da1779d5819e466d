"""From a scenario's [policy] table to a policy, its goal and its Cartesian target.

The built-in reach fits a policy to a minimum-jerk joint-space demonstration from the ``home``
posture to the IK solution of a reaching-grid target; its goal is that solution.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cpsim.demo_io import read_demo
from cpsim.errors import InputError, ScenarioError
from cpsim.ik import solve_ik
from cpsim.policy import Policy, fit, load_policy, min_jerk
from cpsim.robot import Robot
from cpsim.scenario.types import Scenario

#: Sampling rate of the built-in demonstration [Hz] (the Sensuit's rate, seed §4.2.1).
DEMO_RATE_HZ = 100.0
#: The policy must reach an IK target to this accuracy [m], or the scenario is refused.
IK_TOL_M = 2e-3


def fingertip(robot: Robot, arm: str) -> str:
    """Fingertip site of an arm, the point that IK puts on a target."""
    return robot.spec.site(f"{arm}_fingertip")


def arm_of(robot: Robot, joint: str) -> str:
    """The arm of a driven joint; joints of no arm chain count as the right arm's."""
    return robot.spec.arm_of(joint) or "right"


def mirror(robot: Robot, p: np.ndarray) -> np.ndarray:
    """A point mirrored through the robot's sagittal plane (the base's, normal to left)."""
    left = np.asarray(robot.spec.reach.left)
    base = robot.mj_data.xpos[robot.mj_model.body(robot.spec.base).id]
    return p - 2.0 * ((p - base) @ left) * left


def grid_point(robot: Robot, label: list[float] | np.ndarray, arm: str = "right") -> np.ndarray:
    """World position of a reaching-grid target; the left arm's grid is the mirror image."""
    labels, points = robot.reach_targets()
    i = int(np.argmin(np.abs(labels - np.asarray(label)).sum(axis=1)))
    p = points[i].copy()
    if arm == "left":
        p = mirror(robot, p)
    return p


def ik_goal(robot: Robot, joints: list[str], xyz_by_arm: dict[str, np.ndarray],
            source: str, memo: dict | None = None) -> np.ndarray:
    """Goal angles of the driven joints that put each arm's fingertip on its target.

    memo: solutions already found on this robot, by joints and targets (a sweep's cache).
    """
    key = (tuple(joints), tuple((a, tuple(map(float, x))) for a, x in xyz_by_arm.items()))
    if memo is not None and key in memo:
        return memo[key].copy()
    q = robot.home_q.copy()
    for arm, xyz in xyz_by_arm.items():
        arm_joints = [j for j in joints if arm_of(robot, j) == arm]
        if not arm_joints:
            continue
        res = solve_ik(robot, fingertip(robot, arm), xyz, arm_joints, q0=q)
        if res.error_m > IK_TOL_M:
            raise ScenarioError(f"{source}: target {np.round(xyz, 3).tolist()} m is out of "
                                f"reach of the {arm} arm with {', '.join(arm_joints)} "
                                f"(IK error {res.error_m * 1e3:.1f} mm)")
        q = res.q
    goal = np.array([q[robot.joint_index(j)] for j in joints])
    if memo is not None:
        memo[key] = goal.copy()
    return goal


def resolve_goal(table: dict[str, Any], scenario: Scenario, robot: Robot,
                 default: np.ndarray | None, ik_memo: dict | None = None, key: str = "policy"
                 ) -> tuple[np.ndarray, np.ndarray | None]:
    """Goal angles and the right-arm Cartesian target from ``goal``/``target``/``target_xyz``.

    A ``goal`` outside the driven joints' ranges is refused (``key`` names its table in the
    message): the arm could never reach it, and the plan would run on towards it."""
    joints = scenario.policy["joints"]
    arms = sorted({arm_of(robot, j) for j in joints})
    if table.get("goal") is not None:
        goal = np.asarray(table["goal"], float)
        check_in_range(robot, joints, goal, f"{scenario.source}: {key}.goal")
        return goal, None
    if table.get("target_xyz") is not None:
        xyz = np.asarray(table["target_xyz"], float)
        by_arm = {a: (xyz if a == "right" else mirror(robot, xyz)) for a in arms}
        return ik_goal(robot, joints, by_arm, scenario.source, ik_memo), xyz
    if table.get("target") is not None:
        by_arm = {a: grid_point(robot, table["target"], a) for a in arms}
        return ik_goal(robot, joints, by_arm, scenario.source, ik_memo), by_arm.get("right")
    if default is None:
        raise AssertionError("a goal must be resolvable")  # the loader guarantees a default
    return default, None


#: Slack of the joint-range check of a goal [rad] (a goal given at a limit, rounded).
RANGE_SLACK_RAD = 1e-6


def check_in_range(robot: Robot, joints: list[str], goal: np.ndarray, where: str) -> None:
    """ScenarioError unless each angle of ``goal`` lies within its (limited) joint's range."""
    idx = [robot.joint_index(j) for j in joints]
    lo, hi = robot.lower[idx], robot.upper[idx]
    limited = lo < hi  # MuJoCo gives an unlimited joint the range [0, 0]
    bad = limited & ((goal < lo - RANGE_SLACK_RAD) | (goal > hi + RANGE_SLACK_RAD))
    if bad.any():
        ranges = ", ".join(f"{joints[i]} [{lo[i]:.3g}, {hi[i]:.3g}]" for i in np.flatnonzero(bad))
        raise ScenarioError(f"{where}: got {np.round(goal, 4).tolist()}; allowed: angles within "
                            f"the joints' ranges ({ranges} rad)")


def build_policy(scenario: Scenario, robot: Robot, ik_memo: dict | None = None
                 ) -> tuple[Policy, np.ndarray, np.ndarray | None]:
    """The scenario's policy, its goal (n_dof,) and the right-hand Cartesian target (or None).

    ik_memo: IK solutions on this robot to reuse and add to (see :func:`ik_goal`).
    """
    pt = scenario.policy
    joints = pt["joints"]
    start = robot.home_q[[robot.joint_index(j) for j in joints]]
    params = {"n_basis": pt["n_basis"], "method": pt["method"], "kind": pt["kind"],
              "form": pt["form"]}
    if pt["source"] == "reach":
        table = dict(pt)
        if all(pt[k] is None for k in ("goal", "target", "target_xyz")):
            table["target"] = [0.0, 0.0]
        goal, xyz = resolve_goal(table, scenario, robot, None, ik_memo)
        try:
            if pt["demo"] == "human":
                # A recorded-like human reach towards the grid target (or the centre); its own
                # end posture is then modulated to the IK goal, as in the paper's §4.2.3.
                from cpsim.reaching.dataset import demo_for_target

                label = tuple(table["target"] or (0.0, 0.0))
                t, y, _ = demo_for_target(label, seed=scenario.run["seed"])
                policy = fit(t, y, **params)
            else:
                t = np.arange(0.0, pt["demo_duration_s"] + 1e-9, 1.0 / DEMO_RATE_HZ)
                policy = fit(t, min_jerk(t, start, goal), **params)
        except InputError as e:
            raise ScenarioError(f"{scenario.source}: policy: {e}") from None
    else:
        if pt["source"] == "file":
            policy = load_policy(pt["file"])
        else:
            t, y, names = read_demo(pt["file"])
            if names is not None and list(names) != list(joints):
                raise ScenarioError(f"{scenario.source}: policy.joints: got {joints}; allowed: "
                                    f"the demo's columns {names}")
            try:
                policy = fit(t, y, **params)
            except InputError as e:  # the demo's defect: name its file
                raise InputError(f"{pt['file']}: {e}") from None
        if policy.n_dof != len(joints):
            raise ScenarioError(f"{scenario.source}: policy.joints: got {len(joints)} joints; "
                                f"allowed: {policy.n_dof}, the policy's DOFs")
        goal, xyz = resolve_goal(pt, scenario, robot, np.asarray(policy.goal, float), ik_memo)
    policy.time_scale = policy.time_scale * pt["time_scale"]
    return policy, np.asarray(goal, float), xyz
