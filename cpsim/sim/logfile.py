"""The log.npz file: written byte for byte the same for the same run, validated when read.

``np.savez_compressed`` stamps every member with the current time, so two identical runs gave
different files. Here the members are written with a fixed timestamp, in a fixed order, so the
same scenario and seed give a byte-identical log.npz; what differs between two identical runs
(the wall time, the host) goes to ``run.json`` beside it.

Reading checks everything the plots and the renderer rely on (arrays present, numeric, the
widths that the metadata implies, a time column of whole steps, at most ``MAX_SAMPLES`` rows),
so a truncated, foreign or edited file is one line naming the file, not a traceback later.
"""

from __future__ import annotations

import json
import math
import os
import platform
import socket
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from cpsim.errors import CpsimError
from cpsim.limits import MAX_DURATION_S, MAX_SAMPLES

#: Metadata that differs between two runs of the same scenario and seed: kept out of log.npz.
RUN_INFO_KEYS = ("wall_time_s", "loop_time_s")
#: Name of the file beside log.npz that holds them (and the host).
RUN_JSON = "run.json"
#: Timestamp of every member of log.npz (the earliest a zip file can hold).
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)

#: Metadata keys a log must have, and what each must be.
_META = {"name": str, "joints": list, "driven": list, "dt": float, "coupling": bool,
         "diverged": bool, "perturbations": list, "scene_xml": str}
#: Arrays per row and their width: "J" = len(joints), "D" = len(driven), "P" = perturbations.
_ARRAYS = {"q": ("f", "J"), "qd": ("f", "J"), "tau": ("f", "J"), "saturated": ("b", "J"),
           "plan_y": ("f", "D"), "plan_yd": ("f", "D"), "plan_ydd": ("f", "D"),
           "phase_r": ("f", "D"), "phase_s": ("f", "D"), "fed_y": ("f", "D"),
           "goal": ("f", "D"), "active": ("b", "P"), "contact_force": ("f", None),
           "nominal_y": ("f", "D"), "nominal_r": ("f", "D")}
#: Arrays of optional parts, when present: the subgoal sequence's distance of the arm to each
#: subgoal (n, len(meta.sequence.subgoals)) and the avoid coupling's clearance (n,) [m].
_OPTIONAL = {"subgoal_error": "S", "clearance_m": None}
#: Arrays that are finite in every log of a run that did not diverge.
_FINITE = ("q", "qd", "tau", "plan_y", "plan_yd", "plan_ydd", "nominal_y")
#: The hand paths, sampled at the ticks ``hand_k`` (fewer rows than the log).
_HAND = ("hand_xyz", "nominal_hand_xyz")


def save_log_file(path: str | Path, log: Mapping[str, np.ndarray], meta: dict[str, Any]) -> Path:
    """Write log.npz (arrays + the metadata as JSON under ``meta``) and run.json beside it."""
    path = Path(path)
    run_info = {k: meta[k] for k in RUN_INFO_KEYS if k in meta}
    meta = {k: v for k, v in meta.items() if k not in RUN_INFO_KEYS}
    arrays = {"meta": np.array(json.dumps(meta)), **log}
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, arr in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            with zf.open(info, "w", force_zip64=True) as f:
                _write_npy(f, np.asanyarray(arr))
    run_json = path.with_name(RUN_JSON)
    run_json.write_text(json.dumps({**run_info, **host_info()}, indent=2) + "\n")
    return run_json


#: Bytes of an array handed to the compressor at once (np.lib.format.write_array hands it the
#: whole array as one bytes copy, and the compressed output comes back whole too).
_WRITE_CHUNK = 1 << 18


def _write_npy(f: Any, arr: np.ndarray) -> None:
    """``np.lib.format.write_array(f, arr)``, byte for byte, without copying ``arr``: its
    memory is written in slices of ``_WRITE_CHUNK`` bytes (a 10 s log held three extra copies
    of its largest array, ~10 MB, while it was written)."""
    if arr.dtype.hasobject or not (arr.flags.c_contiguous or arr.flags.f_contiguous):
        np.lib.format.write_array(f, arr, allow_pickle=False)
        return
    np.lib.format.write_array_header_1_0(f, np.lib.format.header_data_from_array_1_0(arr))
    flat = (arr.T if arr.flags.f_contiguous and not arr.flags.c_contiguous else arr).reshape(-1)
    data = memoryview(flat.view(np.uint8))  # a view: no copy of the array
    for i in range(0, len(data), _WRITE_CHUNK):
        f.write(data[i:i + _WRITE_CHUNK])


