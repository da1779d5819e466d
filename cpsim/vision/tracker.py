"""Filtering the triangulated ball across camera frames, and the lost-target logic.

Each frame gives a measurement (a 3D point) or none (the ball is not seen in both images,
or the two detections disagree). The tracker

- starts ``searching``; the first measurement initialises the estimate (``tracking``);
- smooths accepted measurements with an alpha-beta filter (position and velocity), so a
  sliding ball is followed without lag at constant speed;
- gates each measurement: one farther than ``gate_m`` from the prediction is an outlier;
  ``confirm_frames`` consecutive outliers that agree with each other (within ``gate_m``)
  mean the ball really moved (a jump) and re-initialise the estimate there;
- ``hold(t)``: no measurement, but for a known reason that is not a loss (the robot's own hand
  covers the ball at the end of the reach): the estimate is held and the lost timer restarts;
- without a measurement it *holds* the last estimate (it does not extrapolate: a guess is not
  a target), and after ``lost_after_s`` without one it declares the target ``lost``; the loss
  is recorded as an interval and ends with the next accepted measurement.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Tracker states, as logged (int codes).
SEARCHING, TRACKING, COASTING, LOST, HELD = 0, 1, 2, 3, 4
STATUS_NAMES = {SEARCHING: "searching", TRACKING: "tracking", COASTING: "coasting", LOST: "lost",
                HELD: "held (own hand in front)"}


@dataclass
class LossInterval:
    """A time the target was lost: from the last good frame to the next one [s]."""

    start_s: float
    stop_s: float | None = None
    #: When the loss was declared (start_s + lost_after_s, on a frame) [s].
    declared_s: float | None = None
    #: Cameras that missed the ball at some frame of the interval.
    cameras: set[str] = field(default_factory=set)


@dataclass
class Tracker:
    """alpha, beta: gains of the alpha-beta filter (0 < alpha <= 1); gate_m: outlier gate [m];
    confirm_frames: outliers in a row that re-initialise the estimate; lost_after_s: time
    without a measurement before the target is lost [s]."""

    alpha: float = 0.6
    beta: float = 0.2
    gate_m: float = 0.05
    confirm_frames: int = 3
    lost_after_s: float = 0.15

    def __post_init__(self) -> None:
        self.status = SEARCHING
        self.estimate: np.ndarray | None = None
        self.velocity = np.zeros(3)
        self.last_good_s: float | None = None
        self.last_frame_s: float | None = None
        self.first_seen_s: float | None = None
        self._outliers: list[np.ndarray] = []
        self.losses: list[LossInterval] = []
        self._missed: set[str] = set()
        self._missed_before_first: set[str] = set()

    def update(self, t: float, z: np.ndarray | None, missed: tuple[str, ...] = ()) -> int:
        """One frame at time t [s] with measurement z (3,) or None; returns the new status.

        missed: cameras that did not see the ball in this frame (for the loss report).
        """
        self.last_frame_s = t
        if z is None:
            self._missed.update(missed)
            if self.status == SEARCHING:
                return self.status
            if self.losses and self.losses[-1].stop_s is None:
                self.losses[-1].cameras.update(missed)
            if t - self.last_good_s >= self.lost_after_s - 1e-9:
                if self.status != LOST:
                    self.losses.append(LossInterval(self.last_good_s, None, declared_s=t,
                                                    cameras=set(self._missed)))
                self.status = LOST
            else:
                self.status = COASTING
            return self.status
        z = np.asarray(z, dtype=float)
        if self.estimate is None:
            self._missed_before_first = set(self._missed)
            self._reset(t, z)
            self.first_seen_s = t
            return self.status
        dt_good = t - self.last_good_s
        # After a gap the velocity is stale: do not extrapolate with it beyond lost_after_s.
        pred = self.estimate + self.velocity * min(dt_good, self.lost_after_s)
        if np.linalg.norm(z - pred) > self.gate_m:
            if self._outliers and np.linalg.norm(z - self._outliers[-1]) > self.gate_m:
                self._outliers = []
            self._outliers.append(z)
            if len(self._outliers) >= self.confirm_frames:
                self._reset(t, z)
            return self.status
        self._outliers = []
        r = z - pred
        self.estimate = pred + self.alpha * r
        if dt_good > 0:
            self.velocity = self.velocity + self.beta * r / dt_good
        self._good(t)
        return self.status

    def hold(self, t: float) -> int:
        """A frame without a measurement whose absence is explained: hold, do not lose."""
        self.last_frame_s = t
        if self.estimate is None or self.status == LOST:
            return self.status
        self.last_good_s = t
        self.status = HELD
        return self.status

    def _reset(self, t: float, z: np.ndarray) -> None:
        self.estimate = z.copy()
        self.velocity = np.zeros(3)
        self._outliers = []
        self._good(t)

    def _good(self, t: float) -> None:
        if self.losses and self.losses[-1].stop_s is None:
            self.losses[-1].stop_s = t
        self.last_good_s = t
        self._missed = set()
        self.status = TRACKING

    def report(self) -> list[dict]:
        """The losses as JSON-able dicts, in time order (stop_s None: until the end of the run).

        A target not seen from the start is reported too, from 0 to the first sight, with
        the action "waited": there was no estimate to hold.
        """
        out = []
        if self.first_seen_s is None or self.first_seen_s > 0:
            out.append({"start_s": 0.0, "stop_s": self.first_seen_s, "declared_s": 0.0,
                        "cameras": sorted(self._missed if self.first_seen_s is None
                                          else self._missed_before_first),
                        "action": "waited (not yet seen)"})
        out += [{"start_s": round(x.start_s, 4),
                 "stop_s": None if x.stop_s is None else round(x.stop_s, 4),
                 "declared_s": round(x.declared_s, 4),
                 "cameras": sorted(x.cameras),
                 "action": "held the last estimate"} for x in self.losses]
        return out
