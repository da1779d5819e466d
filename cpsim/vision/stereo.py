"""Stereo consistency: which pairs of blobs (one per eye) can be the ball.

A pair is a *candidate* when

- neither blob touches the image border (a clipped blob's centroid is biased);
- epipolar: the two rays through the centroids pass within ``max_ray_gap_m`` of each other
  and meet in front of both cameras (positive disparity);
- size: in each eye the blob covers between ``min_area_ratio`` and ``MAX_AREA_RATIO`` of
  the area a sphere of the ball's radius covers at the triangulated distance (so a larger or
  smaller orange-ish object at the same place is not the ball).

Pairs that fail only the lower size bound are *partly hidden* (by the hand, a prop, the edge):
reported apart, never measured. Which candidate is the ball is decided against the track by
:class:`cpsim.vision.tracker.Tracker`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cpsim.errors import InputError
from cpsim.vision.cameras import PinholeCamera
from cpsim.vision.segment import Detection
from cpsim.vision.triangulate import triangulate


@dataclass(frozen=True)
class Candidate:
    """A stereo-consistent pair: the triangulated point (3,) [m], the rays' gap [m], the
    blobs (right, left) and each blob's area over the expected area at that distance."""

    point: np.ndarray
    gap_m: float
    right: Detection
    left: Detection
    area_ratio: tuple[float, float]


#: A blob larger than this multiple of the expected area is another, larger object.
MAX_AREA_RATIO = 1.5


def expected_area_px(cam: PinholeCamera, p: np.ndarray, radius_m: float) -> float:
    """Area [px] a sphere of radius_m centred at p covers in cam: a disc of radius
    f tan(asin(r / D)) on the axis (D the distance from the optical centre), stretched by
    1 / cos^3(theta) at an angle theta off the axis (to first order in r / D)."""
    off = np.asarray(p, float) - cam.pos
    dist = max(float(np.linalg.norm(off)), radius_m * 1.01)
    rad_px = cam.f_px * math.tan(math.asin(radius_m / dist))
    cos_off = max(float(-(cam.rot[:, 2] @ off)) / dist, 0.1)
    return math.pi * rad_px ** 2 / cos_off ** 3


def match(right: list[Detection], left: list[Detection], cams: dict[str, PinholeCamera],
          radius_m: float, max_ray_gap_m: float,
          min_area_ratio: float) -> tuple[list[Candidate], set[str]]:
    """Candidates (sorted by ray gap) and the eyes in which an epipolar-consistent pair was
    too small (the ball partly hidden there)."""
    out: list[Candidate] = []
    partial: set[str] = set()
    for a in right:
        if a.at_border:
            continue
        for b in left:
            if b.at_border:
                continue
            ra, rb = cams["right"].ray(a.u, a.v), cams["left"].ray(b.u, b.v)
            try:
                p, gap = triangulate(ra[0], ra[1], rb[0], rb[1])
            except InputError:
                continue
            if gap > max_ray_gap_m:
                continue
            ratio = (a.area_px / expected_area_px(cams["right"], p, radius_m),
                     b.area_px / expected_area_px(cams["left"], p, radius_m))
            if max(ratio) > MAX_AREA_RATIO:
                continue
            if min(ratio) < min_area_ratio:
                partial.update(e for e, x in zip(("right", "left"), ratio, strict=True)
                               if x < min_area_ratio)
                continue
            out.append(Candidate(p, gap, a, b, ratio))
    out.sort(key=lambda c: c.gap_m)
    return out, partial
