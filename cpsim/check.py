"""Regression checks: a run's metrics against its scenario's [expect] bounds and golden metrics.

Golden files live in ``scenarios/golden/<name>.json`` and are rewritten with
``cpsim check --update``. Each carries its tolerance: a metric has changed when it differs from
the golden value by more than ``abs + rel * |golden|``, in either direction.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cpsim.scenario.schema import METRIC_DIRECTIONS

#: Relative tolerance of golden comparisons.
GOLDEN_REL = 0.05
#: Absolute tolerance of golden comparisons, by unit suffix of the metric name (first match).
GOLDEN_ABS = {"_rad_s3": 10.0, "_rad_s2": 0.05, "_rad_s": 0.01, "_rad": 2e-4, "_s": 0.01,
              "_nm2s": 1.0, "_nm": 0.5, "_n": 0.5, "_m": 1e-3, "_fraction": 0.01}
REGENERATE = "cpsim check --update"


@dataclass(frozen=True)
class Finding:
    metric: str
    value: Any
    reference: str
    ok: bool
    #: "expect" or "golden".
    source: str


def golden_dir(robot: str = "db") -> Path:
    """Goldens of the DB in scenarios/golden/, of another robot in scenarios/golden/<robot>/."""
    from cpsim.scenario.load import scenarios_dir

    base = scenarios_dir() / "golden"
    return base if robot == "db" else base / robot


def _abs_tol(metric: str) -> float:
    for suffix, tol in GOLDEN_ABS.items():
        if metric.endswith(suffix):
            return tol
    return 0.0


def check_expectations(metrics: dict[str, Any], expect: dict[str, dict[str, Any]]) -> list[Finding]:
    out = []
    for name, bound in expect.items():
        v = metrics.get(name)
        if "equals" in bound:
            out.append(Finding(name, v, f"== {bound['equals']}", v == bound["equals"], "expect"))
            continue
        ok = v is not None
        ref = []
        if "min" in bound:
            ref.append(f">= {bound['min']:g}")
            ok = ok and v >= bound["min"]
        if "max" in bound:
            ref.append(f"<= {bound['max']:g}")
            ok = ok and v <= bound["max"]
        out.append(Finding(name, v, " and ".join(ref), bool(ok), "expect"))
    return out


def golden_record(metrics: dict[str, Any]) -> dict[str, Any]:
    """What a golden file stores: the checked metrics and the tolerance of each."""
    kept = {k: metrics.get(k) for k in METRIC_DIRECTIONS if k in metrics}
    return {
        "regenerate_with": REGENERATE,
        "tolerance": {"rel": GOLDEN_REL,
                      "abs": {k: _abs_tol(k) for k in kept if METRIC_DIRECTIONS[k] != "equal"}},
        "metrics": kept,
    }


def check_golden(metrics: dict[str, Any], golden: dict[str, Any]) -> list[Finding]:
    """Every golden metric, two-sided: a value that moved beyond its tolerance in either
    direction is a changed behaviour (better or worse: rewrite the golden and say why)."""
    rel = golden["tolerance"]["rel"]
    out = []
    for name, ref in golden["metrics"].items():
        v = metrics.get(name)
        if METRIC_DIRECTIONS.get(name) == "equal" or ref is None or isinstance(ref, bool):
            shown = "null" if ref is None else ref
            out.append(Finding(name, v, f"== {shown} (golden)", v == ref, "golden"))
            continue
        tol = golden["tolerance"]["abs"].get(name, 0.0) + rel * abs(ref)
        ok = v is not None and abs(v - ref) <= tol
        out.append(Finding(name, v, f"within {ref:.4g} +- {tol:.3g} (golden)", ok, "golden"))
    return out


def load_golden(name: str, robot: str = "db") -> dict[str, Any] | None:
    path = golden_dir(robot) / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def write_golden(name: str, metrics: dict[str, Any], robot: str = "db") -> Path:
    from cpsim.outputs import write_json

    path = golden_dir(robot) / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(path, golden_record(metrics))
    return path
