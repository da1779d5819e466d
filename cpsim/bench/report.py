"""Benchmark plumbing: run sections, judge rows against targets, print a table, write JSON."""

from __future__ import annotations

import datetime as _dt
import importlib
import importlib.metadata as _md
import json
import math
import os
import platform
import sys
import traceback
from collections.abc import Iterable
from pathlib import Path
from typing import Any

#: Packages whose versions go into the machine info.
PACKAGES = ("numpy", "mujoco", "pin", "numba", "scipy", "movement-primitives", "pydmps")


def make_row(section: str, name: str, value: float | None, unit: str,
             target: float | None = None, better: str = "lower", ratio_to: str | None = None,
             note: str = "") -> dict[str, Any]:
    """One benchmark row (format in ``cpsim.bench``'s docstring); optional keys only if set."""
    r: dict[str, Any] = {"section": section, "name": name,
                         "value": None if value is None else float(value), "unit": unit}
    if target is not None:
        r["target"] = float(target)
        r["better"] = better
    if ratio_to:
        r["ratio_to"] = ratio_to
    if note:
        r["note"] = note
    return r


def median_time_s(fn: Any, repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls [s], after one warm-up call."""
    import statistics
    import time

    fn()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return float(statistics.median(out))


def _cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo), else platform.processor()."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_info() -> dict[str, Any]:
    """Platform, CPU count, Python and package versions (None when not installed)."""
    versions: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            versions[name] = _md.version(name)
        except _md.PackageNotFoundError:
            versions[name] = None
    return {
        "platform": platform.platform(),
        "processor": _cpu_model(),
        "cpu_count": os.cpu_count(),
        # timings on a shared machine are only as good as its idleness: record it
        "loadavg_1_5_15": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "python": sys.version.split()[0],
        "packages": versions,
    }


def judge(row: dict[str, Any]) -> bool | None:
    """True / False when the row has a target, None otherwise."""
    if "target" not in row or row.get("value") is None:
        return None
    v = row["value"]
    if isinstance(v, float) and math.isnan(v):
        return False
    return v >= row["target"] if row.get("better") == "higher" else v <= row["target"]


def add_ratios(rows: list[dict[str, Any]]) -> None:
    """Fill ``ratio`` for rows with ``ratio_to`` naming a row of the same section and run."""
    index = {(r["section"], r["name"]): r for r in rows}
    for r in rows:
        ref = index.get((r["section"], r.get("ratio_to")))
        if ref and ref.get("value") and not math.isnan(ref["value"]):
            r["ratio"] = r["value"] / ref["value"]


def run_sections(names: Iterable[str], quick: bool) -> list[dict[str, Any]]:
    """Import and run cpsim.bench.<name> for each name; a missing or failing one is a note row."""
    rows: list[dict[str, Any]] = []
    for name in names:
        try:
            mod = importlib.import_module(f"cpsim.bench.{name}")
        except ModuleNotFoundError as exc:
            rows.append({"section": name, "name": "(skipped)", "value": None, "unit": "",
                         "note": f"module not available: {exc}"})
            continue
        try:
            rows.extend(mod.run(quick))
        except Exception as exc:  # one broken section must not hide the others
            tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
            rows.append({"section": name, "name": "(failed)", "value": None, "unit": "",
                         "note": tb[:300]})
    add_ratios(rows)
    for r in rows:
        r["ok"] = judge(r)
    return rows


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return f"{v:.4g}"
    return str(v)


def format_table(rows: list[dict[str, Any]]) -> str:
    """Plain-text table: section, name, value, unit, target, ok?, ratio, note."""
    head = ("section", "name", "value", "unit", "target", "ok?", "ratio", "note")
    body = []
    for r in rows:
        ok = {True: "yes", False: "NO", None: ""}[r.get("ok")]
        ratio = f"{r['ratio']:.3g}x {r['ratio_to']}" if "ratio" in r else ""
        body.append((r["section"], r["name"], _fmt(r.get("value")), r.get("unit", ""),
                     _fmt(r.get("target")), ok, ratio, r.get("note", "")[:70]))
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h)
              for i, h in enumerate(head)]
    widths[-1] = len(head[-1])
    line = lambda cells: "  ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)).rstrip()  # noqa: E731
    return "\n".join([line(head), line(tuple("-" * w for w in widths))] + [line(b) for b in body])


def write_json(path: str | Path, rows: list[dict[str, Any]], quick: bool) -> None:
    """JSON with machine info, UTC date, quick flag and rows (NaN written as null)."""
    clean = [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
             for r in rows]
    doc = {"date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"), "quick": quick,
           "machine": machine_info(), "rows": clean}
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(doc, indent=1) + "\n")


def format_markdown(doc: dict[str, Any], sections: Iterable[str] | None = None) -> str:
    """A Markdown table of a bench JSON document (as written by :func:`write_json`), headed by
    its date, machine and versions; ``sections`` limits the rows (default: all)."""
    m = doc["machine"]
    pk = ", ".join(f"{k} {v}" for k, v in m["packages"].items() if v)
    load = m.get("loadavg_1_5_15")
    head = [f"Measured {doc['date']} on {m['platform']}, {m['processor']}, {m['cpu_count']} "
            f"CPUs, Python {m['python']}; {pk}"
            + (f"; load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f}" if load else "")
            + (" (quick run)" if doc.get("quick") else "") + ".", "",
            "| section | measure | value | unit | target | ok? | ratio |",
            "|---|---|---|---|---|---|---|"]
    keep = set(sections) if sections else None
    for r in doc["rows"]:
        if keep is not None and r["section"] not in keep:
            continue
        ok = {True: "yes", False: "**no**", None: ""}[r.get("ok")]
        tgt = ""
        if r.get("target") is not None:
            tgt = ("≥ " if r.get("better") == "higher" else "≤ ") + _fmt(r["target"])
        ratio = f"{r['ratio']:.3g}× {r['ratio_to']}" if r.get("ratio") is not None else ""
        head.append(f"| {r['section']} | {r['name']} | {_fmt(r.get('value'))} | "
                    f"{r.get('unit', '')} | {tgt} | {ok} | {ratio} |")
    return "\n".join(head) + "\n"