def host_info() -> dict[str, Any]:
    """Where a run ran (for run.json)."""
    import mujoco

    from cpsim._version import __version__

    return {"host": socket.gethostname(), "pid": os.getpid(), "platform": platform.platform(),
            "python": platform.python_version(), "numpy": np.__version__,
            "mujoco": mujoco.__version__, "cpsim": __version__}


#: What np.load and zipfile raise for a file that is not (or no longer) a whole NPZ.
_READ_ERRORS = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error,
                NotImplementedError, RuntimeError)


def load_log_file(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read and validate a log.npz; (log arrays, meta). CpsimError names the file and defect."""
    path = Path(path)
    if not path.is_file():
        raise CpsimError(f"{path}: no such log file")
    try:
        with np.load(path, allow_pickle=False) as z:
            if "meta" not in z.files:
                raise CpsimError(f"{path}: no meta array; allowed: a log.npz written by "
                                 "cpsim run")
            meta_arr = z["meta"]
            if meta_arr.dtype.kind != "U" or meta_arr.shape != ():
                raise CpsimError(f"{path}: meta is {meta_arr.dtype} {meta_arr.shape}; "
                                 "allowed: one JSON string")
            meta = json.loads(str(meta_arr))
            log = {}
            for k in z.files:
                if k != "meta":
                    log[k] = z[k]
    except CpsimError:
        raise
    except _READ_ERRORS as e:
        msg = " ".join(str(e).split())[:120]
        raise CpsimError(f"{path}: not a readable log.npz ({type(e).__name__}: {msg}); "
                         "allowed: a log.npz written by cpsim run") from None
    check_log(path, log, meta)
    return log, meta


def _fail(path: Path, what: str) -> CpsimError:
    return CpsimError(f"{path}: {what}; allowed: a log.npz written by cpsim run")


def check_log(path: Path, log: dict[str, np.ndarray], meta: Any) -> None:
    """Raise CpsimError unless ``log`` and ``meta`` are what :func:`save_log_file` writes."""
    if not isinstance(meta, dict):
        raise _fail(path, "meta is not a JSON object")
    for key, kind in _META.items():
        v = meta.get(key)
        ok = (isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
              and v > 0) if kind is float else isinstance(v, kind)
        if not ok:
            want = "a number > 0" if kind is float else {str: "a string", list: "a list",
                                                          bool: "true or false"}[kind]
            raise _fail(path, f"meta.{key} is {_short(v)}, not {want}")
    joints, driven, perts = meta["joints"], meta["driven"], meta["perturbations"]
    if not all(isinstance(j, str) for j in joints) or len(set(joints)) != len(joints):
        raise _fail(path, "meta.joints is not a list of distinct names")
    if not all(isinstance(j, str) and j in joints for j in driven) or \
            len(set(driven)) != len(driven):
        raise _fail(path, "meta.driven is not a list of distinct names from meta.joints")
    for i, p in enumerate(perts):
        if not (isinstance(p, dict) and isinstance(p.get("kind"), str)
                and isinstance(p.get("label"), str) and _finite(p.get("start_s"))
                and _finite(p.get("stop_s"))):
            raise _fail(path, f"meta.perturbations[{i}] lacks kind, label, start_s, stop_s")
        if p["kind"] == "push" and not (isinstance(p.get("force_n"), list)
                                        and len(p["force_n"]) == 3
                                        and all(_finite(x) for x in p["force_n"])):
            raise _fail(path, f"meta.perturbations[{i}].force_n is not 3 numbers")
        for k in ("body", "site", "joint"):
            if p.get(k) is not None and not isinstance(p[k], str):
                raise _fail(path, f"meta.perturbations[{i}].{k} is not a name")
    for key in ("target_xyz",):
        v = meta.get(key)
        if v is not None and not _xyz(v):
            raise _fail(path, f"meta.{key} is not null or 3 numbers")
    sw = meta.get("switch_targets", {})
    if not isinstance(sw, dict) or not all(v is None or _xyz(v) for v in sw.values()):
        raise _fail(path, "meta.switch_targets is not a table of 3 numbers (or null) each")
    if not isinstance(meta.get("hand_site", ""), str):
        raise _fail(path, "meta.hand_site is not a name")

    t = log.get("t")
    if t is None or t.dtype.kind != "f" or t.ndim != 1 or not 1 <= len(t) <= MAX_SAMPLES:
        shape = "missing" if t is None else f"{t.dtype} {t.shape}"
        raise _fail(path, f"t is {shape}, not 1 to {MAX_SAMPLES} floats")
    n, dt = len(t), float(meta["dt"])
    if (n - 1) * dt > MAX_DURATION_S + dt:  # bounds the frames of a video of the log
        raise _fail(path, f"{n} steps of {dt:g} s last {(n - 1) * dt:.3g} s; at most "
                    f"{MAX_DURATION_S:g} s (the longest run)")
    if not np.allclose(t, np.arange(n) * dt, rtol=1e-9, atol=1e-9 * dt):
        raise _fail(path, f"t is not the times of {n} steps of meta.dt = {dt:g} s")
    widths = {"J": len(joints), "D": len(driven), "P": len(perts)}
    for key, (kind, w) in _ARRAYS.items():
        a = log.get(key)
        want = (n,) if w is None else (n, widths[w])
        if a is None or a.shape != want or a.dtype.kind != kind or (
                kind == "f" and a.dtype != np.float64):
            got = "missing" if a is None else f"{a.dtype} {a.shape}"
            raise _fail(path, f"{key} is {got}, not {'float64' if kind == 'f' else 'bool'} "
                        f"{want}")
        # A run stops at its first non-finite state or plan (meta.diverged): a healthy log
        # holding NaN or inf has been edited, and its metrics would pass as healthy.
        if kind == "f" and not meta["diverged"] and key in _FINITE and not np.isfinite(a).all():
            raise _fail(path, f"{key} holds NaN or inf while meta.diverged is false")
    hk = log.get("hand_k")
    if hk is None or hk.dtype.kind not in "iu" or hk.ndim != 1 or not len(hk) or \
            hk.min() < 0 or hk.max() >= n or np.any(np.diff(hk) <= 0):
        raise _fail(path, f"hand_k is {_shape(hk)}, not increasing tick indices below {n}")
    for key in _HAND:
        a = log.get(key)
        if a is None or a.dtype.kind != "f" or a.shape != (len(hk), 3):
            raise _fail(path, f"{key} is {_shape(a)}, not float ({len(hk)}, 3)")
    for key, a in log.items():  # addons' arrays (vision): numbers, one row per step
        if key in _HAND or key == "hand_k":
            continue
        if a.dtype.kind not in "biuf" or a.ndim < 1 or len(a) != n:
            raise _fail(path, f"{key} is {a.dtype} {a.shape}, not numbers with {n} rows")
    seq = meta.get("sequence")
    n_sub = len(seq["subgoals"]) if isinstance(seq, dict) and isinstance(
        seq.get("subgoals"), list) else None
    for key, w in _OPTIONAL.items():
        a = log.get(key)
        if a is None:
            continue
        if w == "S" and n_sub is None:
            raise _fail(path, f"{key} is logged but meta.sequence.subgoals is not a list")
        want = (n,) if w is None else (n, n_sub)
        if a.dtype.kind != "f" or a.shape != want:
            raise _fail(path, f"{key} is {a.dtype} {a.shape}, not float {want}")
    mocap = log.get("mocap_pos")
    if mocap is not None and (mocap.ndim != 3 or mocap.shape[2] != 3):
        raise _fail(path, f"mocap_pos is {mocap.shape}, not ({n}, n_mocap, 3)")


def _shape(a: np.ndarray | None) -> str:
    return "missing" if a is None else f"{a.dtype} {a.shape}"


def _finite(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _xyz(v: Any) -> bool:
    return isinstance(v, list) and len(v) == 3 and all(_finite(x) for x in v)


def _short(v: Any) -> str:
    return "missing" if v is None else type(v).__name__ if not isinstance(v, str) else \
        repr(v[:20])
