"""Vision-guided reaching (seed §4.2.5): stereo colour tracking of a ball sets the goals.

Pipeline, at the camera rate: render both eye cameras (:mod:`.cameras`), find the orange-ish
blobs by an HSV threshold (:mod:`.segment`), keep the stereo-consistent pairs (:mod:`.stereo`,
triangulated by :mod:`.triangulate`), pick the ball against the track with lost-target and
ambiguity logic (:mod:`.tracker`), turn eyes and neck towards the ball or search for it
(:mod:`.gaze`), and give the policy the IK goal of the right fingertip at the estimate
(:mod:`.addon`, the runner addon of the ``[vision]`` scenario table). MuJoCo's segmentation
rendering is the ground truth for the metrics (:mod:`.truth`, :mod:`.report`), never an input.

Importing this package imports nothing heavy: the ``[vision]`` table registers through
:mod:`.schema` (which the scenario loader imports), and the runner imports :mod:`.addon` only
for a scenario with that table. The names below load on first use.
"""

from __future__ import annotations

from typing import Any

#: Public names and the module of each, loaded on first use (they import MuJoCo).
_LAZY = {
    "ColourThreshold": "cpsim.vision.segment", "Detection": "cpsim.vision.segment",
    "detect": "cpsim.vision.segment", "EyeRenderer": "cpsim.vision.cameras",
    "PinholeCamera": "cpsim.vision.cameras", "camera_at": "cpsim.vision.cameras",
    "Tracker": "cpsim.vision.tracker", "triangulate": "cpsim.vision.triangulate",
    "VisionAddon": "cpsim.vision.addon",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cpsim.vision' has no attribute {name!r}")


__all__ = sorted(_LAZY)
