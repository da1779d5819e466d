"""Offscreen rendering of a run's log: frames, overlays, videos and the filmstrip.

Frames are made by replaying the log through ``mj_forward`` after the run, never inside the
physics loop, so nothing here is needed to simulate (and the physics tests need no GL).

- :mod:`cpsim.render.backend`: the GL backend (EGL, OSMesa fallback) and its errors;
- :mod:`cpsim.render.cameras`: camera names of the CLI and the free camera;
- :mod:`cpsim.render.overlays`: target, ghost of the plan, hand paths, force arrow, hold marker;
- :mod:`cpsim.render.frames`: :class:`~cpsim.render.frames.FrameRenderer`, one run's frames;
- :mod:`cpsim.render.video`: MP4/GIF of one run or of several side by side;
- :mod:`cpsim.render.filmstrip`: a PNG of key frames around each perturbation.
"""

from __future__ import annotations

__all__ = ["FrameRenderer", "RenderSettings", "check_video_options", "render_video",
           "write_filmstrip"]


def __getattr__(name: str):  # lazy: importing cpsim.render must not create a GL context
    if name in ("FrameRenderer", "RenderSettings"):
        from cpsim.render import frames
        return getattr(frames, name)
    if name in ("check_video_options", "render_video"):
        from cpsim.render import video
        return getattr(video, name)
    if name == "write_filmstrip":
        from cpsim.render.filmstrip import write_filmstrip
        return write_filmstrip
    raise AttributeError(name)
