"""One loader, two engines: the MuJoCo scene and a Pinocchio model of the same db.xml.

Pinocchio reads ``models/db/db.xml`` with ``buildModelFromMJCF``; this module makes it
consistent with MuJoCo (measured pitfalls of mujoco 4.0.1 / pin 4.1.0, see DESIGN.md):

- the pose of the root body (``pelvis``) is dropped by the parser: it is re-applied to the
  joints and frames attached to the universe;
- ``<option gravity>`` is ignored: MuJoCo's gravity is copied;
- armature is read and used by ``crba``/``rnea``; damping is read but ``rnea`` ignores it,
  so :attr:`Robot.damping` is what a controller adds (``mj_inverse`` adds ``D v``).

Pinocchio's q/v order equals MuJoCo's qpos/qvel order equals :data:`cpsim.constants.JOINTS`
(checked at load), so 30-vectors pass between the engines without permutation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
import pinocchio as pin

from cpsim import constants as C
from cpsim.errors import ModelError

ArrayLike = float | Sequence[float] | np.ndarray


def _per_joint(value: ArrayLike, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(C.N_JOINTS, float(arr))
    if arr.shape != (C.N_JOINTS,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ModelError(
            f"{what} must be a non-negative scalar or a ({C.N_JOINTS},) array, got shape "
            f"{arr.shape}"
        )
    return arr


def _robot_bodies(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the bodies in the subtree of the pelvis (the robot, not props)."""
    root = model.body(C.PELVIS).id
    ids = [b for b in range(model.nbody) if model.body_rootid[b] == model.body_rootid[root]]
    return np.asarray(ids, dtype=int)


def build_pinocchio(mj_model: mujoco.MjModel) -> pin.Model:
    """Pinocchio model of DB_XML, made consistent with ``mj_model`` (root pose, gravity)."""
    model = pin.buildModelFromMJCF(str(C.DB_XML))
    names = tuple(model.names[1:])
    if names != C.JOINTS:
        raise ModelError(f"Pinocchio joint order {names} differs from constants.JOINTS")
    # Root pose of the pelvis as MuJoCo compiled it (static body: body_pos/quat are its pose).
    pelvis = mj_model.body(C.PELVIS).id
    quat = mj_model.body_quat[pelvis]  # w, x, y, z
    rot = pin.Quaternion(quat[0], quat[1], quat[2], quat[3]).toRotationMatrix()
    root = pin.SE3(rot, mj_model.body_pos[pelvis].copy())
    for j in range(1, model.njoints):
        if model.parents[j] == 0:
            model.jointPlacements[j] = root * model.jointPlacements[j]
    for i, frame in enumerate(model.frames):
        if frame.parentJoint == 0 and frame.name != "universe":
            frame.placement = root * frame.placement
            model.frames[i] = frame
    # The universe inertia (the fixed pelvis) does not enter the dynamics; move it anyway so
    # that e.g. a centre-of-mass computation agrees with MuJoCo.
    model.inertias[0] = root.act(model.inertias[0])
    model.gravity = pin.Motion(np.asarray(mj_model.opt.gravity, dtype=float), np.zeros(3))
    return model


