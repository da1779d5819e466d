"""Vision over the reaching grid: the ball on each of the 25 targets, reached from home.

``measure_grid`` runs ``reach_ball`` with the ball on each grid target (gaze on) and returns a
row per target: where it is, when the ball was first fixed in stereo, and where the hand
ended. ``fixed_eyes_visibility`` renders the fixed eyes (gaze = false: looking at the middle
of the workspace) once per target and says how much of the ball each eye sees, from the
segmentation ground truth. ``stereo_frame_cost_ms`` times one stereo frame.
``scripts/vision_grid.py`` prints them.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from cpsim.robot import load_robot
from cpsim.robots import load_spec
from cpsim.robots.build import scene_spec


def grid_targets() -> tuple[np.ndarray, np.ndarray]:
    """Names (25, 2) [cm] and points (25, 3) [m] of the reaching grid."""
    robot = load_robot(scene_spec(load_spec("db")))
    return robot.reach_targets()


def measure_grid(duration_s: float = 4.0, gaze: bool = True,
                 progress: Any = None) -> list[dict[str, Any]]:
    """One reach_ball run per grid target; a row of metrics per target."""
    from cpsim.scenario import load_scenario
    from cpsim.sim import run

    names, points = grid_targets()
    rows = []
    for name, p in zip(names, points, strict=True):
        sc = load_scenario("reach_ball", {"vision.ball_xyz_m": [float(x) for x in p],
                                          "vision.gaze": gaze, "run.duration_s": duration_s})
        m = run(sc).metrics
        rows.append({"target_cm": [int(x) for x in name], "ball_m": [float(x) for x in p],
                     "acquired_s": m["ball_acquired_s"], "hand_to_ball_m": m["hand_to_ball_m"],
                     "reached": m["target_reached"], "frames_lost": m["frames_lost"],
                     "failure": m["failure"]})
        if progress is not None:
            progress(rows[-1])
    return rows


def fixed_eyes_visibility() -> list[dict[str, Any]]:
    """Per grid target: the fraction of the ball each fixed eye sees (segmentation truth)."""
    from cpsim.scenario import scenario_from_dict
    from cpsim.vision.addon import BALL_BODY, BALL_GEOM, CAMERAS, EYE_CAM, VisionAddon
    from cpsim.vision.cameras import EyeRenderer, camera_at
    from cpsim.vision.gaze import look_at
    from cpsim.vision.truth import eye_truth

    sc = scenario_from_dict({"vision": {"gaze": False}})
    addon = VisionAddon(sc.extra["vision"], sc)
    spec = scene_spec(load_spec("db"))
    addon.build(spec)
    robot = load_robot(spec)
    m, d = robot.mj_model, robot.mj_data
    cams = {e: m.camera(EYE_CAM[e]).id for e in CAMERAS}
    names, points = robot.reach_targets()
    d.qpos[robot.qpos_adr] = look_at(robot, robot.home_q, points.mean(axis=0), cams)
    robot_geoms = m.body_rootid[m.geom_bodyid] == m.body(load_spec("db").base).id
    w, h, r = sc.extra["vision"]["width"], sc.extra["vision"]["height"], \
        sc.extra["vision"]["ball_radius_m"]
    renderer = EyeRenderer(m, w, h)
    rows = []
    try:
        for name, p in zip(names, points, strict=True):
            d.mocap_pos[int(m.body(BALL_BODY).mocapid[0])] = p
            mujoco.mj_forward(m, d)
            seen = {}
            for e in CAMERAS:
                seg = renderer.segments(d, cams[e])
                cam = camera_at(m, d, cams[e], w, h)
                seen[e] = eye_truth(seg, cam, p, r, m.geom(BALL_GEOM).id, robot_geoms).visible
            rows.append({"target_cm": [int(x) for x in name], **{f"{e}_visible": seen[e]
                                                                 for e in CAMERAS}})
    finally:
        renderer.close()
    return rows


def stereo_frame_cost_ms(blocks: int = 5, n: int = 20) -> dict[str, float]:
    """Median time [ms] of one stereo frame at the default 320x240 (ball at the grid centre):
    both eyes rendered, segmented into blobs and matched (``colour``), and the same plus the
    segmentation ground truth of both eyes (``with_truth``, what a frame without a
    measurement, or every frame with truth_every_frame, costs)."""
    import time

    from cpsim.scenario import scenario_from_dict
    from cpsim.vision.addon import BALL_BODY, CAMERAS, EYE_CAM, VisionAddon
    from cpsim.vision.cameras import EyeRenderer, camera_at
    from cpsim.vision.gaze import look_at
    from cpsim.vision.segment import ColourThreshold, blobs
    from cpsim.vision.stereo import match

    sc = scenario_from_dict({"vision": {}})
    v = sc.extra["vision"]
    addon = VisionAddon(v, sc)
    spec = scene_spec(load_spec("db"))
    addon.build(spec)
    robot = load_robot(spec)
    m, d = robot.mj_model, robot.mj_data
    cams = {e: m.camera(EYE_CAM[e]).id for e in CAMERAS}
    p = robot.reach_targets()[1][12]
    d.qpos[robot.qpos_adr] = look_at(robot, robot.home_q, p, cams)
    d.mocap_pos[int(m.body(BALL_BODY).mocapid[0])] = p
    mujoco.mj_forward(m, d)
    renderer, thr = EyeRenderer(m, v["width"], v["height"]), ColourThreshold()

    def frame(truth: bool) -> None:
        found, pins = {}, {}
        for e in CAMERAS:
            found[e], _ = blobs(renderer.render(d, cams[e]), thr, v["min_area_px"])
            pins[e] = camera_at(m, d, cams[e], v["width"], v["height"])
            if truth:
                renderer.segments(d, cams[e])
        match(found["right"], found["left"], pins, v["ball_radius_m"], v["max_ray_gap_m"],
              v["min_area_ratio"])

    out = {}
    try:
        for name, truth in (("colour", False), ("with_truth", True)):
            frame(truth)
            per = []
            for _ in range(blocks):
                t0 = time.perf_counter()
                for _ in range(n):
                    frame(truth)
                per.append((time.perf_counter() - t0) / n * 1e3)
            out[name] = float(np.median(per))
    finally:
        renderer.close()
    return out


def markdown(rows: list[dict[str, Any]]) -> str:
    """The grid runs as a Markdown table."""
    out = ["| target [cm] (h, v) | acquired at [s] | hand to ball [mm] | reached |",
           "|---|---|---|---|"]
    for r in rows:
        acq = "never" if r["acquired_s"] is None else f"{r['acquired_s']:.3f}"
        out.append(f"| {r['target_cm'][0]}, {r['target_cm'][1]} | {acq} | "
                   f"{r['hand_to_ball_m'] * 1e3:.1f} | {'yes' if r['reached'] else 'NO'} |")
    return "\n".join(out)
