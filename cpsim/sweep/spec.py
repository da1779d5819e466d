"""The sweep file: a base scenario and the keys to vary (see ``docs/sweeps.md``).

Read with ``tomllib`` and validated once, at load. Every error is a
:class:`~cpsim.errors.ScenarioError` whose message is one line:
``FILE: KEY.PATH: got VALUE; allowed: WHAT``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cpsim.errors import ScenarioError
from cpsim.limits import MAX_RUNS
from cpsim.scenario.load import format_value

#: Column names a varied dimension may not take (they are columns of every row).
RESERVED = ("run_id", "index", "seed", "coupling", "status", "error", "wall_s", "worker")
#: Keys that have their own dimension in [sweep] and may not be varied with [[vary]].
OWN_DIMENSIONS = {"run.seed": "sweep.seeds", "coupling.enabled": "sweep.coupling"}

_SWEEP_KEYS = ("name", "description", "scenario", "seed", "seeds", "coupling", "save")
#: What a sweep may keep of each run besides its row (``[sweep] save``), in DIR/runs/<run_id>/.
SAVE_CHOICES = ("log", "plot")
_VARY_KEYS = ("key", "name", "values", "grid", "random", "direction", "follow")
_SUMMARY_KEYS = ("metric", "heatmap", "curves", "split")


@dataclass(frozen=True)
class Dimension:
    """One varied key and its values (in the order the plan walks them).

    ``values`` are what the rows record; the scenario gets ``value * unit(direction)`` when a
    direction is given (a vector key varied by magnitude), and ``follow`` keys get
    ``value + offset`` (e.g. a push's stop_s that moves with its onset).
    """

    key: str
    name: str
    values: tuple[Any, ...]
    direction: tuple[float, ...] | None = None
    follow: dict[str, float] = field(default_factory=dict)

    def overrides(self, value: Any) -> dict[str, Any]:
        """The scenario overrides (dotted keys) for one value of this dimension."""
        if self.direction is not None:
            norm = math.sqrt(sum(d * d for d in self.direction))
            out: dict[str, Any] = {self.key: [_tidy(value * d / norm) for d in self.direction]}
        else:
            out = {self.key: value}
        for key, offset in self.follow.items():
            out[key] = _tidy(value + offset)
        return out


@dataclass(frozen=True)
class SummarySpec:
    """What ``cpsim sweep`` plots at the end: a metric over two dimensions and over one."""

    metric: str = "tracking_max_rad"
    heatmap: tuple[str, str] | None = None
    curves: str | None = None
    split: str | None = None


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: the base scenario (raw TOML table) and the dimensions."""

    name: str
    description: str
    source: str
    #: Path of the base scenario file.
    scenario_path: Path
    #: The base scenario's TOML table, with [set] applied and [[perturbation]] appended.
    base: dict[str, Any]
    #: Overrides from [set], kept for the record.
    set: dict[str, Any]
    dimensions: tuple[Dimension, ...]
    seeds: tuple[int, ...]
    #: Coupling values; (None,) means "as the scenario says".
    coupling: tuple[bool | None, ...]
    #: Seeds the random samples of [[vary]] (not the runs: those take ``seeds``).
    seed: int
    summary: SummarySpec
    #: What is kept of each run besides its row: "log" (log.npz, run.json, metrics.json),
    #: "plot" (plot.png); nothing by default (a row needs neither).
    save: tuple[str, ...] = ()

    @property
    def n_runs(self) -> int:
        n = len(self.seeds) * len(self.coupling)
        for d in self.dimensions:
            n *= len(d.values)
        return n

    @property
    def names(self) -> tuple[str, ...]:
        """Names of all dimensions that can be plotted: varied keys, then seed and coupling."""
        return (*(d.name for d in self.dimensions), "seed", "coupling")


def _tidy(v: Any) -> Any:
    """A float rounded to 12 significant digits (0.30000000000000004 -> 0.3); others as given."""
    if isinstance(v, float | np.floating):
        return float(f"{float(v):.12g}")
    if isinstance(v, np.integer):
        return int(v)
    return v


class _Check:
    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, value: Any, allowed: str) -> ScenarioError:
        got = "missing" if value is _MISSING else f"got {format_value(value)}"
        return ScenarioError(f"{self.source}: {key}: {got}; allowed: {allowed}")

    def unknown(self, key: str, allowed: tuple[str, ...] | list[str]) -> ScenarioError:
        return ScenarioError(f"{self.source}: {key}: unknown key; allowed: the keys "
                             + ", ".join(allowed))

    def keys(self, prefix: str, raw: dict[str, Any], allowed: tuple[str, ...]) -> None:
        for k in raw:
            if k not in allowed:
                raise self.unknown(f"{prefix}.{k}" if prefix else k, allowed)

    def table(self, key: str, raw: Any) -> dict[str, Any]:
        if not isinstance(raw, dict):
            raise self.fail(key, raw, "a table")
        return raw

    def number(self, key: str, v: Any) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self.fail(key, v, "a finite number")
        return float(v)

    def integer(self, key: str, v: Any, low: int) -> int:
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            raise self.fail(key, v, f"an integer >= {low}")
        return v

    def string(self, key: str, v: Any) -> str:
        if not isinstance(v, str) or not v:
            raise self.fail(key, v, "a non-empty string")
        return v


