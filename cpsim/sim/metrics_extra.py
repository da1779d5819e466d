"""Metrics of the seed's §5 capabilities, from the saved log and metadata alone: the subgoal
sequence (:mod:`cpsim.sim.sequence`) and the path and clearance of the avoid coupling
(:mod:`cpsim.sim.avoid`)."""

from __future__ import annotations

from typing import Any

import numpy as np


def subgoal_metrics(log: dict[str, np.ndarray], meta: dict[str, Any]) -> dict[str, Any]:
    """subgoals_reached (count within tolerance), subgoal_errors (closest approach to each,
    from when it was fed, or from its at_s if it never was), subgoal_times_s (first time
    within tolerance from when it was fed, or None); also subgoal_delays_s (reached minus
    scheduled at_s). Empty when the run had no [sequence]."""
    seq = meta.get("sequence")
    if not seq or "subgoal_error" not in log:
        return {}
    t, err = log["t"], log["subgoal_error"]
    dt = float(meta["dt"])
    errors, times, delays = [], [], []
    for i, sg in enumerate(seq["subgoals"]):
        start = sg["fed_at_s"] if sg["fed_at_s"] is not None else sg["at_s"]
        k0 = min(int(round(start / dt)), len(t))
        e = err[k0:, i]
        e = e[np.isfinite(e)]
        errors.append(float(e.min()) if e.size else None)
        hit = np.flatnonzero(err[k0:, i] <= sg["tolerance"]) if sg["fed_at_s"] is not None \
            else np.zeros(0, int)
        times.append(float(t[k0 + hit[0]]) if hit.size else None)
        delays.append(None if times[-1] is None else times[-1] - sg["at_s"])
    return {"subgoals_reached": sum(x is not None for x in times), "subgoal_errors": errors,
            "subgoal_times_s": times, "subgoal_delays_s": delays}


def path_metrics(log: dict[str, np.ndarray]) -> dict[str, Any]:
    """path_length_m of the right fingertip, its excess over the nominal plan's path
    (extra_path_length_m), and min_clearance_m of the arm from the obstacles (None without an
    [avoid] table; negative: penetration)."""
    def length(p: np.ndarray) -> float:
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0

    path, nominal = length(log["hand_xyz"]), length(log["nominal_hand_xyz"])
    out: dict[str, Any] = {"path_length_m": path, "extra_path_length_m": path - nominal,
                           "min_clearance_m": None}
    c = log.get("clearance_m")
    if c is not None and np.isfinite(c).any():
        out["min_clearance_m"] = float(np.nanmin(c))
    return out
