"""Synthetic, human-like reaching demonstrations for the experiment of seed §4.2.

The Sensuit recordings of the paper are not public. This module makes a substitute that has
the properties the experiment depends on:

- **Targets**: the 25 points of :meth:`cpsim.robot.Robot.reach_targets` (a vertical plane
  0.65 m in front of the right shoulder, 5 x 5, 20 cm apart), three repetitions each, from
  the robot's relaxed ``home`` posture.
- **Hand path**: the fingertip follows a nearly straight line from its home position to the
  target with the minimum-jerk time course (Flash & Hogan 1985, J. Neurosci. 5:1688), hence a
  bell-shaped speed profile. A bump perpendicular to the line, 4 u (1 - u) in the path
  parameter u, bows the path away from the shoulder by 15 % (sd 1.5 %, direction sd 8 deg)
  of its length: real
  reaches are nearly straight but slightly curved (Atkeson & Hollerbach 1985, J. Neurosci.
  5:2318), and from the hanging home posture an exactly straight path to the high targets
  passes within 0.45 m of the shoulder and would need the shoulder to extend by up to
  0.9 rad before flexing (with the bow: up to about 0.4 rad).
- **Duration**: movement time grows with distance (Fitts-like), 0.5 s + 1.1 s/m, i.e. about
  1.2-2.3 s over the grid with the spread; plus rest before onset and after the end,
  1.7-3 s in total.
- **Variability, seeded**: per trial, movement time (log-normal, 6 %), onset (uniform
  0.15-0.35 s), path curvature (magnitude and direction: about 1.5 cm mid-path on a 1 m
  reach), end posture (end point scattered by 8 mm in the plane, elbow swivel by 3 deg).
- **Redundancy**: the four joints (SFE, SAA, HR, EB) put the fingertip at a 3-D point with
  one degree of freedom left, the elbow's swivel about the shoulder-fingertip axis. Humans
  pick it consistently (Kang, He & Helms Tillery 2005, Exp. Brain Res. 167:352). At the end
  of a reach to a target on a vertical board in front of the subject, the swivel angle
  depends systematically on the target's height and side, over a range of about 25 deg
  (Kang, Shimansky & He 2002, Proc. IEEE EMBS 24). We use the elevation of the elbow above
  its lowest possible position psi = 20 deg + 8 deg (v / 40 cm) - 5 deg (h / 40 cm) (26 deg
  over the grid; raising the elbow for high and ipsilateral targets is our reading of those
  results, the coefficients are ours). Along the path the swivel angle moves from the home
  posture's to the final one with the same minimum-jerk time course, plus an excursion
  A 4u(1-u), A in -90..90 deg chosen to minimise the summed squared joint steps (a 10 deg
  grid, then a bounded scalar search, so that A is continuous in the trial's parameters).
- **Inverse kinematics** is closed-form for this 4-DOF chain (elbow angle from the
  shoulder-fingertip distance, elbow point on its circle from the swivel angle, then SFE, SAA
  from the upper arm direction and HR from the forearm direction); it is checked against
  Pinocchio's forward kinematics of the model, sample by sample.
- **Recording imperfections** (the Sensuit: Hall-effect sensors, 12-bit A/D, 100 Hz, seed
  §4.2.1): Gaussian noise of 0.3 mrad, then quantisation to 12 bits over each joint's range
  (0.6-1.0 mrad steps).

Every DOF moves (:func:`make_trial` redraws a trial in which a DOF's |goal - start| is
below MIN_DISPLACEMENT_RAD = 5 mrad), so the ``cp2001`` policy, which cannot represent a DOF
that returns to its start (seed footnote 1), can fit every trial. SAA and HR change sign
across the grid, so a few targets have small displacements (>= 13 mrad with seed 0); their
weights are large (they encode the path relative to g, and the path there is mostly
excursion), which the report states.

Randomness: each trial draws from ``numpy.random.default_rng([seed, target_index, rep])``, so a
trial is the same whether it is made alone (:func:`demo_for_target`) or with the others, and
the dataset is bit-identical for a seed.
"""

from __future__ import annotations

import csv
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize_scalar

from cpsim.errors import InputError
from cpsim.robot import Robot, load_robot
from cpsim.robots import load_spec

