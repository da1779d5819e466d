"""Ground truth from MuJoCo's segmentation rendering: what the eyes really see of the ball.

For metrics and tests only; the policy's detector stays colour-based (:mod:`.segment`).

The ball's silhouette as it would be without anything in front is exact: the pixel ray
through (u, v) hits a sphere of radius r centred at c iff the angle between the ray and the
direction to c is at most asin(r / D). Over that silhouette, the segmentation image (a geom id
per pixel) says which pixels show the ball and which geom covers the others: the robot's own
body ("hand"), a prop (eye patch, distractor, obstacle), or nothing because the pixel is
outside the image ("out of view").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cpsim.vision.cameras import PinholeCamera

#: Causes of a missing view of the ball, in the order used to break ties.
CAUSES = ("out of view", "occluded by prop", "occluded by hand", "visible")
#: The ball is "visible" (nothing in front of it) when no cause hides more than this
#: fraction of its silhouette.
HIDDEN_FRACTION = 0.02


@dataclass(frozen=True)
class EyeTruth:
    """One eye at one frame: silhouette area [px] (also the part outside the image), the
    fractions of it that show the ball, are covered by the robot, by props, or out of view,
    and the cause that explains a missed detection best."""

    silhouette_px: int
    visible: float
    hand: float
    prop: float
    out_of_view: float

    @property
    def cause(self) -> str:
        deficits = {"out of view": self.out_of_view, "occluded by prop": self.prop,
                    "occluded by hand": self.hand}
        worst = max(deficits, key=lambda k: (deficits[k], -CAUSES.index(k)))
        return worst if deficits[worst] > HIDDEN_FRACTION else "visible"


def silhouette(cam: PinholeCamera, centre: np.ndarray, radius_m: float,
               pad: int = 2) -> tuple[np.ndarray, tuple[int, int]]:
    """Boolean mask of the unoccluded ball over its bounding box of pixels (not clipped to
    the image), and the (row, column) of the box's top-left corner in image pixels."""
    c = np.asarray(centre, float)
    to_c = c - cam.pos
    dist = float(np.linalg.norm(to_c))
    if dist <= radius_m:
        return np.zeros((0, 0), bool), (0, 0)
    cos_max = math.cos(math.asin(radius_m / dist))
    u, v, depth = cam.project(c)
    if not depth > 0:
        return np.zeros((0, 0), bool), (0, 0)
    # A generous bound of the silhouette's extent (it is an ellipse off the axis).
    half = cam.f_px * math.tan(math.asin(radius_m / dist)) * (1.0 + (math.hypot(
        u - cam.cx, v - cam.cy) / cam.f_px) ** 2) + pad
    r0, c0 = int(math.floor(v - half)), int(math.floor(u - half))
    r1, c1 = int(math.ceil(v + half)), int(math.ceil(u + half))
    rows, cols = np.mgrid[r0:r1, c0:c1]
    d_cam = np.stack([(cols + 0.5 - cam.cx) / cam.f_px, -(rows + 0.5 - cam.cy) / cam.f_px,
                      -np.ones(rows.shape)], axis=-1)
    d_world = d_cam @ cam.rot.T
    cosang = (d_world @ (to_c / dist)) / np.linalg.norm(d_world, axis=-1)
    return cosang >= cos_max, (r0, c0)


def eye_truth(seg: np.ndarray, cam: PinholeCamera, centre: np.ndarray, radius_m: float,
              ball_geom: int, robot_geoms: np.ndarray) -> EyeTruth:
    """Classify the ball's silhouette pixels in one eye's (H, W) geom-id image.

    robot_geoms: bool per geom id, True for the robot's own body (the eye patches are props).
    """
    sil, (r0, c0) = silhouette(cam, centre, radius_m)
    total = int(sil.sum())
    if total == 0:
        return EyeTruth(0, 0.0, 0.0, 0.0, 1.0)
    h, w = seg.shape
    rows, cols = np.nonzero(sil)
    rows, cols = rows + r0, cols + c0
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    ids = seg[rows[inside], cols[inside]]
    ball = ids == ball_geom
    other = ids[~ball & (ids >= 0)]
    hand = int(robot_geoms[other].sum())
    # Geoms that are neither the ball nor the robot in front of the ball: props. (Edge pixels
    # of the silhouette showing the floor behind it are counted as visible: not a cover.)
    prop = int(other.size - hand)
    return EyeTruth(total, int(ball.sum()) / total, hand / total, prop / total,
                    float((~inside).sum()) / total)


def detection_scores(labels: np.ndarray, label: int, seg: np.ndarray,
                     ball_geom: int) -> tuple[float, float]:
    """Precision and recall of one blob (``labels == label``) against the ball's pixels in the
    segmentation image; (nan, nan) when neither the blob nor the ball has a pixel."""
    ball = seg == ball_geom
    blob = labels == label if label > 0 else np.zeros_like(ball)
    hit = int((ball & blob).sum())
    nb, nt = int(blob.sum()), int(ball.sum())
    return (hit / nb if nb else math.nan), (hit / nt if nt else math.nan)
