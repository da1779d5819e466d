"""A seeded synthetic dataset of single-stroke characters, drawn the way a hand draws them.

A sample of letter L is made from its skeleton (:mod:`cpsim.characters.glyphs`) in four steps:

1. **Shape**: every skeleton point moves by a Gaussian jitter (SHAPE_JITTER_EM of the letter's
   height); the points are then scaled (height HEIGHT_MM x log-normal SIZE_SPREAD, width x
   log-normal ASPECT_SPREAD), slanted (shear, SLANT_DEG_MEAN +- SLANT_DEG_SD) and rotated
   (ROTATION_DEG_SD).
2. **Path**: a Catmull-Rom spline through each piece between corners.
3. **Speed**: within a piece the pen follows the two-thirds power law of drawing movements
   (speed ~ curvature^-beta, beta = 1/3 in Lacquaniti, Terzuolo & Viviani 1983; here beta is
   drawn per sample from BETA_RANGE, and a floor KAPPA0_PER_EM keeps straight parts finite),
   under a minimum-jerk envelope (Flash & Hogan 1985), so the pen stops at corners. A piece's
   duration grows less than linearly with its power-law length (exponent ISOCHRONY: short
   pieces are drawn relatively slowly, the isochrony principle), x a per-sample speed factor
   (log-normal SPEED_SPREAD) x a per-piece factor (log-normal PIECE_TIME_SPREAD), with a
   pause of 0-CORNER_PAUSE_S at each corner.
4. **Recording**: rest before the pen moves (ONSET_S) and after it stops (REST_END_S),
   100 Hz, tablet noise NOISE_MM and quantisation to RESOLUTION_MM.

Randomness: sample k of letter L draws from ``numpy.random.default_rng([seed, index of L, k])``,
so a sample is the same whether it is made alone or with the rest of the set.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cpsim.characters.glyphs import GLYPHS, catmull_rom, parse
from cpsim.errors import InputError

#: Pen sampling rate [Hz].
RATE_HZ: float = 100.0
#: Mean letter height [mm] and the log-normal spread of the size (sd of its log).
HEIGHT_MM, SIZE_SPREAD = 25.0, 0.15
#: Log-normal spread of the width relative to the height.
ASPECT_SPREAD: float = 0.08
#: Slant (shear of x by y) [deg]: mean and sd; a right-handed writer leans right.
SLANT_DEG_MEAN, SLANT_DEG_SD = 8.0, 5.0
#: Rotation of the whole letter [deg], sd.
ROTATION_DEG_SD: float = 3.0
#: Jitter of each skeleton point [em], sd.
SHAPE_JITTER_EM: float = 0.03
#: Power-law exponent, drawn uniformly per sample, and the curvature floor [1/em].
BETA_RANGE: tuple[float, float] = (0.25, 0.4)
KAPPA0_PER_EM: float = 1.0
#: Piece duration [s] = PIECE_S * (power-law length [em])^ISOCHRONY * factors.
PIECE_S, ISOCHRONY = 0.3, 0.8
#: Per-sample speed spread and per-piece timing spread (sd of the logs).
SPEED_SPREAD, PIECE_TIME_SPREAD = 0.12, 0.1
#: Pause at a corner: uniform in [0, CORNER_PAUSE_S] [s].
CORNER_PAUSE_S: float = 0.03
#: Rest before the pen moves and after it stops: uniform in these ranges [s].
ONSET_S: tuple[float, float] = (0.05, 0.2)
REST_END_S: tuple[float, float] = (0.1, 0.25)
#: Tablet noise (sd) and resolution [mm] (a pen tablet of 2540 lines per inch).
NOISE_MM, RESOLUTION_MM = 0.02, 0.01
#: Column names of the pen coordinates.
COLUMNS: tuple[str, str] = ("x_mm", "y_mm")
#: Samples per letter of the default dataset.
N_SAMPLES: int = 10


@dataclass(frozen=True)
class Sample:
    """One drawn character: t (T,) [s] from the recording's start, y (T, 2) pen x, y [mm]."""

    letter: str
    index: int
    t: np.ndarray
    y: np.ndarray


@dataclass(frozen=True)
class CharacterSet:
    """The dataset: ``samples`` in letter-major order."""

    seed: int
    letters: tuple[str, ...]
    samples: list[Sample]

    def labels(self) -> np.ndarray:
        return np.array([self.letters.index(s.letter) for s in self.samples])


def _min_jerk(u: np.ndarray) -> np.ndarray:
    return 10 * u**3 - 15 * u**4 + 6 * u**5


