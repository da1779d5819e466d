"""Camera names of the CLI, resolved to MuJoCo cameras.

Named presets are the world-fixed cameras of ``models/db/scene.xml``; the eye cameras move with
the robot's eyes; ``free:AZIMUTH,ELEVATION,DISTANCE`` is a free camera (degrees, degrees, m)
looking at the model's centre (``<statistic center>``, the upper body).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

from cpsim.errors import RenderError
from cpsim.robots import load_spec

#: CLI camera name (a camera role of robot.toml) -> MJCF camera name. The shipped robots' scenes
#: use the DB's camera names, so one table serves them all.
NAMED_CAMERAS: dict[str, str] = {role: load_spec("db").camera(role) for role in (
    "front", "side", "three_quarter", "closeup", "left_eye", "right_eye")}
#: Spellings accepted besides the names above.
ALIASES: dict[str, str] = {"three-quarter": "three_quarter", "closeup_right": "closeup",
                           "close-up": "closeup"}
#: What the error message lists as allowed.
ALLOWED = ", ".join(NAMED_CAMERAS) + ", free:AZIMUTH,ELEVATION,DISTANCE"


@dataclass(frozen=True)
class CameraSpec:
    """A parsed camera: a named MJCF camera, or a free camera (azimuth_deg, elevation_deg,
    distance_m) aimed at the model's centre."""

    text: str
    mjcf_name: str | None = None
    azimuth_deg: float = 0.0
    elevation_deg: float = 0.0
    distance_m: float = 0.0

    @property
    def is_free(self) -> bool:
        return self.mjcf_name is None


def parse_camera(text: str) -> CameraSpec:
    """Parse a CLI camera name.

    Raises:
        RenderError: one line with the bad value and what is allowed.
    """
    if not isinstance(text, str):
        raise RenderError(f"camera {text!r} is not a name; allowed: {ALLOWED}")
    name = text.strip()
    if name.lower().startswith("free:"):
        parts = name[5:].split(",")
        try:
            az, el, dist = (float(p) for p in parts)
        except ValueError:
            raise RenderError(f"camera {text!r}: free camera needs three numbers "
                              "free:AZIMUTH,ELEVATION,DISTANCE (deg, deg, m), "
                              "e.g. free:150,-15,3") from None
        if not all(math.isfinite(v) for v in (az, el, dist)):
            raise RenderError(f"camera {text!r}: values must be finite numbers")
        if not -90.0 <= el <= 90.0:
            raise RenderError(f"camera {text!r}: elevation {el:g} deg is outside [-90, 90]")
        if not 0.1 <= dist <= 50.0:
            raise RenderError(f"camera {text!r}: distance {dist:g} m is outside [0.1, 50]")
        return CameraSpec(text=name, azimuth_deg=az, elevation_deg=el, distance_m=dist)
    key = ALIASES.get(name, name)
    if key not in NAMED_CAMERAS:
        raise RenderError(f"unknown camera {text!r}; allowed: {ALLOWED}")
    return CameraSpec(text=key, mjcf_name=NAMED_CAMERAS[key])


def make_camera(model: mujoco.MjModel, spec: CameraSpec) -> mujoco.MjvCamera:
    """The MjvCamera for ``spec`` on ``model``.

    Raises:
        RenderError: the model lacks the named camera (a scene without it).
    """
    cam = mujoco.MjvCamera()
    if spec.is_free:
        mujoco.mjv_defaultFreeCamera(model, cam)
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = model.stat.center
        cam.azimuth = spec.azimuth_deg
        cam.elevation = spec.elevation_deg
        cam.distance = spec.distance_m
        return cam
    cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, spec.mjcf_name)
    if cam_id < 0:
        have = [model.camera(i).name for i in range(model.ncam)]
        raise RenderError(f"camera {spec.mjcf_name!r} is not in the model; it has {have}")
    cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
    cam.fixedcamid = cam_id
    return cam
