"""A filmstrip PNG: key frames of a run side by side (start, onset / during / after each
perturbation, end), each labelled with its time and the event, for a README or a report."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from cpsim.render.frames import SHADOWS, FrameRenderer, RenderSettings

#: Size of one key frame [pixels].
FRAME_W, FRAME_H = 400, 300
#: Key frames per row of the strip; at most this many rows.
PER_ROW = 5
MAX_FRAMES = 15
#: "After" a perturbation: this long after its end [s] (clamped to the run).
AFTER_S = 0.5
#: Key times closer than this are merged [s].
MERGE_S = 0.05
#: Gap between frames [pixels] and its colour.
GAP_PX = 4
GAP_RGB = (255, 255, 255)


def key_times(duration_s: float, perturbations: list[dict[str, Any]]) -> list[tuple[float, str]]:
    """(time [s], caption) of the key frames: start, then onset, during (mid-window) and after
    (``AFTER_S`` past the end) of each perturbation, then the end; sorted, near-duplicates merged
    (their captions joined), at most ``MAX_FRAMES`` (the start and end are always kept)."""
    keys: list[tuple[float, str]] = [(0.0, "start")]
    for p in perturbations:
        t0, t1, lab = float(p["start_s"]), float(p["stop_s"]), p["label"]
        keys.append((t0, f"{lab}: onset"))
        if t1 > t0:
            keys.append(((t0 + t1) / 2, f"{lab}: during"))
            keys.append((t1 + AFTER_S, f"{lab}: after"))
        else:
            keys.append((t0 + AFTER_S, f"{lab}: after"))
    keys.append((duration_s, "end"))
    keys = sorted((min(max(t, 0.0), duration_s), c) for t, c in keys)
    merged: list[tuple[float, str]] = []
    for t, c in keys:
        if merged and t - merged[-1][0] < MERGE_S:
            merged[-1] = (merged[-1][0], f"{merged[-1][1]}, {c}")
        else:
            merged.append((t, c))
    if len(merged) > MAX_FRAMES:
        inner = merged[1:-1]
        pick = np.linspace(0, len(inner) - 1, MAX_FRAMES - 2).round().astype(int)
        merged = [merged[0], *(inner[i] for i in pick), merged[-1]]
    return merged


def tile(frames: list[np.ndarray], per_row: int = PER_ROW, gap: int = GAP_PX) -> np.ndarray:
    """Frames (all h × w × 3) in a grid, row by row, with ``gap`` pixels between them."""
    h, w = frames[0].shape[:2]
    cols = min(per_row, len(frames))
    rows = -(-len(frames) // cols)
    out = np.empty((rows * h + (rows - 1) * gap, cols * w + (cols - 1) * gap, 3), np.uint8)
    out[:] = GAP_RGB
    for i, f in enumerate(frames):
        r, c = divmod(i, cols)
        out[r * (h + gap):r * (h + gap) + h, c * (w + gap):c * (w + gap) + w] = f
    return out


def write_filmstrip(result: Any, path: Path, *, camera: str = "three_quarter",
                    settings: RenderSettings | str = SHADOWS) -> Path:
    """Write the filmstrip PNG of a run to ``path`` (atomically) and return ``path``.

    Each frame is ``FRAME_W`` × ``FRAME_H`` with the time at the top and the event (e.g.
    ``hold: onset``) at the bottom left; ``PER_ROW`` frames per row. A handful of frames, so
    the default keeps the shadow (``SHADOWS``) that the video drops for speed.
    """
    import imageio.v3 as iio

    path = Path(path)
    with FrameRenderer(result, FRAME_W, FRAME_H, camera, settings) as fr:
        keys = key_times(fr.duration_s, list(result.meta.get("perturbations", [])))
        frames = [fr.render(fr.tick_at(t), caption=c) for t, c in keys]
    strip = tile(frames)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        iio.imwrite(tmp, strip, extension=".png")
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
