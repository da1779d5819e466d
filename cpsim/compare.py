"""Coupling on against coupling off, on the measures the coupling cannot move.

``coupling_table()`` runs each scenario twice (its own coupling gains; ``--no-coupling``) and
returns a Markdown table of the fair metrics (see :mod:`cpsim.sim.metrics`): goal reached and when,
peak torque, effort, the fastest joint and its jerk after the last perturbation ends, and the
arm's distance from the nominal plan in time and of the hand from the nominal path. The
README's coupling table is its output (``python scripts/coupling_table.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

#: Scenarios with a perturbation that coupling can answer, in the README's order.
SCENARIOS = ("hold", "push", "obstacle", "weak_actuator", "sensor_noise", "sensor_delay",
             "mass_mismatch")

#: (metric, column title, format); lower is better in every column.
COLUMNS = (
    ("time_to_goal_s", "goal reached at [s]", ".2f"),
    ("peak_torque_nm", "peak torque [N m]", ".0f"),
    ("effort_nm2s", "effort [N² m² s]", ".3g"),
    ("post_release_peak_speed_rad_s", "speed after [rad/s]", ".2f"),
    ("post_release_peak_jerk_rad_s3", "jerk after [rad/s³]", ".2g"),
    ("deviation_max_rad", "from nominal, same t [rad]", ".3f"),
    ("hand_path_deviation_m", "hand from nominal path [mm]", "mm"),
)


def _cell(key: str, v: Any, fmt: str) -> str:
    if v is None:  # a goal never reached; no perturbation that ends before the run does
        return "never" if key == "time_to_goal_s" else "—"
    return f"{v * 1e3:.0f}" if fmt == "mm" else format(v, fmt)


def measure(names: Sequence[str] = SCENARIOS) -> dict[str, dict[bool, dict[str, Any]]]:
    """Metrics of each scenario with coupling on (True) and off (False)."""
    from cpsim.scenario import load_scenario
    from cpsim.sim import run

    out: dict[str, dict[bool, dict[str, Any]]] = {}
    for name in names:
        sc = load_scenario(name)
        out[name] = {c: run(sc, coupling=c).metrics for c in (True, False)}
    return out


def coupling_table(results: dict[str, dict[bool, dict[str, Any]]]) -> str:
    """The Markdown table: one row per scenario and coupling setting; lower is better in
    every column (a goal never reached is worst)."""
    head = "| scenario | coupling | " + " | ".join(c[1] for c in COLUMNS) + " |"
    rows = [head, "|" + "---|" * (len(COLUMNS) + 2)]
    for name, by in results.items():
        for c in (True, False):
            m = by[c]
            cells = [_cell(k, m.get(k), fmt) for k, _, fmt in COLUMNS]
            rows.append(f"| `{name}` | {'on' if c else 'off'} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def verdicts(results: dict[str, dict[bool, dict[str, Any]]]) -> dict[str, dict[str, str]]:
    """Per scenario and column: "on", "off" or "tie" (within 5 %), whichever is lower."""
    out: dict[str, dict[str, str]] = {}
    for name, by in results.items():
        row = {}
        for key, _, _ in COLUMNS:
            a, b = by[True].get(key), by[False].get(key)
            if a is None or b is None:
                row[key] = "tie" if a is b else ("off" if a is None else "on")
            elif abs(a - b) <= 0.05 * max(abs(a), abs(b)):
                row[key] = "tie"
            else:
                row[key] = "on" if a < b else "off"
        out[name] = row
    return out
