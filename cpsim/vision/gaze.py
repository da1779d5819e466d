"""A small gaze controller: eyes and neck turn to keep the ball near the image centres.

Each camera frame, each eye turns by a fraction ``eye_gain`` of the angle between its optical
axis and the ball (from the detection's pixel offset, or from the current estimate projected
into that eye when the eye does not see the ball). The neck slowly takes over the eyes' common
pan and tilt (time constant ``1 / neck_rate`` [s]) so that the eyes stay near the middle of
their range, as human eye-head coordination does. The result is a posture target for the
undriven joints; ``step`` moves the held posture towards it at bounded joint speeds so that the
computed-torque controller never sees a step.

Sign conventions of the model (models/db): R_EP/L_EP (axis +z) and B_HR (+z) turn left when
positive; R_ET/L_ET (axis -y) tilt up when positive; B_HN (+y) nods down when positive.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cpsim.robot import Robot


@dataclass
class GazeController:
    """eye_gain: fraction of an eye's angular error removed per frame; neck_rate [1/s]:
    rate at which the neck takes over the eyes' mean angles; eye_speed, neck_speed [rad/s]:
    speed limits of the held posture."""

    robot: Robot
    eye_gain: float = 0.7
    neck_rate: float = 2.0
    eye_speed: float = 4.0
    neck_speed: float = 1.0

    def __post_init__(self) -> None:
        ix, spec = self.robot.joint_index, self.robot.spec
        # robot.toml roles: eyes = (right pan, right tilt, left pan, left tilt), neck = (nod,
        # tilt, rotation).
        r_pan, r_tilt, l_pan, l_tilt = spec.joints_of("eyes")
        nod, roll, yaw = spec.joints_of("neck")
        self.pan = {"right": ix(r_pan), "left": ix(l_pan)}
        self.tilt = {"right": ix(r_tilt), "left": ix(l_tilt)}
        self.nod, self.roll, self.yaw = ix(nod), ix(roll), ix(yaw)
        self.eyes = np.array([*self.pan.values(), *self.tilt.values()])
        self.neck = np.array([self.nod, self.yaw])
        self.lower, self.upper = self.robot.lower, self.robot.upper

    def frame(self, target: np.ndarray, errors: dict[str, tuple[float, float] | None],
              dt_frame: float) -> np.ndarray:
        """New posture target (30,) from the current one and each eye's angular error
        (right [rad], down [rad]), or None for an eye with nothing to look at."""
        t = target.copy()
        for eye, err in errors.items():
            if err is None:
                continue
            right, down = err
            t[self.pan[eye]] -= self.eye_gain * right
            t[self.tilt[eye]] -= self.eye_gain * down
        mean_pan = 0.5 * (t[self.pan["right"]] + t[self.pan["left"]])
        mean_tilt = 0.5 * (t[self.tilt["right"]] + t[self.tilt["left"]])
        k = min(1.0, self.neck_rate * dt_frame)
        # The neck turns by k of the eyes' mean angle and the eyes give the same back, so the
        # gaze direction is (to first order) unchanged by the hand-over.
        t[self.yaw] += k * mean_pan
        t[self.nod] -= k * mean_tilt
        for eye in ("right", "left"):
            t[self.pan[eye]] -= k * mean_pan
            t[self.tilt[eye]] -= k * mean_tilt
        return np.clip(t, self.lower, self.upper)

    def step(self, held: np.ndarray, target: np.ndarray, dt: float) -> np.ndarray:
        """The held posture moved towards the target at the speed limits, (30,)."""
        out = held.copy()
        for idx, speed in ((self.eyes, self.eye_speed), (self.neck, self.neck_speed)):
            delta = np.clip(target[idx] - held[idx], -speed * dt, speed * dt)
            out[idx] = held[idx] + delta
        return out


def look_at(robot: Robot, q: np.ndarray, point: np.ndarray, cam_ids: dict[str, int],
            gaze: GazeController | None = None, iters: int = 60) -> np.ndarray:
    """Posture (30,) from ``q`` with eyes and neck turned so both eyes fixate ``point``.

    Iterates the gaze controller on the model's kinematics (a scratch MjData) with a full
    hand-over to the neck at every iteration; used to start a run looking at the workspace.
    """
    import mujoco

    from cpsim.vision.cameras import camera_at

    g = gaze or GazeController(robot)
    m = robot.mj_model
    d = mujoco.MjData(m)
    out = np.array(q, dtype=float)
    for _ in range(iters):
        d.qpos[robot.qpos_adr] = out
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)
        errors: dict[str, tuple[float, float] | None] = {}
        for eye, cid in cam_ids.items():
            cam = camera_at(m, d, cid, 2, 2)
            u, v, depth = cam.project(point)
            errors[eye] = None if depth <= 0 else cam.angles(u, v)
        out = g.frame(out, errors, dt_frame=1.0 / g.neck_rate if g.neck_rate > 0 else 0.0)
    return out


#: Fixation points of the search scan, as offsets (to the left, up) [m] from the middle
#: of the reaching workspace in its plane: a ring over the workspace turning the eyes only
#: (fast saccades), then a wider ring beyond its edges with the neck.
SCAN_OFFSETS_M: tuple[tuple[float, float], ...] = (
    (0.0, 0.3), (0.3, 0.3), (0.3, 0.0), (0.3, -0.3), (0.0, -0.3), (-0.3, -0.3),
    (-0.3, 0.0), (-0.3, 0.3))
SCAN_WIDE_OFFSETS_M: tuple[tuple[float, float], ...] = (
    (0.0, 0.5), (0.5, 0.0), (0.0, -0.5), (-0.5, 0.0))
#: A scan posture counts as reached when every eye and neck joint is this close [rad].
SCAN_REACHED_RAD = 0.01
#: Camera frames the gaze dwells at each scan point once it is there.
SCAN_DWELL_FRAMES = 2


class ScanPattern:
    """The search of a ball that is not seen: gaze postures over the workspace, in turn.

    The postures fixate ``SCAN_OFFSETS_M`` around ``centre`` (world, (3,)) with eyes and neck
    (``look_at``); ``next_target(held)`` gives the posture to go to, advancing to the next
    point once the held posture is there and has dwelt ``SCAN_DWELL_FRAMES`` frames.
    """

    def __init__(self, robot: Robot, q: np.ndarray, centre: np.ndarray,
                 cam_ids: dict[str, int], gaze: GazeController):
        self.gaze = gaze
        self.eyes_only = eyes_only = GazeController(robot, neck_rate=0.0)
        self.postures = [look_at(robot, q, np.asarray(centre) + np.array([0.0, h, v]),
                                 cam_ids, g, iters=30)
                         for offsets, g in ((SCAN_OFFSETS_M, eyes_only),
                                            (SCAN_WIDE_OFFSETS_M, gaze))
                         for h, v in offsets]
        self.base = list(self.postures)
        self.index, self.dwell = 0, 0
        self._joints = np.concatenate([gaze.eyes, gaze.neck])

    def restart(self, held: np.ndarray, first: np.ndarray | None = None) -> None:
        """Start again: from ``first`` (e.g. looking where the ball was last seen), which
        then comes back after every round, or else from the point nearest to the gaze."""
        if first is not None:
            self.postures = [first, *self.base]
            self.index = 0
        else:
            self.postures = list(self.base)
            d = [np.abs(p[self._joints] - held[self._joints]).max() for p in self.postures]
            self.index = int(np.argmin(d))
        self.dwell = 0

    def next_target(self, held: np.ndarray) -> np.ndarray:
        target = self.postures[self.index]
        if np.abs(target[self._joints] - held[self._joints]).max() <= SCAN_REACHED_RAD:
            self.dwell += 1
            if self.dwell > SCAN_DWELL_FRAMES:
                self.index, self.dwell = (self.index + 1) % len(self.postures), 0
                target = self.postures[self.index]
        return target.copy()
