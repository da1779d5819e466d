"""The humanoid model (models/db): structure, sizes, contacts, cameras, stability."""

from __future__ import annotations

import os
import sysconfig
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from cpsim import constants as C
from cpsim.controller import ComputedTorqueController
from cpsim.errors import ModelError
from cpsim.robot import load_robot
from cpsim.robots import load_spec

DB = load_spec("db")
REACH, TIP = DB.reach_joints("right"), DB.site("right_fingertip")

#: example-robot-data ships no Python module; its files sit under site-packages/cmeel.prefix.
HUMAN_URDF = (
    Path(sysconfig.get_paths()["purelib"])
    / "cmeel.prefix/share/example-robot-data/robots/human_description/robots/human.urdf"
)


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _robot_bodies(m: mujoco.MjModel) -> list[int]:
    root = m.body(DB.base).id
    return [b for b in range(m.nbody) if m.body_rootid[b] == root]


def test_scene_runs_one_second_of_control_without_warnings(robot):
    m, d = robot.mj_model, robot.mj_data
    robot.reset_home()
    ctrl = ComputedTorqueController(robot, [])
    empty = np.zeros(0)
    for _ in range(round(1.0 / m.opt.timestep)):
        tau, _ = ctrl.compute(d.qpos[robot.qpos_adr], d.qvel[robot.dof_adr], empty, empty, empty)
        d.ctrl[robot.actuator_ids] = tau
        mujoco.mj_step(m, d)
    assert d.warning.number.sum() == 0, {
        mujoco.mjtWarning(i).name: int(n) for i, n in enumerate(d.warning.number) if n
    }
    assert np.all(np.isfinite(d.qpos))
    # Holding the posture: the robot stays at home to well under a milliradian.
    assert np.abs(robot.get_q() - robot.home_q).max() < 1e-4


def test_thirty_hinges_with_the_design_names_one_per_body(robot):
    m = robot.mj_model
    assert m.njnt == 30 and m.nq == 30 and m.nv == 30
    assert tuple(m.joint(i).name for i in range(m.njnt)) == DB.joints
    assert all(m.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE for i in range(m.njnt))
    assert set(m.body_jntnum.tolist()) == {0, 1}
    assert int(m.body_jntnum.sum()) == 30
    assert np.all(m.jnt_limited == 1)
    np.testing.assert_array_equal(robot.qpos_adr, np.arange(30))
    assert robot.joint_names == DB.joints
    assert robot.joint_index("R_EB") == DB.joints.index("R_EB")
    with pytest.raises(ModelError, match=r"unknown joint 'R_ELBOW'.*R_SFE, R_SAA"):
        robot.joint_index("R_ELBOW")


def test_mass_height_and_explicit_inertials(robot):
    m, d = robot.mj_model, robot.mj_data
    bodies = _robot_bodies(m)
    assert abs(m.body_mass[bodies].sum() - 80.0) < 0.5
    spec = mujoco.MjSpec.from_file(str(DB.model))
    robot_specs = [b for b in spec.bodies if b.name and b.name != "world"]
    assert len(robot_specs) == len(bodies)
    assert all(b.explicitinertial for b in robot_specs), "every body needs an <inertial>"
    assert np.all(m.body_mass[bodies] > 0) and np.all(m.body_inertia[bodies] > 0)
    # Standing height with the stand: the highest point of the robot's geoms at zero pose.
    robot.set_state(np.zeros(30))
    top = 0.0
    for g in range(m.ngeom):
        if m.geom_bodyid[g] in bodies:
            c, h = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
            corners = c + h * np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1)
                                        for k in (-1, 1)])
            top = max(top, float((d.geom_xpos[g] + corners @ d.geom_xmat[g].reshape(3, 3).T)
                                 [:, 2].max()))
    assert 1.9 <= top <= 2.1, top
    # Feet clear the floor at home.
    sole = min(d.geom_xpos[g, 2] - m.geom_size[g, 2] for g in range(m.ngeom)
               if m.geom_bodyid[g] == m.body("r_shank").id and m.geom_type[g] == 6)
    assert 0.0 < sole < 0.05


def test_actuators_are_torque_motors_with_hydraulic_limits(robot):
    m = robot.mj_model
    assert m.nu == 30
    for name in DB.joints:
        a = m.actuator(name)
        assert m.actuator_trnid[a.id, 0] == m.joint(name).id
        assert a.gear[0] == 1.0 and m.actuator_ctrllimited[a.id]
        assert a.ctrlrange[0] == -a.ctrlrange[1]
    lim = dict(zip(DB.joints, robot.torque_limits, strict=True))
    assert lim["R_SFE"] >= 100 and lim["B_TFE"] >= 200 and lim["R_EP"] <= 5
    assert np.all(robot.lower < robot.home_q) and np.all(robot.home_q < robot.upper)


