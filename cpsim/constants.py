"""Constants shared by every robot: where the package data is, and the contact bits.

A robot's own names (joints, sites, bodies, cameras, home posture, reaching grid) are in its
folder's robot.toml, read by :mod:`cpsim.robots` (the DB's: models/db/robot.toml).

Conventions (models/db/README.md): world z up, the robot faces +x, its left is +y; the
base is fixed to the world on a stand. Joint angles are in rad, lengths in m.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

#: The package's data: the robot models and the shipped scenarios (cpsim/data/ links to the
#: repository's models/ and scenarios/; a wheel carries copies).
DATA_DIR: Path = Path(str(resources.files("cpsim") / "data"))
#: contype bit carried by every robot collision geom (robot geoms have conaffinity 0, so they
#: never collide with each other). A prop collides with the robot while
#: ``geom_conaffinity & CONTACT_BIT_ROBOT``; clear the bit to let the robot pass through it.
CONTACT_BIT_ROBOT: int = 2
#: contype bit of the environment (floor, props): props rest on the floor and on each other.
CONTACT_BIT_ENV: int = 1
#: contype / conaffinity for a prop that touches the floor, other props and the robot.
PROP_CONTYPE: int = CONTACT_BIT_ENV
PROP_CONAFFINITY: int = CONTACT_BIT_ENV | CONTACT_BIT_ROBOT
