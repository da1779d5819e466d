"""Decorations added to the scene after ``mjv_updateScene``: they make the mechanism visible.

- the target (goal) marker of the right fingertip, and the switched target after a goal switch;
- a translucent ghost of the planned posture, drawn only for the geoms whose planned pose differs
  from the actual one (so it shows exactly the gap that the coupling closes);
- the hand's actual path up to the current time, and its planned path where the two differ;
- an arrow on a pushed body while the push is active (pointing along the force);
- a marker on a held body (or the anchor of a held joint) while it is held.

All geoms are built with ``mjv_initGeom`` / ``mjv_connector`` in the scene's spare slots; none of
this touches the physics.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from cpsim.kinds import KINDS
from cpsim.robots import load_spec

#: A geom is ghosted when its planned pose is this far from the actual one [m] (centre offset
#: plus bounding radius times the rotation difference).
GHOST_TOL_M = 0.005
#: RGBA of the ghost (translucent blue).
GHOST_RGBA = np.array([0.25, 0.55, 1.0, 0.35], dtype=np.float32)
#: RGBA of the target marker, and of a target that is no longer the goal.
TARGET_RGBA = np.array([0.1, 0.9, 0.2, 0.8], dtype=np.float32)
OLD_TARGET_RGBA = np.array([0.5, 0.5, 0.5, 0.4], dtype=np.float32)
#: Radius of the target marker [m].
TARGET_RADIUS_M = 0.025
#: RGBA of the planned and actual hand paths.
PLAN_PATH_RGBA = np.array([0.25, 0.55, 1.0, 1.0], dtype=np.float32)
ACTUAL_PATH_RGBA = np.array([1.0, 0.55, 0.1, 1.0], dtype=np.float32)
#: The paths are thin capsules (lit like the robot, so they keep their colour with and without
#: the shadow pass, unlike unlit-normal lines); radius [m].
PATH_GEOM = mujoco.mjtGeom.mjGEOM_CAPSULE
PATH_RADIUS_M = 0.006
#: Sampling of the hand paths [s], and the most line segments per path (each segment is a
#: geom drawn in every pass; 2 × 300 line segments cost about 8 ms a frame on llvmpipe).
PATH_DT_S = 0.02
PATH_MAX_SEGMENTS = 80
#: Arrow length per newton [m/N], and its bounds [m]; shaft width [m].
ARROW_M_PER_N = 0.01
ARROW_LEN_M = (0.12, 0.5)
ARROW_WIDTH_M = 0.012
ARROW_RGBA = np.array([0.95, 0.15, 0.1, 1.0], dtype=np.float32)
#: Hold marker: radius [m] and RGBA (translucent yellow).
HOLD_RADIUS_M = 0.06
HOLD_RGBA = np.array([1.0, 0.85, 0.1, 0.45], dtype=np.float32)

_EYE3 = np.eye(3).ravel()
_ZERO3 = np.zeros(3)


def _add(scene: mujoco.MjvScene) -> mujoco.MjvGeom | None:
    """The next free geom slot of the scene, or None when it is full."""
    if scene.ngeom >= scene.maxgeom:
        return None
    g = scene.geoms[scene.ngeom]
    scene.ngeom += 1
    return g


def add_sphere(scene: mujoco.MjvScene, pos: np.ndarray, radius: float, rgba: np.ndarray) -> None:
    g = _add(scene)
    if g is not None:
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_SPHERE, np.array([radius, radius, radius]),
                            np.asarray(pos, float), _EYE3, rgba)
        g.category = mujoco.mjtCatBit.mjCAT_DECOR


def add_connector(scene: mujoco.MjvScene, kind: int, width: float, a: np.ndarray, b: np.ndarray,
                  rgba: np.ndarray) -> None:
    g = _add(scene)
    if g is not None:
        mujoco.mjv_initGeom(g, kind, _ZERO3, _ZERO3, _EYE3, rgba)
        mujoco.mjv_connector(g, kind, width, np.asarray(a, float), np.asarray(b, float))
        g.category = mujoco.mjtCatBit.mjCAT_DECOR


class Overlays:
    """Precomputed overlay data of one run (paths, ids), drawn frame by frame with :meth:`add`.

    Args:
        model: the replay model (built from the log's ``scene_xml``).
        log: the run's arrays; ``q`` (T, 30), ``plan_y`` (T, n_driven), ``active`` (T, n_pert).
        meta: the run's metadata (``driven``, ``perturbations``, ``target_xyz``, ...).
        qpos_adr: qpos address of each logged joint, (30,).
        driven_idx: index into the logged joints of each driven joint, (n_driven,).
        geomgroup: the MjvOption's visible geom groups, (6,); only visible geoms are ghosted.
    """

    def __init__(self, model: mujoco.MjModel, log: dict[str, np.ndarray], meta: dict[str, Any],
                 qpos_adr: np.ndarray, driven_idx: np.ndarray, geomgroup: np.ndarray):
        self.model, self.log, self.meta = model, log, meta
        self.qpos_adr, self.driven_idx = qpos_adr, driven_idx
        self.ghost = mujoco.MjData(model)
        # Robot geoms: visible group, on a body that moves (not welded to the world).
        gb = model.geom_bodyid
        self.robot_geoms = np.flatnonzero((model.body_weldid[gb] != 0)
                                          & (model.body_mocapid[gb] < 0)
                                          & geomgroup[np.clip(model.geom_group, 0, 5)].astype(bool)
                                          & (model.geom_rgba[:, 3] > 0))
        self.perts = list(meta.get("perturbations", []))
        self._bodies = {p["label"]: _id(model, mujoco.mjtObj.mjOBJ_BODY, p.get("body"))
                        for p in self.perts}
        self._joints = {p["label"]: _id(model, mujoco.mjtObj.mjOBJ_JOINT, p.get("joint"))
                        for p in self.perts}
        self._sites = {p["label"]: _id(model, mujoco.mjtObj.mjOBJ_SITE, p.get("site"))
                       for p in self.perts}
        hand = meta.get("hand_site") or load_spec(meta.get("robot") or "db").site(
            "right_fingertip")
        self.hand_site = _id(model, mujoco.mjtObj.mjOBJ_SITE, hand)
        self.target = None if meta.get("target_xyz") is None else np.array(meta["target_xyz"])
        self.switches = [(p["start_s"], np.array(xyz)) for i, p in enumerate(self.perts)
                         if p["kind"] == "goal_switch"
                         and (xyz := (meta.get("switch_targets") or {}).get(str(i))) is not None]
        self._paths()

    def has_plan(self) -> bool:
        return "plan_y" in self.log and len(self.driven_idx) > 0

    def planned_qpos(self, k: int, qpos: np.ndarray) -> np.ndarray:
        """The planned posture at tick k: the actual one with the driven joints at the plan."""
        out = qpos.copy()
        out[self.qpos_adr[self.driven_idx]] = self.log["plan_y"][k]
        return out

    def _paths(self) -> None:
        t = self.log["t"]
        dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
        step = max(int(round(PATH_DT_S / dt)), -(-len(t) // PATH_MAX_SEGMENTS), 1)
        self.path_ticks = np.arange(0, len(t), step)
        self.path_actual = np.zeros((len(self.path_ticks), 3))
        self.path_plan = np.zeros((len(self.path_ticks), 3))
        self.path_apart = np.zeros(len(self.path_ticks), dtype=bool)
        if self.hand_site < 0:
            return
        m, d = self.model, self.ghost
        base = d.qpos.copy()
        for j, k in enumerate(self.path_ticks):
            base[self.qpos_adr] = self.log["q"][k]
            d.qpos[:] = base
            mujoco.mj_kinematics(m, d)
            self.path_actual[j] = d.site_xpos[self.hand_site]
            if self.has_plan():
                d.qpos[:] = self.planned_qpos(k, base)
                mujoco.mj_kinematics(m, d)
            self.path_plan[j] = d.site_xpos[self.hand_site]
        self.path_apart = np.linalg.norm(self.path_plan - self.path_actual, axis=1) > GHOST_TOL_M

    def add(self, scene: mujoco.MjvScene, data: mujoco.MjData, k: int, *, ghost: bool = True,
            paths: bool = True) -> int:
        """Add the overlays of tick k to ``scene`` (after mjv_updateScene). Returns the number of
        ghost geoms drawn."""
        t = float(self.log["t"][k])
        n_ghost = self.add_ghost(scene, data, k) if ghost and self.has_plan() else 0
        self._targets(scene, t)
        if paths and self.hand_site >= 0:
            n = int(np.searchsorted(self.path_ticks, k, side="right"))
            apart = self.path_apart
            for j in range(n - 1):  # the planned path only where it leaves the actual one
                if apart[j] or apart[j + 1]:
                    add_connector(scene, PATH_GEOM, PATH_RADIUS_M,
                                  self.path_plan[j], self.path_plan[j + 1], PLAN_PATH_RGBA)
            for a, b in zip(self.path_actual[:n - 1], self.path_actual[1:n], strict=True):
                add_connector(scene, PATH_GEOM, PATH_RADIUS_M, a, b,
                              ACTUAL_PATH_RGBA)
            if n:  # close the gap between the last sample and the hand now
                add_connector(scene, PATH_GEOM, PATH_RADIUS_M,
                              self.path_actual[n - 1], data.site_xpos[self.hand_site],
                              ACTUAL_PATH_RGBA)
        active = self.log.get("active")
        for i, p in enumerate(self.perts):
            if active is None or i >= active.shape[1] or not active[k, i]:
                continue
            # How each kind is drawn is the kind's own choice (Kind.overlay).
            kind = KINDS.get(p["kind"])
            style = None if kind is None else kind.overlay
            body, site, joint = (self._bodies[p["label"]], self._sites[p["label"]],
                                 self._joints[p["label"]])
            if style == "arrow" and body >= 0:
                force = kind.force_at(p, float(self.log["t"][k]))
                if force is not None:
                    self._arrow(scene, data, body, force)
            elif style == "site" and site >= 0:
                add_sphere(scene, data.site_xpos[site], HOLD_RADIUS_M, HOLD_RGBA)
            elif style in ("site", "body") and body >= 0:
                add_sphere(scene, data.xipos[body], HOLD_RADIUS_M, HOLD_RGBA)
            elif style == "joint" and joint >= 0:
                add_sphere(scene, data.xanchor[joint], 0.7 * HOLD_RADIUS_M, HOLD_RGBA)
        return n_ghost

    def add_ghost(self, scene: mujoco.MjvScene, data: mujoco.MjData, k: int) -> int:
        """Translucent copies of the robot geoms whose planned pose differs from the actual."""
        m, g = self.model, self.ghost
        g.qpos[:] = self.planned_qpos(k, data.qpos)
        mujoco.mj_kinematics(m, g)
        ids = self.robot_geoms
        dpos = np.linalg.norm(g.geom_xpos[ids] - data.geom_xpos[ids], axis=1)
        drot = np.abs(g.geom_xmat[ids] - data.geom_xmat[ids]).max(axis=1)
        err = dpos + m.geom_rbound[ids] * drot
        n = 0
        for gid in ids[err > GHOST_TOL_M]:
            geom = _add(scene)
            if geom is None:
                break
            mujoco.mjv_initGeom(geom, int(m.geom_type[gid]), m.geom_size[gid], g.geom_xpos[gid],
                                g.geom_xmat[gid], GHOST_RGBA)
            geom.dataid = int(m.geom_dataid[gid])  # robot geoms are primitives; -1 for them
            geom.category = mujoco.mjtCatBit.mjCAT_DECOR
            n += 1
        return n

    def _targets(self, scene: mujoco.MjvScene, t: float) -> None:
        current = self.target
        for start, xyz in self.switches:
            if t >= start:
                if current is not None:
                    add_sphere(scene, current, 0.8 * TARGET_RADIUS_M, OLD_TARGET_RGBA)
                current = xyz
        if current is not None:
            add_sphere(scene, current, TARGET_RADIUS_M, TARGET_RGBA)

    @staticmethod
    def _arrow(scene: mujoco.MjvScene, data: mujoco.MjData, body: int, force: np.ndarray) -> None:
        mag = float(np.linalg.norm(force))
        if mag <= 0:
            return
        length = float(np.clip(mag * ARROW_M_PER_N, *ARROW_LEN_M))
        tip = data.xipos[body]
        add_connector(scene, mujoco.mjtGeom.mjGEOM_ARROW, ARROW_WIDTH_M, tip - force / mag * length,
                      tip, ARROW_RGBA)


def _id(model: mujoco.MjModel, objtype: int, name: str | None) -> int:
    return -1 if not name else mujoco.mj_name2id(model, objtype, name)