def test_sites_bodies_and_no_name_clashes(robot):
    m = robot.mj_model
    for s in tuple(DB.sites.values()):
        robot.site_id(s)
        robot.frame_id(s)
    for b in DB.bodies.values():
        robot.body_id(b)
    bodies = {m.body(i).name for i in range(m.nbody)}
    sites = {m.site(i).name for i in range(m.nsite)}
    assert not bodies & sites
    assert not bodies & set(DB.joints)
    with pytest.raises(ModelError, match=r"unknown site 'r_palm'.*r_palm_site"):
        robot.site_id("r_palm")
    with pytest.raises(ModelError, match=r"unknown body 'hand'.*r_hand"):
        robot.body_id("hand")
    for cam in DB.cameras.values():
        robot.camera_id(cam)
    # Sites are where they should be at home: palm and fingertip below the shoulder.
    d = robot.mj_data
    robot.reset_home()
    sh, tip = d.site(DB.site("right_shoulder")).xpos, d.site(TIP).xpos
    assert sh[1] < 0 < d.site(DB.site("left_shoulder")).xpos[1]
    assert 0.85 < np.linalg.norm(tip - sh) < 0.92


def test_eye_cameras_are_a_stereo_pair_that_moves_with_the_eye_joints(robot):
    d = robot.mj_data
    robot.set_state(robot.home_q)
    r0, l0 = d.cam(DB.camera("right_eye")).xpos.copy(), d.cam(DB.camera("left_eye")).xpos.copy()
    assert abs(np.linalg.norm(r0 - l0) - 0.065) < 0.005
    assert l0[1] > r0[1]  # the left eye is on the left (+y)
    # At zero pan/tilt they look forward (+x): the camera's -z axis.
    np.testing.assert_allclose(-d.cam(DB.camera("right_eye")).xmat.reshape(3, 3)[:, 2], [1, 0, 0],
                               atol=1e-12)
    q = robot.home_q.copy()
    q[robot.joint_index("R_EP")] = 0.4  # pan left
    q[robot.joint_index("R_ET")] = 0.3  # tilt up
    robot.set_state(q)
    look = -d.cam(DB.camera("right_eye")).xmat.reshape(3, 3)[:, 2]
    assert look[1] > 0.3 and look[2] > 0.2
    np.testing.assert_allclose(-d.cam(DB.camera("left_eye")).xmat.reshape(3, 3)[:, 2], [1, 0, 0],
                               atol=1e-12)
    # The cameras sit outside the head's geoms (else they would film the inside of the head).
    m = robot.mj_model
    robot.set_state(robot.home_q)
    for g in range(m.ngeom):
        ellipsoid = m.geom_type[g] == mujoco.mjtGeom.mjGEOM_ELLIPSOID
        if m.geom_bodyid[g] == m.body(DB.body("head")).id and ellipsoid:
            for cam in (DB.camera("right_eye"), DB.camera("left_eye")):
                local = d.geom_xmat[g].reshape(3, 3).T @ (d.cam(cam).xpos - d.geom_xpos[g])
                assert np.sum((local / m.geom_size[g]) ** 2) > 1.0


def test_closeup_camera_frames_the_reaching_grid(robot):
    """All 25 targets and the shoulder project inside a 4:3 image of closeup_right."""
    m, d = robot.mj_model, robot.mj_data
    robot.set_state(robot.home_q)
    _, points = robot.reach_targets()
    pts = np.vstack([points, d.site(DB.site("right_shoulder")).xpos])
    cam = d.cam(DB.camera("closeup"))
    local = (pts - cam.xpos) @ cam.xmat.reshape(3, 3)
    assert np.all(local[:, 2] < 0)  # in front of the camera (it looks along -z)
    f = 1.0 / np.tan(np.deg2rad(m.cam(DB.camera("closeup")).fovy[0]) / 2)
    u = local[:, 0] / -local[:, 2] * f / (4 / 3)
    v = local[:, 1] / -local[:, 2] * f
    assert np.abs(u).max() < 0.9 and np.abs(v).max() < 0.9


def _can_collide(m, g1, g2) -> bool:
    return bool((m.geom_contype[g1] & m.geom_conaffinity[g2])
                or (m.geom_contype[g2] & m.geom_conaffinity[g1]))


def test_robot_links_do_not_collide_with_each_other_but_with_a_prop(robot):
    m = robot.mj_model
    bodies = set(_robot_bodies(m))
    geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] in bodies]
    colliding = [g for g in geoms if m.geom_contype[g]]
    arm = {m.body(DB.body(r)).id for r in ("right_upper_arm", "right_forearm", "right_hand")}
    assert {m.geom_bodyid[g] for g in colliding} >= arm
    assert not any(_can_collide(m, a, b) for a in geoms for b in geoms if a < b)

    def contacts_with_prop(conaffinity: int) -> int:
        spec = mujoco.MjSpec.from_file(str(DB.scene))
        r = load_robot(spec)
        r.set_state(r.home_q)
        forearm = r.mj_data.body(DB.body("right_forearm")).xpos.copy()
        spec.worldbody.add_geom(
            name="prop", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 0.05, 0.05],
            pos=forearm + [0.0, 0.0, -0.15], contype=C.PROP_CONTYPE, conaffinity=conaffinity,
        )
        r = load_robot(spec)
        r.set_state(r.home_q)
        d, pid = r.mj_data, r.mj_model.geom("prop").id
        return sum(1 for c in d.contact[: d.ncon] if pid in (c.geom1, c.geom2))

    assert contacts_with_prop(C.PROP_CONAFFINITY) > 0
    assert contacts_with_prop(C.PROP_CONAFFINITY & ~C.CONTACT_BIT_ROBOT) == 0


