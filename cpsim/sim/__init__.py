"""The run core: the loop, the log, the metrics, the hook context and the addon registry.

- :mod:`.loop`: :class:`Simulation` and :func:`run`, a pure function of scenario and seed;
- :mod:`.log`, :mod:`.logfile`: :class:`RunResult`, the log's keys, log.npz (save, load, checks);
- :mod:`.metrics`: ``compute_metrics(log, meta)``, from what the run saved alone;
- :mod:`.context`: :class:`HookContext`, what a perturbation kind's hooks may touch;
- :mod:`.addons`: :class:`Addon` and the registry of addons (vision);
- :mod:`.tick_kernels`: the loop's compiled per-tick glue.

The perturbation kinds themselves are :mod:`cpsim.kinds` (below the scenario layer: the
scenario schema reads their fields).
"""

from cpsim.sim.addons import ADDONS, Addon
from cpsim.sim.context import HookContext
from cpsim.sim.log import RunResult, load_log, save_log
from cpsim.sim.loop import DIVERGED_LIMIT, DIVERGED_SPEED, Simulation, run
from cpsim.sim.metrics import compute_metrics

__all__ = ["ADDONS", "Addon", "DIVERGED_LIMIT", "DIVERGED_SPEED", "HookContext", "RunResult",
           "Simulation", "compute_metrics", "load_log", "run", "save_log"]
