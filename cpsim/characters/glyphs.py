"""The glyph skeletons: one single-stroke path per letter, written by hand as a table.

The letters follow the single-stroke style of the Palm "Graffiti" alphabet (the kind of
characters of the seed's ref. [8]), drawn from memory of its shapes, not copied from a font.

Each entry is a string of points ``x,y`` in an em box (x right, y up, baseline 0, height 1;
descenders below 0), in drawing order. A point marked ``!`` is a corner: the pen slows to a
stop there and the path has a kink. The path is a Catmull-Rom spline through the points of
each piece between corners (first and last point are corners too).
"""

from __future__ import annotations

import numpy as np

from cpsim.errors import InputError

#: letter -> skeleton (see the module docstring).
GLYPHS: dict[str, str] = {
    "A": "0,0 0.5,1! 1,0",
    "B": "0,1 0,0! 0,1! 0.6,0.92 0.62,0.66 0.1,0.55! 0.78,0.42 0.75,0.08 0,0",
    "C": "0.9,0.85 0.55,1 0.15,0.82 0.02,0.45 0.2,0.1 0.55,0 0.9,0.15",
    "D": "0,1 0,0! 0,1! 0.6,0.9 0.92,0.5 0.6,0.1 0,0",
    "E": "0.9,0.9 0.5,1 0.15,0.85 0.2,0.62 0.5,0.52! 0.15,0.42 0.08,0.15 0.5,0 0.9,0.1",
    "F": "1,1 0,1! 0,0",
    "G": "0.9,0.85 0.55,1 0.15,0.82 0.02,0.45 0.2,0.1 0.55,0 0.9,0.2 0.9,0.45! 0.5,0.45",
    "H": "0,1 0,0! 0,0.45 0.3,0.65 0.7,0.65 1,0.4 1,0",
    "I": "0.5,1 0.5,0",
    "J": "0.8,1 0.8,0.25 0.6,0 0.3,0 0.1,0.2",
    "K": "0.9,1 0.1,0.5! 0.9,0",
    "L": "0,1 0,0! 0.8,0",
    "M": "0,0 0,1! 0.5,0.35! 1,1! 1,0",
    "N": "0,0 0,1! 0.9,0! 0.9,1",
    "O": "0.5,1 0.15,0.85 0,0.5 0.15,0.15 0.5,0 0.85,0.15 1,0.5 0.85,0.85 0.55,1",
    "P": "0,0 0,1! 0.55,0.98 0.8,0.75 0.55,0.5 0,0.5",
    "Q": "0.5,1 0.15,0.85 0,0.5 0.15,0.15 0.5,0 0.85,0.15 1,0.5 0.85,0.85 0.5,1! 0.7,0.3 1,0",
    "R": "0,0 0,1! 0.55,0.98 0.8,0.75 0.55,0.5 0.05,0.5! 0.8,0",
    "S": "0.9,0.9 0.5,1 0.1,0.85 0.15,0.6 0.5,0.5 0.85,0.35 0.9,0.12 0.5,0 0.1,0.1",
    "T": "0,1 1,1! 0.5,1! 0.5,0",
    "U": "0,1 0,0.35 0.2,0.05 0.5,0 0.8,0.05 1,0.35 1,1",
    "V": "0,1 0.5,0! 1,1",
    "W": "0,1 0.25,0! 0.5,0.65! 0.75,0! 1,1",
    "X": "0,1 1,0! 1,1! 0,0",
    "Y": "0,1 0.1,0.6 0.5,0.45 0.9,0.6 1,1! 1,-0.1 0.8,-0.4 0.4,-0.45 0.1,-0.3",
    "Z": "0,1 1,1! 0,0! 1,0",
}


def parse(skeleton: str) -> list[np.ndarray]:
    """The pieces of a skeleton: a list of (k, 2) point arrays, consecutive pieces sharing the
    corner between them."""
    pts, corners = [], []
    for tok in skeleton.split():
        corner = tok.endswith("!")
        try:
            x, y = (float(v) for v in tok.rstrip("!").split(","))
        except ValueError:
            raise InputError(f"glyph point {tok!r}: expected x,y or x,y!") from None
        pts.append((x, y))
        corners.append(corner)
    if len(pts) < 2:
        raise InputError(f"glyph {skeleton!r}: needs at least 2 points")
    corners[0] = corners[-1] = True
    P = np.array(pts, float)
    cut = [i for i, c in enumerate(corners) if c]
    return [P[a:b + 1] for a, b in zip(cut[:-1], cut[1:], strict=True)]


def catmull_rom(P: np.ndarray, n_per_span: int = 40) -> np.ndarray:
    """A centripetal Catmull-Rom spline through the points P (k, 2), ends clamped (the end
    tangents point at the neighbours), sampled densely: (m, 2)."""
    if len(P) == 2:
        u = np.linspace(0.0, 1.0, n_per_span + 1)[:, None]
        return P[0] + u * (P[1] - P[0])
    Q = np.vstack([2 * P[0] - P[1], P, 2 * P[-1] - P[-2]])
    out = [P[:1]]
    for i in range(1, len(Q) - 2):
        p0, p1, p2, p3 = Q[i - 1], Q[i], Q[i + 1], Q[i + 2]
        d = [max(np.linalg.norm(b - a), 1e-9) ** 0.5 for a, b in ((p0, p1), (p1, p2), (p2, p3))]
        t0, t1 = 0.0, d[0]
        t2, t3 = t1 + d[1], t1 + d[1] + d[2]
        t = np.linspace(t1, t2, n_per_span + 1)[1:, None]
        a1 = (t1 - t) / (t1 - t0) * p0 + (t - t0) / (t1 - t0) * p1
        a2 = (t2 - t) / (t2 - t1) * p1 + (t - t1) / (t2 - t1) * p2
        a3 = (t3 - t) / (t3 - t2) * p2 + (t - t2) / (t3 - t2) * p3
        b1 = (t2 - t) / (t2 - t0) * a1 + (t - t0) / (t2 - t0) * a2
        b2 = (t3 - t) / (t3 - t1) * a2 + (t - t1) / (t3 - t1) * a3
        out.append((t2 - t) / (t2 - t1) * b1 + (t - t1) / (t2 - t1) * b2)
    return np.vstack(out)
