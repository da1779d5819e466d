"""Demonstration generators for tests, benchmarks and the demo."""

from __future__ import annotations

from typing import Any

import numpy as np

from cpsim.errors import InputError


def min_jerk(t: Any, start: Any, goal: Any) -> np.ndarray:
    """Minimum-jerk movement from ``start`` to ``goal`` over the span of t.

    t: (T,) [s], increasing; start, goal: (n_dof,) [rad] (or scalars). Returns (T, n_dof):
    y = start + (goal - start) (10 u^3 - 15 u^4 + 6 u^5), u = (t - t0) / (t_end - t0).
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or not t[-1] > t[0]:
        raise InputError(f"t must be (T,) with T >= 2 and t[-1] > t[0]; got shape {t.shape}")
    start = np.atleast_1d(np.asarray(start, dtype=float))
    goal = np.atleast_1d(np.asarray(goal, dtype=float))
    if start.shape != goal.shape or start.ndim != 1:
        raise InputError(
            f"start and goal must have the same shape (n_dof,); got {start.shape}, {goal.shape}"
        )
    u = np.clip((t - t[0]) / (t[-1] - t[0]), 0.0, 1.0)[:, None]
    return start + (goal - start) * (10 * u**3 - 15 * u**4 + 6 * u**5)


def bench_demo(n_dof: int = 4, duration: float = 2.0, rate_hz: float = 100.0):
    """The benchmark demo: an n-DOF min-jerk reach of ``duration`` s sampled at ``rate_hz``.

    Returns t (T,), y (T, n_dof). Starts and goals are fixed, distinct per DOF.
    """
    t = np.arange(int(round(duration * rate_hz)) + 1) / rate_hz
    j = np.arange(n_dof)
    start = 0.1 * np.sin(1.0 + j) - 0.2
    goal = start + (0.4 + 0.6 * np.abs(np.cos(0.7 * j + 0.3))) * np.where(j % 2 == 0, 1.0, -1.0)
    return t, min_jerk(t, start, goal)
