"""Write models/db/db.xml from de Leva (1996) segment parameters.

Run from the repository root: ``python models/db/generate.py``. The numbers and their
sources are explained in models/db/README.md; this script is the arithmetic.

Body frames: at the zero pose every body frame is aligned with the world
(x forward, y to the robot's left, z up); segments hang along -z (limbs) or rise along +z
(trunk, head). Inertias are therefore diagonal in the body frame.
"""

from __future__ import annotations

from pathlib import Path

OUT = Path(__file__).with_name("db.xml")

#: de Leva (1996) male reference: stature [m] and body mass [kg] of the tables.
DELEVA_STATURE_M = 1.741
#: Our robot: stature [m] and total mass [kg].
STATURE_M = 2.0
MASS_KG = 80.0
#: Uniform length scale from de Leva's reference man to the robot.
S = STATURE_M / DELEVA_STATURE_M
#: Extra length factor on upper arm and forearm so that all 25 reaching targets are reachable.
ARM_FACTOR = 1.08
#: Feet clear the floor by this much [m] at the zero pose.
FOOT_CLEARANCE_M = 0.02

# de Leva (1996), Table 4, males: length [mm], mass [% body mass], CoM [% length from the
# proximal (cranial) endpoint], radii of gyration [% length] about the segment's sagittal
# (antero-posterior, our x), transverse (medio-lateral, our y) and longitudinal (our z) axes.
DELEVA = {
    "head": (242.9, 6.94, 59.76, 36.2, 37.6, 31.2),  # vertex -> cervicale (CoM from vertex)
    "upt": (242.1, 15.96, 50.66, 50.5, 32.0, 46.5),  # cervicale -> xiphion
    "mpt": (215.5, 16.33, 45.02, 48.2, 38.3, 46.8),  # xiphion -> omphalion
    "lpt": (145.7, 11.17, 61.15, 61.5, 55.1, 58.7),  # omphalion -> hip joint centres
    "upper_arm": (281.7, 2.71, 57.72, 28.5, 26.9, 15.8),  # shoulder -> elbow joint centre
    "forearm": (268.9, 1.62, 45.74, 27.6, 26.5, 12.1),  # elbow -> wrist (stylion)
    "hand": (86.2, 0.61, 79.00, 62.8, 51.3, 40.1),  # wrist -> 3rd metacarpale
    "thigh": (422.2, 14.16, 40.95, 32.9, 32.9, 14.9),  # hip -> knee joint centre
    "shank": (434.0, 4.33, 44.59, 25.5, 24.9, 10.3),  # knee -> lateral malleolus
    "foot": (258.1, 1.37, 44.15, 25.7, 24.5, 12.4),  # heel -> toe tip (long axis = x)
}
#: Winter (2009), Fig. 4.1: hand length wrist -> fingertip = 0.108 H.
HAND_LENGTH_M = 0.108 * STATURE_M
#: Shoulder (glenohumeral) centre below cervicale [m] and lateral offset [m] (de Leva
#: reference man: ~100 mm and ~175 mm, scaled).
SHOULDER_DROP_M = 0.100 * S
SHOULDER_HALF_WIDTH_M = 0.175 * S
#: Hip joint centres lateral offset [m] (~88 mm, scaled).
HIP_HALF_WIDTH_M = 0.088 * S
#: Lateral malleolus height above the sole [m] (de Leva: stature minus the segment chain).
ANKLE_HEIGHT_M = (1741.0 - 242.9 - 242.1 - 215.5 - 145.7 - 422.2 - 434.0) / 1000.0 * S
#: Eyes: interpupillary distance [m] (a stereo pair ~6.5 cm apart), height above cervicale, forward.
EYE_IPD_M = 0.065
EYE_UP_M = 0.165
EYE_FWD_M = 0.105

#: Masses [kg] of the actuator housings between the hinges of a multi-axis joint; each is
#: taken out of the segment named beside it so that the segment totals stay de Leva's.
HOUSING = {
    "torso": 0.3,
    "head": 0.1,
    "upper_arm": 0.15,
    "forearm": 0.05,
    "thigh": 0.3,
    "eye": 0.01,
}
#: Mass of one eye (camera + tilt stage) [kg], taken out of the head.
EYE_MASS_KG = 0.02

