"""Every MJCF name the code uses, and the model paths: the one place to change them.

Conventions (models/db/README.md): world z up, the robot faces +x, its left is +y; the
pelvis is fixed to the world on a stand. Joint angles are in rad, lengths in m.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

#: The package's data: the robot models and the shipped scenarios (cpsim/data/ links to the
#: repository's models/ and scenarios/; a wheel carries copies).
DATA_DIR: Path = Path(str(resources.files("cpsim") / "data"))
#: Folder of the robot model (Menagerie layout).
MODEL_DIR: Path = DATA_DIR / "models" / "db"
#: The robot alone; Pinocchio reads this file.
DB_XML: Path = MODEL_DIR / "db.xml"
#: The robot plus floor, lights, stand and cameras; MuJoCo reads this file.
SCENE_XML: Path = MODEL_DIR / "scene.xml"

#: Trunk joints: flexion-extension, abduction-adduction, rotation.
TRUNK: tuple[str, ...] = ("B_TFE", "B_TAA", "B_TR")
#: Neck joints: nod (flexion), tilt (lateral), rotation.
NECK: tuple[str, ...] = ("B_HN", "B_HT", "B_HR")
#: Eye joints: pan and tilt of each eye camera.
EYES: tuple[str, ...] = ("R_EP", "R_ET", "L_EP", "L_ET")
#: Right arm: shoulder FE, AA, humeral rotation, elbow, wrist rotation, wrist FE, wrist AA.
RIGHT_ARM: tuple[str, ...] = ("R_SFE", "R_SAA", "R_HR", "R_EB", "R_WR", "R_WFE", "R_WAA")
#: Left arm, same order as RIGHT_ARM.
LEFT_ARM: tuple[str, ...] = ("L_SFE", "L_SAA", "L_HR", "L_EB", "L_WR", "L_WFE", "L_WAA")
#: Right leg: hip FE, hip AA, knee.
RIGHT_LEG: tuple[str, ...] = ("R_HFE", "R_HAA", "R_KFE")
#: Left leg: hip FE, hip AA, knee.
LEFT_LEG: tuple[str, ...] = ("L_HFE", "L_HAA", "L_KFE")
#: All 30 hinge joints in MuJoCo qpos order, which is also Pinocchio's q/v order.
JOINTS: tuple[str, ...] = TRUNK + NECK + EYES + RIGHT_ARM + LEFT_ARM + RIGHT_LEG + LEFT_LEG
#: Number of joints (= nq = nv = nu).
N_JOINTS: int = len(JOINTS)
#: The four joints of the reaching experiment (seed §4.2).
REACH_JOINTS: tuple[str, ...] = ("R_SFE", "R_SAA", "R_HR", "R_EB")
#: Actuators are torque motors named after their joints.
ACTUATORS: tuple[str, ...] = JOINTS

#: Site at the centre of the right palm (palmar surface).
R_PALM: str = "r_palm_site"
#: Site at the tip of the right middle finger (hand length 0.108 H from the wrist).
R_FINGERTIP: str = "r_fingertip_site"
#: Site at the centre of the left palm.
L_PALM: str = "l_palm_site"
#: Site at the tip of the left middle finger.
L_FINGERTIP: str = "l_fingertip_site"
#: Site at the right glenohumeral joint centre (where SFE, SAA and HR axes meet).
R_SHOULDER: str = "r_shoulder_site"
#: Site at the left glenohumeral joint centre.
L_SHOULDER: str = "l_shoulder_site"
#: All sites of the robot.
SITES: tuple[str, ...] = (R_PALM, R_FINGERTIP, L_PALM, L_FINGERTIP, R_SHOULDER, L_SHOULDER)

#: Right eye camera (moves with R_EP, R_ET); looks along +x at zero pan and tilt.
R_EYE_CAM: str = "r_eye_cam"
#: Left eye camera (moves with L_EP, L_ET); 6.5 cm to the left of the right one.
L_EYE_CAM: str = "l_eye_cam"
#: Preset cameras of scene.xml.
CAM_FRONT: str = "front"
CAM_SIDE: str = "side"
CAM_THREE_QUARTER: str = "three_quarter"
#: Aimed at the right arm's reaching workspace.
CAM_CLOSEUP_RIGHT: str = "closeup_right"
#: All preset (world-fixed) cameras.
PRESET_CAMERAS: tuple[str, ...] = (CAM_FRONT, CAM_SIDE, CAM_THREE_QUARTER, CAM_CLOSEUP_RIGHT)

#: Keyframe with the arms relaxed at the sides.
HOME_KEY: str = "home"

#: Body fixed to the stand (the root of the robot's tree).
PELVIS: str = "pelvis"
TORSO: str = "torso"
HEAD: str = "head"
#: Hand bodies (for pushes via xfrc_applied and holds).
R_HAND: str = "r_hand"
L_HAND: str = "l_hand"
R_FOREARM: str = "r_forearm"
L_FOREARM: str = "l_forearm"
R_UPPER_ARM: str = "r_upper_arm"
L_UPPER_ARM: str = "l_upper_arm"

#: contype bit carried by every robot collision geom (robot geoms have conaffinity 0, so they
#: never collide with each other). A prop collides with the robot while
#: ``geom_conaffinity & CONTACT_BIT_ROBOT``; clear the bit to let the robot pass through it.
CONTACT_BIT_ROBOT: int = 2
#: contype bit of the environment (floor, props): props rest on the floor and on each other.
CONTACT_BIT_ENV: int = 1
#: contype / conaffinity for a prop that touches the floor, other props and the robot.
PROP_CONTYPE: int = CONTACT_BIT_ENV
PROP_CONAFFINITY: int = CONTACT_BIT_ENV | CONTACT_BIT_ROBOT

#: Reaching grid (seed §4.2): distance of the vertical plane in front of R_SHOULDER [m].
REACH_PLANE_DISTANCE_M: float = 0.65
#: Grid spacing [m] and points per side.
REACH_SPACING_M: float = 0.20
REACH_GRID_N: int = 5
