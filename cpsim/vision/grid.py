"""Vision over the reaching grid: the ball on each of the 25 targets, reached from home.

``measure_grid`` runs ``reach_ball`` with the ball on each grid target (gaze on) and returns a
row per target: where it is, when the ball was first fixed in stereo, and where the hand
ended. ``fixed_eyes_visibility`` renders the fixed eyes (gaze = false: looking at the middle of
the workspace) once per target and says which targets both eyes see whole, from the
segmentation ground truth. ``scripts/vision_grid.py`` prints both as Markdown tables.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from cpsim import constants
from cpsim.robot import load_robot


def grid_targets() -> tuple[np.ndarray, np.ndarray]:
    """Names (25, 2) [cm] and points (25, 3) [m] of the reaching grid."""
    robot = load_robot(mujoco.MjSpec.from_file(str(constants.SCENE_XML)))
    return robot.reach_targets()


def measure_grid(duration_s: float = 4.0, gaze: bool = True,
                 progress: Any = None) -> list[dict[str, Any]]:
    """One reach_ball run per grid target; a row of metrics per target."""
    from cpsim.runner import run
    from cpsim.scenario import load_scenario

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
    spec = mujoco.MjSpec.from_file(str(constants.SCENE_XML))
    addon.build(spec)
    robot = load_robot(spec)
    m, d = robot.mj_model, robot.mj_data
    cams = {e: m.camera(EYE_CAM[e]).id for e in CAMERAS}
    names, points = robot.reach_targets()
    d.qpos[robot.qpos_adr] = look_at(robot, robot.home_q, points.mean(axis=0), cams)
    robot_geoms = m.body_rootid[m.geom_bodyid] == m.body(constants.PELVIS).id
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


def markdown(rows: list[dict[str, Any]]) -> str:
    """The grid runs as a Markdown table."""
    out = ["| target [cm] (h, v) | acquired at [s] | hand to ball [mm] | reached |",
           "|---|---|---|---|"]
    for r in rows:
        acq = "never" if r["acquired_s"] is None else f"{r['acquired_s']:.3f}"
        out.append(f"| {r['target_cm'][0]}, {r['target_cm'][1]} | {acq} | "
                   f"{r['hand_to_ball_m'] * 1e3:.1f} | {'yes' if r['reached'] else 'NO'} |")
    return "\n".join(out)
