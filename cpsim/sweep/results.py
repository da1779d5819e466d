"""The results table: one CSV row per run, appended (and flushed to disk) as each run finishes.

CSV rather than Parquet: pyarrow is not a dependency, and a CSV file can be appended to row by
row, so an interrupted sweep loses at most the row being written. On ``--resume`` every row
is validated (its field count, each value, a known status, the metrics of an ok row); a torn
or invalid row is dropped and its run done again, so each run is recorded exactly once.

Values: floats are written with ``repr`` (they read back bit-identical), ``None`` as an empty
field, booleans as ``true``/``false``, lists as JSON.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from cpsim.errors import CpsimError
from cpsim.sweep.plan import ID_DIGITS

#: Scalar metrics recorded per run (the runner's top-level metrics; ``timing`` is excluded:
#: it is wall-clock, not a function of the scenario).
METRIC_COLUMNS: tuple[str, ...] = (
    "tracking_rms_rad", "tracking_max_rad", "goal_error_rad", "time_to_goal_s",
    "peak_torque_nm", "torque_rms_nm", "saturation_fraction", "overshoot_rad",
    "post_release_tracking_max_rad", "post_release_peak_speed_rad_s", "phase_delay_s",
    "hand_final_error_m", "min_clearance_m", "contact_time_s", "path_length_m",
    "extra_path_length_m", "subgoals_reached", "diverged", "diverged_at_s",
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


#: Outcomes a row may record.
#: Row statuses: a healthy run, a diverged one, one that ran but says it failed (e.g. a vision
#: run that never found its ball: metrics["failure"]), one that raised.
STATUSES = ("ok", "diverged", "failed", "error")
#: Metrics every ok row has (the others may be empty: no goal reached, no release, no target).
OK_REQUIRED = ("tracking_rms_rad", "tracking_max_rad", "goal_error_rad", "peak_torque_nm",
               "torque_rms_nm", "saturation_fraction", "overshoot_rad")
_RUN_ID = re.compile(r"[0-9a-f]{12}")


def row_problem(row: dict[str, Any], n_fields: int, n_columns: int) -> str | None:
    """Why a recorded row cannot be kept (it is then run again), or None if it is sound."""
    if n_fields != n_columns:
        return f"{n_fields} fields for {n_columns} columns"
    if not _RUN_ID.fullmatch(str(row["run_id"])):
        return f"run_id {str(row['run_id'])[:20]!r} is not {ID_DIGITS} hex digits"
    for col in ("index", "seed"):
        if isinstance(row[col], bool) or not isinstance(row[col], int) or row[col] < 0:
            return f"{col} is not an integer >= 0"
    if not isinstance(row["coupling"], bool):
        return "coupling is not true or false"
    if row["status"] not in STATUSES:
        return f"status {str(row['status'])[:20]!r} is not one of {', '.join(STATUSES)}"
    for col in METRIC_COLUMNS:
        v = row[col]
        if col == "diverged":
            if v is not None and not isinstance(v, bool):
                return "diverged is not true or false"
        elif v is not None and (isinstance(v, bool) or not isinstance(v, int | float)):
            return f"{col} is not a number"
    if row["status"] == "ok":
        missing = [c for c in OK_REQUIRED if row[c] is None]
        if missing or row["diverged"] is not False:
            return f"an ok row without {', '.join(missing) or 'diverged = false'}"
    elif not row.get("error"):
        return f"a {row['status']} row without its error"
    return None


class ResultsTable:
    """Append-only CSV of a sweep's rows. Open with ``resume`` to keep what is recorded.

    Opening only reads (and validates) the file; nothing is written until :meth:`start` (or
    the first :meth:`append`), so a sweep that cannot start leaves the folder as it was. Rows
    that do not validate (a torn row, a foreign value) are listed in ``rerun`` and dropped
    from the file on start, so that their runs are done again and recorded once.
    """

    def __init__(self, path: str | Path, cols: Sequence[str], *, resume: bool = False):
        self.path = Path(path)
        self.columns = list(cols)
        self.recorded: dict[str, dict[str, Any]] = {}
        #: "line N (run ID): why" for every recorded row that is run again.
        self.rerun: list[str] = []
        self._lines: list[str] = []
        self._existing = self.path.exists() and self.path.stat().st_size > 0
        self._started = False
        if self._existing:
            if not resume:
                raise CpsimError(f"{self.path} exists; pass --resume to continue that sweep, "
                                 "or choose another --out")
            self._read()

    @staticmethod
    def _line(values: Iterable[str]) -> str:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(values)
        return buf.getvalue()

    def _read(self) -> None:
        data = self.path.read_bytes()
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as e:
            raise CpsimError(f"{self.path}: byte {e.start} is not UTF-8; allowed: the "
                             "results.csv of this sweep (remove it or choose another --out)"
                             ) from None
        lines = text.splitlines(keepends=True)
        header = next(csv.reader(lines[:1]), []) if lines else []
        if header != self.columns:
            raise CpsimError(f"{self.path}: its columns are not this sweep's "
                             f"({', '.join(header[:6])[:80]}, ...); allowed: the results.csv "
                             "of this sweep (remove it or choose another --out)")
        self._lines = [lines[0]]
        for n, line in enumerate(lines[1:], start=2):
            why = None
            if not line.endswith("\n"):
                why = "torn (no end of line)"
            try:
                fields = next(csv.reader([line]), [])
            except csv.Error as e:
                fields, why = [], f"not CSV ({e})"
            row = dict(zip(self.columns, (_decode(s) for s in fields), strict=False))
            row = {c: row.get(c) for c in self.columns}
            rid = str(fields[0]) if fields else ""
            why = why or row_problem(row, len(fields), len(self.columns))
            if why is None and rid in self.recorded:
                why = "a second row of this run"
            if why is not None:
                self.rerun.append(f"line {n} (run {rid[:ID_DIGITS] or '?'}): {why}")
                continue
            row["run_id"] = rid
            self.recorded[rid] = row
            self._lines.append(line)

    def start(self) -> None:
        """Write the header (a new table) or drop the rows to rerun (a resumed one)."""
        if self._started:
            return
        self._started = True
        if self._existing and not self.rerun and self.path.read_bytes().endswith(b"\n"):
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        with open(tmp, "w", newline="") as f:
            f.write("".join(self._lines) if self._existing else self._line(self.columns))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)

    def append(self, row: dict[str, Any]) -> None:
        """Write one row and flush it to disk; a run id already recorded is an error."""
        self.start()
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
    try:
        text = Path(path).read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise CpsimError(f"{path}: byte {e.start} is not UTF-8; allowed: a results.csv "
                         "written by cpsim sweep") from None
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
