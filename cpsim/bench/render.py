"""Benchmark: offscreen rendering (EGL on this machine) and the video of a 3 s scenario.

Rows: frames/s of :class:`~cpsim.render.frames.FrameRenderer` (replay + overlays + GL + read
back) at 640×480 with the default settings (``FAST``: no shadow, no reflection, no MSAA, 16 × 8
tessellation), with ``SHADOWS`` (FAST plus the key light's shadow), with the scene's own settings
(offsamples 0, shadowsize 1024, shadow, reflection, 28 × 16) and with MuJoCo's quality defaults;
frames/s at 1280×720 (``FAST``); the total time to render and encode the MP4 of the ``hold``
scenario cut to 3 s (30 frames/s, 640×480; the simulation itself is not counted).
Each frame rate is the median over blocks of frames (the machine is shared; medians resist the
other processes better than means).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from cpsim.render.frames import FAST, MUJOCO_DEFAULTS, SHADOWS, FrameRenderer, RenderSettings

SECTION = "render"
#: Target of the issue: frames/s at 640×480 on this CPU-only machine.
TARGET_FPS_640 = 25.0
#: The scene's own settings: MSAA off, 1024 shadow map, reflection on, full tessellation.
SCENE_SETTINGS = RenderSettings(offsamples=0, shadowsize=1024, numslices=28, numstacks=16,
                                shadows=True, reflection=True)


def _result(duration_s: float) -> Any:
    """A real run of ``hold`` cut to ``duration_s``, or a synthetic log if the runner fails."""
    try:
        from cpsim.scenario import load_scenario
        from cpsim.sim import run

        return run(load_scenario("hold", {"run.duration_s": duration_s})), "hold"
    except Exception as e:  # the benchmark still measures the renderer
        from cpsim.render.synthetic import synthetic_result

        return synthetic_result(duration_s, dt=0.001, lag_s=0.2), f"synthetic ({e})"


def _fps(result: Any, width: int, height: int, settings: RenderSettings, n: int,
         blocks: int) -> tuple[float, float]:
    """(median, best) frames/s over ``blocks`` blocks of ``n`` frames spread over the run."""
    with FrameRenderer(result, width, height, "three_quarter", settings) as fr:
        ticks = np.linspace(0, len(fr.t) - 1, n * blocks).astype(int)
        fr.render(int(ticks[0]))  # warm-up (shader compilation, texture upload)
        per = []
        for b in range(blocks):
            t0 = time.perf_counter()
            for k in ticks[b * n:(b + 1) * n]:
                fr.render(int(k))
            per.append(n / (time.perf_counter() - t0))
    return float(np.median(per)), float(np.max(per))


def run(quick: bool) -> list[dict]:
    from cpsim.render import backend
    from cpsim.render.video import render_video

    result, source = _result(3.0)
    n, blocks = (10, 3) if quick else (30, 5)
    gl = backend.backend_name()
    note = f"{gl}, three_quarter camera, all overlays, log: {source}"
    rows: list[dict] = []
    fast, best = _fps(result, 640, 480, FAST, n, blocks)
    rows.append({"section": SECTION, "name": "frames/s 640x480 (default FAST)", "value": fast,
                 "unit": "frames/s", "target": TARGET_FPS_640, "better": "higher",
                 "note": f"offsamples 0, shadows off, reflection off, "
                         f"tessellation 16x8; best block {best:.1f}; {note}"})
    for label, s in (("SHADOWS: FAST + shadow", SHADOWS), ("scene settings", SCENE_SETTINGS),
                     ("MuJoCo defaults", MUJOCO_DEFAULTS)):
        med, best = _fps(result, 640, 480, s, max(n // 2, 5), blocks)
        rows.append({"section": SECTION, "name": f"frames/s 640x480 ({label})", "value": med,
                     "unit": "frames/s", "better": "higher",
                     "ratio_to": "frames/s 640x480 (default FAST)",
                     "note": f"offsamples {s.offsamples}, shadowsize {s.shadowsize}, shadows "
                             f"{'on' if s.shadows else 'off'}, reflection "
                             f"{'on' if s.reflection else 'off'}, tessellation "
                             f"{s.numslices}x{s.numstacks}; best block {best:.1f}"})
    med, best = _fps(result, 1280, 720, FAST, n, blocks)
    rows.append({"section": SECTION, "name": "frames/s 1280x720 (default FAST)", "value": med,
                 "unit": "frames/s", "better": "higher", "note": f"best block {best:.1f}; {note}"})
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        render_video([result], Path(tmp) / "hold.mp4", width=640, height=480, fps=30.0,
                     progress=False)
        total = time.perf_counter() - t0
    rows.append({"section": SECTION, "name": "video of a 3 s scenario (640x480, 30 fps, MP4)",
                 "value": total, "unit": "s", "better": "lower",
                 "note": f"91 frames rendered + H.264 encoded (libx264 veryfast, crf 20), "
                         f"simulation not counted; {note}"})
    return rows


if __name__ == "__main__":
    for r in run(quick=True):
        print(f"{r['name']:<52} {r['value']:8.2f} {r['unit']}  {r.get('note', '')}")
