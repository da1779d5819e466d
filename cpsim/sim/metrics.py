"""Metrics of a run, computed from its saved log and metadata alone (``metrics.json``).

Two kinds of error, which must not be confused (see README, "Measuring fairly"):

- ``tracking_*`` is plan minus arm at the same tick, both sampled before the physics step: the
  error the servo sees. With coupling on, the plan moves towards the arm, so this error
  shrinks by construction; it cannot judge the coupling.
- ``deviation_*`` and ``hand_path_deviation_m`` compare the arm with the *nominal plan* (the
  same policy and goal schedule, uncoupled and unperturbed, integrated by the runner beside the
  real one), which the coupling cannot move. Goal, time to goal, torque, effort, speed, jerk
  and acceleration are judged against physics and the goal.

Top-level values are over the driven joints; ``per_joint`` repeats the joint measures per
joint. Values that do not exist (a goal never reached, a diverged run's NaNs) are ``None``, so
``metrics.json`` is strict JSON.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cpsim.kinds import KINDS
from cpsim.sim.metrics_extra import path_metrics, subgoal_metrics

#: Progress r at which a movement counts as done, for phase_delay_s.
PHASE_DONE = 0.95
#: Window after the end of the last perturbation over which post-release behaviour is measured [s].
POST_RELEASE_S = 0.5
#: Points of the hand path compared at once with the nominal path (bounds the memory used).
_PATH_CHUNK = 16
#: Points of the hand path given a near vertex at once (bounds the memory of near_vertices).
_VERTEX_CHUNK = 256
#: Vertices either side of a point's own time that near_vertices tries (samples).
_SAME_TIME_SPAN = 8


def _first_settled(ok: np.ndarray) -> int | None:
    """First index from which ``ok`` stays true to the end, or None."""
    if not ok.size or not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return 0 if bad.size == 0 else int(bad[-1]) + 1


def _max_abs(x: np.ndarray) -> float | None:
    return float(np.abs(x).max()) if x.size else None


def joint_measures(t: np.ndarray, q: np.ndarray, plan: np.ndarray, goal: np.ndarray,
                   tau: np.ndarray, sat: np.ndarray, tol: float) -> dict[str, Any]:
    """Measures of one joint (1-D arrays) or of all driven joints together (2-D arrays)."""
    err = plan - q
    at_goal = np.abs(q - goal) < tol
    settled = _first_settled(at_goal.all(axis=1) if at_goal.ndim == 2 else at_goal)
    return {
        "tracking_rms_rad": float(np.sqrt(np.mean(err ** 2))),
        "tracking_max_rad": float(np.abs(err).max()),
        "goal_error_rad": float(np.abs(q[-1] - goal[-1]).max()),
        "time_to_goal_s": None if settled is None else float(t[settled]),
        "peak_torque_nm": float(np.abs(tau).max()),
        "torque_rms_nm": float(np.sqrt(np.mean(tau ** 2))),
        "saturation_fraction": float(np.mean(sat)),
    }


def compute_metrics(log: dict[str, np.ndarray], meta: dict[str, Any]) -> dict[str, Any]:
    """The metrics dict of a run from its log and metadata (as saved in log.npz)."""
    joints, driven = list(meta["joints"]), list(meta["driven"])
    didx = [joints.index(j) for j in driven]
    dt = float(meta["dt"])
    t, q = log["t"], log["q"][:, didx]
    plan, goal = log["plan_y"], log["goal"]
    tau, sat = log["tau"][:, didx], log["saturated"][:, didx]
    tol = meta["scenario"]["metrics"]["goal_tol_rad"]
    top = joint_measures(t, q, plan, goal, tau, sat, tol)
    top["goal_reached"] = top["time_to_goal_s"] is not None

    nominal = log["nominal_y"]
    dev = q - nominal
    top["deviation_rms_rad"] = float(np.sqrt(np.mean(dev ** 2)))
    top["deviation_max_rad"] = float(np.abs(dev).max())
    top["hand_path_deviation_m"] = path_deviation(log["hand_xyz"], log["nominal_hand_xyz"])
    top["peak_plan_acc_rad_s2"] = float(np.abs(log["plan_ydd"]).max())
    acc = np.diff(log["qd"][:, didx], axis=0) / dt
    top["peak_acc_rad_s2"] = _max_abs(acc)
    top["effort_nm2s"] = float(np.sum(tau ** 2) * dt)
    # What the perturbation did to the scene: goal changes on line, time in contact.
    top["goal_changes"] = int(np.count_nonzero((goal[1:] != goal[:-1]).any(axis=1)))
    top["contact_time_s"] = float(np.count_nonzero(log["contact_force"] > 0.0) * dt)
    top["peak_contact_force_n"] = float(log["contact_force"].max(initial=0.0))

    # After the last windowed perturbation ends (e.g. a release): the overshoot past the final
    # goal, in the direction of the remaining movement, and how the arm behaves.
    ends = [p["stop_s"] for p in meta["perturbations"]
            if p["stop_s"] > p["start_s"] and p["stop_s"] < t[-1]]
    k_end = int(np.searchsorted(t, max(ends))) if ends else 0
    direction = np.sign(goal[-1] - q[k_end])
    top["overshoot_rad"] = float(np.clip((q[k_end:] - goal[-1]) * direction, 0, None).max())
    top["post_release_tracking_max_rad"] = None
    top["post_release_peak_speed_rad_s"] = None
    top["post_release_peak_jerk_rad_s3"] = None
    if ends:
        sel = slice(k_end, int(np.searchsorted(t, max(ends) + POST_RELEASE_S)))
        top["post_release_tracking_max_rad"] = _max_abs(plan[sel] - q[sel])
        # The jump on release: the fastest joint speed just after it, and its jerk (second
        # difference of the speed over one tick).
        top["post_release_peak_speed_rad_s"] = _max_abs(log["qd"][sel, didx])
        top["post_release_peak_jerk_rad_s3"] = _max_abs(
            np.diff(log["qd"][sel, didx], n=2, axis=0) / dt ** 2)

    top["phase_delay_s"] = _phase_delay(t, log["phase_r"], log["nominal_r"])
    top["hand_final_error_m"] = _hand_error(log, meta)
    top.update(path_metrics(log))
    top.update(subgoal_metrics(log, meta))
    top["diverged"] = bool(meta["diverged"])
    top["diverged_at_s"] = meta["diverged_at_s"]
    top["diverged_cause"] = meta.get("diverged_cause")
    top["mujoco_warnings"] = dict(meta.get("mujoco_warnings", {}))
    fit = meta.get("fit") or {}
    # How well the policy reproduces its demo (RMS / range per DOF), and the warnings above 5 %.
    top["fit_error"] = fit.get("fit_error")
    top["fit_warnings"] = list(fit.get("fit_warnings", []))
    top["coupling"] = bool(meta["coupling"])
    top["scenario"] = meta["name"]
    top["seed"] = int(meta["seed"])
    for info in meta["perturbations"]:  # each kind's own metrics
        kind = KINDS.get(info["kind"])
        if kind is not None:
            top.update(kind.metrics(log, meta, info))
    top["per_joint"] = {
        name: {**joint_measures(t, q[:, i], plan[:, i], goal[:, i], tau[:, i], sat[:, i], tol),
               "deviation_max_rad": float(np.abs(dev[:, i]).max())}
        for i, name in enumerate(driven)
    }
    return strict(top)


def path_deviation(path: np.ndarray, reference: np.ndarray) -> float | None:
    """Largest distance [m] of the points of ``path`` (P, 3) from the polyline ``reference``
    (R, 3), independent of time: how far the hand strayed from the nominal hand path.

    Exact, without measuring every point against every segment: a point's distance to the
    segments beside its nearest reference vertex bounds its distance to the polyline from
    above, so once the points left have bounds below the largest distance found, none of them
    can be the answer (points are measured in order of their bounds).
    """
    if not len(path) or not len(reference):
        return None
    if len(reference) == 1:
        return float(np.linalg.norm(path - reference[0], axis=1).max())
    a, b = reference[:-1], reference[1:]
    ab = b - a
    ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    # The nearest polyline point is almost always on a segment next to the nearest vertex.
    vertex = near_vertices(path, reference)
    seg = np.clip(vertex[:, None] + [-1, 0], 0, len(a) - 1)  # (P, 2)
    pa = path[:, None, :] - a[seg]
    u = np.clip(np.sum(pa * ab[seg], axis=2) / ab2[seg], 0.0, 1.0)
    bound = np.sqrt(np.sum((pa - u[..., None] * ab[seg]) ** 2, axis=2).min(axis=1))
    order = np.argsort(-bound, kind="stable")
    worst = 0.0
    for i in range(0, len(path), _PATH_CHUNK):
        rows = order[i:i + _PATH_CHUNK]
        if bound[rows[0]] <= worst:
            break
        p = path[rows, None, :]
        u = np.clip(np.einsum("pij,ij->pi", p - a, ab) / ab2, 0.0, 1.0)
        d2 = np.sum((a + u[..., None] * ab - p) ** 2, axis=2)
        worst = max(worst, float(np.sqrt(d2.min(axis=1)).max()))
    return worst


def near_vertices(path: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Index of a vertex of ``reference`` (R, 3) near each point of ``path`` (P, 3): the
    nearest of the 2k + 1 vertices around the nearest of every k-th one (k = sqrt R) and of the
    vertices around the point's own time (the two are sampled at the same ticks).

    :func:`path_deviation` is exact with any vertex (it only orders and bounds the points
    with them); a near one keeps it fast. Nearly always the nearest, at P sqrt(R) cost,
    without a k-d tree (scipy.spatial costs a run ~9 MB resident).
    """
    n_p, n_r = len(path), len(reference)
    k = max(1, math.isqrt(n_r))
    coarse = reference[::k]
    around = np.arange(-(k // 2) - 1, k // 2 + 2)  # a coarse vertex's share, and one more
    own_time = np.arange(-_SAME_TIME_SPAN, _SAME_TIME_SPAN + 1)
    same_time = np.rint(np.arange(n_p) * ((n_r - 1) / max(n_p - 1, 1))).astype(np.intp)
    ref = np.ascontiguousarray(reference.T)  # (3, R): gathers of one coordinate are fast
    out = np.empty(n_p, dtype=np.intp)
    for i in range(0, n_p, _VERTEX_CHUNK):
        p = path[i:i + _VERTEX_CHUNK]
        c = _sq(p[:, None] - coarse).argmin(axis=1) * k
        cand = np.clip(np.concatenate([c[:, None] + around,
                                       same_time[i:i + len(p), None] + own_time], axis=1),
                       0, n_r - 1)
        d = sum((ref[j].take(cand) - p[:, j, None]) ** 2 for j in range(3))
        out[i:i + len(p)] = cand[np.arange(len(p)), d.argmin(axis=1)]
    return out


def _sq(d: np.ndarray) -> np.ndarray:
    """Squared lengths of the vectors along the last axis."""
    return np.einsum("...i,...i->...", d, d)


def _phase_delay(t: np.ndarray, r: np.ndarray, nominal_r: np.ndarray) -> float | None:
    """Time lost against the nominal plan: when mean progress r reaches PHASE_DONE."""
    done = np.flatnonzero(r.mean(axis=1) >= PHASE_DONE)
    nominal = np.flatnonzero(nominal_r.mean(axis=1) >= PHASE_DONE)
    if not done.size or not nominal.size:
        return None
    return float(t[done[0]] - t[nominal[0]])


def _hand_error(log: dict[str, np.ndarray], meta: dict[str, Any]) -> float | None:
    """Distance from the right fingertip to the final Cartesian target [m], if one is set."""
    target = meta.get("target_xyz")
    switches = meta.get("switch_targets", {})
    for i, p in enumerate(meta["perturbations"]):
        if p["kind"] == "goal_switch":
            target = switches.get(str(i))
    seq = meta.get("sequence")
    if seq and seq["subgoals"]:  # the last subgoal is the movement's final target
        target = seq["subgoals"][-1]["target_xyz"]
    if target is None or not len(log["hand_xyz"]):
        return None
    return float(np.linalg.norm(log["hand_xyz"][-1] - np.asarray(target)))


def strict(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(value, dict):
        return {k: strict(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [strict(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