#: The synthetic recording is of the DB's right arm (the seed's robot).
_DB = load_spec("db")
#: The recorded joints, in column order (SFE, SAA, HR, EB).
JOINTS: tuple[str, ...] = _DB.reach_joints("right")
_TIP, _SHOULDER = _DB.site("right_fingertip"), _DB.site("right_shoulder")
#: Sampling rate of the recording [Hz] (Sensuit, seed §4.2.1).
RATE_HZ: float = 100.0
#: Repetitions per target (seed §4.2.1).
N_REPS: int = 3
#: A/D resolution of the recording [bits].
ADC_BITS: int = 12
#: Std. dev. of the sensor noise added before quantisation [rad].
NOISE_RAD: float = 3e-4
#: Movement time = MT_A + MT_B * path length [s, s/m] (Fitts-like growth with distance).
MT_A_S, MT_B_S_PER_M = 0.5, 1.1
#: Log-normal trial-to-trial spread of the movement time (std. dev. of its log).
MT_SPREAD: float = 0.06
#: Rest before the onset: uniform in this range [s].
ONSET_S: tuple[float, float] = (0.15, 0.35)
#: Rest after the end of the movement: uniform in this range [s].
REST_END_S: tuple[float, float] = (0.3, 0.5)
#: Path curvature: peak deviation / path length, mean and std. dev.
CURVATURE_MEAN, CURVATURE_SD = 0.15, 0.015
#: Spread of the curvature's direction about "away from the shoulder" [rad].
CURVATURE_DIR_SD: float = np.deg2rad(8.0)
#: End-point scatter in the target plane (std. dev. per axis) [m].
END_SCATTER_M: float = 0.008
#: Elbow elevation above its lowest position at the target: PSI0 + PSI_V v/0.4 + PSI_H h/0.4.
PSI0_RAD, PSI_V_RAD, PSI_H_RAD = np.deg2rad(20.0), np.deg2rad(8.0), np.deg2rad(-5.0)
#: Candidate excursions of the swivel angle along the path [rad] (see make_trial).
SWIVEL_EXCURSIONS_RAD: np.ndarray = np.deg2rad(np.arange(-90.0, 90.1, 10.0))
#: Criterion for the swivel excursion: "excursion" (summed joint path lengths) or "speed".
SWIVEL_COST: str = "speed"
#: Trial-to-trial spread of the final swivel angle [rad].
PSI_SD_RAD: float = np.deg2rad(3.0)
#: The hand never goes further from the shoulder than this fraction of the arm's length.
MAX_REACH_FRACTION: float = 0.995
#: A DOF must move at least this much [rad] (cp2001 cannot fit a DOF that stays put).
MIN_DISPLACEMENT_RAD: float = 0.005
#: Draws of a trial before giving up on a DOF that does not move (see make_trial).
MAX_DRAWS: int = 20
#: Largest accepted difference between the IK hand position and Pinocchio's FK [m].
FK_CHECK_TOL_M: float = 1e-6


@dataclass(frozen=True)
class ArmGeometry:
    """The right arm's 4-DOF chain in the (unrotated) shoulder frame: world axes at the shoulder.

    upper_m: shoulder to elbow [m]; fore_m: elbow to fingertip with the wrist at 0 [m];
    shoulder: world position of R_SHOULDER at home (3,) [m]; home: (4,) home angles [rad];
    lower, upper: (4,) joint limits [rad]; q_home: (30,) full home posture.
    """

    upper_m: float
    fore_m: float
    shoulder: np.ndarray
    home: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    q_home: np.ndarray = field(repr=False)

    @property
    def reach_m(self) -> float:
        return self.upper_m + self.fore_m


