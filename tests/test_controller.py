"""Computed-torque tracking of a 2 s minimum-jerk reach on the four reach joints."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from cpsim.controller import ComputedTorqueController
from cpsim.errors import InputError, ModelError
from cpsim.ik import solve_ik
from cpsim.robot import load_robot
from cpsim.robots import load_spec

DB = load_spec("db")
REACH, TIP = DB.reach_joints("right"), DB.site("right_fingertip")

DURATION_S = 2.0


def min_jerk(y0: np.ndarray, y1: np.ndarray, duration: float, t: float):
    """Minimum-jerk position, velocity, acceleration (Flash & Hogan 1985), held after the end."""
    s = min(max(t / duration, 0.0), 1.0)
    d = y1 - y0
    return (
        y0 + d * (10 * s**3 - 15 * s**4 + 6 * s**5),
        d * (30 * s**2 - 60 * s**3 + 30 * s**4) / duration,
        d * (60 * s - 180 * s**2 + 120 * s**3) / duration**2,
    )


@pytest.fixture(scope="module")
def goal():
    robot = load_robot()
    _, points = robot.reach_targets()
    # Upper-left corner of the grid: the farthest and highest target, a large reach.
    q = solve_ik(robot, TIP, points[24], REACH, posture_weight=1e-2).q
    return q[robot.joint_indices(REACH)]


def track(robot, goal, *, omega_n=50.0, lag=False, controller=None):
    """Run the reach; returns (errors (n, 4) on the driven joints, max |error| of the others,
    any saturation). Plan and state are compared before mj_step (``lag`` compares after)."""
    m, d = robot.mj_model, robot.mj_data
    robot.reset_home()
    ctrl = controller or ComputedTorqueController(robot, REACH, omega_n=omega_n)
    idx = ctrl.driven_idx
    others = np.setdiff1d(np.arange(30), idx)
    y0 = robot.home_q[idx]
    n = round(DURATION_S / m.opt.timestep)
    errors = np.empty((n, len(idx)))
    held = 0.0
    saturated = False
    for k in range(n):
        y, yd, ydd = min_jerk(y0, goal, DURATION_S, k * m.opt.timestep)
        q, qd = d.qpos[robot.qpos_adr], d.qvel[robot.dof_adr]
        if not lag:
            errors[k] = q[idx] - y
        held = max(held, float(np.abs(q[others] - robot.home_q[others]).max()))
        tau, sat = ctrl.compute(q, qd, y, yd, ydd)
        saturated |= bool(sat.any())
        d.ctrl[robot.actuator_ids] = tau
        mujoco.mj_step(m, d)
        if lag:
            errors[k] = d.qpos[robot.qpos_adr][idx] - y
    assert d.warning.number.sum() == 0
    return errors, held, saturated


def rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(e**2)))


def test_nominal_tracking_rms_below_1e_4_rad(goal):
    robot = load_robot()
    errors, held, saturated = track(robot, goal)
    assert np.abs(goal - robot.home_q[robot.joint_indices(REACH)]).max() > 1.0
    assert rms(errors) <= 1e-4, rms(errors)
    assert held <= 1e-4
    assert not saturated


def test_comparing_after_the_step_shows_a_one_step_lag(goal):
    robot = load_robot()
    before, _, _ = track(robot, goal)
    after, _, _ = track(robot, goal, lag=True)
    # q_{k+1} - y_k ~ dt * yd: an artefact of the comparison, much larger than the tracking error.
    assert rms(after) > 10 * rms(before)


def test_mismatched_link_masses_rms_below_2e_3_rad(goal):
    robot = load_robot(mass_scale=1.1)
    errors, held, saturated = track(robot, goal)
    assert rms(errors) <= 2e-3, rms(errors)
    assert held <= 2e-3
    assert not saturated


def test_mismatched_armature_and_damping_stays_stable(goal):
    robot = load_robot(armature=0.05, damping=3.0)
    errors, _, _ = track(robot, goal)
    assert rms(errors) <= 2e-2


def test_torque_saturation_is_reported_and_enforced(goal):
    robot = load_robot()
    ctrl = ComputedTorqueController(robot, REACH)
    sfe = robot.joint_index("R_SFE")
    limits = ctrl.torque_limits.copy()
    limits[sfe] = 2.0  # a weak shoulder cannot lift the arm
    ctrl.torque_limits = limits
    errors, _, saturated = track(robot, goal, controller=ctrl)
    assert saturated
    assert rms(errors) > 1e-2
    q, qd = robot.get_q(), robot.get_qd()
    tau, sat = ctrl.compute(q, qd, goal, np.zeros(4), np.zeros(4))
    assert sat[sfe] and abs(tau[sfe]) == pytest.approx(2.0)
    assert abs(ctrl.tau_unclipped[sfe]) > 2.0
    assert np.all(np.abs(tau) <= ctrl.torque_limits)


def test_gains_from_natural_frequency_and_damping_ratio():
    robot = load_robot()
    wn = np.full(30, 40.0)
    wn[robot.joint_index("R_EB")] = 20.0
    ctrl = ComputedTorqueController(robot, ["R_EB"], omega_n=wn, zeta=0.7)
    i = robot.joint_index("R_EB")
    assert ctrl.kp[i] == pytest.approx(400.0) and ctrl.kd[i] == pytest.approx(28.0)
    assert ctrl.kp[0] == pytest.approx(1600.0)
    # At rest on the plan the torque is pure gravity compensation (+ no damping at qd = 0).
    q = robot.home_q
    tau, sat = ctrl.compute(q, np.zeros(30), q[[i]], np.zeros(1), np.zeros(1))
    g = pin.computeGeneralizedGravity(robot.pin_model, robot.pin_model.createData(), q)
    np.testing.assert_allclose(tau, g, atol=1e-12)
    assert not sat.any()


def test_bad_arguments():
    robot = load_robot()
    with pytest.raises(ModelError, match="unknown joint 'R_X'"):
        ComputedTorqueController(robot, ["R_X"])
    with pytest.raises(InputError, match="omega_n"):
        ComputedTorqueController(robot, ["R_EB"], omega_n=np.ones(3))
    with pytest.raises(InputError, match="distinct"):
        ComputedTorqueController(robot, ["R_EB", "R_EB"])


def test_numpy_path_equals_compiled_path(monkeypatch):
    import cpsim.controller as ctl

    robot = load_robot()
    rng = np.random.default_rng(3)
    q = rng.uniform(robot.lower, robot.upper)
    qd = rng.normal(size=30)
    plan = [rng.normal(size=4) for _ in range(3)]
    ctrl = ComputedTorqueController(robot, ["R_SFE", "L_EB", "R_HR", "B_TR"], omega_n=30.0)
    ctrl.torque_limits = np.full(30, 5.0)
    tau_c, sat_c = (x.copy() for x in ctrl.compute(q, qd, *plan))
    monkeypatch.setattr(ctl, "_USE_NUMBA", False)
    tau_n, sat_n = ctrl.compute(q, qd, *plan)
    np.testing.assert_allclose(tau_n, tau_c, rtol=1e-13, atol=1e-12)
    np.testing.assert_array_equal(sat_n, sat_c)
    assert sat_c.any() and not sat_c.all()