@dataclass(eq=False)
class Robot:
    """The MuJoCo model/data and the nominal Pinocchio model/data of the humanoid.

    Vectors of length 30 are in :data:`cpsim.constants.JOINTS` order, which is also
    Pinocchio's q/v order. ``qpos_adr``/``dof_adr`` give the MuJoCo addresses (they equal
    ``arange(30)`` for scene.xml but not necessarily for a scene with props added first).
    """

    mj_model: mujoco.MjModel
    mj_data: mujoco.MjData
    pin_model: pin.Model
    pin_data: pin.Data
    joint_names: tuple[str, ...]
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    torque_limits: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    home_q: np.ndarray
    damping: np.ndarray
    actuator_ids: np.ndarray = field(repr=False)
    _joint_index: dict[str, int] = field(repr=False, default_factory=dict)

    def joint_index(self, name: str) -> int:
        """Index of joint ``name`` in the 30-vectors; ModelError lists the valid names."""
        try:
            return self._joint_index[name]
        except KeyError:
            raise ModelError(
                f"unknown joint {name!r}; valid joints: {', '.join(self.joint_names)}"
            ) from None

    def joint_indices(self, names: Sequence[str]) -> np.ndarray:
        """Indices of several joints, (len(names),) int."""
        return np.array([self.joint_index(n) for n in names], dtype=int)

    def _id(self, kind: mujoco.mjtObj, name: str, what: str, count: int) -> int:
        i = mujoco.mj_name2id(self.mj_model, kind, name)
        if i < 0:
            valid = [
                mujoco.mj_id2name(self.mj_model, kind, k) for k in range(count)
            ]
            valid = [v for v in valid if v]
            raise ModelError(f"unknown {what} {name!r}; valid {what}s: {', '.join(valid)}")
        return i

    def site_id(self, name: str) -> int:
        """MuJoCo id of site ``name``."""
        return self._id(mujoco.mjtObj.mjOBJ_SITE, name, "site", self.mj_model.nsite)

    def body_id(self, name: str) -> int:
        """MuJoCo id of body ``name``."""
        return self._id(mujoco.mjtObj.mjOBJ_BODY, name, "body", self.mj_model.nbody)

    def camera_id(self, name: str) -> int:
        """MuJoCo id of camera ``name``."""
        return self._id(mujoco.mjtObj.mjOBJ_CAMERA, name, "camera", self.mj_model.ncam)

    def frame_id(self, name: str) -> int:
        """Pinocchio frame id of a site (or body) ``name``."""
        if not self.pin_model.existFrame(name):
            valid = [f.name for f in self.pin_model.frames if f.type == pin.FrameType.OP_FRAME]
            raise ModelError(f"unknown site {name!r}; valid sites: {', '.join(valid)}")
        return self.pin_model.getFrameId(name)

    def get_q(self, data: mujoco.MjData | None = None) -> np.ndarray:
        """Joint angles (30,) [rad] read from MuJoCo data (default: ``mj_data``)."""
        d = self.mj_data if data is None else data
        return d.qpos[self.qpos_adr].copy()

    def get_qd(self, data: mujoco.MjData | None = None) -> np.ndarray:
        """Joint velocities (30,) [rad/s] read from MuJoCo data."""
        d = self.mj_data if data is None else data
        return d.qvel[self.dof_adr].copy()

    def set_state(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Write joint angles (and velocities, default 0) into ``mj_data`` and run mj_forward."""
        self.mj_data.qpos[self.qpos_adr] = q
        self.mj_data.qvel[self.dof_adr] = 0.0 if qd is None else qd
        mujoco.mj_forward(self.mj_model, self.mj_data)

    def reset_home(self) -> None:
        """Reset ``mj_data`` to the ``home`` keyframe (props keep their own qpos0)."""
        key = self.mj_model.key(C.HOME_KEY).id
        mujoco.mj_resetDataKeyframe(self.mj_model, self.mj_data, key)
        mujoco.mj_forward(self.mj_model, self.mj_data)

    def site_position_pin(self, name: str, q: np.ndarray) -> np.ndarray:
        """World position (3,) [m] of a site at joint angles ``q`` (Pinocchio)."""
        fid = self.frame_id(name)
        pin.framesForwardKinematics(self.pin_model, self.pin_data, np.asarray(q, dtype=float))
        return self.pin_data.oMf[fid].translation.copy()

    def reach_targets(self) -> tuple[np.ndarray, np.ndarray]:
        """The 25 reaching targets of seed §4.2 at the home pose.

        A vertical plane 0.65 m in front of R_SHOULDER (along +x), 5 x 5 points 20 cm apart,
        centred on the shoulder. Returns ``labels`` (25, 2) in cm as (h, v) -- h positive
        towards the robot's left (+y), v positive up -- and ``points`` (25, 3) world [m].
        Order: index = 5 * iv + ih, iv from the bottom row, ih from h = -40 cm.
        """
        shoulder = self.site_position_pin(C.R_SHOULDER, self.home_q)
        n = C.REACH_GRID_N
        offsets = (np.arange(n) - (n - 1) / 2) * C.REACH_SPACING_M
        labels = np.empty((n * n, 2))
        points = np.empty((n * n, 3))
        for iv in range(n):
            for ih in range(n):
                k = n * iv + ih
                h, vv = offsets[ih], offsets[iv]
                labels[k] = (round(h * 100.0), round(vv * 100.0))
                points[k] = shoulder + (C.REACH_PLANE_DISTANCE_M, h, vv)
        return labels, points


def load_robot(
    spec: mujoco.MjSpec | None = None,
    *,
    mass_scale: float = 1.0,
    armature: ArrayLike | None = None,
    damping: ArrayLike | None = None,
    added_armature: float = 0.0,
    damping_scale: float = 1.0,
) -> Robot:
    """Compile the scene and build the matching Pinocchio model.

    spec: an MjSpec of scene.xml that a scenario may have modified (props, mocap bodies,
        equalities); default: SCENE_XML. It is compiled as given (not modified).
    mass_scale: factor on the mass and inertia of every robot body, in MuJoCo only.
    armature: joint armature [kg m^2] (scalar or (30,)) replacing the nominal, MuJoCo only.
    damping: joint damping [N m s/rad] (scalar or (30,)) replacing the nominal, MuJoCo only.
    added_armature: rotor inertia [kg m^2] added to every robot joint's, MuJoCo only.
    damping_scale: factor on every robot joint's damping (after ``damping``), MuJoCo only.

    The variations make a model mismatch for robustness studies; the Pinocchio model and
    :attr:`Robot.damping` stay nominal (what the controller believes).
    """
    if spec is None:
        spec = mujoco.MjSpec.from_file(str(C.SCENE_XML))
    mj_model = spec.compile()
    if not (np.isfinite(mass_scale) and mass_scale > 0):
        raise ModelError(f"mass_scale must be a positive number, got {mass_scale!r}")

    jids = []
    for name in C.JOINTS:
        j = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            raise ModelError(f"the scene lacks joint {name!r}; expected: {', '.join(C.JOINTS)}")
        jids.append(j)
    jids_a = np.asarray(jids)
    qpos_adr = mj_model.jnt_qposadr[jids_a].astype(int)
    dof_adr = mj_model.jnt_dofadr[jids_a].astype(int)

    changed = False
    if mass_scale != 1.0:
        bodies = _robot_bodies(mj_model)
        mj_model.body_mass[bodies] *= mass_scale
        mj_model.body_inertia[bodies] *= mass_scale
        changed = True
    if armature is not None:
        mj_model.dof_armature[dof_adr] = _per_joint(armature, "armature")
        changed = True
    if damping is not None:
        mj_model.dof_damping[dof_adr] = _per_joint(damping, "damping")
        changed = True
    if added_armature:
        mj_model.dof_armature[dof_adr] += _per_joint(added_armature, "added_armature")
        changed = True
    if damping_scale != 1.0:
        mj_model.dof_damping[dof_adr] *= _per_joint(damping_scale, "damping_scale")
        changed = True
    mj_data = mujoco.MjData(mj_model)
    if changed:
        # Recompute the quantities derived from masses and armature (subtree masses,
        # invweight0 used by the constraint solver, ...).
        mujoco.mj_setConst(mj_model, mj_data)

    act_ids = []
    for name in C.ACTUATORS:
        a = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if a < 0:
            raise ModelError(f"the scene lacks actuator {name!r}")
        act_ids.append(a)
    act = np.asarray(act_ids)
    ctrl_hi = np.where(mj_model.actuator_ctrllimited[act], mj_model.actuator_ctrlrange[act, 1],
                       np.inf)
    force_hi = np.where(mj_model.actuator_forcelimited[act],
                        mj_model.actuator_forcerange[act, 1], np.inf)
    torque_limits = np.minimum(ctrl_hi * np.abs(mj_model.actuator_gear[act, 0]), force_hi)

    pin_model = build_pinocchio(mj_model)
    pin_data = pin_model.createData()

    key = mj_model.key(C.HOME_KEY).id
    home_q = mj_model.key_qpos[key][qpos_adr].copy()
    mujoco.mj_resetDataKeyframe(mj_model, mj_data, key)
    mujoco.mj_forward(mj_model, mj_data)

    return Robot(
        mj_model=mj_model,
        mj_data=mj_data,
        pin_model=pin_model,
        pin_data=pin_data,
        joint_names=C.JOINTS,
        qpos_adr=qpos_adr,
        dof_adr=dof_adr,
        torque_limits=torque_limits,
        lower=mj_model.jnt_range[jids_a, 0].copy(),
        upper=mj_model.jnt_range[jids_a, 1].copy(),
        home_q=home_q,
        damping=np.asarray(pin_model.damping, dtype=float).copy(),
        actuator_ids=act,
        _joint_index={n: i for i, n in enumerate(C.JOINTS)},
    )
