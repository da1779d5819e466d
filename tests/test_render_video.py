"""Videos and the filmstrip, written and decoded for real (EGL + imageio-ffmpeg)."""

from __future__ import annotations

import numpy as np
import pytest

from cpsim.errors import RenderError
from cpsim.render.filmstrip import FRAME_H, FRAME_W, GAP_PX, key_times, write_filmstrip
from cpsim.render.frames import FrameRenderer
from cpsim.render.synthetic import synthetic_result
from cpsim.render.video import GAP_PX as VGAP
from cpsim.render.video import check_video_options, render_video

iio = pytest.importorskip("imageio.v3")
W, H = 160, 120


@pytest.fixture(scope="module")
def runs():
    from cpsim.scenario import load_scenario
    from cpsim.sim import run

    return {name: run(load_scenario(name, {"run.duration_s": 1.5}))
            for name in ("hold", "hold_open_loop")}


def test_mp4_decodes_with_frame_count_and_size(runs, tmp_path):
    out = render_video([runs["hold"]], tmp_path / "v.mp4", width=W, height=H, fps=10.0)
    frames = iio.imread(out)
    assert frames.shape == (16, H, W, 3)  # 1.5 s at 10 frames/s: frames at 0, 0.1, ..., 1.5
    assert [p.name for p in tmp_path.iterdir()] == ["v.mp4"]  # no temporary left behind
    assert frames[0].std() > 10


def test_slow_motion_has_more_frames(tmp_path):
    r = synthetic_result(0.5, dt=0.01)
    out = render_video([r], tmp_path / "slow.mp4", width=W, height=H, fps=10.0, speed=0.5)
    assert iio.imread(out).shape[0] == 11


def test_side_by_side_has_both_runs(runs, tmp_path):
    a, b = runs["hold"], runs["hold_open_loop"]
    out = render_video([a, b], tmp_path / "ab.mp4", width=W, height=H, fps=4.0)
    frames = iio.imread(out)
    assert frames.shape == (7, H, 2 * W + VGAP, 3)
    last = frames[-1].astype(int)
    # Each panel is the corresponding run (up to H.264 loss), and the two differ.
    with FrameRenderer(a, W, H) as fa, FrameRenderer(b, W, H) as fb:
        ref_a, ref_b = fa.render(len(fa.t) - 1).astype(int), fb.render(len(fb.t) - 1).astype(int)
    left, right = last[:, :W], last[:, W + VGAP:]
    assert np.abs(left - ref_a).mean() < 6 and np.abs(right - ref_b).mean() < 6
    assert np.abs(left - ref_b).mean() > np.abs(left - ref_a).mean()
    assert np.abs(ref_a - ref_b).mean() > 0.5


def test_gif(tmp_path):
    r = synthetic_result(0.5, dt=0.01)
    out = render_video([r], tmp_path / "v.gif", width=W, height=H, fps=10.0, progress=False)
    frames = iio.imread(out)
    # Pillow merges identical consecutive frames (adding their durations), so at most 6.
    assert frames.shape[1:3] == (H, W) and 2 <= frames.shape[0] <= 6


def test_interrupted_render_leaves_nothing(tmp_path, monkeypatch):
    r = synthetic_result(0.5, dt=0.01)
    calls = {"n": 0}
    real = FrameRenderer.render

    def flaky(self, k, **kw):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(self, k, **kw)

    monkeypatch.setattr(FrameRenderer, "render", flaky)
    with pytest.raises(KeyboardInterrupt):
        render_video([r], tmp_path / "v.mp4", width=W, height=H, fps=10.0, progress=False)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kw,match", [
    ({"camera": "top"}, r"unknown camera 'top'; allowed: front, side"),
    ({"width": 641}, r"width 641 is not allowed; use an even number of pixels from 16 to 3840"),
    ({"height": 10}, r"height 10 is not allowed"),
    ({"fps": 0}, r"fps 0 is not allowed; use a number from 1 to 120"),
    ({"speed": -1.0}, r"speed -1.0 is not allowed; use a number from 0.01 to 100"),
])
def test_bad_options_are_one_line(kw, match):
    with pytest.raises(RenderError, match=match):
        check_video_options(**kw)


def test_bad_suffix(tmp_path):
    with pytest.raises(RenderError, match=r"must end in .mp4 or .gif"):
        render_video([synthetic_result(0.2)], tmp_path / "v.avi")


@pytest.mark.parametrize("args,match", [
    (["--camera", "top"], "unknown camera 'top'; allowed: front"),
    (["--width", "641"], "width 641 is not allowed"),
    (["--height", "99999"], "height 99999 is not allowed"),
])
def test_cli_render_bad_option_exits_2(runs, tmp_path, capsys, args, match):
    from cpsim.cli import main
    from cpsim.sim import save_log

    log = tmp_path / "log.npz"
    save_log(runs["hold"], log)
    rc = main(["render", str(log), "--out", str(tmp_path / "v.mp4"), *args])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and match in err
    assert not (tmp_path / "v.mp4").exists()


def test_cli_render_side_by_side(runs, tmp_path, capsys):
    from cpsim.cli import main
    from cpsim.sim import save_log

    paths = []
    for name, r in runs.items():
        paths.append(tmp_path / f"{name}.npz")
        save_log(r, paths[-1])
    out = tmp_path / "ab.mp4"
    rc = main(["render", *map(str, paths), "--side-by-side", "--out", str(out),
               "--width", "96", "--height", "64", "--fps", "2", "--camera", "closeup"])
    assert rc == 0, capsys.readouterr().err
    assert iio.imread(out).shape == (4, 64, 2 * 96 + VGAP, 3)


def test_filmstrip_key_frames(runs, tmp_path):
    r = runs["hold"]
    keys = key_times(1.5, r.meta["perturbations"])
    times = [t for t, _ in keys]
    assert times[0] == 0.0 and times[-1] == 1.5
    assert any("onset" in c for _, c in keys) and any("during" in c for _, c in keys)
    assert 0.6 in times and 1.0 in times
    out = write_filmstrip(r, tmp_path / "filmstrip.png")
    img = iio.imread(out)
    n = len(keys)
    assert img.shape == (FRAME_H, n * FRAME_W + (n - 1) * GAP_PX, 3)
    assert [p.name for p in tmp_path.iterdir()] == ["filmstrip.png"]
