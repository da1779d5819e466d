"""Demonstration files: CSV (a time column, then one column per joint) or NPZ (t, y, joints)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from cpsim.errors import InputError

#: Accepted names of the time column of a CSV demo.
TIME_COLUMNS = ("t", "time", "time_s")


def read_demo(path: str | Path) -> tuple[np.ndarray, np.ndarray, list[str] | None]:
    """Read a demo: ``t`` (T,) in s, ``y`` (T, n_dof) in rad, and the joint names if given."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such demonstration file")
    if path.suffix.lower() == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                if "t" not in z.files or "y" not in z.files:
                    raise InputError(f"{path}: keys {sorted(z.files)}; allowed: an NPZ with "
                                     "arrays t (T,) and y (T, n_dof), and optionally joints")
                t, y = np.asarray(z["t"], float), np.asarray(z["y"], float)
                joints = [str(j) for j in z["joints"]] if "joints" in z.files else None
        except (OSError, ValueError) as e:
            raise InputError(f"{path}: not a readable NPZ file ({e})") from None
        if y.ndim == 1:
            y = y[:, None]
        return t, y, joints
    if path.suffix.lower() != ".csv":
        raise InputError(f"{path}: unknown demonstration format {path.suffix!r}; allowed: "
                         ".csv, .npz")
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    if len(rows) < 2:
        raise InputError(f"{path}: no data rows; allowed: a header (time, joint names) and "
                         "one row per sample")
    header = [h.strip() for h in rows[0]]
    if header[0].lower() not in TIME_COLUMNS or len(header) < 2:
        raise InputError(f"{path}: first column {header[0]!r}; allowed: a time column named "
                         f"{', '.join(TIME_COLUMNS)} followed by one column per joint")
    try:
        data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float)
    except ValueError as e:
        raise InputError(f"{path}: a value is not a number ({e})") from None
    if data.shape[1] != len(header):
        raise InputError(f"{path}: rows have {data.shape[1]} values for {len(header)} columns")
    return data[:, 0], data[:, 1:], header[1:]


def write_demo_csv(path: str | Path, t: np.ndarray, y: np.ndarray, joints: list[str]) -> None:
    """Write a demo as CSV in the format :func:`read_demo` reads."""
    with Path(path).open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", *joints])
        for ti, yi in zip(t, y, strict=True):
            w.writerow([f"{ti:.6f}", *(f"{v:.9f}" for v in yi)])
