"""Policy files: JSON with every parameter, the kind and ``format_version``; validated on load."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from cpsim.errors import InputError, PolicyFileError
from cpsim.limits import MAX_BASIS, MAX_DOF

#: Version written by :func:`save_policy`; :func:`load_policy` accepts only known versions.
FORMAT_VERSION = 1
SUPPORTED_VERSIONS = (1,)
_REQUIRED = ("kind", "n_dof", "n_basis", "weights", "start", "goal", "centers", "widths",
             "time_scale", "fit_time_scale", "duration", "alpha_py", "alpha_pr", "gains")


def save_policy(pol: Any, path: Any) -> None:
    """Write ``pol`` to ``path`` as JSON (floats written with full precision)."""
    data = {"format_version": FORMAT_VERSION, **pol.to_dict()}
    Path(path).write_text(json.dumps(data, indent=1, allow_nan=False) + "\n")


def policy_from_dict(data: Any, where: str = "<dict>") -> Any:
    """Build a Policy from the dict of a policy file, raising PolicyFileError on any defect."""
    from cpsim.policy import KINDS

    if not isinstance(data, dict):
        raise PolicyFileError(f"{where}: expected a JSON object, got {type(data).__name__}")
    ver = data.get("format_version")
    if not _integer(ver) or ver not in SUPPORTED_VERSIONS:
        raise PolicyFileError(
            f"{where}: unknown format_version {ver!r}; supported: {list(SUPPORTED_VERSIONS)}"
        )
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise PolicyFileError(f"{where}: missing key(s) {missing}")
    kind = data["kind"]
    if not isinstance(kind, str) or kind not in KINDS:  # (a list or table is not hashable)
        raise PolicyFileError(f"{where}: unknown kind {kind!r}; valid kinds: {sorted(KINDS)}")
    n, N = data["n_dof"], data["n_basis"]
    if not (_integer(n) and _integer(N) and n >= 1 and N >= 1):
        raise PolicyFileError(
            f"{where}: n_dof and n_basis must be positive integers; got {n!r}, {N!r}"
        )
    if N > MAX_BASIS or n > MAX_DOF:
        raise PolicyFileError(f"{where}: n_dof {n}, n_basis {N}; allowed: at most {MAX_DOF} "
                              f"DOF and {MAX_BASIS} basis functions")

    def arr(key: str, shape: tuple[int, ...], dtype: Any = float) -> np.ndarray:
        try:
            a = np.array(data[key], dtype=dtype)
        except (TypeError, ValueError) as exc:
            raise PolicyFileError(f"{where}: {key} is not a numeric array: {exc}") from exc
        if a.shape != shape:
            raise PolicyFileError(f"{where}: {key} must have shape {shape}; got {a.shape}")
        if dtype is float and not np.all(np.isfinite(a)):
            raise PolicyFileError(f"{where}: {key} contains NaN or inf")
        return a

    gains = data["gains"]
    cls = KINDS[kind]
    if not isinstance(gains, dict) or set(gains) != set(cls.GAINS):
        raise PolicyFileError(f"{where}: gains must have exactly the keys {sorted(cls.GAINS)}")
    extra = data.get("extra", {}) or {}
    # files written before the smooth form existed hold a policy of the paper's form
    kw: dict[str, Any] = {"form": data.get("form", "paper")}
    if data.get("fit_error") is not None:
        kw["fit_error_"] = arr("fit_error", (n,))
    if kind == "dmp":
        if "amplitude" not in extra or "amplitude_fixed" not in extra:
            raise PolicyFileError(
                f"{where}: a dmp policy needs extra.amplitude and extra.amplitude_fixed"
            )
        try:
            kw["amplitude"] = np.array(extra["amplitude"], dtype=float)
            kw["amplitude_fixed"] = np.array(extra["amplitude_fixed"], dtype=bool)
        except (TypeError, ValueError) as exc:
            raise PolicyFileError(f"{where}: bad amplitude: {exc}") from exc
        if kw["amplitude"].shape != (n,) or kw["amplitude_fixed"].shape != (n,):
            raise PolicyFileError(f"{where}: amplitude and amplitude_fixed must have shape ({n},)")
    try:
        return cls(
            weights_=arr("weights", (n, N)), start=arr("start", (n,)), goal=arr("goal", (n,)),
            centers=arr("centers", (N,)), widths=_positive(arr("widths", (N,)), "widths", where),
            time_scale_=data["time_scale"], fit_time_scale=data["fit_time_scale"],
            duration=data["duration"], gains=dict(gains), alpha_py_=data["alpha_py"],
            alpha_pr_=data["alpha_pr"], integrator_=data.get("integrator", "rk4"),
            info=dict(data.get("info", {}) or {}), **kw,
        )
    except (InputError, TypeError, ValueError) as exc:
        # A value of the wrong type (a list for a scale, a string for a gain) fails in the
        # constructor's arithmetic: still a defect of the file.
        raise PolicyFileError(f"{where}: {' '.join(str(exc).split())}") from None


def _positive(a: np.ndarray, key: str, where: str) -> np.ndarray:
    if not np.all(a > 0):  # a zero width divides by zero in every basis function
        raise PolicyFileError(f"{where}: {key} has a value <= 0; allowed: widths > 0")
    return a


def _integer(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def load_policy(path: Any) -> Any:
    """Read a policy file written by :meth:`Policy.save`; PolicyFileError if it is invalid."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise PolicyFileError(f"{p}: cannot read policy file: {exc.strerror or exc}") from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise PolicyFileError(f"{p}: byte {exc.start} is not UTF-8 (0x{raw[exc.start]:02x}); "
                              "allowed: a UTF-8 JSON policy file") from None
    try:
        data = json.loads(text, object_pairs_hook=_unique_keys)
    except json.JSONDecodeError as exc:
        raise PolicyFileError(f"{p}: corrupt policy file (not valid JSON): {exc}") from None
    except (_DuplicateKey, RecursionError) as exc:
        raise PolicyFileError(f"{p}: corrupt policy file ({exc or 'nested too deep'}); "
                              "allowed: a JSON object with each key once") from None
    return policy_from_dict(data, str(p))


class _DuplicateKey(ValueError):
    pass


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object whose keys are unique (json.loads would silently keep the last)."""
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise _DuplicateKey(f"key {k!r} given twice")
        out[k] = v
    return out
