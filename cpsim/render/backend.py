"""The OpenGL backend for offscreen rendering: EGL by default, OSMesa as the fallback.

``import mujoco`` picks its own ``mujoco.GLContext`` from ``MUJOCO_GL`` at import time (GLFW when
unset, which needs a display), and the runner imports mujoco long before anything renders. So the
context class is taken from ``mujoco.egl`` or ``mujoco.osmesa`` directly, after setting
``MUJOCO_GL`` and ``PYOPENGL_PLATFORM`` (PyOpenGL fixes its platform at its first import).
``MUJOCO_GL`` set by the user (egl, osmesa, glfw) is respected and not second-guessed.
"""

from __future__ import annotations

import os
import sys
from typing import Any

from cpsim.errors import RenderError

#: Backends tried in order when MUJOCO_GL is not set.
DEFAULT_ORDER: tuple[str, ...] = ("egl", "osmesa")
#: Debian/Ubuntu packages each backend needs (named in the error when none works).
SYSTEM_PACKAGES: dict[str, str] = {"egl": "libegl1 libgl1-mesa-dri", "osmesa": "libosmesa6",
                                   "glfw": "libglfw3 (and a display)"}

_selected: tuple[str, Any] | None = None


def _import_context_class(name: str) -> Any:
    """The GLContext class of backend ``name``; raises on a missing library."""
    os.environ["MUJOCO_GL"] = name
    os.environ["PYOPENGL_PLATFORM"] = name if name != "glfw" else "glx"
    if name == "egl":
        from mujoco.egl import GLContext
    elif name == "osmesa":
        from mujoco.osmesa import GLContext
    elif name == "glfw":
        from mujoco.glfw import GLContext
    else:
        raise RenderError(f"MUJOCO_GL={name!r} is not a backend cpsim can use; "
                          "allowed: egl, osmesa, glfw")
    return GLContext


def _purge_opengl() -> None:
    """Forget a half-initialised PyOpenGL so another platform can be tried in this process."""
    for mod in [m for m in sys.modules if m == "OpenGL" or m.startswith("OpenGL.")
                or m.startswith("mujoco.egl") or m.startswith("mujoco.osmesa")]:
        del sys.modules[mod]


def gl_context_class() -> tuple[str, Any]:
    """(backend name, GLContext class) of the first backend that makes a working context.

    Raises:
        RenderError: one line naming the system packages to install when no backend works.
    """
    global _selected
    if _selected is not None:
        return _selected
    requested = os.environ.get("MUJOCO_GL", "").strip().lower()
    order = (requested,) if requested else DEFAULT_ORDER
    failures = []
    saved = {k: os.environ.get(k) for k in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    for name in order:
        try:
            cls = _import_context_class(name)
            ctx = cls(8, 8)
            ctx.make_current()
            ctx.free()
        except RenderError:
            raise
        except Exception as e:  # missing library, no device, bad driver: try the next one
            first = str(e).splitlines()[0] if str(e) else ""
            failures.append(f"{name}: {type(e).__name__}: {first}".rstrip(": "))
            _purge_opengl()
            continue
        _selected = (name, cls)
        return _selected
    for k, v in saved.items():  # leave the environment as it was found
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v
    packages = " or ".join(f"{SYSTEM_PACKAGES[n]} ({n})" for n in order if n in SYSTEM_PACKAGES)
    raise RenderError(f"no OpenGL backend for offscreen rendering ({'; '.join(failures)}); "
                      f"install the system packages {packages}")


def backend_name() -> str:
    """The name of the backend in use (egl, osmesa or glfw)."""
    return gl_context_class()[0]


class OffscreenContext:
    """A GL context with MuJoCo's render context bound to its offscreen framebuffer.

    ``con`` is the ``MjrContext``; call ``make_current()`` before rendering with it and
    ``close()`` (idempotent) to free both. Used by the video frames and the eye cameras.
    """

    def __init__(self, model: Any, width: int, height: int, font_scale: Any):
        import mujoco

        from cpsim.errors import RenderError

        _, ctx_cls = gl_context_class()
        self._gl = ctx_cls(width, height)
        self._gl.make_current()
        try:
            self.con = mujoco.MjrContext(model, font_scale)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
            if self.con.currentBuffer != mujoco.mjtFramebuffer.mjFB_OFFSCREEN:
                raise RenderError("the GL backend gave no offscreen framebuffer")
        except Exception:
            self._gl.free()
            self._gl = None
            raise

    def make_current(self) -> None:
        self._gl.make_current()

    def close(self) -> None:
        if self._gl is not None:
            self._gl.make_current()
            self.con.free()
            self._gl.free()
            self._gl = None
