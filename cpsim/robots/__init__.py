"""Robots as plug-ins: a robot is a folder with its model, scene and ``robot.toml``.

``load_spec("db")`` reads a shipped robot (cpsim/data/models/<name>/); ``load_spec(DIR)`` reads
any robot folder. The specs are frozen and cached per folder.
"""

from __future__ import annotations

import functools
from pathlib import Path

from cpsim.constants import DATA_DIR
from cpsim.errors import ModelError
from cpsim.robots.spec import ROLES, RobotSpec, RoleError, read_spec

__all__ = ["DEFAULT_ROBOT", "ROBOTS_DIR", "ROLES", "RobotSpec", "RoleError", "load_spec",
           "robot_folder", "shipped_robots"]

#: The robot of a scenario without a [robot] table.
DEFAULT_ROBOT = "db"
#: Folder of the shipped robots (one subfolder each, with a robot.toml).
ROBOTS_DIR: Path = DATA_DIR / "models"


def shipped_robots() -> tuple[str, ...]:
    """Names of the shipped robots (folders of ROBOTS_DIR with a robot.toml)."""
    return tuple(sorted(p.parent.name for p in ROBOTS_DIR.glob("*/robot.toml")))


def robot_folder(name_or_dir: str | Path) -> Path:
    """The folder of a shipped robot's name, or a robot folder given as a path."""
    text = str(name_or_dir)
    shipped = ROBOTS_DIR / text
    if "/" not in text and (shipped / "robot.toml").is_file():
        return shipped
    p = Path(text).expanduser()
    if (p / "robot.toml").is_file():
        return p.resolve()
    raise ModelError(f"robot {text!r}: not a shipped robot nor a folder with a robot.toml; "
                     f"allowed: {', '.join(shipped_robots())} or a robot folder")


@functools.lru_cache(maxsize=16)
def _load(folder: Path, mtime: float) -> RobotSpec:
    return read_spec(folder)


def load_spec(name_or_dir: str | Path = DEFAULT_ROBOT) -> RobotSpec:
    """The frozen spec of a robot (cached while its robot.toml is unchanged)."""
    folder = robot_folder(name_or_dir)
    return _load(folder, (folder / "robot.toml").stat().st_mtime)