def _curvature(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Arc length (m,) and unsigned curvature (m,) of a dense path (m, 2)."""
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    d1 = np.gradient(p, axis=0)
    d2 = np.gradient(d1, axis=0)
    num = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    den = np.maximum(np.linalg.norm(d1, axis=1) ** 3, 1e-15)
    return s, num / den


def _piece_motion(p: np.ndarray, beta: float, duration: float, dt: float) -> np.ndarray:
    """Positions (n, 2) at steps dt along the dense piece p (em units) drawn in ``duration``."""
    s, kappa = _curvature(p)
    cost = (kappa + KAPPA0_PER_EM) ** beta
    tau = np.concatenate([[0.0], np.cumsum(0.5 * (cost[1:] + cost[:-1]) * np.diff(s))])
    tau /= tau[-1]
    n = max(int(np.ceil(duration / dt)), 2)
    u = _min_jerk(np.linspace(0.0, 1.0, n + 1))
    si = np.interp(u, tau, s)
    return np.column_stack([np.interp(si, s, p[:, 0]), np.interp(si, s, p[:, 1])])


def _power_law_length(p: np.ndarray, beta: float) -> float:
    s, kappa = _curvature(p)
    cost = (kappa + KAPPA0_PER_EM) ** beta
    return float(np.sum(0.5 * (cost[1:] + cost[:-1]) * np.diff(s)))


def make_sample(letter: str, index: int, seed: int = 0) -> Sample:
    """Sample ``index`` of ``letter`` (see the module docstring)."""
    if letter not in GLYPHS:
        raise InputError(f"unknown letter {letter!r}; known: {''.join(GLYPHS)}")
    rng = np.random.default_rng([seed, list(GLYPHS).index(letter), index])
    pieces = parse(GLYPHS[letter])
    # 1. shape: jitter each distinct point once (corners are shared by two pieces)
    pts = np.vstack([pieces[0][:1]] + [pc[1:] for pc in pieces])
    pts = pts + rng.normal(0.0, SHAPE_JITTER_EM, pts.shape)
    size = rng.lognormal(0.0, SIZE_SPREAD)
    aspect = rng.lognormal(0.0, ASPECT_SPREAD)
    slant = np.deg2rad(rng.normal(SLANT_DEG_MEAN, SLANT_DEG_SD))
    rot = np.deg2rad(rng.normal(0.0, ROTATION_DEG_SD))
    A = np.array([[np.cos(rot), -np.sin(rot)], [np.sin(rot), np.cos(rot)]]) @ np.array(
        [[aspect, np.tan(slant)], [0.0, 1.0]])
    pts = pts @ A.T
    # 2. path per piece, in em units
    cuts = np.cumsum([0] + [len(pc) - 1 for pc in pieces])
    dense = [catmull_rom(pts[a:b + 1]) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
    # 3. speed and timing
    beta = rng.uniform(*BETA_RANGE)
    speed = rng.lognormal(0.0, SPEED_SPREAD)
    dt_fine = 1e-3
    path = [np.repeat(dense[0][:1], int(rng.uniform(*ONSET_S) / dt_fine), axis=0)]
    for k, p in enumerate(dense):
        dur = (PIECE_S * _power_law_length(p, beta) ** ISOCHRONY * speed
               * rng.lognormal(0.0, PIECE_TIME_SPREAD))
        path.append(_piece_motion(p, beta, dur, dt_fine))
        rest = CORNER_PAUSE_S * rng.uniform() if k < len(dense) - 1 else rng.uniform(*REST_END_S)
        path.append(np.repeat(p[-1:], int(rest / dt_fine), axis=0))
    P = np.vstack(path) * HEIGHT_MM * size
    t_fine = np.arange(len(P)) * dt_fine
    # 4. recording at 100 Hz: noise, resolution, an arbitrary place on the tablet
    t = np.arange(0.0, t_fine[-1] + 1e-9, 1.0 / RATE_HZ)
    y = np.column_stack([np.interp(t, t_fine, P[:, j]) for j in range(2)])
    y = y + rng.uniform(20.0, 80.0, 2) + rng.normal(0.0, NOISE_MM, y.shape)
    y = np.round(y / RESOLUTION_MM) * RESOLUTION_MM
    return Sample(letter=letter, index=index, t=t, y=y)


def make_dataset(seed: int = 0, letters: str | None = None,
                 n_samples: int = N_SAMPLES) -> CharacterSet:
    """``n_samples`` samples of each of ``letters`` (default: all of :data:`GLYPHS`)."""
    letters = letters or "".join(GLYPHS)
    if n_samples < 1:
        raise InputError(f"n_samples must be >= 1; got {n_samples}")
    samples = [make_sample(L, k, seed) for L in letters for k in range(n_samples)]
    return CharacterSet(seed=seed, letters=tuple(letters), samples=samples)


def save_dataset(cs: CharacterSet, root: str | Path) -> Path:
    """Write ``root/<letter>/<letter>_<k>.csv`` (columns t, x_mm, y_mm): a library folder
    for ``cpsim classify``. Returns root."""
    root = Path(root)
    for s in cs.samples:
        d = root / s.letter
        d.mkdir(parents=True, exist_ok=True)
        with (d / f"{s.letter}_{s.index:02d}.csv").open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t", *COLUMNS])
            for ti, yi in zip(s.t, s.y, strict=True):
                w.writerow([f"{ti:.3f}", f"{yi[0]:.2f}", f"{yi[1]:.2f}"])
    return root
