"""Kept for code written against the first versions: the run core is :mod:`cpsim.sim`."""

from cpsim.sim import (  # noqa: F401
    ADDONS,
    DIVERGED_SPEED,
    Addon,
    RunResult,
    Simulation,
    load_log,
    run,
    save_log,
)