_MISSING = object()


def load_sweep(path: str | Path) -> SweepSpec:
    """Load and validate a sweep file. The base scenario is read but not yet validated per run
    (:func:`cpsim.sweep.plan.expand` validates every run before any runs)."""
    from cpsim.scenario.load import read_toml

    path = Path(path)
    return sweep_from_dict(read_toml(path), source=str(path), base_dir=path.parent,
                           default_name=path.stem)


def sweep_from_dict(raw: dict[str, Any], *, source: str = "<sweep>",
                    base_dir: Path | None = None, default_name: str = "sweep") -> SweepSpec:
    """Validate an already parsed sweep table (``load_sweep`` without the file)."""
    from cpsim.scenario.load import (
        NAME_ALLOWED,
        apply_overrides,
        is_safe_name,
        read_toml,
        resolve_scenario_path,
    )

    chk = _Check(source)
    base_dir = base_dir or Path.cwd()
    top = ("sweep", "set", "perturbation", "vary", "summary")
    for k in raw:
        if k not in top:
            raise ScenarioError(f"{source}: {k}: unknown key; allowed: the tables [sweep], "
                                "[set], [[perturbation]], [[vary]], [summary]")
    sw = chk.table("sweep", raw.get("sweep", {}))
    chk.keys("sweep", sw, _SWEEP_KEYS)
    if "scenario" not in sw:
        raise chk.fail("sweep.scenario", _MISSING, "a scenario file (relative to the sweep "
                       "file) or the name of a shipped scenario, e.g. \"push\"")
    scen = chk.string("sweep.scenario", sw["scenario"])
    candidate = base_dir / scen
    try:
        scenario_path = resolve_scenario_path(candidate if candidate.exists() else scen)
    except ScenarioError:
        raise chk.fail("sweep.scenario", scen, "an existing scenario file or a shipped "
                       "scenario name (cpsim list)") from None
    try:
        base = read_toml(scenario_path)
    except ScenarioError as e:
        raise chk.fail("sweep.scenario", scen, f"a readable scenario file ({e})") from None
    name = chk.string("sweep.name", sw.get("name", default_name))
    if not is_safe_name(name):
        raise chk.fail("sweep.name", name, NAME_ALLOWED)
    description = sw.get("description", "")
    if not isinstance(description, str):
        raise chk.fail("sweep.description", description, "a string")
    seed = chk.integer("sweep.seed", sw.get("seed", 0), 0)
    seeds = _seeds(chk, sw.get("seeds", _MISSING))
    coupling = _coupling(chk, sw.get("coupling", _MISSING))

    overrides = chk.table("set", raw.get("set", {}))
    overrides = _flatten(overrides)
    for k in overrides:
        if k in OWN_DIMENSIONS:
            raise chk.fail(f"set.{k}", overrides[k], f"nothing: set it with "
                           f"{OWN_DIMENSIONS[k]}")
    try:
        apply_overrides(base, overrides, source)
    except ScenarioError as e:
        raise ScenarioError(f"{e} (in [set])") from None
    extra = raw.get("perturbation", [])
    if not isinstance(extra, list) or not all(isinstance(p, dict) for p in extra):
        raise chk.fail("perturbation", extra, "an array of tables, written [[perturbation]]")
    if extra:
        base.setdefault("perturbation", [])
        base["perturbation"] = [*base["perturbation"], *extra]

    vary = raw.get("vary", [])
    if not isinstance(vary, list) or not all(isinstance(v, dict) for v in vary):
        raise chk.fail("vary", vary, "an array of tables, written [[vary]]")
    rng = np.random.default_rng(seed)
    dims: list[Dimension] = []
    for i, v in enumerate(vary):
        dims.append(_dimension(chk, f"vary[{i}]", v, rng))
    seen: dict[str, str] = {}
    for i, d in enumerate(dims):
        for other_key in (d.key, *d.follow):
            if other_key in seen:
                raise chk.fail(f"vary[{i}].key", other_key, f"a key not already set by "
                               f"{seen[other_key]}")
            seen[other_key] = f"vary[{i}]"
        if d.name in RESERVED or d.name in [e.name for e in dims[:i]]:
            raise chk.fail(f"vary[{i}].name", d.name, "a name unique among the dimensions and "
                           "not one of " + ", ".join(RESERVED))

    n_runs = len(seeds) * len(coupling) * math.prod(len(d.values) for d in dims)
    if n_runs > MAX_RUNS:
        sizes = " x ".join([*(str(len(d.values)) for d in dims), str(len(coupling)),
                            str(len(seeds))])
        raise ScenarioError(f"{source}: vary: {sizes} = {n_runs} runs; allowed: at most "
                            f"{MAX_RUNS} runs in one sweep (split it into several)")
    summary = _summary(chk, raw.get("summary", {}), dims, coupling)
    return SweepSpec(name=name, description=description, source=source,
                     scenario_path=scenario_path, base=base, set=overrides,
                     dimensions=tuple(dims), seeds=seeds, coupling=coupling, seed=seed,
                     summary=summary, save=_save(chk, sw.get("save", [])))


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"run": {"duration_s": 1}}`` and ``{"run.duration_s": 1}`` both give the dotted form."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _seeds(chk: _Check, raw: Any) -> tuple[int, ...]:
    allowed = "a count n (seeds 0..n-1) or a non-empty list of distinct integers >= 0"
    if raw is _MISSING:
        return (0,)
    if isinstance(raw, int) and not isinstance(raw, bool):
        if not 1 <= raw <= MAX_RUNS:
            raise chk.fail("sweep.seeds", raw, f"{allowed}; at most {MAX_RUNS} runs")
        return tuple(range(raw))
    # (the types first: a list holding a table or a list is not hashable, so set() fails)
    if (not isinstance(raw, list) or not raw
            or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in raw)
            or len(set(raw)) != len(raw)):
        raise chk.fail("sweep.seeds", raw, allowed)
    return tuple(raw)


