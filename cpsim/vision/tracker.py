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
  covers the ball at the end of the reach): the estimate is held. The lost timer is *not*
  restarted: the estimate is as old as the last measurement, and a frame that the hand does
  not explain after the hold is a loss from that last measurement;
- ``choose(t, points)``: of several stereo candidates, the one gated by the track; candidates
  seen beside the tracked ball are remembered as distractors and never confirmed as a jump;
  two or more unexplained candidates (or two before the first fix, after which the scene stays
  ambiguous) are *ambiguous*: no measurement, the status says so, and the arm holds;
- without a measurement it *holds* the last estimate (it does not extrapolate: a guess is not
  a target), and after ``lost_after_s`` without one it declares the target ``lost``; the loss
  is recorded as an interval and ends with the next accepted measurement.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Tracker states, as logged (int codes).
SEARCHING, TRACKING, COASTING, LOST, HELD, AMBIGUOUS = 0, 1, 2, 3, 4, 5
STATUS_NAMES = {SEARCHING: "searching", TRACKING: "tracking", COASTING: "coasting", LOST: "lost",
                HELD: "held (own hand in front)", AMBIGUOUS: "ambiguous"}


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
        #: Positions (3,) of ball-like objects seen beside the tracked ball.
        self.distractors: list[np.ndarray] = []
        #: Re-initialisations after a confirmed jump: (time [s], distance moved [m]).
        self.jumps: list[tuple[float, float]] = []
        self.ambiguous_frames = 0

    def predict(self, t: float) -> np.ndarray | None:
        """Where the ball is expected at t [s] (None before the first fix)."""
        if self.estimate is None:
            return None
        return self.estimate + self.velocity * min(t - self.last_good_s, self.lost_after_s)

    def _known_distractor(self, p: np.ndarray) -> bool:
        return any(np.linalg.norm(p - q) <= self.gate_m for q in self.distractors)

    def choose(self, t: float, points: list[np.ndarray]) -> tuple[int | None, bool]:
        """Index of the candidate to use as this frame's measurement (or None), and whether
        the frame is ambiguous (several ball-like objects, none explained by the track)."""
        if not points:
            return None, False
        pred = self.predict(t)
        if pred is None:
            # Before the first fix, several ball-like objects are ambiguous, and stay so when
            # the view changes and only one of them is left in it.
            if len(points) > 1 or self.ambiguous_frames:
                return None, True
            return 0, False
        dist = [float(np.linalg.norm(p - pred)) for p in points]
        best = int(np.argmin(dist))
        if dist[best] <= self.gate_m:
            for i, p in enumerate(points):
                if i != best and not self._known_distractor(p):
                    self.distractors.append(np.asarray(p, float).copy())
            return best, False
        fresh = [i for i, p in enumerate(points) if not self._known_distractor(p)]
        if len(fresh) == 1:
            return fresh[0], False
        return None, len(fresh) > 1

    def update(self, t: float, z: np.ndarray | None, missed: tuple[str, ...] = (),
               ambiguous: bool = False) -> int:
        """One frame at time t [s] with measurement z (3,) or None; returns the new status.

        missed: cameras that did not see the ball in this frame (for the loss report);
        ambiguous: no measurement because several ball-like objects were seen.
        """
        self.last_frame_s = t
        if z is None:
            self._missed.update(missed)
            self.ambiguous_frames += bool(ambiguous)
            if self.estimate is None:
                self.status = AMBIGUOUS if self.ambiguous_frames else SEARCHING
                return self.status
            if self.losses and self.losses[-1].stop_s is None:
                self.losses[-1].cameras.update(missed)
            if t - self.last_good_s >= self.lost_after_s - 1e-9:
                if not (self.losses and self.losses[-1].stop_s is None):
                    self.losses.append(LossInterval(self.last_good_s, None, declared_s=t,
                                                    cameras=set(self._missed)))
                self.status = LOST
            else:
                self.status = COASTING
            if ambiguous:
                self.status = AMBIGUOUS
            return self.status
        z = np.asarray(z, dtype=float)
        if self.estimate is None:
            self._missed_before_first = set(self._missed)
            self._reset(t, z)
            self.first_seen_s = t
            return self.status
        dt_good = t - self.last_good_s
        # After a gap the velocity is stale: do not extrapolate with it beyond lost_after_s.
        pred = self.predict(t)
        if np.linalg.norm(z - pred) > self.gate_m:
            if self._outliers and np.linalg.norm(z - self._outliers[-1]) > self.gate_m:
                self._outliers = []
            self._outliers.append(z)
            if len(self._outliers) >= self.confirm_frames:
                self.jumps.append((t, float(np.linalg.norm(z - self.estimate))))
                self._reset(t, z)
            elif t - self.last_good_s >= self.lost_after_s - 1e-9:
                # Outliers are not measurements: the lost timer keeps running.
                if not (self.losses and self.losses[-1].stop_s is None):
                    self.losses.append(LossInterval(self.last_good_s, None, declared_s=t,
                                                    cameras=set(self._missed)))
                self.status = LOST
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

    def reacquisitions(self) -> list[dict]:
        """Re-initialisations of the estimate after a confirmed jump, in time order."""
        return [{"at_s": round(t, 4), "moved_m": round(d, 4)} for t, d in self.jumps]
