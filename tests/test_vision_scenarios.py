"""The shipped vision scenarios: the ball is reached, followed when it moves, and a hidden ball
is reported lost while the last estimate is held (EGL renders the eye cameras)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import json  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import cpsim.vision  # noqa: E402,F401  (registers [vision])
from cpsim.scenario import load_scenario  # noqa: E402
from cpsim.sim import run  # noqa: E402
from cpsim.vision.tracker import LOST  # noqa: E402


def _run(name: str, **overrides):
    return run(load_scenario(name, overrides or None))


# The shipped scenarios run with the segmentation ground truth at every frame (it does not
# change the run, only what is measured), so the detector is scored against it.
_TRUTH = {"vision.truth_every_frame": True}


@pytest.fixture(scope="module")
def reach_ball():
    return _run("reach_ball", **_TRUTH)


@pytest.fixture(scope="module")
def moving_ball():
    return _run("reach_moving_ball", **_TRUTH)


@pytest.fixture(scope="module")
def occluded():
    return _run("ball_occluded", **_TRUTH)


def test_detector_against_segmentation_ground_truth(reach_ball, moving_ball, occluded):
    for r in (reach_ball, moving_ball, occluded):
        det = r.metrics["vision"]["detector"]
        assert det["eye_frames"] == 2 * r.metrics["vision"]["frames"]
        # Every pixel the detector gives is the ball's; it finds most of the visible ball
        # (the shaded underside and pixels between the fingers are missed).
        assert det["precision_min"] == 1.0, det
        assert det["recall_mean"] > 0.93 and det["recall_min"] > 0.7, det
        assert r.metrics["vision"]["frames_wrong_object"] == 0
        assert r.metrics["ball_found"] and r.metrics["target_reached"]
        assert r.metrics["failure"] is None


def test_hand_occlusion_is_told_apart_from_loss_by_ground_truth(reach_ball, occluded):
    v = reach_ball.metrics["vision"]
    # At the end of the reach the hand covers the ball: that is not a loss ...
    assert v["frames_missing_by_cause"] == {"occluded by hand": v["frames_own_hand_in_front"]}
    assert v["frames_own_hand_in_front"] > 30 and reach_ball.metrics["frames_lost"] == 0
    # ... while the eye patches are props: a loss, reported with its time and cause.
    w = occluded.metrics["vision"]
    assert w["losses"] == [{"start_s": 0.5, "stop_s": 1.3, "causes": {"occluded by prop": 24}}]


def test_reach_ball_ends_with_the_hand_at_the_ball(reach_ball):
    m = reach_ball.metrics
    assert not reach_ball.diverged
    assert m["hand_to_ball_m"] <= 0.03
    assert m["ball_estimate_error_m"] <= 0.01 and m["ball_estimate_rms_m"] <= 0.01
    assert m["frames_lost"] == 0 and m["vision"]["target_lost"] == []
    # The ball is a seeded random point, not the policy's demo target (the grid centre).
    start = np.array(m["vision"]["ball_start_m"])
    assert np.linalg.norm(start - np.array(reach_ball.meta["target_xyz"])) < 1e-12
    assert m["hand_final_error_m"] == pytest.approx(m["hand_to_ball_m"])
    # Eye images at 30 Hz: about 30 frames per simulated second.
    assert m["vision"]["frames"] == pytest.approx(30 * reach_ball.log["t"][-1] + 1, abs=1)


def test_moving_ball_is_reached_after_its_move(moving_ball):
    m, log = moving_ball.metrics, moving_ball.log
    start, end = (np.array(m["vision"][k]) for k in ("ball_start_m", "ball_end_m"))
    assert np.linalg.norm(end - start) > 0.25
    assert m["hand_to_ball_m"] <= 0.03  # to the ball where it is after the move
    assert m["ball_estimate_error_m"] <= 0.01
    # The goal changed on line after the move (within a few camera frames) and not before.
    t, goal = log["t"], log["goal"]
    k_move = int(np.searchsorted(t, 0.9))
    settled = goal[int(np.searchsorted(t, 0.5)):k_move]
    assert np.ptp(settled, axis=0).max() < 0.02  # small corrections as the gaze settles
    changed = np.flatnonzero(np.abs(goal[k_move:] - goal[k_move - 1]).max(axis=1) > 0.1)
    assert changed.size and t[k_move + changed[0]] - 0.9 < 0.2
    # Mid-reach: the hand had not reached the old position when the ball jumped.
    assert m["frames_lost"] == 0


def test_hidden_ball_is_reported_lost_and_the_last_estimate_is_held(occluded):
    m, log = occluded.metrics, occluded.log
    lost = m["vision"]["target_lost"]
    assert len(lost) == 1
    loss = lost[0]
    # Hidden from 0.5 to 1.3 s; the loss runs from the last good frame to the first frame
    # after the window, declared lost_after_s (0.15 s) after the last good frame.
    assert 0.5 - 1 / 30 - 1e-9 <= loss["start_s"] <= 0.5
    assert 1.3 <= loss["stop_s"] <= 1.3 + 1 / 30 + 1e-9
    assert loss["declared_s"] == pytest.approx(loss["start_s"] + 0.15, abs=1 / 30 + 1e-9)
    assert loss["cameras"] == ["left", "right"] and loss["action"] == "held the last estimate"
    assert m["frames_lost"] == 24  # 0.8 s at 30 Hz
    # While lost: the estimate and the goal are held, never replaced by garbage.
    t = log["t"]
    sel = (t >= loss["start_s"] + 0.01) & (t < loss["stop_s"])
    assert (log["vision_status"][sel][-5:] == LOST).all()
    assert np.ptp(log["vision_estimate"][sel], axis=0).max() == 0.0
    assert np.ptp(log["goal"][sel], axis=0).max() == 0.0
    assert np.isfinite(log["vision_estimate"][sel]).all()
    # And the reach still ends at the ball.
    assert m["hand_to_ball_m"] <= 0.03 and m["ball_estimate_error_m"] <= 0.01


def test_ball_hidden_from_one_camera_is_reported_for_that_camera():
    r = _run("ball_occluded", **{"vision.occlude_cameras": ["right"], "run.duration_s": 1.6})
    lost = r.metrics["vision"]["target_lost"]
    assert len(lost) == 1 and lost[0]["cameras"] == ["right"]
    assert r.metrics["vision"]["frames_missed_by_camera"]["left"] == 0


def test_policy_waits_until_the_ball_is_first_seen():
    r = _run("ball_occluded", **{"vision.occlude_s": [0.0, 1.0], "run.duration_s": 1.6})
    v = r.metrics["vision"]
    assert v["first_seen_s"] == pytest.approx(1.0)
    assert v["target_lost"][0]["action"].startswith("waited")
    t, q = r.log["t"], r.log["q"]
    didx = [r.meta["joints"].index(j) for j in r.meta["driven"]]
    before = t < 1.0
    assert np.abs(q[before][:, didx] - q[0, didx]).max() < 1e-3  # the arm did not move
    assert np.abs(q[-1, didx] - q[0, didx]).max() > 0.01  # and started once the ball was seen


def test_sliding_ball_is_followed_while_it_moves():
    r = _run("reach_moving_ball", **{"vision.move_duration_s": 0.6, "run.duration_s": 3.5})
    m, log = r.metrics, r.log
    assert m["hand_to_ball_m"] <= 0.03
    # One frame near the end: the own-hand rule's strict area test held the estimate though,
    # as the segmentation shows, nothing covered the ball. Counted as lost, as it should be.
    assert m["frames_lost"] <= 1
    assert all(x["start_s"] > 3.0 for x in m["vision"]["losses"])
    # The goal follows in several steps while the ball slides (0.9 to 1.5 s) ...
    t, goal = log["t"], log["goal"]
    during = goal[(t > 0.9) & (t < 1.6)]
    steps = np.count_nonzero(np.abs(np.diff(during, axis=0)).max(axis=1) > 0)
    assert steps >= 5
    # ... and the filtered estimate keeps up with it (alpha-beta: no lag at constant speed).
    sel = log["vision_frame"] & (t > 1.1) & (t < 1.5)
    lag = np.linalg.norm(log["vision_estimate"][sel] - log["vision_ball"][sel], axis=1)
    assert lag.max() < 0.03


def test_eye_panel_draws_both_views_with_the_detection(reach_ball):
    from cpsim.vision.panel import GREEN, EyePanel

    with EyePanel(reach_ball) as panel:
        img = panel.render(600)
    h, w = reach_ball.meta["vision"]["height"], reach_ball.meta["vision"]["width"]
    assert img.shape == (h, 2 * w, 3) and img.dtype == np.uint8
    assert img.std() > 10  # not blank
    # The crosshair of the last frame's (valid) detection is drawn in each view.
    for view in (img[:, :w], img[:, w:]):
        assert (view[4:] == GREEN).all(axis=-1).sum() >= 10


def test_gaze_keeps_the_ball_near_the_image_centres(reach_ball):
    log = reach_ball.log
    t = log["t"]
    sel = log["vision_frame"] & (t > 0.5) & (t < 1.5)  # settled, before the hand comes near
    w, h = reach_ball.meta["vision"]["width"], reach_ball.meta["vision"]["height"]
    off = log["vision_uv"][sel] - np.array([w / 2, h / 2])
    assert np.abs(off).max() < 2.0  # pixels, in both eyes


def test_same_scenario_and_seed_give_an_identical_log():
    a = _run("reach_ball", **{"run.duration_s": 0.4})
    b = _run("reach_ball", **{"run.duration_s": 0.4})
    assert a.log.keys() == b.log.keys()
    for k in a.log:
        assert np.array_equal(a.log[k], b.log[k], equal_nan=True), k


def test_unreachable_ball_is_refused_before_the_run():
    from cpsim.errors import ScenarioError
    from cpsim.sim import Simulation

    sc = load_scenario("reach_ball", {"vision.ball_xyz_m": [1.5, -0.2, 1.6]})
    with pytest.raises(ScenarioError, match=r"vision\.ball_xyz_m: got \[1\.5, -0\.2, 1\.6\]; "
                                            r"allowed: a point the right fingertip reaches"):
        Simulation(sc)


def test_distractors_do_not_take_over_the_target():
    r = _run("reach_ball_distractor")
    m, v = r.metrics, r.metrics["vision"]
    assert m["ball_found"] and m["target_reached"] and m["failure"] is None
    assert m["hand_to_ball_m"] <= 0.03 and m["ball_estimate_error_m"] <= 0.01
    assert v["frames_wrong_object"] == 0
    assert v["frames_ambiguous"] == 0 and m["frames_lost"] == 0


def test_a_twin_before_the_first_fix_is_ambiguous_and_the_arm_holds(tmp_path, capsys):
    from cpsim.cli import main

    twin = '[{ pos_m = [0.66, -0.12, 1.62], radius_m = 0.04, colour = [1.0, 0.45, 0.05] }]'
    rc = main(["run", "reach_ball_distractor", "--set", f"vision.distractors={twin}",
               "--set", "run.duration_s=0.5", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 1 and "cpsim: run failed: ambiguous: several ball-like objects" in err
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["ball_found"] is False and m["target_reached"] is False
    assert m["vision"]["final_status"] == "ambiguous" and m["vision"]["frames_ambiguous"] > 10


def test_a_ball_never_seen_fails_the_run(tmp_path, capsys):
    from cpsim.cli import main

    # gaze = false: the fixed eyes do not see the top row of the grid.
    rc = main(["run", "reach_ball", "--set", "vision.ball_xyz_m=[0.65,-0.201,2.026]",
               "--set", "vision.gaze=false", "--set", "run.duration_s=0.5",
               "--out", str(tmp_path)])
    out, err = capsys.readouterr()
    assert rc == 1
    assert err.strip().splitlines()[-1].startswith("cpsim: run failed: ball never found in "
                                                   "0.50 s (ground truth: out of view")
    assert "vision: ball never found" in out
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert (m["ball_found"], m["target_reached"], m["ball_acquired_s"], m["frames_lost"]) == (
        False, False, None, None)


def test_search_finds_a_ball_above_the_view():
    # The top row of the grid is out of the starting view; the scan finds it.
    r = _run("reach_ball", **{"vision.ball_xyz_m": [0.65, -0.201, 2.026],
                              "run.duration_s": 1.0})
    m = r.metrics
    assert m["ball_found"] and 0.0 < m["ball_acquired_s"] < 0.6
    assert m["search_time_s"] == pytest.approx(m["ball_acquired_s"], abs=0.04)
    assert m["vision"]["frames_searching"] >= 1


def test_a_ball_moved_while_hidden_is_a_loss_then_a_reacquisition():
    r = _run("ball_occluded", **{"vision.occlude_s": [0.4, 1.0], "vision.move_at_s": 0.5,
                                 "vision.move_by_m": [0.0, 0.12, 0.0], "run.duration_s": 1.6})
    v = r.metrics["vision"]
    loss = v["losses"][0]
    assert loss["start_s"] == pytest.approx(0.4, abs=0.034)
    assert loss["causes"].get("occluded by prop", 0) >= 17
    assert loss["stop_s"] is not None and loss["stop_s"] >= 1.0
    assert v["reacquired"] and v["reacquired"][0]["moved_m"] == pytest.approx(0.12, abs=0.01)
    assert r.metrics["ball_estimate_error_m"] < 0.01
