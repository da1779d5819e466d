"""Pinhole models of MuJoCo cameras, and an offscreen renderer for the eye cameras.

Conventions (MuJoCo): ``data.cam_xmat`` is row-major; its columns are the camera's x (image
right), y (image up) and z axes in the world frame, and the camera looks along its local -z.
Images here are top-down (row 0 at the top) with pixel (u, v) = (column, row); the centre of
pixel (i, j) is at (i + 0.5, j + 0.5). With ``fovy`` the focal length in pixels is
``f = (H / 2) / tan(fovy / 2)`` for both axes (MuJoCo keeps pixels square and widens the
horizontal field of view with the aspect ratio) and the principal point is the image centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from cpsim.errors import InputError


@dataclass(frozen=True)
class PinholeCamera:
    """One camera at one instant.

    width, height: image size [px]; f_px: focal length [px]; cx, cy: principal point [px]
    from the top-left corner; pos: (3,) optical centre, world [m]; rot: (3, 3) camera-to-world
    rotation whose columns are the camera's x (right), y (up), z (backward) axes.
    """

    width: int
    height: int
    f_px: float
    cx: float
    cy: float
    pos: np.ndarray
    rot: np.ndarray

    def __post_init__(self) -> None:
        if np.shape(self.pos) != (3,) or np.shape(self.rot) != (3, 3):
            raise InputError(f"pos must be (3,) and rot (3, 3); got {np.shape(self.pos)}, "
                             f"{np.shape(self.rot)}")
        if not self.f_px > 0:
            raise InputError(f"f_px must be > 0; got {self.f_px}")

    def project(self, p_world: np.ndarray) -> tuple[float, float, float]:
        """(u, v, depth [m]) of a world point; depth <= 0 means behind the camera."""
        pc = self.rot.T @ (np.asarray(p_world, float) - self.pos)
        depth = -pc[2]
        if depth <= 1e-9:
            return math.nan, math.nan, float(depth)
        return (self.cx + self.f_px * pc[0] / depth, self.cy - self.f_px * pc[1] / depth,
                float(depth))

    def ray(self, u: float, v: float) -> tuple[np.ndarray, np.ndarray]:
        """(origin, unit direction), world frame, of the ray through pixel position (u, v)."""
        d_cam = np.array([(u - self.cx) / self.f_px, -(v - self.cy) / self.f_px, -1.0])
        d = self.rot @ d_cam
        return self.pos.copy(), d / np.linalg.norm(d)

    def angles(self, u: float, v: float) -> tuple[float, float]:
        """Angles [rad] of pixel (u, v) off the optical axis: (to the right, downwards)."""
        return math.atan2(u - self.cx, self.f_px), math.atan2(v - self.cy, self.f_px)


def focal_px(model: mujoco.MjModel, cam_id: int, height: int) -> float:
    """Focal length [px] of camera ``cam_id`` rendered ``height`` pixels high.

    Only cameras defined by ``fovy`` are supported: with ``sensorsize`` MuJoCo takes the
    frustum from the intrinsics in length units and this pinhole model would be wrong.
    """
    if np.any(model.cam_sensorsize[cam_id] > 0):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, cam_id)
        raise InputError(f"camera {name!r} is defined by sensorsize/focal: not supported; "
                         "allowed: cameras with fovy")
    return (height / 2.0) / math.tan(math.radians(float(model.cam_fovy[cam_id])) / 2.0)


def camera_at(model: mujoco.MjModel, data: mujoco.MjData, cam_id: int, width: int,
              height: int) -> PinholeCamera:
    """The pinhole model of camera ``cam_id`` at the pose in ``data`` (as rendered from it)."""
    return PinholeCamera(width=width, height=height, f_px=focal_px(model, cam_id, height),
                         cx=width / 2.0, cy=height / 2.0, pos=data.cam_xpos[cam_id].copy(),
                         rot=data.cam_xmat[cam_id].reshape(3, 3).copy())


class EyeRenderer:
    """Offscreen RGB images of model cameras (one GL context, shared by all cameras).

    ``render(data, cam_id, hidden_groups)`` returns a (height, width, 3) uint8 image, top-down.
    ``hidden_groups`` are geom groups not drawn in that image (the default option shows groups
    0-2 only; the vision addon draws its eye patches in group 5 and shows them per camera).
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int):
        from cpsim.render import backend

        if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise InputError(f"eye image {width}x{height} exceeds the model's offscreen buffer "
                             f"{model.vis.global_.offwidth}x{model.vis.global_.offheight}")
        self.model, self.width, self.height = model, width, height
        self._gl = backend.OffscreenContext(model, width, height,
                                            mujoco.mjtFontScale.mjFONTSCALE_100)
        self._con = self._gl.con
        self.scene = mujoco.MjvScene(model, maxgeom=model.ngeom + 10)
        # Eye images need colour, not looks: no shadows, reflections or skybox (each costs a
        # render pass on a software rasteriser).
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
                     mujoco.mjtRndFlag.mjRND_SKYBOX):
            self.scene.flags[flag] = 0
        self.option = mujoco.MjvOption()
        self.option.sitegroup[:] = 0
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._pert = mujoco.MjvPerturb()
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._buf = np.empty((height, width, 3), dtype=np.uint8)

    def render(self, data: mujoco.MjData, cam_id: int,
               shown_groups: tuple[int, ...] = ()) -> np.ndarray:
        """The (height, width, 3) uint8 RGB image of camera ``cam_id``, top-down."""
        self._update(data, cam_id, shown_groups)
        return self._read_rgb()

    def render_with_segments(self, data: mujoco.MjData, cam_id: int,
                             shown_groups: tuple[int, ...] = ()) -> tuple[np.ndarray, np.ndarray]:
        """The RGB image and, from the same scene, the geom id of every pixel: (height, width)
        int32, -1 where no geom is drawn (MuJoCo's segmentation rendering, mjRND_SEGMENT with
        mjRND_IDCOLOR: each pixel's colour is the scene geom's segid + 1, 0 for none)."""
        self._update(data, cam_id, shown_groups)
        return self._read_rgb(), self._read_segments()

    def segments(self, data: mujoco.MjData, cam_id: int,
                 shown_groups: tuple[int, ...] = ()) -> np.ndarray:
        """Only the (height, width) geom-id image (see :meth:`render_with_segments`)."""
        self._update(data, cam_id, shown_groups)
        return self._read_segments()

    def _read_segments(self) -> np.ndarray:
        flags = self.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 1
        try:
            mujoco.mjr_render(self._rect, self.scene, self._con)
            mujoco.mjr_readPixels(self._buf, None, self._rect, self._con)
        finally:
            flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 0
        code = self._buf.astype(np.int32)
        code = np.flipud(code[..., 0] | (code[..., 1] << 8) | (code[..., 2] << 16))
        # segid + 1 -> geom id (-1 for the background and for non-geom objects).
        lut = np.full(self.scene.ngeom + 1, -1, dtype=np.int32)
        geom_type = int(mujoco.mjtObj.mjOBJ_GEOM)
        for i in range(self.scene.ngeom):
            g = self.scene.geoms[i]
            if g.segid >= 0 and g.objtype == geom_type:
                lut[g.segid + 1] = g.objid
        return lut[np.clip(code, 0, self.scene.ngeom)]

    def _update(self, data: mujoco.MjData, cam_id: int, shown_groups: tuple[int, ...]) -> None:
        self._gl.make_current()
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self.camera.fixedcamid = cam_id
        groups = self.option.geomgroup
        saved = groups.copy()
        for g in shown_groups:
            groups[g] = 1
        mujoco.mjv_updateScene(self.model, data, self.option, self._pert, self.camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        groups[:] = saved

    def _read_rgb(self) -> np.ndarray:
        mujoco.mjr_render(self._rect, self.scene, self._con)
        mujoco.mjr_readPixels(self._buf, None, self._rect, self._con)
        return np.flipud(self._buf).copy()

    def close(self) -> None:
        if getattr(self, "_gl", None) is not None:
            self._gl.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: GL may already be gone
            pass