def arm_geometry(robot: Robot) -> ArmGeometry:
    """Read the chain's lengths from the Pinocchio model and check the axes it assumes."""
    m = robot.pin_model
    ids = [m.getJointId(j) for j in JOINTS]
    # SFE, SAA, HR meet at the shoulder; EB sits below it along the upper arm.
    for j in ids[1:3]:
        if np.linalg.norm(m.jointPlacements[j].translation) > 1e-9:
            raise InputError("the arm model changed: SAA/HR are not at the shoulder centre")
    upper = float(np.linalg.norm(m.jointPlacements[ids[3]].translation))
    q = robot.home_q.copy()
    idx = robot.joint_indices(JOINTS)
    q[idx] = 0.0
    elbow = _joint_pos(robot, JOINTS[3], q)
    tip = robot.site_position_pin(_TIP, q)
    fore = float(np.linalg.norm(tip - elbow))
    shoulder = robot.site_position_pin(_SHOULDER, robot.home_q)
    return ArmGeometry(upper_m=upper, fore_m=fore, shoulder=shoulder,
                       home=robot.home_q[idx].copy(), lower=robot.lower[idx].copy(),
                       upper=robot.upper[idx].copy(), q_home=robot.home_q.copy())


def _joint_pos(robot: Robot, joint: str, q: np.ndarray) -> np.ndarray:
    pin.forwardKinematics(robot.pin_model, robot.pin_data, q)
    return robot.pin_data.oMi[robot.pin_model.getJointId(joint)].translation.copy()


# ---------------------------------------------------------------- closed-form kinematics
def _rot_y(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1),
                     np.stack([-s, z, c], -1)], -2)


def _rot_x(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1),
                     np.stack([z, s, c], -1)], -2)


def _rot_z(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1),
                     np.stack([z, z, o], -1)], -2)


