"""Videos of runs: MP4 (H.264 through imageio-ffmpeg) or GIF, one run or several side by side.

Frame j shows simulated time j · speed / fps, so the frame rate is independent of the control
rate and ``speed`` < 1 is slow motion. Files are written to a temporary name in the target
folder and moved into place with ``os.replace`` only when complete: an interrupted render leaves
no broken file behind.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cpsim.errors import RenderError
from cpsim.render.cameras import parse_camera
from cpsim.render.frames import (
    FAST,
    FrameRenderer,
    RenderSettings,
    check_size,
    frame_ticks,
    resolve_settings,
)

#: Frame rate limits [frames/s] and playback speed limits (0.5 = half speed).
FPS_RANGE = (1.0, 120.0)
SPEED_RANGE = (0.01, 100.0)
#: Video formats by file suffix.
FORMATS = (".mp4", ".gif")
#: libx264 constant rate factor (lower is better; 18 is visually lossless for these scenes).
CRF = 20
#: Gap between side-by-side panels [pixels].
GAP_PX = 4


def check_video_options(camera: Any = None, width: Any = None, height: Any = None,
                        fps: Any = None, speed: Any = None) -> None:
    """Validate video options given on the command line (None = not given, the default is used).

    Raises:
        RenderError: one line naming the bad value and what is allowed.
    """
    if camera is not None:
        parse_camera(camera)
    if width is not None or height is not None:
        check_size(640 if width is None else width, 480 if height is None else height)
    for name, v, (lo, hi) in (("fps", fps, FPS_RANGE), ("speed", speed, SPEED_RANGE)):
        if v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or not lo <= v <= hi:
            raise RenderError(f"{name} {v!r} is not allowed; use a number from {lo:g} to {hi:g}")


def _progress(label: str, j: int, n: int, t0: float) -> None:
    if j + 1 != n and (j % max(n // 20, 1)):
        return
    frac = (j + 1) / n
    bar = "#" * int(frac * 30)
    rate = (j + 1) / max(time.perf_counter() - t0, 1e-9)
    end = "\n" if j + 1 == n else ""
    sys.stderr.write(f"\r  {label}: [{bar:<30}] {frac * 100:5.1f} % ({j + 1}/{n} frames, "
                     f"{rate:.1f} frames/s){end}")
    sys.stderr.flush()


def _writer(path: Path, fps: float) -> Any:
    import imageio.v2 as imageio

    if path.suffix.lower() == ".gif":
        # Pillow quantises each frame with its own palette (better than ffmpeg's fixed one).
        return imageio.get_writer(path, format="GIF", mode="I", duration=1000.0 / fps, loop=0)
    return imageio.get_writer(path, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                              pixelformat="yuv420p", macro_block_size=2,
                              ffmpeg_log_level="error",
                              output_params=["-crf", str(CRF), "-preset", "veryfast"])


def render_video(results: Sequence[Any], out_path: Path, *, camera: str = "three_quarter",
                 width: int = 640, height: int = 480, fps: float = 30.0, speed: float = 1.0,
                 settings: RenderSettings | str = FAST, progress: bool = True) -> Path:
    """Render the video of one run, or of several runs side by side, to ``out_path``.

    results: RunResults (``log`` and ``meta``); with several, each panel is ``width`` ×
        ``height`` and labelled with its scenario name and coupling on/off; the video is
        ``n · width + (n - 1) · GAP_PX`` wide (rounded up to even), and as long as the longest
        run (a shorter one holds its last frame). A run with vision (a [vision] table) gets
        its two eye-camera views, with the detection drawn on them, below the scene view.
    out_path: ``.mp4`` (H.264) or ``.gif``.
    fps: frames per second of the video; speed: simulated seconds per video second.
    settings: quality and overlays, or a preset name: fast (default), shadows, mujoco.
    Returns ``out_path``. Progress goes to stderr.

    Raises:
        RenderError: bad options, no GL backend, or a log that cannot be replayed.
    """
    out_path = Path(out_path)
    check_video_options(camera=camera, width=width, height=height, fps=fps, speed=speed)
    if out_path.suffix.lower() not in FORMATS:
        raise RenderError(f"video file {str(out_path)!r} must end in {' or '.join(FORMATS)}")
    if not results:
        raise RenderError("no run to render")
    spec = parse_camera(camera)
    settings = resolve_settings(settings)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    renderers: list[FrameRenderer] = []
    eyes: list[Any] = []
    fd, tmp_name = tempfile.mkstemp(prefix=f".{out_path.stem}.", suffix=out_path.suffix,
                                    dir=out_path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        for r in results:
            renderers.append(FrameRenderer(r, width, height, spec, settings))
            eyes.append(_eye_panel(r, width))
        longest = max(renderers, key=lambda fr: fr.duration_s)
        times = longest.t[frame_ticks(longest.t, fps, speed)]
        ticks = [[fr.tick_at(t) for t in times] for fr in renderers]
        n = len(times)
        total_w = len(renderers) * width + (len(renderers) - 1) * GAP_PX
        total_w += total_w % 2
        eye_h = max((e.h for e in eyes if e is not None), default=0)
        frame = np.zeros((height + eye_h, total_w, 3), dtype=np.uint8)
        writer = _writer(tmp, fps)
        t0 = time.perf_counter()
        try:
            for j in range(n):
                for i, fr in enumerate(renderers):
                    x = i * (width + GAP_PX)
                    frame[:height, x:x + width] = fr.render(ticks[i][j])
                    if eyes[i] is not None:
                        panel = eyes[i].render(ticks[i][j])
                        frame[height:height + panel.shape[0], x:x + panel.shape[1]] = panel
                writer.append_data(frame)
                if progress:
                    _progress(out_path.name, j, n, t0)
        finally:
            writer.close()
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a video is an ordinary file
        os.replace(tmp, out_path)
    except BaseException:
        if progress:
            sys.stderr.write("\n")
        tmp.unlink(missing_ok=True)
        raise
    finally:
        for fr in renderers:
            fr.close()
        for e in eyes:
            if e is not None:
                e.close()
    return out_path


#: Panels drawn under the scene for a log whose metadata has the key: the module and class of
#: each (an addon's plug-in, found by name so that rendering does not depend on the addon).
PANELS = {"vision": ("cpsim.vision.panel", "EyePanel")}


def _eye_panel(result: Any, width: int) -> Any:
    """The panel of an addon's run (the eye cameras of a vision run), across ``width``."""
    import importlib

    for key, (module, name) in PANELS.items():
        if key in result.meta:
            panel = getattr(importlib.import_module(module), name)
            w = (width // 2) & ~1
            return panel(result, width=w, height=(w * 3 // 4) & ~1)
    return None
