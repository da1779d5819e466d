"""The results table: one CSV row per run, appended (and flushed to disk) as each run finishes.

CSV rather than Parquet: pyarrow is not a dependency, and a CSV file can be appended to row by
row, so an interrupted sweep loses at most the row being written. A torn last line (no
newline) is dropped when the table is reopened; ``--resume`` skips every run id on record, so
each run is recorded exactly once.

Values: floats are written with ``repr`` (they read back bit-identical), ``None`` as an empty
field, booleans as ``true``/``false``, lists as JSON.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from cpsim.errors import CpsimError

#: Scalar metrics recorded per run (the runner's top-level metrics; ``timing`` is excluded:
#: it is wall-clock, not a function of the scenario).
METRIC_COLUMNS: tuple[str, ...] = (
    "tracking_rms_rad", "tracking_max_rad", "goal_error_rad", "time_to_goal_s",
    "peak_torque_nm", "torque_rms_nm", "saturation_fraction", "overshoot_rad",
    "post_release_tracking_max_rad", "post_release_peak_speed_rad_s", "phase_delay_s",
    "hand_final_error_m", "diverged", "diverged_at_s",
)

#: Name of the table in the output folder.
RESULTS_CSV = "results.csv"


def columns(dimension_names: Sequence[str]) -> list[str]:
    """Column order: id and position, the varied values, seed, coupling, outcome, metrics."""
    return ["run_id", "index", *dimension_names, "seed", "coupling", "status", "error",
            *METRIC_COLUMNS, "wall_s", "worker"]


def _encode(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, list | tuple | dict):
        return json.dumps(v)
    return str(v)


def _decode(s: str) -> Any:
    if s == "":
        return None
    if s in ("true", "false"):
        return s == "true"
    try:
        return int(s)
    except ValueError:
        pass
    try:
        return float(s)
    except ValueError:
        pass
    if s[:1] in "[{":
        try:
            return json.loads(s)
        except json.JSONDecodeError:
            pass
    return s


class ResultsTable:
    """Append-only CSV of a sweep's rows. Open with ``resume`` to keep what is recorded."""

    def __init__(self, path: str | Path, cols: Sequence[str], *, resume: bool = False):
        self.path = Path(path)
        self.columns = list(cols)
        self.recorded: dict[str, dict[str, Any]] = {}
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists() and self.path.stat().st_size > 0:
            if not resume:
                raise CpsimError(f"{self.path} exists; pass --resume to continue that sweep, "
                                 "or choose another --out")
            self._reopen()
        else:
            with open(self.path, "w", newline="") as f:
                f.write(self._line(self.columns))
                f.flush()
                os.fsync(f.fileno())

    @staticmethod
    def _line(values: Iterable[str]) -> str:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(values)
        return buf.getvalue()

    def _reopen(self) -> None:
        data = self.path.read_bytes()
        if not data.endswith(b"\n"):
            # Interrupted while writing a row: drop the torn line.
            cut = data.rfind(b"\n") + 1
            with open(self.path, "r+b") as f:
                f.truncate(cut)
            data = data[:cut]
        rows = list(csv.reader(io.StringIO(data.decode())))
        if not rows:
            raise CpsimError(f"{self.path}: no header; remove the file or choose another --out")
        if rows[0] != self.columns:
            raise CpsimError(f"{self.path}: its columns are not this sweep's "
                             f"({', '.join(rows[0][:6])}, ...); choose another --out")
        for r in rows[1:]:
            row = dict(zip(self.columns, (_decode(s) for s in r), strict=False))
            self.recorded[str(r[0])] = row

    def append(self, row: dict[str, Any]) -> None:
        """Write one row and flush it to disk; a run id already recorded is an error."""
        rid = str(row["run_id"])
        if rid in self.recorded:
            raise CpsimError(f"{self.path}: run {rid} is already recorded")
        line = self._line(_encode(row.get(c)) for c in self.columns)
        with open(self.path, "a", newline="") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())
        self.recorded[rid] = row


def read_results(path: str | Path) -> list[dict[str, Any]]:
    """All complete rows of a results CSV, values decoded (numbers, booleans, None, lists)."""
    text = Path(path).read_text()
    if not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return []
    header = rows[0]
    out = []
    for r in rows[1:]:
        row = {c: _decode(s) for c, s in zip(header, r, strict=False)}
        row["run_id"] = str(r[0])
        out.append(row)
    return out
