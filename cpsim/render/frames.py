"""Frames of a run: the log replayed through ``mj_forward`` on the model it was run with.

The replay model is rebuilt from ``meta["scene_xml"]`` (the compiled scene with the scenario's
props), so obstacles and hold anchors are where they were. The GL work is one offscreen
framebuffer per :class:`FrameRenderer`; several renderers (side by side) each own a context.

Speed on Mesa llvmpipe (2 cores, ``python scripts/bench.py --sections render``): the key
light's shadow pass (shadow map plus a second lit pass of the whole scene) costs 2–3× a frame
without it, the floor's reflection pass about 1.5×, MSAA 4 and the 4096 shadow map of MuJoCo's
defaults another 2×, and llvmpipe is partly vertex-bound, so the tessellation of the round
geoms matters too. :data:`FAST` (the default) drops shadows, the reflection and MSAA and halves
the tessellation (16 × 8 instead of 28 × 16); :data:`SHADOWS` puts the shadow back (about
half the frame rate); :data:`MUJOCO_DEFAULTS` is MuJoCo's own quality.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from cpsim.errors import RenderError
from cpsim.render import backend
from cpsim.render.cameras import CameraSpec, make_camera, parse_camera
from cpsim.render.overlays import Overlays
from cpsim.robots import load_spec
from cpsim.robots.build import compile_scene, scene_spec

#: Resolution limits [pixels] (even numbers: H.264 with yuv420p needs them).
MIN_SIZE_PX = 16
MAX_WIDTH_PX = 3840
MAX_HEIGHT_PX = 2160
#: Opacity of an obstacle while passable / solid (as in cpsim.perturbations; the saved scene
#: keeps whichever the run ended with).
OBSTACLE_ALPHA = (0.35, 0.9)
#: Extra scene slots for overlays (ghost, paths, markers) beyond the model's own geoms.
OVERLAY_GEOMS = 1500


@dataclass(frozen=True)
class RenderSettings:
    """Image quality versus speed, and which overlays to draw.

    offsamples: MSAA samples of the offscreen buffer (MuJoCo's default is 4).
    shadowsize: side of the shadow map [pixels] (MuJoCo's default is 4096).
    numslices / numstacks: tessellation of the built-in capsule, sphere and cylinder meshes
        (MuJoCo's defaults are 28 / 16); llvmpipe is vertex-bound here, so this matters most.
    shadows / reflection: the shadow pass and the floor's reflection pass.
    ghost, paths, text: the planned-posture ghost, the hand paths, the text overlay.
    """

    offsamples: int = 0
    shadowsize: int = 1024
    numslices: int = 16
    numstacks: int = 8
    shadows: bool = False
    reflection: bool = False
    ghost: bool = True
    paths: bool = True
    text: bool = True

    def __post_init__(self) -> None:
        if not 0 <= self.offsamples <= 16:
            raise RenderError(f"offsamples {self.offsamples} is outside [0, 16]")
        if not 0 <= self.shadowsize <= 8192:
            raise RenderError(f"shadowsize {self.shadowsize} is outside [0, 8192]")
        if not (3 <= self.numslices <= 64 and 1 <= self.numstacks <= 64):
            raise RenderError(f"numslices/numstacks {self.numslices}/{self.numstacks} outside "
                              "[3, 64] / [1, 64]")


#: The default: no shadow, no reflection, no MSAA, 16 × 8 tessellation (≥ 25 frames/s at
#: 640×480 on llvmpipe even with the machine shared).
FAST = RenderSettings()
#: FAST with the key light's shadow (1024 map): a depth cue, at about half the frame rate.
SHADOWS = RenderSettings(shadows=True)
#: MuJoCo's own quality defaults (MSAA 4, 4096 shadow map, reflections, 28 × 16 tessellation).
MUJOCO_DEFAULTS = RenderSettings(offsamples=4, shadowsize=4096, numslices=28, numstacks=16,
                                 shadows=True, reflection=True)
#: Settings by name (for a ``--quality`` option).
PRESETS: dict[str, RenderSettings] = {"fast": FAST, "shadows": SHADOWS,
                                      "mujoco": MUJOCO_DEFAULTS}


def resolve_settings(settings: RenderSettings | str) -> RenderSettings:
    """A RenderSettings, or the preset of that name (fast, shadows, mujoco)."""
    if isinstance(settings, RenderSettings):
        return settings
    if settings not in PRESETS:
        raise RenderError(f"unknown render quality {settings!r}; allowed: {', '.join(PRESETS)}")
    return PRESETS[settings]


def check_size(width: Any, height: Any) -> None:
    """Raise RenderError (one line) unless width × height is a resolution cpsim renders."""
    for name, v, hi in (("width", width, MAX_WIDTH_PX), ("height", height, MAX_HEIGHT_PX)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) \
                or not MIN_SIZE_PX <= v <= hi or v % 2:
            raise RenderError(f"{name} {v!r} is not allowed; use an even number of pixels "
                              f"from {MIN_SIZE_PX} to {hi}")


def replay_model(meta: dict[str, Any], width: int, height: int,
                 settings: RenderSettings) -> mujoco.MjModel:
    """The model a run was simulated with (from ``meta["scene_xml"]``), set up for rendering."""
    xml = meta.get("scene_xml")
    try:
        model = (mujoco.MjModel.from_xml_string(xml) if xml else compile_scene(scene_spec(
            load_spec(meta.get("robot") or "db"))))
    except ValueError as e:
        raise RenderError(f"the log's scene does not compile: {str(e).splitlines()[0]}") from None
    vis = model.vis
    vis.global_.offwidth = max(vis.global_.offwidth, width)
    vis.global_.offheight = max(vis.global_.offheight, height)
    vis.quality.offsamples = settings.offsamples
    vis.quality.shadowsize = settings.shadowsize
    vis.quality.numslices = settings.numslices
    vis.quality.numstacks = settings.numstacks
    return model


def _font_scale(height: int) -> int:
    if height <= 300:
        return mujoco.mjtFontScale.mjFONTSCALE_100.value
    if height <= 600:
        return mujoco.mjtFontScale.mjFONTSCALE_150.value
    return mujoco.mjtFontScale.mjFONTSCALE_200.value


class FrameRenderer:
    """Renders the frames of one run.

    Args:
        result: a RunResult (``log`` arrays and ``meta``), e.g. from ``runner.run`` or ``load_log``.
        width, height: frame size [pixels].
        camera: a CLI camera name (see :mod:`cpsim.render.cameras`) or a parsed CameraSpec.
        settings: quality and overlays, or a preset name (fast, shadows, mujoco).
        label: the title in the text overlay (default: scenario name and coupling on/off).

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, result: Any, width: int = 640, height: int = 480,
                 camera: str | CameraSpec = "three_quarter",
                 settings: RenderSettings | str = FAST, label: str | None = None):
        check_size(width, height)
        settings = resolve_settings(settings)
        self.width, self.height, self.settings = width, height, settings
        self.log, self.meta = result.log, result.meta
        self.t = np.asarray(self.log["t"], dtype=float)
        if len(self.t) == 0:
            raise RenderError("the log is empty: nothing to render")
        self.spec = camera if isinstance(camera, CameraSpec) else parse_camera(camera)
        self.model = m = replay_model(self.meta, width, height, settings)
        self.data = mujoco.MjData(m)
        robot = load_spec(self.meta.get("robot") or "db")
        key = robot.home_key
        if key and m.nkey and mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, key) >= 0:
            mujoco.mj_resetDataKeyframe(m, self.data, m.key(key).id)
        joints = self.meta.get("joints") or list(robot.joints)
        try:
            self.qpos_adr = np.array([int(m.joint(j).qposadr[0]) for j in joints])
            self.dof_adr = np.array([int(m.joint(j).dofadr[0]) for j in joints])
        except KeyError as e:
            raise RenderError(f"the log names a joint the model lacks: {e}") from None
        index = {j: i for i, j in enumerate(joints)}
        self.driven_idx = np.array([index[j] for j in self.meta.get("driven", [])], dtype=int)
        self.camera = make_camera(m, self.spec)
        self.option = mujoco.MjvOption()
        self.option.sitegroup[:] = 0  # sites (hold anchors, reference points) are not shown
        self.overlays = Overlays(m, self.log, self.meta, self.qpos_adr, self.driven_idx,
                                 np.asarray(self.option.geomgroup))
        self._obstacles = [(i, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM,
                                                 f"cpsim_{p['label']}_geom"))
                           for i, p in enumerate(self.meta.get("perturbations", []))
                           if p["kind"] == "obstacle"]
        name = self.meta.get("name", "run")
        coupling = self.meta.get("coupling")
        self.label = label if label is not None else (
            name if coupling is None else f"{name} (coupling {'on' if coupling else 'off'})")

        self._gl = backend.OffscreenContext(m, width, height, _font_scale(height))
        self._con = self._gl.con
        self.scene = mujoco.MjvScene(m, maxgeom=m.ngeom + OVERLAY_GEOMS)
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._buf = np.empty((height, width, 3), dtype=np.uint8)
        self.last_ghost_geoms = 0

    # -- time ----------------------------------------------------------------------------------
    @property
    def duration_s(self) -> float:
        return float(self.t[-1])

    def tick_at(self, t_s: float) -> int:
        """Index of the log row nearest to time ``t_s`` [s] (clamped to the run)."""
        k = int(np.searchsorted(self.t, t_s))
        if k >= len(self.t):
            return len(self.t) - 1
        if k > 0 and abs(self.t[k - 1] - t_s) <= abs(self.t[k] - t_s):
            return k - 1
        return k

    # -- frames --------------------------------------------------------------------------------
    def set_state(self, k: int) -> None:
        """Put the replay data at log row k (mj_forward: positions, velocities, derived)."""
        d = self.data
        d.qpos[self.qpos_adr] = self.log["q"][k]
        if "qd" in self.log:
            d.qvel[self.dof_adr] = self.log["qd"][k]
        mocap = self.log.get("mocap_pos")
        if mocap is not None and mocap.ndim == 3 and mocap.shape[1] == self.model.nmocap:
            d.mocap_pos[:] = mocap[k]  # hold anchors and moving props, where they were
        mujoco.mj_forward(self.model, d)
        active = self.log.get("active")
        for i, g in self._obstacles:
            if g >= 0 and active is not None and i < active.shape[1]:
                self.model.geom_rgba[g, 3] = OBSTACLE_ALPHA[bool(active[k, i])]

    def render(self, k: int, *, caption: str | None = None) -> np.ndarray:
        """The frame at log row k: (height, width, 3) uint8, a new array.

        caption: extra text at the bottom left (the filmstrip's event names).
        """
        if not 0 <= k < len(self.t):
            raise IndexError(f"tick {k} outside the log (0..{len(self.t) - 1})")
        s = self.settings
        self.set_state(k)
        mujoco.mjv_updateScene(self.model, self.data, self.option, None, self.camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        flags = self.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = s.shadows
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = s.reflection
        self.last_ghost_geoms = self.overlays.add(self.scene, self.data, k, ghost=s.ghost,
                                                  paths=s.paths)
        self._gl.make_current()
        mujoco.mjr_render(self._rect, self.scene, self._con)
        if s.text:
            self._text(k, caption)
        mujoco.mjr_readPixels(self._buf, None, self._rect, self._con)
        return np.flipud(self._buf).copy()  # GL's rows start at the bottom

    def _text(self, k: int, caption: str | None) -> None:
        font = mujoco.mjtFont.mjFONT_NORMAL
        t = float(self.t[k])
        mujoco.mjr_overlay(font, mujoco.mjtGridPos.mjGRID_TOPLEFT, self._rect,
                           f"{self.label}", f"t = {t:6.3f} s", self._con)
        active = self.log.get("active")
        names = [p["label"] for i, p in enumerate(self.meta.get("perturbations", []))
                 if active is not None and i < active.shape[1] and active[k, i]]
        lines = ([caption] if caption else []) + [f"{n} active" for n in names]
        if lines:
            mujoco.mjr_overlay(font, mujoco.mjtGridPos.mjGRID_BOTTOMLEFT, self._rect,
                               "\n".join(lines), "", self._con)
        if self.width >= 400 and (self.settings.ghost or self.settings.paths):
            mujoco.mjr_overlay(font, mujoco.mjtGridPos.mjGRID_BOTTOMRIGHT, self._rect,
                               "blue: plan\norange: hand", "", self._con)

    def close(self) -> None:
        if getattr(self, "_gl", None) is not None:
            self._gl.close()

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass


def frame_ticks(t: np.ndarray, fps: float, speed: float) -> np.ndarray:
    """Log rows of the video frames: frame j shows simulated time j · speed / fps.

    t: the log's times (T,) [s]; returns (n_frames,) indices, the last at the end of the run.
    """
    duration = float(t[-1] - t[0])
    n = int(np.floor(duration / speed * fps + 1e-9)) + 1
    times = t[0] + np.arange(n) * speed / fps
    return np.clip(np.searchsorted(t, times - 1e-9), 0, len(t) - 1)


__all__ = ["FAST", "MUJOCO_DEFAULTS", "PRESETS", "SHADOWS", "FrameRenderer", "RenderSettings",
           "check_size", "frame_ticks", "resolve_settings"]
