"""Demonstration files: CSV (a time column, then one column per joint) or NPZ (t, y, joints).

Read at the door: undecodable bytes, a truncated archive, foreign arrays, blank or comment
lines and absurd sizes are each one InputError naming the file and what is allowed.
"""

from __future__ import annotations

import csv
import io
import zipfile
from pathlib import Path

import numpy as np

from cpsim.errors import InputError
from cpsim.limits import MAX_ANGLE_RAD, MAX_DURATION_S, MAX_SAMPLES

#: Accepted names of the time column of a CSV demo.
TIME_COLUMNS = ("t", "time", "time_s")
_NPZ_ALLOWED = "an NPZ with float arrays t (T,) and y (T, n_dof), and optionally joints"


def read_text(path: Path, what: str) -> str:
    """A file's text as UTF-8; undecodable bytes are an InputError naming the byte's offset."""
    try:
        data = path.read_bytes()
    except OSError as e:
        raise InputError(f"{path}: cannot read the {what} ({e.strerror or e})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputError(f"{path}: byte {e.start} is not UTF-8 (0x{data[e.start]:02x}); "
                         f"allowed: a UTF-8 text {what}") from None


def read_demo(path: str | Path) -> tuple[np.ndarray, np.ndarray, list[str] | None]:
    """Read a demo: ``t`` (T,) in s, ``y`` (T, n_dof) in rad, and the joint names if given."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such demonstration file")
    if path.suffix.lower() == ".npz":
        t, y, joints = _read_npz(path)
    elif path.suffix.lower() == ".csv":
        t, y, joints = _read_csv(path)
    else:
        raise InputError(f"{path}: unknown demonstration format {path.suffix!r}; allowed: "
                         ".csv, .npz")
    if len(t) > MAX_SAMPLES:
        raise InputError(f"{path}: {len(t)} samples; allowed: at most {MAX_SAMPLES}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise InputError(f"{path}: a value is NaN or infinite; allowed: finite numbers")
    if len(t) and t[-1] - t[0] > MAX_DURATION_S:
        raise InputError(f"{path}: the demo lasts {t[-1] - t[0]:.3g} s; allowed: at most "
                         f"{MAX_DURATION_S:g} s (the longest run)")
    if y.size and np.abs(y).max() > MAX_ANGLE_RAD:
        raise InputError(f"{path}: a joint angle of {np.abs(y).max():.3g} rad; allowed: at "
                         f"most {MAX_ANGLE_RAD:g} rad in magnitude")
    return t, y, joints


def _read_npz(path: Path) -> tuple[np.ndarray, np.ndarray, list[str] | None]:
    try:
        with np.load(path, allow_pickle=False) as z:
            if "t" not in z.files or "y" not in z.files:
                raise InputError(f"{path}: arrays {sorted(z.files)}; allowed: {_NPZ_ALLOWED}")
            raw = {k: z[k] for k in ("t", "y", "joints") if k in z.files}
    except InputError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as e:
        raise InputError(f"{path}: not a readable NPZ file ({type(e).__name__}: "
                         f"{' '.join(str(e).split())[:120]}); allowed: {_NPZ_ALLOWED}") from None
    for k in ("t", "y"):
        if raw[k].dtype.kind not in "iuf":
            raise InputError(f"{path}: {k} has dtype {raw[k].dtype}; allowed: {_NPZ_ALLOWED}")
    t, y = raw["t"].astype(float), raw["y"].astype(float)
    if y.ndim == 1:
        y = y[:, None]
    if t.ndim != 1 or y.ndim != 2 or len(y) != len(t):
        raise InputError(f"{path}: t has shape {t.shape} and y {y.shape}; allowed: "
                         f"{_NPZ_ALLOWED}")
    joints = None
    if "joints" in raw:
        j = raw["joints"]
        if j.dtype.kind != "U" or j.shape != (y.shape[1],):
            raise InputError(f"{path}: joints has shape {j.shape} and dtype {j.dtype}; "
                             f"allowed: {y.shape[1]} strings, one per column of y")
        joints = [str(s) for s in j]
    return t, y, joints


def _read_csv(path: Path) -> tuple[np.ndarray, np.ndarray, list[str]]:
    text = read_text(path, "CSV file")
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as e:
        raise InputError(f"{path}: not a CSV file ({e})") from None
    if not rows or not rows[0] or not rows[0][0].strip():
        raise InputError(f"{path}: line 1 is blank; allowed: a header (a time column named "
                         f"{', '.join(TIME_COLUMNS)}, then joint names) on line 1")
    header = [h.strip() for h in rows[0]]
    if header[0].lower() not in TIME_COLUMNS or len(header) < 2:
        raise InputError(f"{path}: first column {header[0]!r}; allowed: a time column named "
                         f"{', '.join(TIME_COLUMNS)} followed by one column per joint")
    if len(rows) < 2:
        raise InputError(f"{path}: no data rows; allowed: a header (time, joint names) and "
                         "one row per sample")
    if len(rows) - 1 > MAX_SAMPLES:
        raise InputError(f"{path}: {len(rows) - 1} samples; allowed: at most {MAX_SAMPLES}")
    data = np.empty((len(rows) - 1, len(header)))
    for i, r in enumerate(rows[1:]):
        line = i + 2
        if not r or (len(r) == 1 and not r[0].strip()):
            raise InputError(f"{path}: line {line} is blank; allowed: one row per sample, "
                             "no blank or comment lines")
        if r[0].lstrip().startswith("#"):
            raise InputError(f"{path}: line {line} is a comment; allowed: one row per sample, "
                             "no blank or comment lines")
        if len(r) != len(header):
            raise InputError(f"{path}: line {line} has {len(r)} values for {len(header)} "
                             "columns")
        try:
            data[i] = [float(x) for x in r]
        except ValueError:
            bad = next(x for x in r if not _is_float(x))
            raise InputError(f"{path}: line {line}: {bad.strip()[:40]!r} is not a number; "
                             "allowed: numbers only, no comment lines") from None
    return data[:, 0], data[:, 1:], header[1:]


def _is_float(x: str) -> bool:
    try:
        float(x)
    except ValueError:
        return False
    return True


def write_demo_csv(path: str | Path, t: np.ndarray, y: np.ndarray, joints: list[str]) -> None:
    """Write a demo as CSV in the format :func:`read_demo` reads."""
    with Path(path).open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", *joints])
        for ti, yi in zip(t, y, strict=True):
            w.writerow([f"{ti:.6f}", *(f"{v:.9f}" for v in yi)])
