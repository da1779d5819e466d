"""MuJoCo and Pinocchio agree on every shipped robot (100 random states, relative error <= 1e-9).

The DB: both engines read db.xml. The G1: MuJoCo compiles the URDF, Pinocchio loads it.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from cpsim import constants as C
from cpsim.robot import load_robot
from cpsim.robots import shipped_robots
from cpsim.robots.build import scene_spec

N_STATES = 100
RTOL = 1e-9


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-12))


@pytest.fixture(scope="module", params=shipped_robots())
def robot(request):
    """Each shipped robot, loaded once for this module (the G1's meshes take ~1 s)."""
    return load_robot(robot=request.param)


@pytest.fixture(scope="module")
def states(robot):
    robot = load_robot(robot=robot.spec)
    m, d = robot.mj_model, robot.mj_data
    nv = len(robot.joint_names)
    # Pure rigid-body dynamics: no contacts, no limit constraints in mj_inverse/qfrc_bias.
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    rng = np.random.default_rng(20261212)
    out = []
    for _ in range(N_STATES):
        q = rng.uniform(robot.lower, robot.upper)
        v = rng.normal(scale=2.0, size=nv)
        a = rng.normal(scale=10.0, size=nv)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(m, d)
        full_m = np.zeros((nv, nv))
        mujoco.mj_fullM(m, d, full_m)
        bias = d.qfrc_bias.copy()
        sites = {s: d.site(s).xpos.copy() for s in robot.spec.sites.values()}
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        grav = d.qfrc_bias.copy()
        d.qvel[:], d.qacc[:] = v, a
        mujoco.mj_inverse(m, d)
        out.append((q, v, a, full_m, bias, grav, d.qfrc_inverse.copy(), sites))
    return robot, out


def test_mass_matrix_crba_vs_mj_fullM(states):
    robot, data = states
    pm, pd = robot.pin_model, robot.pin_data
    worst = 0.0
    for q, _, _, full_m, *_ in data:
        mp = pin.crba(pm, pd, q)
        mp = np.triu(mp) + np.triu(mp, 1).T
        worst = max(worst, rel(mp, full_m))
    assert worst <= RTOL


def test_bias_forces_and_gravity(states):
    robot, data = states
    pm, pd = robot.pin_model, robot.pin_data
    worst_b = worst_g = 0.0
    for q, v, _, _, bias, grav, _, _ in data:
        worst_b = max(worst_b, rel(pin.rnea(pm, pd, q, v, np.zeros(len(q))), bias))
        worst_g = max(worst_g, rel(pin.computeGeneralizedGravity(pm, pd, q), grav))
        worst_g = max(worst_g, rel(pin.rnea(pm, pd, q, np.zeros(len(q)), np.zeros(len(q))), grav))
    assert worst_b <= RTOL
    assert worst_g <= RTOL


def test_inverse_dynamics_rnea_plus_damping_vs_mj_inverse(states):
    robot, data = states
    pm, pd = robot.pin_model, robot.pin_data
    worst = 0.0
    for q, v, a, _, _, _, tau_mj, _ in data:
        worst = max(worst, rel(pin.rnea(pm, pd, q, v, a) + robot.damping * v, tau_mj))
    assert worst <= RTOL
    # Without the damping term the two disagree: the controller must add it.
    q, v, a, *_, tau_mj, _ = data[0]
    if robot.damping.any():
        assert rel(pin.rnea(pm, pd, q, v, a), tau_mj) > 1e-6


def test_world_positions_of_sites(states):
    robot, data = states
    assert len(data[0][-1]) == 6  # hands, fingertips, shoulders
    pm, pd = robot.pin_model, robot.pin_data
    worst = 0.0
    for q, *_, sites in data:
        pin.framesForwardKinematics(pm, pd, q)
        for name, xpos in sites.items():
            worst = max(worst, rel(pd.oMf[robot.frame_id(name)].translation, xpos))
    assert worst <= RTOL


def test_base_root_pose_is_reapplied(robot):
    robot.reset_home()
    pin.framesForwardKinematics(robot.pin_model, robot.pin_data, robot.home_q)
    base = robot.spec.base
    pelvis = robot.pin_data.oMf[robot.pin_model.getFrameId(base)].translation
    np.testing.assert_allclose(pelvis, robot.mj_data.body(base).xpos, atol=1e-12)
    assert pelvis[2] > 0.8  # on its stand, not at the origin where the parsers put it


def test_scene_with_props_keeps_the_robot_consistent(robot):
    """A scenario's spec with a free ball and a mocap body: addresses, masses, dynamics."""
    n = len(robot.joint_names)
    nominal = robot
    spec = scene_spec(robot.spec)
    ball = spec.worldbody.add_body(name="ball", pos=[0.6, -0.2, 0.3])
    ball.add_freejoint()
    ball.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.05, 0, 0], mass=0.5,
                  contype=C.PROP_CONTYPE, conaffinity=C.PROP_CONAFFINITY)
    anchor = spec.worldbody.add_body(name="anchor", mocap=True, pos=[0.5, -0.2, 1.2])
    anchor.add_site(name="anchor_site")
    robot = load_robot(spec, robot=robot.spec, mass_scale=1.1)
    m, d = robot.mj_model, robot.mj_data
    assert m.nq == n + 7 and m.nv == n + 6
    assert m.body_mass[m.body("ball").id] == pytest.approx(0.5)  # props are not scaled
    np.testing.assert_array_equal(robot.qpos_adr, np.arange(n))
    np.testing.assert_allclose(robot.home_q, nominal.home_q)
    # The robot block of MuJoCo's mass matrix is the scaled Pinocchio one (armature unscaled).
    q = np.random.default_rng(1).uniform(robot.lower, robot.upper)
    d.qpos[robot.qpos_adr] = q
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    block = full[np.ix_(robot.dof_adr, robot.dof_adr)]
    mp = pin.crba(robot.pin_model, robot.pin_data, q)
    mp = np.triu(mp) + np.triu(mp, 1).T
    arm = np.diag(robot.pin_model.armature)
    assert rel(block, 1.1 * (mp - arm) + arm) <= RTOL
