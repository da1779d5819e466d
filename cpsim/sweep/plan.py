"""Expand a sweep into runs: the cartesian product of its dimensions, seeds and coupling.

Every run is validated here, before any runs, so a value that makes a bad scenario is an
error at load (one line, naming the run), not a failed row an hour later.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from typing import Any

from cpsim.errors import ScenarioError
from cpsim.scenario.types import Scenario
from cpsim.sweep.spec import SweepSpec

#: Hex digits of a run id (48 bits: collisions are negligible for any sweep that fits a disk).
ID_DIGITS = 12


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: what it varies, its overrides, and the validated scenario.

    ``run_id`` hashes the base scenario, the overrides, the seed and the coupling, so it stays
    the same when the sweep file gains or loses values (``--resume`` then only runs the new).
    """

    run_id: str
    #: Position in the plan (the order the runs are submitted in).
    index: int
    #: Dimension name -> value, as the row records it.
    values: dict[str, Any]
    overrides: dict[str, Any]
    seed: int
    coupling: bool
    scenario: Scenario

    def label(self) -> str:
        parts = [f"{k}={_short(v)}" for k, v in self.values.items()]
        parts += [f"seed={self.seed}", f"coupling={'on' if self.coupling else 'off'}"]
        return " ".join(parts)


def _short(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else json.dumps(v) if isinstance(v, list) else str(v)


def run_id(base: dict[str, Any], overrides: dict[str, Any], seed: int, coupling: bool) -> str:
    """A stable id: the same base scenario table, overrides, seed and coupling give the same id."""
    blob = json.dumps({"base": base, "overrides": overrides, "seed": seed,
                       "coupling": coupling}, sort_keys=True, default=repr)
    return hashlib.sha1(blob.encode()).hexdigest()[:ID_DIGITS]


def expand(spec: SweepSpec) -> list[RunSpec]:
    """All runs of the sweep, validated, in a fixed order (dimensions, then coupling, then seed)."""
    from cpsim.scenario.load import scenario_from_dict

    runs: list[RunSpec] = []
    axes = [d.values for d in spec.dimensions]
    base_dir = spec.scenario_path.parent
    stem = spec.scenario_path.stem
    for combo in itertools.product(*axes, spec.coupling, spec.seeds):
        *vals, coupling, seed = combo
        overrides: dict[str, Any] = {}
        for dim, v in zip(spec.dimensions, vals, strict=True):
            overrides.update(dim.overrides(v))
        overrides["run.seed"] = seed
        if coupling is not None:
            overrides["coupling.enabled"] = coupling
        values = {d.name: v for d, v in zip(spec.dimensions, vals, strict=True)}
        i = len(runs)
        try:
            sc = scenario_from_dict(spec.base, source=str(spec.scenario_path),
                                    base_dir=base_dir, default_name=stem, overrides=overrides)
        except ScenarioError as e:
            what = " ".join(f"{k}={_short(v)}" for k, v in values.items()) or "the base"
            raise ScenarioError(f"{spec.source}: run {i} ({what}): {e}") from None
        cpl = sc.coupling["enabled"]
        rid = run_id(spec.base, {k: v for k, v in overrides.items() if k != "run.seed"},
                     seed, cpl)
        runs.append(RunSpec(run_id=rid, index=i, values=values, overrides=overrides, seed=seed,
                            coupling=cpl, scenario=sc))
    ids = [r.run_id for r in runs]
    if len(set(ids)) != len(ids):
        raise ScenarioError(f"{spec.source}: vary: two runs are the same scenario; allowed: "
                            "dimensions whose values give distinct runs")
    return runs