def test_segments_match_example_robot_data_human_description(robot):
    """Mass fractions within 20 %, lengths (relative to the thigh) within 20 %.

    The tolerance covers the difference between de Leva's tables and the Gepetto model
    (e.g. thigh 14.2 % vs 12.3 % of body mass) and our arm, made 8 % longer on purpose so that
    all reaching targets are reachable (models/db/README.md).
    """
    hm = pin.buildModelFromUrdf(str(HUMAN_URDF))
    h_total = sum(i.mass for i in hm.inertias)

    def h_mass(*joints):
        return sum(hm.inertias[hm.getJointId(j)].mass for j in joints) / h_total

    def h_len(joint):
        return float(np.linalg.norm(hm.jointPlacements[hm.getJointId(joint)].translation))

    m = robot.mj_model
    total = m.body_mass[_robot_bodies(m)].sum()

    def o_mass(*bodies):
        return sum(m.body_mass[m.body(b).id] for b in bodies) / total

    def o_len(body):
        return float(np.linalg.norm(m.body_pos[m.body(body).id]))

    pairs = {
        "upper arm": (o_mass("r_shoulder_fe", "r_shoulder_aa", "r_upper_arm"),
                      h_mass("right_shoulder_Y")),
        "forearm": (o_mass("r_forearm", "r_wrist_rot", "r_wrist_fe"), h_mass("right_elbow_Y")),
        "hand": (o_mass("r_hand"), h_mass("right_wrist_X")),
        "thigh": (o_mass("r_hip_fe", "r_thigh"), h_mass("right_hip_Y")),
        "shank+foot": (o_mass("r_shank"), h_mass("right_knee_Z", "right_ankle_X")),
        "head": (o_mass("neck_fe", "neck_aa", "head", "r_eye_pan", "r_eye", "l_eye_pan",
                        "l_eye"), h_mass("middle_cervical_Y")),
    }
    for name, (ours, ref) in pairs.items():
        assert abs(ours / ref - 1) < 0.20, (name, ours, ref)
    thigh_o, thigh_h = o_len("r_shank"), h_len("right_knee_Z")
    lengths = {
        "upper arm": (o_len("r_forearm") / thigh_o, h_len("right_elbow_Z") / thigh_h),
        "forearm": (o_len("r_wrist_rot") / thigh_o, h_len("right_wrist_Z") / thigh_h),
    }
    for name, (ours, ref) in lengths.items():
        assert abs(ours / ref - 1) < 0.20, (name, ours, ref)


def test_model_variations_change_mujoco_only():
    nominal = load_robot()
    varied = load_robot(mass_scale=1.1, armature=0.03, damping=1.5)
    b = _robot_bodies(nominal.mj_model)
    np.testing.assert_allclose(varied.mj_model.body_mass[b], 1.1 * nominal.mj_model.body_mass[b])
    np.testing.assert_allclose(varied.mj_model.dof_armature, 0.03)
    np.testing.assert_allclose(varied.mj_model.dof_damping, 1.5)
    q = nominal.home_q
    np.testing.assert_array_equal(pin.crba(varied.pin_model, varied.pin_data, q),
                                  pin.crba(nominal.pin_model, nominal.pin_data, q))
    np.testing.assert_array_equal(varied.damping, nominal.damping)
    with pytest.raises(ModelError, match="mass_scale"):
        load_robot(mass_scale=0.0)
    with pytest.raises(ModelError, match="armature"):
        load_robot(armature=np.ones(3))


def test_compiled_scene_is_one_self_contained_xml_string():
    spec = mujoco.MjSpec.from_file(str(DB.scene))
    model = spec.compile()
    xml = spec.to_xml()
    assert "<include" not in xml and ".stl" not in xml.lower() and ".obj" not in xml.lower()
    again = mujoco.MjModel.from_xml_string(xml)
    assert (again.nq, again.nbody, again.ngeom, again.ncam) == (
        model.nq, model.nbody, model.ngeom, model.ncam)
    np.testing.assert_allclose(again.body_mass, model.body_mass)
    assert model.nmesh == 0


def test_dm_control_mjcf_reads_the_robot_and_the_scene(monkeypatch):
    # dm_control picks its GL backend at import; headless machines have no X display.
    monkeypatch.setenv("MUJOCO_GL", os.environ.get("MUJOCO_GL", "egl"))
    from dm_control import mjcf

    robot_mjcf = mjcf.from_path(str(DB.model))
    assert len(robot_mjcf.find_all("joint")) == 30
    physics = mjcf.Physics.from_mjcf_model(mjcf.from_path(str(DB.scene)))
    assert physics.model.nq == 30
