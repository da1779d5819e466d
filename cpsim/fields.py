"""The building block of every file format cpsim reads: a typed, documented field.

Scenario tables (:mod:`cpsim.scenario.schema`), perturbation kinds (:mod:`cpsim.kinds`), addon
tables and sweep files declare their keys with :class:`Field`; one checker validates them all
(:mod:`cpsim.scenario.load`) and one generator writes their reference (scenarios/README.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Field:
    """One key of a table.

    kind: "str", "float", "int", "bool", "floats" (list of numbers), "strs" (list of strings),
      "path" (a file, relative to the scenario file), "tables" (a list of tables with the keys
      ``fields``), or "metric_bounds" (see [expect]).
    """

    kind: str
    default: Any
    unit: str = ""
    doc: str = ""
    min: float | None = None
    max: float | None = None
    choices: tuple[Any, ...] | None = None
    length: int | None = None
    #: True for a lower bound that the value must exceed strictly.
    exclusive_min: bool = False
    #: Keys of each item of a "tables" field (a list of tables).
    fields: Any = None


REQUIRED = object()  # sentinel default: the key must be given