def _save(chk: _Check, raw: Any) -> tuple[str, ...]:
    if (not isinstance(raw, list) or len(set(map(repr, raw))) != len(raw)
            or not all(isinstance(x, str) and x in SAVE_CHOICES for x in raw)):
        raise chk.fail("sweep.save", raw, "a list of distinct names from " + ", ".join(
            f'"{c}"' for c in SAVE_CHOICES) + ' (e.g. ["log", "plot"]), or [] for rows only')
    return tuple(raw)


def _coupling(chk: _Check, raw: Any) -> tuple[bool | None, ...]:
    if raw is _MISSING:
        return (None,)
    if isinstance(raw, bool):
        return (raw,)
    if (not isinstance(raw, list) or not raw or not all(isinstance(c, bool) for c in raw)
            or len(set(raw)) != len(raw)):
        raise chk.fail("sweep.coupling", raw, "true, false, or a list of them, e.g. "
                       "[true, false]")
    return tuple(raw)


def _dimension(chk: _Check, key: str, raw: dict[str, Any], rng: np.random.Generator) -> Dimension:
    chk.keys(key, raw, _VARY_KEYS)
    if "key" not in raw:
        raise chk.fail(f"{key}.key", _MISSING, "a dotted scenario key, e.g. "
                       "\"perturbation.0.start_s\"")
    dotted = chk.string(f"{key}.key", raw["key"])
    if dotted in OWN_DIMENSIONS:
        raise chk.fail(f"{key}.key", dotted, f"another key: set this one with "
                       f"{OWN_DIMENSIONS[dotted]}")
    name = chk.string(f"{key}.name", raw.get("name", dotted))
    given = [k for k in ("values", "grid", "random") if k in raw]
    if len(given) != 1:
        raise ScenarioError(f"{chk.source}: {key}: "
                            + (" and ".join(given) if given else "no values")
                            + "; allowed: exactly one of values, grid, random")
    kind = given[0]
    if kind == "values":
        vals = raw["values"]
        if not isinstance(vals, list) or not vals:
            raise chk.fail(f"{key}.values", vals, "a non-empty list")
        values = tuple(_tidy(v) for v in vals)
        try:
            distinct = len({repr(v) for v in values}) == len(values)
        except TypeError:
            distinct = True
        if not distinct:
            raise chk.fail(f"{key}.values", vals, "a list without repeats")
    elif kind == "grid":
        g = chk.table(f"{key}.grid", raw["grid"])
        chk.keys(f"{key}.grid", g, ("start", "stop", "num"))
        for k in ("start", "stop", "num"):
            if k not in g:
                raise chk.fail(f"{key}.grid.{k}", _MISSING, "start, stop (numbers) and num "
                               "(an integer >= 2): num values from start to stop inclusive")
        start, stop = chk.number(f"{key}.grid.start", g["start"]), chk.number(
            f"{key}.grid.stop", g["stop"])
        num = chk.integer(f"{key}.grid.num", g["num"], 2)
        if num > MAX_RUNS:
            raise chk.fail(f"{key}.grid.num", num, f"an integer from 2 to {MAX_RUNS} (the most "
                           "runs of a sweep)")
        if stop == start:
            raise chk.fail(f"{key}.grid.stop", g["stop"], f"a number other than start ({start:g})")
        values = tuple(_tidy(v) for v in np.linspace(start, stop, num))
    else:
        r = chk.table(f"{key}.random", raw["random"])
        chk.keys(f"{key}.random", r, ("low", "high", "n", "log"))
        for k in ("low", "high", "n"):
            if k not in r:
                raise chk.fail(f"{key}.random.{k}", _MISSING, "low, high (numbers) and n (an "
                               "integer >= 1): n uniform samples seeded by sweep.seed")
        low, high = chk.number(f"{key}.random.low", r["low"]), chk.number(
            f"{key}.random.high", r["high"])
        n = chk.integer(f"{key}.random.n", r["n"], 1)
        if n > MAX_RUNS:
            raise chk.fail(f"{key}.random.n", n, f"an integer from 1 to {MAX_RUNS} (the most "
                           "runs of a sweep)")
        log = r.get("log", False)
        if not isinstance(log, bool):
            raise chk.fail(f"{key}.random.log", log, "true or false")
        if high <= low:
            raise chk.fail(f"{key}.random.high", r["high"], f"a number above low ({low:g})")
        if log and low <= 0:
            raise chk.fail(f"{key}.random.low", r["low"], "a number > 0 (log = true)")
        u = rng.uniform(0.0, 1.0, n)
        samples = np.exp(np.log(low) + u * (np.log(high) - np.log(low))) if log else \
            low + u * (high - low)
        values = tuple(_tidy(v) for v in samples)

    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    direction = None
    if "direction" in raw:
        d = raw["direction"]
        ok = isinstance(d, list) and d and all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in d)
        if not ok or math.sqrt(sum(x * x for x in d)) == 0:
            raise chk.fail(f"{key}.direction", d, "a non-zero list of numbers (the key gets "
                           "value * direction / |direction|)")
        if not numeric:
            raise chk.fail(f"{key}.values", list(values), "numbers, since a direction is given")
        direction = tuple(float(x) for x in d)
    follow: dict[str, float] = {}
    if "follow" in raw:
        f = chk.table(f"{key}.follow", raw["follow"])
        f = _flatten(f)
        for k, off in f.items():
            follow[k] = chk.number(f"{key}.follow.{k}", off)
            if k in OWN_DIMENSIONS or k == dotted:
                raise chk.fail(f"{key}.follow.{k}", off, "a key other than the varied one, "
                               "run.seed and coupling.enabled")
        if follow and not numeric:
            raise chk.fail(f"{key}.values", list(values), "numbers, since follow is given")
    return Dimension(key=dotted, name=name, values=values, direction=direction, follow=follow)


