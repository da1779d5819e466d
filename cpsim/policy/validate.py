"""Checks of demonstration data shared by both policy kinds."""

from __future__ import annotations

from typing import Any

import numpy as np

from cpsim.errors import InputError

#: Fewest demo samples a fit accepts (np.gradient with edge_order=2 needs 3; a movement needs more).
MIN_SAMPLES = 5


def check_demo(t: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validate a demo. t: (T,) [s], strictly increasing; y: (T, n_dof) [rad]. Returns copies."""
    try:
        t = np.array(t, dtype=float)
        y = np.array(y, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"t and y must be numeric arrays: {exc}") from exc
    if t.ndim != 1:
        raise InputError(f"t must have shape (T,); got shape {t.shape}")
    if y.ndim != 2:
        hint = " (use y[:, None] for one DOF)" if y.ndim == 1 else ""
        raise InputError(f"y must have shape (T, n_dof); got shape {y.shape}{hint}")
    if y.shape[0] != t.shape[0]:
        raise InputError(
            f"y must have shape (T, n_dof) with T = len(t) = {t.shape[0]}; got shape {y.shape}"
        )
    if y.shape[1] < 1:
        raise InputError(f"y must have at least one DOF column; got shape {y.shape}")
    if t.shape[0] < MIN_SAMPLES:
        raise InputError(
            f"too few samples: got {t.shape[0]}, need at least {MIN_SAMPLES} (T >= {MIN_SAMPLES})"
        )
    for name, a in (("t", t), ("y", y)):
        bad = ~np.isfinite(a)
        if bad.any():
            idx = np.argwhere(bad)[0].tolist()
            raise InputError(
                f"{name} contains NaN or inf (first at index {idx}); all values must be finite"
            )
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0))
        raise InputError(
            f"time must be strictly increasing: t[{k + 1}] = {t[k + 1]!r} <= t[{k}] = {t[k]!r}"
        )
    return t, y


def reach_time(t: np.ndarray, y: np.ndarray, tol: float) -> float:
    """Time [s from t[0]] after which every DOF stays within tol * |g - y0| of its goal."""
    g = y[-1]
    amp = np.abs(g - y[0])
    amp = np.where(amp > 0, amp, 1.0)
    far = np.abs(y - g) > tol * amp
    idx = np.nonzero(far.any(axis=1))[0]
    k = 0 if idx.size == 0 else min(int(idx[-1]) + 1, len(t) - 1)
    return float(max(t[k] - t[0], (t[1] - t[0])))
