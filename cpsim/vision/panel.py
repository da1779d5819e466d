"""The two eye views of a logged vision run, with the detection drawn on them.

For a video beside the scene view (``cpsim run reach_ball --video``): ``EyePanel(result)``
replays the log through ``mj_forward`` (the eyes move with the logged joint angles, the ball
with the logged mocap positions), renders both eye cameras and draws

- a crosshair at the ball's centroid of the last camera frame: green when that frame gave a
  stereo measurement, red when it did not (partly hidden, not seen);
- a cyan square where the tracker's estimate projects into the image;
- a status bar on top: green tracking, yellow holding (coasting or own hand in front),
  red lost, grey searching.

The panel is (height, 2 * width, 3) uint8: the left eye's view on the left (as a viewer facing
the same way as the robot would place them).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from cpsim.errors import InputError
from cpsim.vision.cameras import EyeRenderer, camera_at
from cpsim.vision.tracker import AMBIGUOUS, COASTING, HELD, LOST, SEARCHING, TRACKING

#: Colours (RGB) of the drawings.
GREEN, RED, CYAN = (40, 220, 60), (230, 40, 40), (40, 220, 230)
STATUS_COLOURS = {SEARCHING: (120, 120, 120), TRACKING: GREEN, COASTING: (230, 200, 40),
                  HELD: (230, 200, 40), LOST: RED, AMBIGUOUS: (230, 120, 230)}
#: Order of the views in the panel, and the index of each eye in the logged (2, ...) arrays.
VIEWS = (("left", 1), ("right", 0))


def _cross(img: np.ndarray, u: float, v: float, colour: tuple[int, int, int], r: int = 6) -> None:
    h, w = img.shape[:2]
    iu, iv = int(round(u - 0.5)), int(round(v - 0.5))
    if 0 <= iv < h:
        img[iv, max(iu - r, 0):min(iu + r + 1, w)] = colour
    if 0 <= iu < w:
        img[max(iv - r, 0):min(iv + r + 1, h), iu] = colour


def _square(img: np.ndarray, u: float, v: float, colour: tuple[int, int, int], r: int = 4) -> None:
    h, w = img.shape[:2]
    iu, iv = int(round(u - 0.5)), int(round(v - 0.5))
    for row in (iv - r, iv + r):
        if 0 <= row < h:
            img[row, max(iu - r, 0):min(iu + r + 1, w)] = colour
    for col in (iu - r, iu + r):
        if 0 <= col < w:
            img[max(iv - r, 0):min(iv + r + 1, h), col] = colour


class EyePanel:
    """Renders the eye views of a vision run's log; use as a context manager or ``close()``.

    result: a RunResult (or a loaded log) of a scenario with a [vision] table.
    width, height: size of each eye view [px] (default: the run's eye image size).
    """

    def __init__(self, result: Any, width: int | None = None, height: int | None = None):
        meta, log = result.meta, result.log
        info = meta.get("vision")
        if info is None or "vision_uv" not in log:
            raise InputError("the log has no vision data: run a scenario with a [vision] table")
        self.log, self.info = log, info
        self.run_w, self.run_h = int(info["width"]), int(info["height"])
        self.w, self.h = width or self.run_w, height or self.run_h
        self.model = mujoco.MjModel.from_xml_string(meta["scene_xml"])
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.qpos_adr = np.array([int(m.joint(j).qposadr[0]) for j in meta["joints"]])
        self.cams = {e: m.camera(info["cameras"][e]).id for e in ("right", "left")}
        self.groups = {e: int(g) for e, g in info["patch_groups"].items()}
        self.renderer = EyeRenderer(m, self.w, self.h)

    def render(self, k: int) -> np.ndarray:
        """The panel (height, 2 * width, 3) uint8 at log tick k."""
        log, m, d = self.log, self.model, self.data
        n = len(log["t"])
        if not 0 <= k < n:
            raise InputError(f"tick {k} is outside the log (0..{n - 1})")
        d.qpos[self.qpos_adr] = log["q"][k]
        if m.nmocap:
            d.mocap_pos[:] = log["mocap_pos"][k]
        mujoco.mj_forward(m, d)
        status = int(log["vision_status"][k])
        # The detection drawn is the one of the last camera frame at or before tick k.
        frames = np.flatnonzero(log["vision_frame"][:k + 1])
        kf = int(frames[-1]) if frames.size else None
        est = log["vision_estimate"][k]
        scale = (self.w / self.run_w, self.h / self.run_h)
        views = []
        for eye, i in VIEWS:
            covered = bool(log["vision_occluded"][k, i])
            img = self.renderer.render(d, self.cams[eye], (self.groups[eye],) if covered else ())
            if kf is not None and np.isfinite(log["vision_uv"][kf, i]).all():
                u, v = log["vision_uv"][kf, i]
                _cross(img, u * scale[0], v * scale[1], GREEN if log["vision_valid"][kf] else RED)
            if np.isfinite(est).all():
                cam = camera_at(m, d, self.cams[eye], self.w, self.h)
                u, v, depth = cam.project(est)
                if depth > 0:
                    _square(img, u, v, CYAN)
            img[:4] = STATUS_COLOURS.get(status, (255, 255, 255))
            views.append(img)
        return np.concatenate(views, axis=1)

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self) -> EyePanel:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def eye_panel(result: Any, k: int, width: int | None = None,
              height: int | None = None) -> np.ndarray:
    """One panel (height, 2 * width, 3) uint8 at log tick k (see :class:`EyePanel`)."""
    with EyePanel(result, width, height) as panel:
        return panel.render(k)


__all__ = ["EyePanel", "eye_panel"]
