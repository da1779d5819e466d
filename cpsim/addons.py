"""Optional parts of a run that register a scenario table and a runner addon when imported.

Each module listed here adds its fields to ``cpsim.scenario.schema.EXTRA_TABLES`` and its class
to ``cpsim.runner.ADDONS`` at import time; the scenario loader imports them all once.
"""

from __future__ import annotations

import importlib

#: Modules of optional parts, imported before the first scenario is validated.
ADDON_MODULES: tuple[str, ...] = ("cpsim.vision",)

_loaded = False


def load_addons() -> None:
    """Import every addon module (once)."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    for name in ADDON_MODULES:
        importlib.import_module(name)