# (range [rad], torque limit [N m], armature [kg m^2], damping [N m s/rad]) per joint kind.
JOINT = {
    "B_TFE": ((-0.50, 1.00), 300.0, 0.05, 2.0),
    "B_TAA": ((-0.50, 0.50), 300.0, 0.05, 2.0),
    "B_TR": ((-0.80, 0.80), 150.0, 0.05, 2.0),
    "B_HN": ((-0.90, 0.90), 40.0, 0.005, 0.2),
    "B_HT": ((-0.60, 0.60), 40.0, 0.005, 0.2),
    "B_HR": ((-1.20, 1.20), 20.0, 0.005, 0.2),
    "EP": ((-0.80, 0.80), 1.0, 1e-4, 0.002),
    "ET": ((-0.60, 0.60), 1.0, 1e-4, 0.002),
    "SFE": ((-1.00, 3.10), 150.0, 0.02, 0.5),
    "SAA": ((-0.90, 3.00), 150.0, 0.02, 0.5),
    "HR": ((-1.60, 1.60), 80.0, 0.01, 0.3),
    "EB": ((0.00, 2.60), 80.0, 0.01, 0.3),
    "WR": ((-1.60, 1.60), 20.0, 0.002, 0.05),
    "WFE": ((-1.20, 1.20), 20.0, 0.002, 0.05),
    "WAA": ((-0.40, 0.60), 20.0, 0.002, 0.05),
    "HFE": ((-0.50, 2.00), 300.0, 0.05, 2.0),
    "HAA": ((-0.50, 0.80), 300.0, 0.05, 2.0),
    "KFE": ((0.00, 2.40), 200.0, 0.03, 1.0),
}


def seg(name: str, length_factor: float = 1.0):
    """(length [m], mass [kg], com from proximal [m], (rx, ry, rz) radii of gyration [m])."""
    l_mm, m_pct, com_pct, r_sag, r_tra, r_lon = DELEVA[name]
    length = l_mm / 1000.0 * S * length_factor
    return (
        length,
        m_pct / 100.0 * MASS_KG,
        com_pct / 100.0 * length,
        (r_sag / 100.0 * length, r_tra / 100.0 * length, r_lon / 100.0 * length),
    )


def diag(mass: float, r: tuple[float, float, float]) -> tuple[float, float, float]:
    return tuple(mass * ri * ri for ri in r)


def combine(parts):
    """Combine point masses with diagonal inertias (mass, com (3,), I (3,)) -> same."""
    m = sum(p[0] for p in parts)
    c = [sum(p[0] * p[1][k] for p in parts) / m for k in range(3)]
    inertia = [0.0, 0.0, 0.0]
    for mi, ci, ii in parts:
        d = [ci[k] - c[k] for k in range(3)]
        inertia[0] += ii[0] + mi * (d[1] ** 2 + d[2] ** 2)
        inertia[1] += ii[1] + mi * (d[0] ** 2 + d[2] ** 2)
        inertia[2] += ii[2] + mi * (d[0] ** 2 + d[1] ** 2)
    # Off-diagonal products vanish because every part's CoM lies in the x-z plane of the body.
    return m, c, inertia


def housing_inertia(mass: float, radius: float) -> tuple[float, float, float]:
    i = 0.4 * mass * radius * radius  # solid sphere
    return (i, i, i)


def f(x: float) -> str:
    s = f"{x:.6g}"
    return "0" if s in ("-0", "0") else s


def v(*xs: float) -> str:
    return " ".join(f(x) for x in xs)


class W:
    def __init__(self) -> None:
        self.lines: list[str] = []
        self.depth = 0

    def line(self, s: str) -> None:
        self.lines.append("  " * self.depth + s if s else "")

    def open(self, s: str) -> None:
        self.line(s)
        self.depth += 1

    def close(self, tag: str) -> None:
        self.depth -= 1
        self.line(f"</{tag}>")


