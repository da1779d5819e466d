"""The scenario tables of optional parts (addons), registered by light schema modules.

Each module listed here adds its table's fields to ``cpsim.scenario.schema.EXTRA_TABLES`` (and
its metrics to ``METRIC_DIRECTIONS``) at import time; the scenario loader imports them once.
They import nothing heavy: the run-time part of an addon (``cpsim.sim.addons``) is imported by
the runner only when a scenario uses its table.
"""

from __future__ import annotations

import importlib

#: Light modules that register an addon's scenario table, by table name.
ADDON_SCHEMAS: dict[str, str] = {"vision": "cpsim.vision.schema",
                                 "sequence": "cpsim.scenario.sequence",
                                 "avoid": "cpsim.scenario.avoid"}

_loaded = False


def load_addons() -> None:
    """Import every addon schema module (once)."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    for name in ADDON_SCHEMAS.values():
        importlib.import_module(name)