def forward(geo: ArmGeometry, q4: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and fingertip positions relative to the shoulder, (T, 3) each, for angles (T, 4).

    Axes of db.xml: SFE about -y, SAA about -x, HR about -z (the upper arm), EB about -y;
    the arm hangs along -z at zero.
    """
    q4 = np.atleast_2d(q4)
    down = np.array([0.0, 0.0, -1.0])
    R = _rot_y(-q4[:, 0]) @ _rot_x(-q4[:, 1]) @ _rot_z(-q4[:, 2])
    elbow = geo.upper_m * (R @ down)
    tip = elbow + geo.fore_m * ((R @ _rot_y(-q4[:, 3])) @ down)
    return elbow, tip


def _unit(x: np.ndarray) -> np.ndarray:
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


#: Reference direction of the swivel angle along a path (never parallel to the shoulder-hand
#: axis in this workspace, unlike gravity at the hanging home posture): down and backwards.
_SWIVEL_REF = _unit(np.array([-1.0, 0.0, -1.0]))


def _circle(geo: ArmGeometry, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre (T, 3) and radius (T,) of the elbow's circle for hand positions p (T, 3), and
    the unit shoulder-hand axis (T, 3)."""
    d = np.linalg.norm(p, axis=-1)
    n = p / d[:, None]
    L1, L2 = geo.upper_m, geo.fore_m
    cos_a = np.clip((L1**2 + d**2 - L2**2) / (2 * L1 * d), -1.0, 1.0)
    return L1 * cos_a[:, None] * n, L1 * np.sqrt(1.0 - cos_a**2), n


def _frame(n: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    u = _unit(ref - np.sum(ref * n, -1, keepdims=True) * n)
    return u, np.cross(n, u)


def swivel_of(geo: ArmGeometry, elbow: np.ndarray, tip: np.ndarray) -> np.ndarray:
    """Swivel angle (T,) [rad] of the elbow about the shoulder-fingertip axis, from _SWIVEL_REF."""
    n = _unit(tip)
    u, w = _frame(n, np.broadcast_to(_SWIVEL_REF, n.shape))
    e = elbow - np.sum(elbow * n, -1, keepdims=True) * n
    return np.arctan2(np.sum(e * w, -1), np.sum(e * u, -1))


def elevation_to_swivel(geo: ArmGeometry, tip: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """Swivel angle (from _SWIVEL_REF) of an elbow raised psi [rad] above its lowest position,
    outwards (to the right of the right arm)."""
    tip = np.atleast_2d(tip)
    n = _unit(tip)
    u_g, _ = _frame(n, np.broadcast_to(np.array([0.0, 0.0, -1.0]), n.shape))
    w_out = np.cross(u_g, n)
    c, R, _ = _circle(geo, tip)
    e = c + R[:, None] * (np.cos(psi)[:, None] * u_g + np.sin(psi)[:, None] * w_out)
    return swivel_of(geo, e, tip)


def inverse(geo: ArmGeometry, tip: np.ndarray, swivel: np.ndarray) -> np.ndarray:
    """Closed-form IK: angles (T, 4) [rad] putting the fingertip at ``tip`` (T, 3, relative to
    the shoulder) with the elbow at swivel angle ``swivel`` (T,) [rad] from _SWIVEL_REF."""
    tip = np.atleast_2d(tip)
    d = np.linalg.norm(tip, axis=-1)
    if np.any(d >= geo.reach_m) or np.any(d <= abs(geo.upper_m - geo.fore_m)):
        raise InputError("a hand position is out of the arm's reach")
    L1, L2 = geo.upper_m, geo.fore_m
    eb = np.arccos(np.clip((d**2 - L1**2 - L2**2) / (2 * L1 * L2), -1.0, 1.0))
    c, R, n = _circle(geo, tip)
    u, w = _frame(n, np.broadcast_to(_SWIVEL_REF, n.shape))
    elbow = c + R[:, None] * (np.cos(swivel)[:, None] * u + np.sin(swivel)[:, None] * w)
    d1 = elbow / L1
    sfe = np.arctan2(d1[:, 0], -d1[:, 2])
    saa = np.arcsin(np.clip(-d1[:, 1], -1.0, 1.0))
    R_sa = _rot_y(-sfe) @ _rot_x(-saa)
    d2 = (tip - elbow) / L2
    d2l = np.einsum("tji,tj->ti", R_sa, d2)
    hr = np.arctan2(-d2l[:, 1], d2l[:, 0])
    return np.stack([sfe, saa, hr, eb], axis=-1)


# ---------------------------------------------------------------- one trial
@dataclass(frozen=True)
class Trial:
    """One recorded reach. t (T,) [s] from 0 at 100 Hz; y (T, 4) recorded angles [rad] (noise,
    12 bits); y_true (T, 4) the angles before the recording's imperfections; hand (T, 3) world
    fingertip path [m]; onset_s and movement_s: rest before the movement and its duration."""

    target_index: int
    label_cm: tuple[float, float]
    point: np.ndarray
    rep: int
    t: np.ndarray
    y: np.ndarray
    y_true: np.ndarray
    hand: np.ndarray
    onset_s: float
    movement_s: float


def _min_jerk_u(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return 10 * x**3 - 15 * x**4 + 6 * x**5


def quantise(y: np.ndarray, lower: np.ndarray, upper: np.ndarray,
             bits: int = ADC_BITS) -> np.ndarray:
    """Round angles (T, n) to ``bits``-bit codes over each joint's range [lower, upper]."""
    levels = 2**bits - 1
    step = (upper - lower) / levels
    code = np.clip(np.round((y - lower) / step), 0, levels)
    return lower + code * step


def _swivel_cost(q: np.ndarray) -> float:
    """Cost of a joint path (T, 4) for the choice of the swivel excursion."""
    if SWIVEL_COST == "speed":
        return float(np.sum(np.diff(q, axis=0) ** 2))
    return float(np.sum(np.abs(np.diff(q, axis=0))))


def make_trial(geo: ArmGeometry, target_index: int, label_cm: tuple[float, float],
               point: np.ndarray, rep: int, seed: int) -> Trial:
    """One trial towards ``point`` (world [m]); randomness from rng([seed, target_index, rep]).

    A draw in which a DOF moves less than MIN_DISPLACEMENT_RAD from start to end (cp2001
    cannot represent it, seed footnote 1) is discarded and drawn again from the same
    generator (at most MAX_DRAWS times), as an experimenter would repeat such a recording.
    """
    rng = np.random.default_rng([int(seed), int(target_index), int(rep)])
    for _ in range(MAX_DRAWS):
        tr = _draw_trial(geo, rng, target_index, label_cm, point, rep)
        if np.all(np.abs(tr.y[-1] - tr.y[0]) >= MIN_DISPLACEMENT_RAD):
            return tr
    disp = np.abs(tr.y[-1] - tr.y[0])
    j = int(np.argmin(disp))
    raise InputError(f"target {tr.label_cm} rep {rep}: {JOINTS[j]} moves only {disp[j]:.4f} rad "
                     f"in {MAX_DRAWS} draws; cp2001 cannot fit it (seed footnote 1)")


def _draw_trial(geo: ArmGeometry, rng: np.random.Generator, target_index: int,
                label_cm: tuple[float, float], point: np.ndarray, rep: int) -> Trial:
    h, v = float(label_cm[0]) / 100.0, float(label_cm[1]) / 100.0
    _, tip0 = forward(geo, geo.home[None, :])
    p0 = tip0[0]
    # End point: the target, scattered in its plane (y, z).
    p1 = np.asarray(point, float) - geo.shoulder
    p1 = p1 + np.array([0.0, *rng.normal(0.0, END_SCATTER_M, 2)])
    length = float(np.linalg.norm(p1 - p0))
    movement = (MT_A_S + MT_B_S_PER_M * length) * float(np.exp(rng.normal(0.0, MT_SPREAD)))
    onset = float(rng.uniform(*ONSET_S))
    rest = float(rng.uniform(*REST_END_S))
    # Curvature: a bump perpendicular to the line, mostly upwards and outwards.
    kappa = max(0.0, float(rng.normal(CURVATURE_MEAN, CURVATURE_SD)))
    ang = float(rng.normal(0.0, CURVATURE_DIR_SD))
    psi = PSI0_RAD + PSI_V_RAD * v / 0.4 + PSI_H_RAD * h / 0.4 + float(rng.normal(0.0, PSI_SD_RAD))

    line = (p1 - p0) / length
    # Away from the shoulder: where the straight line passes closest to it.
    mid = 0.5 * (p0 + p1)
    a = _unit(mid - (mid @ line) * line)
    b = np.cross(line, a)
    bump_dir = np.cos(ang) * a + np.sin(ang) * b

    n = int(round((onset + movement + rest) * RATE_HZ)) + 1
    t = np.arange(n) / RATE_HZ
    u = _min_jerk_u((t - onset) / movement)
    tip = p0 + np.outer(u, p1 - p0) + np.outer(4 * u * (1 - u), kappa * length * bump_dir)
    dist = np.linalg.norm(tip, axis=-1)
    far = dist > MAX_REACH_FRACTION * geo.reach_m
    tip[far] *= (MAX_REACH_FRACTION * geo.reach_m / dist[far])[:, None]

    elbow0, _ = forward(geo, geo.home[None, :])
    sw0 = float(swivel_of(geo, elbow0, tip0)[0])
    sw1 = float(elevation_to_swivel(geo, tip[-1], np.array([psi]))[0])
    dsw = (sw1 - sw0 + np.pi) % (2 * np.pi) - np.pi
    # Along the path the swivel angle goes from the home posture's to the final one; an
    # extra excursion A 4u(1-u) is chosen to minimise the squared joint speeds (a smoothness /
    # effort criterion in the spirit of Kang et al. 2005's minimum work), within the limits.
    bump = 4 * u * (1 - u)

    def path(amp: float) -> np.ndarray:
        return inverse(geo, tip, sw0 + dsw * u + amp * bump)

    def cost(amp: float) -> float:
        q = path(amp)
        over = np.maximum(q - geo.upper, 0.0) + np.maximum(geo.lower - q, 0.0)
        return _swivel_cost(q) + 1e3 * float(np.sum(over))

    # Coarse grid for the basin, then a bounded scalar search inside it: the choice must be
    # continuous in the trial's parameters (a grid alone makes repetitions jump between
    # neighbouring candidates).
    grid = SWIVEL_EXCURSIONS_RAD
    costs = [cost(float(a)) for a in grid]
    k = int(np.argmin(costs))
    step = float(grid[1] - grid[0]) if len(grid) > 1 else 0.0
    amp = float(grid[k])
    if step > 0.0:
        sol = minimize_scalar(cost, bounds=(amp - step, amp + step), method="bounded",
                              options={"xatol": 1e-4})
        if sol.fun <= costs[k]:
            amp = float(sol.x)
    y_true = path(amp)
    # The first samples are the home posture exactly (up to the IK's rounding).
    y_true[u == 0.0] = geo.home
    if np.any(y_true < geo.lower - 1e-9) or np.any(y_true > geo.upper + 1e-9):
        raise InputError(f"target {label_cm} rep {rep}: the human-like posture leaves the "
                         "joint limits")
    noisy = y_true + rng.normal(0.0, NOISE_RAD, y_true.shape)
    y = quantise(noisy, geo.lower, geo.upper)
    return Trial(target_index=int(target_index), label_cm=(float(label_cm[0]), float(label_cm[1])),
                 point=np.asarray(point, float).copy(), rep=int(rep), t=t, y=y, y_true=y_true,
                 hand=tip + geo.shoulder, onset_s=onset, movement_s=movement)


# ---------------------------------------------------------------- the dataset
@dataclass(frozen=True)
class Dataset:
    """All trials, ordered by target index (5 iv + ih, see ``reach_targets``) then repetition."""

    trials: tuple[Trial, ...]
    labels_cm: np.ndarray
    points: np.ndarray
    seed: int
    joints: tuple[str, ...] = JOINTS
    rate_hz: float = RATE_HZ

    def by_target(self, index: int) -> list[Trial]:
        return [tr for tr in self.trials if tr.target_index == index]

    def target_index(self, label_cm: tuple[float, float]) -> int:
        d = np.abs(self.labels_cm - np.asarray(label_cm, float)).sum(axis=1)
        i = int(np.argmin(d))
        if d[i] > 1e-6:
            raise InputError(f"no target {tuple(label_cm)}; targets are h, v in "
                             "{-40, -20, 0, 20, 40} cm")
        return i


_ROBOT_CACHE: dict[str, Any] = {}


def _geometry(robot: Robot | None = None) -> tuple[Robot, ArmGeometry]:
    if robot is None:
        if "robot" not in _ROBOT_CACHE:
            r = load_robot()
            _ROBOT_CACHE["robot"] = r
            _ROBOT_CACHE["geo"] = arm_geometry(r)
        return _ROBOT_CACHE["robot"], _ROBOT_CACHE["geo"]
    return robot, arm_geometry(robot)


def check_fk(robot: Robot, trial: Trial, stride: int = 1) -> float:
    """Largest distance [m] between the trial's hand path and Pinocchio's FK of y_true."""
    q = robot.home_q.copy()
    idx = robot.joint_indices(JOINTS)
    worst = 0.0
    for k in range(0, len(trial.t), stride):
        q[idx] = trial.y_true[k]
        p = robot.site_position_pin(_TIP, q)
        worst = max(worst, float(np.linalg.norm(p - trial.hand[k])))
    return worst


def make_dataset(seed: int = 0, targets: list[int] | None = None, robot: Robot | None = None,
                 fk_stride: int = 10) -> Dataset:
    """The synthetic recording: N_REPS trials per target (all 25 unless ``targets`` lists
    indices). Checks every ``fk_stride``-th sample against Pinocchio's FK."""
    robot, geo = _geometry(robot)
    labels, points = robot.reach_targets()
    idx = range(len(labels)) if targets is None else targets
    trials = []
    for i in idx:
        for rep in range(N_REPS):
            tr = make_trial(geo, i, (labels[i, 0], labels[i, 1]), points[i], rep, seed)
            if fk_stride:
                err = check_fk(robot, tr, fk_stride)
                if err > FK_CHECK_TOL_M:
                    raise InputError(f"closed-form IK disagrees with Pinocchio by {err:.2e} m")
            trials.append(tr)
    return Dataset(trials=tuple(trials), labels_cm=labels.copy(), points=points.copy(),
                   seed=int(seed))


def demo_for_target(label_cm: tuple[float, float], rep: int = 0, seed: int = 0, *,
                    recorded: bool = True) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """A human-like demo towards the grid target ``label_cm`` = (h, v) [cm], from home.

    Returns t (T,) [s] at 100 Hz, y (T, 4) angles [rad] of SFE, SAA, HR, EB, and the joint
    names. Identical to trial (target, rep) of ``make_dataset(seed)``: with ``recorded`` the
    recording (noise, 12 bits; its first sample is home to within 1.5 mrad), else the clean
    angles (first sample exactly the home posture).
    """
    robot, geo = _geometry()
    labels, points = robot.reach_targets()
    d = np.abs(labels - np.asarray(label_cm, float)).sum(axis=1)
    i = int(np.argmin(d))
    if d[i] > 1e-6:
        raise InputError(f"no target {tuple(label_cm)}; targets are h, v in "
                         "{-40, -20, 0, 20, 40} cm")
    if not (isinstance(rep, int) and rep >= 0):
        raise InputError(f"rep must be a non-negative integer, got {rep!r}")
    tr = make_trial(geo, i, (labels[i, 0], labels[i, 1]), points[i], rep, seed)
    return tr.t.copy(), (tr.y if recorded else tr.y_true).copy(), list(JOINTS)


# ---------------------------------------------------------------- files
def save_dataset(ds: Dataset, path: str | Path) -> tuple[Path, Path]:
    """Write ``<stem>.npz`` and ``<stem>.csv`` (see docs/reaching.md for the format)."""
    path = Path(path)
    stem = path.with_suffix("") if path.suffix.lower() in (".npz", ".csv") else path
    stem.parent.mkdir(parents=True, exist_ok=True)
    npz, csvp = stem.with_suffix(".npz"), stem.with_suffix(".csv")
    lengths = np.array([len(tr.t) for tr in ds.trials])
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    np.savez_compressed(
        npz,
        joints=np.array(ds.joints),
        rate_hz=np.array(ds.rate_hz),
        seed=np.array(ds.seed),
        offsets=offsets,
        t=np.concatenate([tr.t for tr in ds.trials]),
        y=np.concatenate([tr.y for tr in ds.trials]),
        y_true=np.concatenate([tr.y_true for tr in ds.trials]),
        hand_xyz=np.concatenate([tr.hand for tr in ds.trials]),
        target_index=np.array([tr.target_index for tr in ds.trials]),
        target_cm=np.array([tr.label_cm for tr in ds.trials]),
        target_xyz=np.array([tr.point for tr in ds.trials]),
        rep=np.array([tr.rep for tr in ds.trials]),
        onset_s=np.array([tr.onset_s for tr in ds.trials]),
        movement_s=np.array([tr.movement_s for tr in ds.trials]),
        grid_cm=ds.labels_cm,
        grid_xyz=ds.points,
    )
    with csvp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["trial", "target_index", "target_h_cm", "target_v_cm", "target_x_m",
                    "target_y_m", "target_z_m", "rep", "t_s", *ds.joints])
        for k, tr in enumerate(ds.trials):
            head = [k, tr.target_index, f"{tr.label_cm[0]:g}", f"{tr.label_cm[1]:g}",
                    *(f"{x:.6f}" for x in tr.point), tr.rep]
            for ti, yi in zip(tr.t, tr.y, strict=True):
                w.writerow([*head, f"{ti:.2f}", *(f"{x:.9f}" for x in yi)])
    return npz, csvp


def load_dataset(path: str | Path) -> Dataset:
    """Read a dataset NPZ written by :func:`save_dataset`."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such dataset file")
    try:
        with np.load(path, allow_pickle=False) as z:
            off = z["offsets"]
            trials = []
            for k in range(len(off) - 1):
                a, b = int(off[k]), int(off[k + 1])
                trials.append(Trial(
                    target_index=int(z["target_index"][k]),
                    label_cm=tuple(float(x) for x in z["target_cm"][k]),  # type: ignore[arg-type]
                    point=z["target_xyz"][k].copy(), rep=int(z["rep"][k]), t=z["t"][a:b].copy(),
                    y=z["y"][a:b].copy(), y_true=z["y_true"][a:b].copy(),
                    hand=z["hand_xyz"][a:b].copy(), onset_s=float(z["onset_s"][k]),
                    movement_s=float(z["movement_s"][k])))
            return Dataset(trials=tuple(trials), labels_cm=z["grid_cm"].copy(),
                           points=z["grid_xyz"].copy(), seed=int(z["seed"]),
                           joints=tuple(str(j) for j in z["joints"]), rate_hz=float(z["rate_hz"]))
    except (KeyError, OSError, ValueError, IndexError, EOFError, zipfile.BadZipFile,
            zlib.error) as e:
        msg = " ".join(str(e).split())[:120]
        raise InputError(f"{path}: not a cpsim reaching dataset ({type(e).__name__}: {msg}); "
                         "allowed: an NPZ written by cpsim dataset") from None
