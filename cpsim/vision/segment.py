"""Colour segmentation: an HSV threshold gives the blobs that may be the ball.

``blobs`` returns every 8-connected blob of in-range pixels of at least ``min_area_px`` (largest
first): which of them is the ball is decided by stereo consistency and the track
(:mod:`.stereo`), not by size alone, since an orange-ish distractor may be larger. ``detect``
keeps the largest blob (for a single ball in view). Hue in degrees [0, 360), saturation and
value in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from scipy import ndimage

#: 8-connectivity for blob labelling.
_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class ColourThreshold:
    """An HSV box: hue in [hue_min_deg, hue_max_deg], saturation >= sat_min, value >= val_min."""

    hue_min_deg: float = 5.0
    hue_max_deg: float = 55.0
    sat_min: float = 0.5
    val_min: float = 0.25


@dataclass(frozen=True)
class Detection:
    """The ball in one image: centroid (u, v) [px] from the top-left, area [px], and whether
    the blob touches the image border (its centroid is then biased)."""

    u: float
    v: float
    area_px: int
    at_border: bool
    #: Label of the blob in the image's label array (see :func:`blobs`); 0 if unknown.
    label: int = 0


def _hue(r: np.ndarray, g: np.ndarray, b: np.ndarray, mx: np.ndarray,
         c: np.ndarray) -> np.ndarray:
    """Hue [deg] from float channels, their max and chroma c > 0 (same shapes)."""
    h = np.where(mx == r, ((g - b) / c) % 6.0,
                 np.where(mx == g, (b - r) / c + 2.0, (r - g) / c + 4.0))
    return h * 60.0


def hsv(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hue [deg], saturation and value of an (H, W, 3) uint8 image, each (H, W) float."""
    x = rgb.astype(np.float32) / 255.0
    r, g, b = x[..., 0], x[..., 1], x[..., 2]
    mx = np.maximum(np.maximum(r, g), b)
    c = mx - np.minimum(np.minimum(r, g), b)
    h = np.where(c > 0, _hue(r, g, b, mx, np.where(c > 0, c, 1.0)), 0.0)
    s = np.where(mx > 0, c / np.where(mx > 0, mx, 1.0), 0.0)
    return h, s, mx


@numba.njit(cache=True)
def _mask_kernel(rgb: np.ndarray, val_min: float, sat_min: float, hue_min: np.float32,
                 hue_max: np.float32, out: np.ndarray) -> None:  # pragma: no cover (compiled)
    """One pass of :func:`mask_numpy` over the pixels, with the same arithmetic: the value
    and saturation tests in float64, the hue in float32 (bit-identical masks)."""
    six, sixty = np.float32(6.0), np.float32(60.0)
    two, four = np.float32(2.0), np.float32(4.0)
    for i in range(rgb.shape[0]):
        for j in range(rgb.shape[1]):
            r, g, b = np.int16(rgb[i, j, 0]), np.int16(rgb[i, j, 1]), np.int16(rgb[i, j, 2])
            mx = max(r, g, b)
            c = mx - min(r, g, b)
            if c <= 0 or not (float(mx) >= val_min * 255.0 and float(c) >= sat_min * float(mx)):
                out[i, j] = False
                continue
            fr, fg, fb, fc = np.float32(r), np.float32(g), np.float32(b), np.float32(c)
            if mx == r:
                h = ((fg - fb) / fc) % six
            elif mx == g:
                h = (fb - fr) / fc + two
            else:
                h = (fr - fg) / fc + four
            h = h * sixty
            out[i, j] = h >= hue_min and h <= hue_max


def mask(rgb: np.ndarray, thr: ColourThreshold) -> np.ndarray:
    """(H, W) bool: pixels inside the HSV box (compiled; the same mask as :func:`mask_numpy`,
    in a tenth of the time)."""
    out = np.empty(rgb.shape[:2], dtype=np.bool_)
    _mask_kernel(np.ascontiguousarray(rgb, dtype=np.uint8), float(thr.val_min),
                 float(thr.sat_min), np.float32(thr.hue_min_deg), np.float32(thr.hue_max_deg),
                 out)
    return out


def mask_numpy(rgb: np.ndarray, thr: ColourThreshold) -> np.ndarray:
    """(H, W) bool: pixels inside the HSV box (the reference, in numpy).

    Saturation and value are tested first in integers on the whole image; the hue (the
    costly part) only on the pixels that pass, usually a few hundred.
    """
    r, g, b = (rgb[..., i].astype(np.int16) for i in range(3))
    mx = np.maximum(np.maximum(r, g), b)
    c = mx - np.minimum(np.minimum(r, g), b)
    cand = (mx >= thr.val_min * 255.0) & (c >= thr.sat_min * mx) & (c > 0)
    out = np.zeros(cand.shape, dtype=bool)
    idx = np.nonzero(cand)
    if idx[0].size:
        h = _hue(*(a[idx].astype(np.float32) for a in (r, g, b, mx, c)))
        out[idx] = (h >= thr.hue_min_deg) & (h <= thr.hue_max_deg)
    return out


def blobs(rgb: np.ndarray, thr: ColourThreshold,
          min_area_px: int = 8) -> tuple[list[Detection], np.ndarray]:
    """Every in-range blob of an (H, W, 3) image with >= min_area_px pixels, largest first,
    and the (H, W) int32 label array (a detection's pixels are ``labels == det.label``)."""
    m = mask(rgb, thr)
    h, w = m.shape
    if m.sum() < min_area_px:
        return [], np.zeros((h, w), dtype=np.int32)
    labels, n = ndimage.label(m, structure=_EIGHT)
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    sizes[0] = 0
    keep = [int(i) for i in np.argsort(-sizes, kind="stable") if sizes[i] >= min_area_px]
    if not keep:
        return [], labels
    objs = ndimage.find_objects(labels)
    out = []
    for lab in keep:
        sl = objs[lab - 1]
        rows, cols = np.nonzero(labels[sl] == lab)
        rows, cols = rows + sl[0].start, cols + sl[1].start
        border = bool(sl[0].start == 0 or sl[1].start == 0 or sl[0].stop == h or sl[1].stop == w)
        out.append(Detection(u=float(cols.mean()) + 0.5, v=float(rows.mean()) + 0.5,
                             area_px=int(sizes[lab]), at_border=border, label=lab))
    return out, labels


def detect(rgb: np.ndarray, thr: ColourThreshold, min_area_px: int = 8) -> Detection | None:
    """The largest in-range blob of an (H, W, 3) image, or None if it has < min_area_px."""
    found, _ = blobs(rgb, thr, min_area_px)
    return found[0] if found else None
