"""Vision-guided reaching (seed §4.2.5): stereo colour tracking of a ball sets the goals.

Pipeline, at the camera rate: render both eye cameras (:mod:`.cameras`), find the orange-ish
blobs by an HSV threshold (:mod:`.segment`), keep the stereo-consistent pairs (:mod:`.stereo`,
triangulated by :mod:`.triangulate`), pick the ball against the track with lost-target and
ambiguity logic (:mod:`.tracker`), turn eyes and neck towards the ball or search for it
(:mod:`.gaze`), and give the policy the IK goal of the right fingertip at the estimate
(:mod:`.addon`, the runner addon of the ``[vision]`` scenario table). MuJoCo's segmentation
rendering is the ground truth for the metrics (:mod:`.truth`, :mod:`.report`), never an input.

Importing this package registers the ``[vision]`` table and the runner addon.
"""

from cpsim.vision import schema as _schema  # noqa: F401  (registers [vision])
from cpsim.vision.addon import VisionAddon
from cpsim.vision.cameras import EyeRenderer, PinholeCamera, camera_at
from cpsim.vision.segment import ColourThreshold, Detection, detect
from cpsim.vision.tracker import Tracker
from cpsim.vision.triangulate import triangulate

__all__ = ["ColourThreshold", "Detection", "EyeRenderer", "PinholeCamera", "Tracker",
           "VisionAddon", "camera_at", "detect", "triangulate"]
