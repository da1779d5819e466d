"""The log, the product of a run: :class:`RunResult`, the log's keys, and its file.

Metrics, plots and videos are made from the log afterwards (``cpsim metrics``, ``cpsim
render``); the file format and its checks are in :mod:`cpsim.sim.logfile`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Log keys filled by the loop, in the order of the log (after "t"): measured angles and
#: speeds (n, n_joints), the plan and its phase (n, n_driven), the fed-back reading, the goal,
#: the torques and their saturation, which perturbations were active (n, n_perturbations),
#: the contact force (n,) and the mocap bodies (n, n_mocap, 3).
LOG_KEYS = ("q", "qd", "plan_y", "plan_yd", "plan_ydd", "phase_r", "phase_s", "fed_y", "goal",
            "tau", "saturated", "active", "contact_force", "mocap_pos")
#: Added after the loop: the nominal plan (n, n_driven) and its progress, and the hand paths
#: (n_samples, 3) at the ticks hand_k.
DERIVED_KEYS = ("nominal_y", "nominal_r", "hand_k", "hand_xyz", "nominal_hand_xyz")


@dataclass
class RunResult:
    """What a run produces: the log (arrays), its metadata (JSON-able) and the metrics."""

    log: dict[str, np.ndarray]
    meta: dict[str, Any]
    metrics: dict[str, Any] = field(default_factory=dict)

    @property
    def diverged(self) -> bool:
        return bool(self.meta["diverged"])


def save_log(result: RunResult, path: Any) -> None:
    """Write log.npz (byte-identical for the same scenario and seed) and run.json beside it
    (wall time, host: what differs between identical runs). See :mod:`cpsim.sim.logfile`."""
    from cpsim.sim.logfile import save_log_file

    save_log_file(path, result.log, result.meta)


def load_log(path: Any) -> RunResult:
    """Read a log.npz written by :func:`save_log`; CpsimError (one line) if it is not one."""
    from cpsim.sim.logfile import load_log_file

    log, meta = load_log_file(path)
    return RunResult(log=log, meta=meta)
