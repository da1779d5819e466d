"""The accounting of a vision run: per-frame records, loss intervals, the failure line.

Pure functions over the :class:`FrameRecord` of each camera frame (made by the addon); the
causes come from the segmentation ground truth (:mod:`.truth`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cpsim.vision.truth import EyeTruth

#: The target is reached when the fingertip ends this close to the ball [m].
REACH_TOL_M = 0.03
#: The cause that is not a loss: the robot's own hand in front of the ball.
OWN_HAND = "occluded by hand"


@dataclass(frozen=True)
class FrameRecord:
    """One camera frame: time [s], the tracker's estimate after it ((3,) or None), the true
    ball (3,), whether it gave a measurement, the tracker status, the ground-truth cause of a
    missing measurement (None when measured) and the eyes that missed the ball."""

    t: float
    estimate: np.ndarray | None
    ball: np.ndarray
    measured: bool
    status: int
    cause: str | None
    missed: tuple[str, ...]

    @property
    def lost(self) -> bool:
        return not self.measured and self.cause != OWN_HAND


def frame_cause(eyes: dict[str, EyeTruth], missed: tuple[str, ...]) -> str:
    """Ground-truth cause of a frame without a measurement: the own hand only when it
    explains every eye that missed; otherwise the first other cause among them."""
    causes = [eyes[e].cause for e in (missed or tuple(eyes))]
    others = [c for c in causes if c != OWN_HAND]
    return others[0] if others else OWN_HAND


def count_causes(frames: list[FrameRecord]) -> dict[str, int]:
    """Frames without a measurement, by cause (sorted by name)."""
    out: dict[str, int] = {}
    for f in frames:
        if not f.measured and f.cause is not None:
            out[f.cause] = out.get(f.cause, 0) + 1
    return dict(sorted(out.items()))


def loss_intervals(frames: list[FrameRecord]) -> list[dict[str, Any]]:
    """Runs of consecutive lost frames: start, stop (the first frame after it that is not
    lost; None: until the end) [s], and the causes with their frame counts."""
    out: list[dict[str, Any]] = []
    cur: dict[str, Any] | None = None
    for f in frames:
        if f.lost:
            if cur is None:
                cur = {"start_s": round(f.t, 4), "stop_s": None, "causes": {}}
                out.append(cur)
            cur["causes"][f.cause] = cur["causes"].get(f.cause, 0) + 1
        elif cur is not None:
            cur["stop_s"] = round(f.t, 4)
            cur = None
    return out


def detector_summary(scores: list[tuple[float, float]]) -> dict[str, Any]:
    """Mean and minimum of per-eye-frame (precision, recall), ignoring undefined ones."""
    prec = np.array([p for p, _ in scores], dtype=float)
    rec = np.array([r for _, r in scores], dtype=float)
    return {"eye_frames": len(scores),
            "precision_mean": _stat(np.mean, prec), "precision_min": _stat(np.min, prec),
            "recall_mean": _stat(np.mean, rec), "recall_min": _stat(np.min, rec)}


def _stat(fn: Any, x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(fn(x)) if x.size else None


def failure_line(m: dict[str, Any], vis: dict[str, Any], frames: list[FrameRecord],
                 t_end: float, goal_set: bool, ambiguous_now: bool,
                 last_measured_s: float | None) -> str | None:
    """One line saying why the run failed at its task (never found; never a usable target;
    ambiguous at the end; lost and not re-acquired; not reached), or None."""
    if not m["ball_found"] and vis["frames_ambiguous"]:
        return (f"ambiguous: several ball-like objects in view ({vis['frames_ambiguous']}/"
                f"{len(frames)} frames), none told apart as the ball; the arm stayed at its "
                "start")
    if not m["ball_found"]:
        causes = count_causes(frames)
        why = max(causes, key=lambda c: causes[c]) if causes else "not seen"
        return (f"ball never found in {t_end:.2f} s (ground truth: {why} in "
                f"{causes.get(why, 0)}/{len(frames)} frames); the arm stayed at its start")
    hand = f"hand {m['hand_to_ball_m'] * 1e3:.0f} mm from the ball"
    if not goal_set:
        return f"ball seen but never a reachable, unambiguous target; the arm held; {hand}"
    if ambiguous_now:
        return f"ambiguous at the end (several ball-like objects); the arm held; {hand}"
    if vis["lost_at_end"]:
        last = "" if last_measured_s is None else f"; last measured at {last_measured_s:.2f} s"
        if vis["losses"] and vis["losses"][-1]["stop_s"] is None:
            loss = vis["losses"][-1]
            why = ", ".join(f"{c} {n}" for c, n in loss["causes"].items())
            return (f"target lost at {loss['start_s']:.2f} s ({why} frames) and not "
                    f"re-acquired{last}; {hand}")
        return f"target lost and not re-acquired{last}; {hand}"
    if not m["target_reached"]:
        return f"target not reached: {hand} (limit {REACH_TOL_M * 1e3:.0f} mm)"
    return None
