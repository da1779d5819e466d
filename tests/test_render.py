"""Rendering, for real with EGL (Mesa's llvmpipe on CI): frames, ghost, cameras, backend errors.

Real runs of ``hold`` and ``hold_open_loop`` cut to 1.5 s (the hold is 0.6–1.4 s) are made once
per module; frames are small (160 × 120) to keep the whole file fast on 2 cores.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from cpsim.errors import RenderError
from cpsim.render import backend
from cpsim.render.cameras import NAMED_CAMERAS, parse_camera
from cpsim.render.frames import FAST, FrameRenderer, RenderSettings, frame_ticks
from cpsim.render.overlays import PATH_GEOM
from cpsim.render.synthetic import synthetic_result

W, H = 160, 120
#: Settings with only the ghost among the overlays, so image differences are the ghost's.
GHOST_ONLY = RenderSettings(paths=False, text=False)
NO_OVERLAYS = RenderSettings(ghost=False, paths=False, text=False)


@pytest.fixture(scope="module")
def runs():
    from cpsim.scenario import load_scenario
    from cpsim.sim import run

    return {name: run(load_scenario(name, {"run.duration_s": 1.5}))
            for name in ("hold", "hold_open_loop")}


def _driven_error(result) -> np.ndarray:
    joints = result.meta["joints"]
    idx = [joints.index(j) for j in result.meta["driven"]]
    return np.abs(result.log["plan_y"] - result.log["q"][:, idx]).max(axis=1)


def test_frame_shape_dtype_not_blank_and_moves(runs):
    with FrameRenderer(runs["hold"], W, H) as fr:
        a = fr.render(0)
        b = fr.render(fr.tick_at(0.5))  # mid-reach, before the hold
        c = fr.render(fr.tick_at(0.5))
    assert a.shape == (H, W, 3) and a.dtype == np.uint8
    assert a.std() > 10.0, "frame is blank"
    assert len(np.unique(a.reshape(-1, 3), axis=0)) > 50
    moved = np.abs(a.astype(int) - b.astype(int)).max(axis=2) > 30
    assert moved.sum() > 20, "the arm moved but the frames are the same"
    np.testing.assert_array_equal(b, c)  # replay is deterministic


def test_ghost_only_where_plan_and_state_differ(runs):
    r = runs["hold_open_loop"]
    err = _driven_error(r)
    with FrameRenderer(r, W, H, settings=GHOST_ONLY) as ghost, \
            FrameRenderer(r, W, H, settings=NO_OVERLAYS) as bare:
        k0 = 0
        assert err[k0] < 1e-9
        assert np.array_equal(ghost.render(k0), bare.render(k0))
        assert ghost.last_ghost_geoms == 0
        k1 = ghost.tick_at(1.2)  # held, open loop: the plan runs on without the arm
        assert err[k1] > 0.05
        img_g, img_b = ghost.render(k1), bare.render(k1)
        assert ghost.last_ghost_geoms > 0
        diff = np.abs(img_g.astype(int) - img_b.astype(int)).max(axis=2) > 20
        assert diff.sum() > 30
        # The ghost is blue: the pixels it changes get bluer.
        assert (img_g[diff][:, 2].astype(int) - img_b[diff][:, 2]).mean() > 0


def test_no_ghost_when_plan_equals_state():
    r = synthetic_result(0.5, lag_s=0.0)
    with FrameRenderer(r, W, H, settings=GHOST_ONLY) as ghost, \
            FrameRenderer(r, W, H, settings=NO_OVERLAYS) as bare:
        for k in (0, 25, 50):
            assert np.array_equal(ghost.render(k), bare.render(k))
            assert ghost.last_ghost_geoms == 0


def test_overlays_draw_hold_marker_only_while_held(runs):
    r = runs["hold"]
    plain = RenderSettings(ghost=False, paths=False, text=False)
    with FrameRenderer(r, W, H, "closeup", settings=plain) as fr:
        fr.render(fr.tick_at(1.0))
        held = fr.scene.ngeom
        fr.render(fr.tick_at(0.3))
        free = fr.scene.ngeom
    assert held == free + 1


@pytest.mark.parametrize("camera", [*NAMED_CAMERAS, "free:120,-20,3.5"])
def test_every_camera_renders(runs, camera):
    with FrameRenderer(runs["hold"], 64, 48, camera, settings=NO_OVERLAYS) as fr:
        img = fr.render(0)
    assert img.shape == (48, 64, 3) and img.std() > 3.0


def test_bad_camera_is_one_line():
    with pytest.raises(RenderError, match=r"unknown camera 'top'; allowed: front, side, "
                       r"three_quarter, closeup, left_eye, right_eye, free:"):
        parse_camera("top")
    with pytest.raises(RenderError, match=r"free camera needs three numbers"):
        parse_camera("free:1,2")
    with pytest.raises(RenderError, match=r"elevation 120 deg is outside \[-90, 90\]"):
        parse_camera("free:0,120,3")


@pytest.mark.parametrize("w,h,bad", [(641, 480, "width 641"), (640, 0, "height 0"),
                                     (8000, 480, "width 8000"), (640.0, 480, "width 640.0")])
def test_bad_resolution_is_one_line(runs, w, h, bad):
    with pytest.raises(RenderError, match=rf"^{bad} is not allowed; use an even number of "
                       r"pixels from 16 to \d+$"):
        FrameRenderer(runs["hold"], w, h)


def test_frame_ticks_follow_fps_and_speed():
    t = np.arange(1501) * 0.001
    k = frame_ticks(t, fps=30.0, speed=1.0)
    assert len(k) == 46 and k[0] == 0 and k[-1] == 1500
    np.testing.assert_allclose(t[k[:4]], [0, 1 / 30, 2 / 30, 3 / 30], atol=1e-3)
    assert len(frame_ticks(t, fps=30.0, speed=0.5)) == 91  # slow motion: twice the frames


def test_no_backend_names_the_packages(monkeypatch):
    def fail(name):
        raise ImportError(f"lib{name} not found")

    monkeypatch.setattr(backend, "_selected", None)
    monkeypatch.setattr(backend, "_import_context_class", fail)
    monkeypatch.setattr(backend, "_purge_opengl", lambda: None)
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    with pytest.raises(RenderError) as e:
        backend.gl_context_class()
    msg = str(e.value)
    assert "\n" not in msg
    assert "libegl1 libgl1-mesa-dri (egl)" in msg and "libosmesa6 (osmesa)" in msg
    assert "egl: ImportError: libegl not found" in msg


def test_backend_is_egl_by_default():
    assert backend.backend_name() in ("egl", "osmesa")
    # The default settings are the fast ones the benchmark measures.
    assert (FAST.offsamples, FAST.shadows, FAST.reflection) == (0, False, False)


def test_quality_presets_render_and_differ(runs):
    imgs = {}
    for q in ("fast", "shadows", "mujoco"):
        with FrameRenderer(runs["hold"], W, H, settings=q) as fr:
            imgs[q] = fr.render(0).astype(int)
    assert np.abs(imgs["fast"] - imgs["shadows"]).mean() > 1.0  # the shadow is drawn
    with pytest.raises(RenderError, match=r"unknown render quality 'best'; allowed: fast, "
                       r"shadows, mujoco"):
        FrameRenderer(runs["hold"], W, H, settings="best")


def test_osmesa_is_the_fallback(monkeypatch):
    class FakeContext:
        def __init__(self, w, h):
            pass

        def make_current(self):
            pass

        def free(self):
            pass

    tried = []

    def importer(name):
        tried.append(name)
        if name == "egl":
            raise OSError("libEGL.so.1: cannot open shared object file")
        return FakeContext

    monkeypatch.setattr(backend, "_selected", None)
    monkeypatch.setattr(backend, "_import_context_class", importer)
    monkeypatch.setattr(backend, "_purge_opengl", lambda: None)
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    assert backend.gl_context_class() == ("osmesa", FakeContext)
    assert tried == ["egl", "osmesa"]


def test_user_choice_of_backend_is_respected(monkeypatch):
    def fail(name):
        raise ImportError("no glfw")

    monkeypatch.setattr(backend, "_selected", None)
    monkeypatch.setattr(backend, "_import_context_class", fail)
    monkeypatch.setattr(backend, "_purge_opengl", lambda: None)
    monkeypatch.setenv("MUJOCO_GL", "glfw")
    with pytest.raises(RenderError, match=r"glfw: ImportError: no glfw\); install the system "
                       r"packages libglfw3"):
        backend.gl_context_class()


def _decor(scene, geom_type):
    return [scene.geoms[i] for i in range(scene.ngeom)
            if scene.geoms[i].type == geom_type
            and scene.geoms[i].category == mujoco.mjtCatBit.mjCAT_DECOR]


def test_target_marker_force_arrow_and_paths():
    push = {"kind": "push", "start_s": 0.2, "stop_s": 0.3, "label": "push", "body": "r_hand",
            "force_n": [0.0, 0.0, -40.0], "torque_nm": [0.0, 0.0, 0.0]}
    r = synthetic_result(0.5, lag_s=0.2, perturbations=[push])
    with FrameRenderer(r, W, H, settings=RenderSettings(ghost=False, text=False)) as fr:
        fr.render(fr.tick_at(0.25))
        spheres = _decor(fr.scene, mujoco.mjtGeom.mjGEOM_SPHERE)
        assert any(np.allclose(g.pos, r.meta["target_xyz"]) for g in spheres)
        arrows = _decor(fr.scene, mujoco.mjtGeom.mjGEOM_ARROW)
        assert len(arrows) == 1
        hand = fr.data.xipos[fr.model.body("r_hand").id]
        np.testing.assert_allclose(arrows[0].pos, hand - [0, 0, -0.4], atol=1e-9)  # from above
        lines = len(_decor(fr.scene, PATH_GEOM))
        fr.render(fr.tick_at(0.45))  # push over: no arrow
        assert not _decor(fr.scene, mujoco.mjtGeom.mjGEOM_ARROW)
        assert fr.overlays.path_apart.any() and lines > 0
    same = synthetic_result(0.5, lag_s=0.0)
    with FrameRenderer(same, W, H, settings=RenderSettings(ghost=False, text=False)) as fr:
        fr.render(len(fr.t) - 1)
        n_samples = int(np.searchsorted(fr.overlays.path_ticks, len(fr.t) - 1, side="right"))
        # plan == state: only the actual path (segments + the closing one), no planned path
        assert not fr.overlays.path_apart.any()
        assert len(_decor(fr.scene, PATH_GEOM)) == n_samples