def _summary(chk: _Check, raw: Any, dims: list[Dimension],
             coupling: tuple[bool | None, ...]) -> SummarySpec:
    from cpsim.sweep.results import METRIC_COLUMNS

    raw = chk.table("summary", raw)
    chk.keys("summary", raw, _SUMMARY_KEYS)
    names = [d.name for d in dims] + ["seed", "coupling"]
    allowed_names = "the name of a varied dimension: " + ", ".join(names)
    metric = raw.get("metric", "tracking_max_rad")
    if metric not in METRIC_COLUMNS or metric in ("diverged", "diverged_at_s"):
        raise chk.fail("summary.metric", metric, "one of " + ", ".join(
            m for m in METRIC_COLUMNS if m not in ("diverged", "diverged_at_s")))
    heat = raw.get("heatmap")
    if heat is not None:
        if (not isinstance(heat, list) or len(heat) != 2 or not all(h in names for h in heat)
                or heat[0] == heat[1]):
            raise chk.fail("summary.heatmap", heat, "two different names of varied "
                           "dimensions [x, y] from " + ", ".join(names))
        heat = (heat[0], heat[1])
    elif len(dims) >= 2:
        heat = (dims[0].name, dims[1].name)
    curves = raw.get("curves")
    if curves is not None and curves not in names:
        raise chk.fail("summary.curves", curves, allowed_names)
    if curves is None and dims:
        curves = dims[0].name
    split = raw.get("split")
    if split is not None and split not in names:
        raise chk.fail("summary.split", split, allowed_names)
    if split is None and len(coupling) > 1:
        split = "coupling"
    if split is not None and heat is not None and split in heat:
        raise chk.fail("summary.split", split, "a dimension not on the heatmap's axes")
    return SummarySpec(metric=metric, heatmap=heat, curves=curves, split=split)
