"""The runner addon of the [vision] table: the ball, the eye cameras, the goal from vision.

Per control tick (``tick``, before the policy steps): the ball moves if it is scheduled to;
at the camera rate both eyes render, the ball is segmented and triangulated, the tracker
filters the measurement, the gaze controller updates the eye/neck posture, and the right
fingertip's IK goal at the estimate goes to the policy.

Goal policy (documented behaviour):
- until the ball is first seen the policy *waits*: its goal is the start posture, so the arm
  does not move;
- at the first estimate the movement starts: the policy is reset from its current plan
  towards the IK goal, so the full learned movement (phase from 0) is used;
- afterwards every move of the estimate by more than ``goal_update_m`` changes the goal on
  line (``Simulation.set_goal``, the paper's goal modulation);
- a measurement is used only when both eyes see the whole ball (blob not at the image border,
  area at least ``min_area_ratio`` of what the ball should cover at its triangulated distance)
  and the two rays pass within ``max_ray_gap_m``; otherwise the tracker holds its last
  estimate and, after ``lost_after_s``, reports the target lost. An estimate that IK cannot
  reach is not sent. So the arm never reaches for garbage: at worst it keeps going towards
  the last good estimate;
- at the end of a reach the robot's own hand covers part of the ball. While the fingertip
  (known from the joint angles) is within ``hand_zone_m`` of the estimate, a ball that is not
  fully seen is taken as covered by the hand: the estimate is held and no loss is reported
  (such frames are counted apart, ``vision.frames_own_hand_in_front``). A real occlusion that
  starts while the hand is that close is therefore not reported as a loss.

Metrics: ``ball_estimate_error_m`` is |estimate - ball| at the last camera frame and
``ball_estimate_rms_m`` its RMS over the frames since the first sight (both include the lag
after a move); ``hand_to_ball_m`` is |fingertip - ball| at the end; ``frames_lost`` counts the
camera frames without a stereo measurement, except those with the own hand in front; the
``vision`` dict holds the loss report (``target_lost``: intervals from the last good frame to
the next, when each was declared, the cameras that missed the ball, the action taken) and
counts by reason.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from cpsim.errors import InputError, ScenarioError
from cpsim.ik import solve_ik
from cpsim.policy_setup import IK_TOL_M, ik_goal
from cpsim.robots import load_spec
from cpsim.sim import ADDONS, Addon
from cpsim.vision import schema as _schema  # noqa: F401  (registers [vision])
from cpsim.vision.cameras import EyeRenderer, camera_at
from cpsim.vision.gaze import GazeController, look_at
from cpsim.vision.segment import ColourThreshold, Detection, detect
from cpsim.vision.tracker import LOST, SEARCHING, STATUS_NAMES, TRACKING, Tracker
from cpsim.vision.triangulate import triangulate

if TYPE_CHECKING:
    from cpsim.scenario.types import Scenario
    from cpsim.sim import RunResult, Simulation

#: Names given to the props this addon adds to the scene.
BALL_BODY = "vision_ball"
BALL_GEOM = "vision_ball_geom"
#: Eye patches (the occluders): a visual plate in front of each eye camera, drawn only while
#: that camera is covered, in its own geom group (hidden in every other view).
PATCH_GEOM = {"right": "vision_r_eye_patch", "left": "vision_l_eye_patch"}
PATCH_GROUP = {"right": 4, "left": 5}
CAMERAS = ("right", "left")
#: The ball's colour (RGB): orange, hue about 25 deg.
BALL_RGBA = (1.0, 0.45, 0.05, 1.0)
#: With the hand near the ball, a blob smaller than this fraction of the ball's usual area
#: (measured while the hand was away) is taken as partly covered by the hand.
HAND_AREA_RATIO = 0.97
#: Tries to draw a reachable random ball position.
_DRAWS = 50


class VisionAddon(Addon):
    """Stereo colour tracking of an orange ball sets the reach's goal (seed §4.2.5)."""

    def __init__(self, table: dict[str, Any], scenario: Scenario):
        robot = load_spec(scenario.robot.get("folder") or scenario.robot["name"])
        #: The eye cameras and the eyeballs carrying them (robot.toml roles).
        self.eye_cam = {e: robot.camera(f"{e}_eye") for e in CAMERAS}
        self.eye_body = {e: robot.body(f"{e}_eye") for e in CAMERAS}
        self.fingertip = robot.site("right_fingertip")
        super().__init__(table, scenario)
        src, v = scenario.source, table
        if v["move_at_s"] is not None:
            given = [k for k in ("move_to_m", "move_by_m") if v[k] is not None]
            if len(given) != 1:
                what = " and ".join(given) or "no destination"
                raise ScenarioError(f"{src}: vision: a move with {what}; allowed: exactly one "
                                    "of move_to_m, move_by_m")
            if not 0.0 <= v["move_at_s"] < scenario.run["duration_s"]:
                raise ScenarioError(f"{src}: vision.move_at_s: got {v['move_at_s']}; allowed: "
                                    f"a time within the run (0 to {scenario.run['duration_s']:g}"
                                    " s)")
        elif v["move_to_m"] is not None or v["move_by_m"] is not None:
            raise ScenarioError(f"{src}: vision.move_at_s: missing; allowed: a time [s], since "
                                "move_to_m or move_by_m is given")
        if v["occlude_s"] is not None and not v["occlude_s"][0] < v["occlude_s"][1]:
            raise ScenarioError(f"{src}: vision.occlude_s: got {v['occlude_s']}; allowed: "
                                "[start, stop] with start < stop")
        if v["hue_deg"][0] >= v["hue_deg"][1]:
            raise ScenarioError(f"{src}: vision.hue_deg: got {v['hue_deg']}; allowed: "
                                "[min, max] with min < max")
        self.threshold = ColourThreshold(v["hue_deg"][0], v["hue_deg"][1], v["sat_min"],
                                         v["val_min"])
        self.tracker = Tracker(alpha=v["filter_alpha"], beta=v["filter_beta"],
                               gate_m=v["gate_m"], confirm_frames=v["confirm_frames"],
                               lost_after_s=v["lost_after_s"])
        self.renderer: EyeRenderer | None = None

    # ------------------------------------------------------------------ scene
    def build(self, spec: mujoco.MjSpec) -> None:
        v = self.table
        spec.add_material(name="vision_ball_mat", rgba=list(BALL_RGBA), specular=0.0,
                          shininess=0.0, reflectance=0.0)
        pos = v["ball_xyz_m"] or [0.65, -0.2, 1.6]
        ball = spec.worldbody.add_body(name=BALL_BODY, mocap=True, pos=pos)
        ball.add_geom(name=BALL_GEOM, type=mujoco.mjtGeom.mjGEOM_SPHERE,
                      size=[v["ball_radius_m"], 0, 0], material="vision_ball_mat",
                      rgba=list(BALL_RGBA), contype=0, conaffinity=0, group=0)
        for eye in CAMERAS:
            # 5 cm in front of the camera (beyond the near clipping plane), large enough to
            # fill the eye's whole field of view.
            spec.body(self.eye_body[eye]).add_geom(
                name=PATCH_GEOM[eye], type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.002, 0.08, 0.08],
                pos=[0.066, 0, 0], rgba=[0.12, 0.12, 0.12, 1], contype=0, conaffinity=0,
                group=PATCH_GROUP[eye], density=0.0)

    # ------------------------------------------------------------------ setup
    def bind(self, sim: Simulation) -> None:
        v, m, d, robot = self.table, sim.model, sim.data, sim.robot
        self.dt = sim.dt
        self.mocap = int(m.body(BALL_BODY).mocapid[0])
        self.ball_body = m.body(BALL_BODY).id
        self.cam = {e: m.camera(self.eye_cam[e]).id for e in CAMERAS}
        self.w, self.h = v["width"], v["height"]
        self.f_px = {e: camera_at(m, d, self.cam[e], self.w, self.h).f_px for e in CAMERAS}

        self.start_xyz = self._ball_start(sim)
        self.end_xyz = self.start_xyz
        if v["move_at_s"] is not None:
            self.end_xyz = (np.asarray(v["move_to_m"], float) if v["move_to_m"] is not None
                            else self.start_xyz + np.asarray(v["move_by_m"], float))
            self._reachable(sim, self.end_xyz, "vision.move_to_m / move_by_m")
        d.mocap_pos[self.mocap] = self.start_xyz
        sim.target_xyz = self.start_xyz.copy()

        # Start looking at the middle of the reaching workspace (where a ball is expected).
        _, points = robot.reach_targets()
        # A robot without eye and neck joints (the G1) keeps a fixed gaze.
        movable = all(r in robot.spec.roles for r in ("eyes", "neck"))
        self.gaze = GazeController(robot) if v["gaze"] and movable else None
        held = sim.controller.posture.copy()
        if self.gaze is not None:
            held = look_at(robot, held, points.mean(axis=0), self.cam, self.gaze)
            d.qpos[robot.qpos_adr] = held
            sim.controller.set_posture(held)
        mujoco.mj_forward(m, d)
        self.held, self.gaze_target = held, held.copy()

        # The policy waits at its start until the ball is seen.
        self.start_q = sim.posture[sim.driven_idx].copy()
        sim.set_goal(self.start_q)
        self.goal_xyz: np.ndarray | None = None
        self.started = False
        self.goal_updates = 0
        self.unreachable = 0
        self.rejected: dict[str, int] = {}
        self.missed = {e: 0 for e in CAMERAS}
        self.hand_frames = 0
        self.area_gain: dict[str, float | None] = {e: None for e in CAMERAS}
        self.tip = m.site(self.fingertip).id

        n = sim.n_ticks
        self.frame_period_s = 1.0 / v["camera_hz"]
        self.n_frames = 0
        self.next_k = 0
        self.log_est = np.full((n, 3), np.nan)
        self.log_ball = np.zeros((n, 3))
        self.log_status = np.zeros(n, dtype=np.int8)
        self.log_frame = np.zeros(n, dtype=bool)
        self.log_uv = np.full((n, 2, 2), np.nan)
        self.log_area = np.zeros((n, 2), dtype=np.int32)
        self.log_valid = np.zeros(n, dtype=bool)
        self.log_occluded = np.zeros((n, 2), dtype=bool)
        self._uv = np.full((2, 2), np.nan)
        self._area = np.zeros(2, dtype=np.int32)
        self.frames: list[tuple[float, np.ndarray | None, np.ndarray, bool]] = []
        self.renderer = EyeRenderer(m, self.w, self.h)

    def _reachable(self, sim: Simulation, xyz: np.ndarray, key: str) -> np.ndarray:
        try:
            return ik_goal(sim.robot, sim.driven, {"right": xyz}, self.scenario.source)
        except ScenarioError:
            raise ScenarioError(f"{self.scenario.source}: {key}: got "
                                f"{np.round(xyz, 3).tolist()}; allowed: a point the right "
                                f"fingertip reaches with {', '.join(sim.driven)}") from None

    def _ball_start(self, sim: Simulation) -> np.ndarray:
        v = self.table
        if v["ball_xyz_m"] is not None:
            xyz = np.asarray(v["ball_xyz_m"], float)
            self._reachable(sim, xyz, "vision.ball_xyz_m")
            return xyz
        _, points = sim.robot.reach_targets()
        centre = points.mean(axis=0)
        ext, depth = v["random_extent_cm"] / 100.0, v["random_depth_cm"] / 100.0
        for _ in range(_DRAWS):
            h, up = sim.rng.uniform(-ext, ext, size=2)
            dx = sim.rng.uniform(-depth, depth)
            xyz = centre + np.array([dx, h, up])
            try:
                ik_goal(sim.robot, sim.driven, {"right": xyz}, self.scenario.source)
            except ScenarioError:
                continue
            return xyz
        raise ScenarioError(f"{self.scenario.source}: vision.random_extent_cm: no reachable "
                            f"ball position in {_DRAWS} draws; allowed: a smaller extent")

    # ------------------------------------------------------------------ every tick
    def ball_at(self, t: float) -> np.ndarray:
        """True ball centre (3,) [m] at time t [s]."""
        v = self.table
        if v["move_at_s"] is None or t < v["move_at_s"]:
            return self.start_xyz
        dur = v["move_duration_s"]
        frac = 1.0 if dur <= 0 else min(1.0, (t - v["move_at_s"]) / dur)
        return self.start_xyz + frac * (self.end_xyz - self.start_xyz)

    def occluded(self, t: float) -> tuple[str, ...]:
        w = self.table["occlude_s"]
        if w is None or not w[0] <= t < w[1]:
            return ()
        return tuple(self.table["occlude_cameras"])

    def tick(self, sim: Simulation, k: int) -> None:
        d = sim.data
        t = k * self.dt
        ball = self.ball_at(t)
        d.mocap_pos[self.mocap] = ball
        sim.target_xyz = ball.copy()
        if k >= self.next_k:
            self._frame(sim, k, t)
            self.n_frames += 1
            self.next_k = int(math.ceil(self.n_frames * self.frame_period_s / self.dt - 1e-9))
        if self.gaze is not None:
            self.held = self.gaze.step(self.held, self.gaze_target, self.dt)
            sim.controller.set_posture(self.held)
        est = self.tracker.estimate
        if est is not None:
            self.log_est[k] = est
        self.log_ball[k] = ball
        self.log_status[k] = self.tracker.status
        self.log_uv[k], self.log_area[k] = self._uv, self._area
        self.log_occluded[k] = [e in self.occluded(t) for e in CAMERAS]

    def _frame(self, sim: Simulation, k: int, t: float) -> None:
        m, d = sim.model, sim.data
        if self.renderer is None:  # log() closed it: the run is over
            return
        covered = self.occluded(t)
        dets: dict[str, Detection | None] = {}
        cams = {}
        for i, eye in enumerate(CAMERAS):
            shown = (PATCH_GROUP[eye],) if eye in covered else ()
            img = self.renderer.render(d, self.cam[eye], shown)
            det = detect(img, self.threshold, self.table["min_area_px"])
            dets[eye], cams[eye] = det, camera_at(m, d, self.cam[eye], self.w, self.h)
            self._uv[i] = (det.u, det.v) if det else (np.nan, np.nan)
            self._area[i] = det.area_px if det else 0
        # The ball as rendered: geoms are placed at the last step's kinematics.
        truth = d.xpos[self.ball_body].copy()
        est = self.tracker.estimate
        tip = d.site_xpos[self.tip]
        hand_near = est is not None and np.linalg.norm(tip - est) < self.table["hand_zone_m"]
        z, reason, full = self._measure(dets, cams, hand_near)
        missed = tuple(e for e in CAMERAS if not full[e])
        for e in missed:
            self.missed[e] += 1
        if z is None:
            if hand_near:
                reason = "own hand in front"
            self.rejected[reason] = self.rejected.get(reason, 0) + 1
        if z is None and hand_near:
            status = self.tracker.hold(t)
            self.hand_frames += 1
        else:
            status = self.tracker.update(t, z, missed if missed else tuple(CAMERAS))
        self.log_frame[k] = True
        self.log_valid[k] = z is not None
        est = self.tracker.estimate
        self.frames.append((t, None if est is None else est.copy(), truth, z is not None))
        if self.gaze is not None:
            self._gaze({e: dets[e] if full[e] else None for e in CAMERAS}, cams)
        if status == TRACKING and est is not None:
            self._set_goal(sim, est)

    def _measure(self, dets: dict[str, Detection | None], cams: dict[str, Any],
                 hand_near: bool = False) -> tuple[np.ndarray | None, str, dict[str, bool]]:
        """The triangulated ball centre (or None), the reason it was not measured, and which
        cameras saw the whole ball (for the gaze: a partial blob's centroid is biased).

        A blob counts as the whole ball when its area is at least ``min_area_ratio`` of the
        area a sphere of the ball's radius covers at the triangulated distance. With the hand
        near, the test is stricter: within ``HAND_AREA_RATIO`` of the area ratio measured
        while the hand was away (``area_gain``), since the hand creeps over the ball gradually.
        """
        v = self.table
        full = {e: dets[e] is not None and not dets[e].at_border for e in CAMERAS}
        if not all(full.values()):
            return None, ("not seen" if any(dets[e] is None for e in CAMERAS)
                          else "at image border"), full
        rays = [cams[e].ray(dets[e].u, dets[e].v) for e in CAMERAS]
        try:
            p, gap = triangulate(rays[0][0], rays[0][1], rays[1][0], rays[1][1])
        except InputError:
            return None, "no intersection", full
        if gap > v["max_ray_gap_m"]:
            return None, "rays disagree", full
        r = v["ball_radius_m"]
        ratio = {}
        for e in CAMERAS:
            depth = cams[e].project(p)[2]
            # Apparent radius [px] of a sphere of radius r at distance D: f tan(asin(r / D)).
            dist = max(float(np.linalg.norm(p - cams[e].pos)), r * 1.01)
            rad_px = cams[e].f_px * math.tan(math.asin(r / dist))
            ratio[e] = dets[e].area_px / (math.pi * rad_px ** 2) if depth > 0 else 0.0
            low = (HAND_AREA_RATIO * self.area_gain[e] if hand_near and self.area_gain[e]
                   else v["min_area_ratio"])
            if ratio[e] < low:
                full[e] = False
        if not all(full.values()):
            return None, "partly hidden", full
        if not hand_near:
            for e in CAMERAS:
                g = self.area_gain[e]
                self.area_gain[e] = ratio[e] if g is None else 0.8 * g + 0.2 * ratio[e]
        return p, "", full

    def _gaze(self, dets: dict[str, Detection | None], cams: dict[str, Any]) -> None:
        est = self.tracker.estimate
        errors: dict[str, tuple[float, float] | None] = {}
        for eye in CAMERAS:
            det = dets[eye]
            if det is not None:
                errors[eye] = cams[eye].angles(det.u, det.v)
            elif est is not None:
                u, v, depth = cams[eye].project(est)
                errors[eye] = cams[eye].angles(u, v) if depth > 0 else None
            else:
                errors[eye] = None
        self.gaze_target = self.gaze.frame(self.gaze_target, errors, self.frame_period_s)

    def _set_goal(self, sim: Simulation, est: np.ndarray) -> None:
        if self.goal_xyz is not None and \
                np.linalg.norm(est - self.goal_xyz) <= self.table["goal_update_m"]:
            return
        goal = self._ik(sim, est)
        if goal is None:
            self.unreachable += 1
            return
        if not self.started:
            # Start the movement now, from where the plan waited, with the phase from 0.
            y = np.array(sim.policy.output()[0], dtype=float)
            sim.policy.reset(start=y, goal=goal)
            self.started = True
        sim.set_goal(goal)
        self.goal_xyz = est.copy()
        self.goal_updates += 1

    def _ik(self, sim: Simulation, xyz: np.ndarray) -> np.ndarray | None:
        """Goal angles of the driven joints for the fingertip at xyz, or None if out of reach.

        The 4-DOF arm is redundant for a point: IK starts from the current goal so that a
        small change of the estimate gives a small change of the goal (from the home posture,
        as the built-in reach does, the solver may land on another branch of solutions).
        """
        q0 = sim.robot.home_q.copy()
        if self.goal_xyz is not None:
            q0[sim.driven_idx] = sim.goal
        res = solve_ik(sim.robot, self.fingertip, xyz, sim.driven, q0=q0)
        if res.error_m > IK_TOL_M:
            return None
        return res.q[sim.driven_idx].copy()

    # ------------------------------------------------------------------ outputs
    def log(self, sim: Simulation, n: int) -> dict[str, np.ndarray]:
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None
        return {"vision_estimate": self.log_est, "vision_ball": self.log_ball,
                "vision_status": self.log_status, "vision_frame": self.log_frame,
                "vision_uv": self.log_uv, "vision_area_px": self.log_area,
                "vision_valid": self.log_valid, "vision_occluded": self.log_occluded}

    def metrics(self, sim: Simulation, result: RunResult) -> dict[str, Any]:
        errs = [float(np.linalg.norm(est - truth)) for _, est, truth, _ in self.frames
                if est is not None]
        q_end = result.log["q"][-1]
        dk = mujoco.MjData(sim.model)
        dk.qpos[sim.robot.qpos_adr] = q_end
        dk.mocap_pos[:] = sim.data.mocap_pos
        mujoco.mj_kinematics(sim.model, dk)
        tip = dk.site_xpos[sim.model.site(self.fingertip).id]
        ball_end = result.log["vision_ball"][-1]
        lost = sum(1 for f in self.frames if not f[3]) - self.hand_frames
        return {
            "ball_estimate_error_m": errs[-1] if errs else None,
            "ball_estimate_rms_m": float(np.sqrt(np.mean(np.square(errs)))) if errs else None,
            "hand_to_ball_m": float(np.linalg.norm(tip - ball_end)),
            "frames_lost": lost,
            "vision": {
                "frames": len(self.frames),
                "frames_lost": lost,
                "frames_own_hand_in_front": self.hand_frames,
                "frames_missed_by_camera": dict(self.missed),
                "rejected": dict(sorted(self.rejected.items())),
                "first_seen_s": self.tracker.first_seen_s,
                "target_lost": self.tracker.report(),
                "lost_at_end": self.tracker.status == LOST,
                "never_seen": self.tracker.status == SEARCHING,
                "goal_updates": self.goal_updates,
                "unreachable_estimates": self.unreachable,
                "final_status": STATUS_NAMES[self.tracker.status],
                "ball_start_m": [float(x) for x in self.start_xyz],
                "ball_end_m": [float(x) for x in self.end_xyz],
            },
        }

    def info(self) -> dict[str, Any]:
        v = self.table
        return {"vision": {"ball_body": BALL_BODY, "ball_radius_m": v["ball_radius_m"],
                           "cameras": dict(self.eye_cam), "width": v["width"],
                           "height": v["height"],
                           "camera_hz": v["camera_hz"], "patch_groups": dict(PATCH_GROUP),
                           "status_names": {str(k): s for k, s in STATUS_NAMES.items()}}}


ADDONS["vision"] = VisionAddon
