"""Two rays to one 3D point: the midpoint of their common perpendicular."""

from __future__ import annotations

import numpy as np

from cpsim.errors import InputError


def triangulate(o1: np.ndarray, d1: np.ndarray, o2: np.ndarray,
                d2: np.ndarray) -> tuple[np.ndarray, float]:
    """Point closest to both rays o_i + t_i d_i (t_i >= 0), and the rays' gap [m].

    Minimises |o1 + t1 d1 - (o2 + t2 d2)|: with w = o1 - o2, a = d1.d1, b = d1.d2, c = d2.d2,
    d = d1.w, e = d2.w, t1 = (b e - c d) / (a c - b^2), t2 = (a e - b d) / (a c - b^2).
    The gap (the length of the common perpendicular) measures how well the two detections
    agree; a point behind either camera or near-parallel rays raise InputError.
    """
    o1, d1, o2, d2 = (np.asarray(x, dtype=float) for x in (o1, d1, o2, d2))
    w = o1 - o2
    a, b, c = d1 @ d1, d1 @ d2, d2 @ d2
    d, e = d1 @ w, d2 @ w
    den = a * c - b * b
    if den < 1e-12 * a * c:
        raise InputError("the rays are parallel: no triangulation")
    t1 = (b * e - c * d) / den
    t2 = (a * e - b * d) / den
    if t1 <= 0 or t2 <= 0:
        raise InputError("the rays meet behind a camera")
    p1, p2 = o1 + t1 * d1, o2 + t2 * d2
    return 0.5 * (p1 + p2), float(np.linalg.norm(p1 - p2))