def inertial(w: W, mass: float, com, inertia) -> None:
    w.line(f'<inertial pos="{v(*com)}" mass="{f(mass)}" diaginertia="{v(*inertia)}"/>')


def joint(w: W, name: str, kind: str, axis) -> None:
    w.line(f'<joint name="{name}" class="{kind}" axis="{v(*axis)}"/>')


def housing(w: W, name: str, mass: float, radius: float, jname: str, kind: str, axis, pos):
    w.open(f'<body name="{name}" pos="{v(*pos)}">')
    inertial(w, mass, (0, 0, 0), housing_inertia(mass, radius))
    joint(w, jname, kind, axis)
    w.line(f'<geom class="visual_joint" size="{f(radius)}"/>')


def build() -> str:  # noqa: C901 - a straight-line description of the body tree
    w = W()
    lpt = seg("lpt")
    mpt = seg("mpt")
    upt = seg("upt")
    head = seg("head")
    ua = seg("upper_arm", ARM_FACTOR)
    fa = seg("forearm", ARM_FACTOR)
    hand = seg("hand")
    thigh = seg("thigh")
    shank = seg("shank")
    foot = seg("foot")
    z_root = thigh[0] + shank[0] + ANKLE_HEIGHT_M + FOOT_CLEARANCE_M

    w.line('<mujoco model="db">')
    w.depth += 1
    w.line('<compiler angle="radian" autolimits="true"/>')
    w.line("")
    w.open("<default>")
    w.open('<default class="db">')
    w.line('<joint type="hinge" limited="true"/>')
    w.line('<motor ctrllimited="true"/>')
    w.line('<site group="4" size="0.01" rgba="1 0.3 0.1 1"/>')
    w.open('<default class="visual">')
    w.line('<geom contype="0" conaffinity="0" group="2" density="0" rgba="0.75 0.77 0.8 1"/>')
    w.open('<default class="visual_joint">')
    w.line('<geom type="sphere" rgba="0.25 0.27 0.3 1"/>')
    w.close("default")
    w.open('<default class="visual_eye">')
    w.line('<geom type="sphere" rgba="0.95 0.95 0.95 1"/>')
    w.close("default")
    w.close("default")
    w.open('<default class="collision">')
    # Robot geoms: contype bit 2, conaffinity 0 -> never collide with each other; a prop
    # collides with the robot while its conaffinity has bit 2 (see README, "Contacts").
    w.line('<geom contype="2" conaffinity="0" group="3" density="0" condim="3" '
           'rgba="0.4 0.55 0.8 0.5"/>')
    w.close("default")
    for kind, (rng, tau, arm, damp) in JOINT.items():
        w.open(f'<default class="{kind}">')
        w.line(f'<joint range="{v(*rng)}" armature="{f(arm)}" damping="{f(damp)}"/>')
        w.line(f'<motor ctrlrange="{v(-tau, tau)}"/>')
        w.close("default")
    w.close("default")
    w.close("default")
    w.line("")
    w.open("<worldbody>")
    # ---- pelvis (fixed to the stand) ----
    w.open(f'<body name="pelvis" childclass="db" pos="0 0 {f(z_root)}">')
    # LPT: omphalion at +L, hip centres at 0; CoM 61.15 % of L below omphalion.
    inertial(w, lpt[1], (0, 0, lpt[0] - lpt[2]), diag(lpt[1], lpt[3]))
    w.line(f'<geom class="visual" type="box" size="0.1 {f(HIP_HALF_WIDTH_M + 0.06)} '
           f'{f(lpt[0] / 2 + 0.02)}" pos="0 0 {f(lpt[0] / 2)}"/>')
    w.line(f'<geom class="collision" type="box" size="0.1 {f(HIP_HALF_WIDTH_M + 0.06)} '
           f'{f(lpt[0] / 2 + 0.02)}" pos="0 0 {f(lpt[0] / 2)}"/>')
    # ---- trunk: B_TFE, B_TAA, B_TR at the omphalion ----
    h = HOUSING["torso"]
    housing(w, "torso_fe", h, 0.06, "B_TFE", "B_TFE", (0, 1, 0), (0, 0, lpt[0]))
    housing(w, "torso_aa", h, 0.06, "B_TAA", "B_TAA", (1, 0, 0), (0, 0, 0))
    w.open('<body name="torso">')
    # MPT (omphalion -> xiphion) and UPT (xiphion -> cervicale), CoM from the cranial end.
    z_mpt = mpt[0] - mpt[2]
    z_upt = mpt[0] + upt[0] - upt[2]
    m_t, c_t, i_t = combine([
        (mpt[1], (0, 0, z_mpt), diag(mpt[1], mpt[3])),
        (upt[1], (0, 0, z_upt), diag(upt[1], upt[3])),
    ])
    m_t -= 2 * h
    i_t = [x * m_t / (m_t + 2 * h) for x in i_t]
    inertial(w, m_t, c_t, i_t)
    joint(w, "B_TR", "B_TR", (0, 0, 1))
    l_trunk = mpt[0] + upt[0]
    for cls in ("visual", "collision"):
        w.line(f'<geom class="{cls}" type="box" size="0.12 {f(SHOULDER_HALF_WIDTH_M - 0.02)} '
               f'{f(l_trunk / 2)}" pos="0 0 {f(l_trunk / 2)}"/>')
    # ---- neck and head ----
    hh = HOUSING["head"]
    housing(w, "neck_fe", hh, 0.04, "B_HN", "B_HN", (0, 1, 0), (0, 0, l_trunk))
    housing(w, "neck_aa", hh, 0.04, "B_HT", "B_HT", (1, 0, 0), (0, 0, 0))
    w.open('<body name="head">')
    m_h = head[1] - 2 * hh - 2 * (EYE_MASS_KG + HOUSING["eye"])
    i_h = diag(m_h, head[3])
    inertial(w, m_h, (0, 0, head[0] - head[2]), i_h)
    joint(w, "B_HR", "B_HR", (0, 0, 1))
    w.line(f'<geom class="visual" type="capsule" size="0.055" fromto="0 0 0 0 0 {f(0.06 * S)}"/>')
    # The face is at x = 0.1: the eyes (x = 0.105, radius 0.015) stand out of it, so the eye
    # cameras are outside the head.
    w.line(f'<geom class="visual" type="ellipsoid" size="0.1 0.085 0.12" '
           f'pos="0 0 {f(head[0] - 0.12)}"/>')
    w.line(f'<geom class="collision" type="sphere" size="0.11" pos="0 0 {f(head[0] - 0.12)}"/>')
    for side, sy in (("R", -1.0), ("L", 1.0)):
        s = side.lower()
        he = HOUSING["eye"]
        housing(w, f"{s}_eye_pan", he, 0.012, f"{side}_EP", "EP", (0, 0, 1),
                (EYE_FWD_M, sy * EYE_IPD_M / 2, EYE_UP_M))
        w.open(f'<body name="{s}_eye">')
        inertial(w, EYE_MASS_KG, (0, 0, 0), housing_inertia(EYE_MASS_KG, 0.015))
        # Positive tilt looks up.
        joint(w, f"{side}_ET", "ET", (0, -1, 0))
        w.line('<geom class="visual_eye" size="0.015"/>')
        w.line('<geom class="visual" type="cylinder" size="0.007 0.002" pos="0.0145 0 0" '
               'zaxis="1 0 0" rgba="0.05 0.05 0.05 1"/>')
        # MuJoCo cameras look along their -z with +y up: this one looks along the body's +x.
        w.line(f'<camera name="{s}_eye_cam" pos="0.016 0 0" xyaxes="0 -1 0 0 0 1" fovy="60"/>')
        w.close("body")
        w.close("body")
    w.close("body")  # head
    w.close("body")
    w.close("body")
    # ---- arms ----
    for side, sy in (("R", -1.0), ("L", 1.0)):
        s = side.lower()
        hs = HOUSING["upper_arm"]
        sh_pos = (0, sy * SHOULDER_HALF_WIDTH_M, l_trunk - SHOULDER_DROP_M)
        # Positive SFE: flexion (arm forward); positive SAA: abduction (arm away from the
        # body); positive HR: external rotation; positive EB: elbow flexion.
        housing(w, f"{s}_shoulder_fe", hs, 0.05, f"{side}_SFE", "SFE", (0, -1, 0), sh_pos)
        w.line(f'<site name="{s}_shoulder_site" size="0.02"/>')
        housing(w, f"{s}_shoulder_aa", hs, 0.05, f"{side}_SAA", "SAA", (sy, 0, 0), (0, 0, 0))
        w.open(f'<body name="{s}_upper_arm">')
        m_ua = ua[1] - 2 * hs
        inertial(w, m_ua, (0, 0, -ua[2]), diag(m_ua, ua[3]))
        joint(w, f"{side}_HR", "HR", (0, 0, sy))
        for cls in ("visual", "collision"):
            w.line(f'<geom class="{cls}" type="capsule" size="0.045" '
                   f'fromto="0 0 -0.04 0 0 {f(-ua[0] + 0.03)}"/>')
        w.open(f'<body name="{s}_forearm" pos="0 0 {f(-ua[0])}">')
        hf = HOUSING["forearm"]
        m_fa = fa[1] - 2 * hf
        inertial(w, m_fa, (0, 0, -fa[2]), diag(m_fa, fa[3]))
        joint(w, f"{side}_EB", "EB", (0, -1, 0))
        w.line('<geom class="visual_joint" size="0.045"/>')
        for cls in ("visual", "collision"):
            w.line(f'<geom class="{cls}" type="capsule" size="0.037" '
                   f'fromto="0 0 -0.02 0 0 {f(-fa[0] + 0.02)}"/>')
        # Positive WR: supination (right: about -z); positive WFE: flexion towards the palm
        # (palms face the thighs at zero); positive WAA: radial deviation (thumb forward).
        housing(w, f"{s}_wrist_rot", hf, 0.03, f"{side}_WR", "WR", (0, 0, sy), (0, 0, -fa[0]))
        housing(w, f"{s}_wrist_fe", hf, 0.03, f"{side}_WFE", "WFE", (-sy, 0, 0), (0, 0, 0))
        w.open(f'<body name="{s}_hand">')
        # Hand: de Leva segment to MET3 plus fingers; CoM and radii from de Leva.
        inertial(w, hand[1], (0, 0, -hand[2]), diag(hand[1], hand[3]))
        joint(w, f"{side}_WAA", "WAA", (0, -1, 0))
        palm_half = hand[0] / 2 + 0.005
        finger_len = HAND_LENGTH_M - 2 * palm_half
        for cls in ("visual", "collision"):
            w.line(f'<geom class="{cls}" type="box" size="0.045 0.015 {f(palm_half)}" '
                   f'pos="0 0 {f(-palm_half)}"/>')
            w.line(f'<geom class="{cls}" type="box" size="0.04 0.01 {f(finger_len / 2)}" '
                   f'pos="0 0 {f(-2 * palm_half - finger_len / 2)}"/>')
        w.line(f'<site name="{s}_palm_site" pos="0 {f(-sy * 0.016)} {f(-palm_half)}"/>')
        w.line(f'<site name="{s}_fingertip_site" pos="0 0 {f(-HAND_LENGTH_M)}"/>')
        w.close("body")  # hand
        w.close("body")  # wrist_fe
        w.close("body")  # wrist_rot
        w.close("body")  # forearm
        w.close("body")  # upper arm
        w.close("body")  # shoulder_aa
        w.close("body")  # shoulder_fe
    w.close("body")  # torso
    w.close("body")  # torso_aa
    w.close("body")  # torso_fe
    # ---- legs ----
    for side, sy in (("R", -1.0), ("L", 1.0)):
        s = side.lower()
        ht = HOUSING["thigh"]
        # Positive HFE: flexion (thigh forward); positive HAA: abduction; positive KFE: flexion.
        housing(w, f"{s}_hip_fe", ht, 0.07, f"{side}_HFE", "HFE", (0, -1, 0),
                (0, sy * HIP_HALF_WIDTH_M, 0))
        w.open(f'<body name="{s}_thigh">')
        m_th = thigh[1] - ht
        inertial(w, m_th, (0, 0, -thigh[2]), diag(m_th, thigh[3]))
        joint(w, f"{side}_HAA", "HAA", (sy, 0, 0))
        for cls in ("visual", "collision"):
            w.line(f'<geom class="{cls}" type="capsule" size="0.07" '
                   f'fromto="0 0 -0.07 0 0 {f(-thigh[0] + 0.04)}"/>')
        w.open(f'<body name="{s}_shank" pos="0 0 {f(-thigh[0])}">')
        # Shank and foot are one rigid body (the DB has no ankle joints).
        foot_com = (foot[2] - 0.25 * foot[0], 0, -shank[0] - 0.5 * ANKLE_HEIGHT_M)
        # Foot long axis is x (longitudinal r); y is its transverse axis; z takes the sagittal r.
        foot_i = (foot[1] * foot[3][2] ** 2, foot[1] * foot[3][1] ** 2, foot[1] * foot[3][0] ** 2)
        m_sf, c_sf, i_sf = combine([
            (shank[1], (0, 0, -shank[2]), diag(shank[1], shank[3])),
            (foot[1], foot_com, foot_i),
        ])
        inertial(w, m_sf, c_sf, i_sf)
        joint(w, f"{side}_KFE", "KFE", (0, 1, 0))
        w.line('<geom class="visual_joint" size="0.065"/>')
        sole_z = -shank[0] - ANKLE_HEIGHT_M
        for cls in ("visual", "collision"):
            w.line(f'<geom class="{cls}" type="capsule" size="0.055" '
                   f'fromto="0 0 -0.03 0 0 {f(-shank[0] + 0.03)}"/>')
            w.line(f'<geom class="{cls}" type="box" size="{f(foot[0] / 2)} 0.05 '
                   f'{f(ANKLE_HEIGHT_M / 2 + 0.01)}" pos="{f(0.5 * foot[0] - 0.25 * foot[0])} 0 '
                   f'{f(sole_z + ANKLE_HEIGHT_M / 2 + 0.01)}"/>')
        w.close("body")  # shank
        w.close("body")  # thigh
        w.close("body")  # hip_fe
    w.close("body")  # pelvis
    w.close("worldbody")
    w.line("")
    w.open("<actuator>")
    names = joint_order()
    for n in names:
        kind = n if n.startswith("B_") else n.split("_", 1)[1]
        w.line(f'<motor name="{n}" class="{kind}" joint="{n}"/>')
    w.close("actuator")
    w.line("")
    w.open("<keyframe>")
    # Arms relaxed at the sides (slightly abducted, elbows slightly bent), knees slightly bent;
    # no joint sits on a limit.
    home = {n: 0.0 for n in names}
    home.update({"R_SAA": 0.1, "L_SAA": 0.1, "R_EB": 0.25, "L_EB": 0.25,
                 "R_KFE": 0.1, "L_KFE": 0.1})
    w.line(f'<key name="home" qpos="{v(*(home[n] for n in names))}"/>')
    w.close("keyframe")
    w.depth -= 1
    w.line("</mujoco>")
    return "\n".join(w.lines) + "\n"


def joint_order() -> list[str]:
    arm = ["SFE", "SAA", "HR", "EB", "WR", "WFE", "WAA"]
    return (
        ["B_TFE", "B_TAA", "B_TR", "B_HN", "B_HT", "B_HR", "R_EP", "R_ET", "L_EP", "L_ET"]
        + [f"R_{j}" for j in arm]
        + [f"L_{j}" for j in arm]
        + ["R_HFE", "R_HAA", "R_KFE", "L_HFE", "L_HAA", "L_KFE"]
    )


if __name__ == "__main__":
    OUT.write_text(build())
    print(f"wrote {OUT}")
