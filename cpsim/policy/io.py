"""Policy files: JSON with every parameter, the kind and ``format_version``; validated on load."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from cpsim.errors import InputError, PolicyFileError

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
    if ver not in SUPPORTED_VERSIONS:
        raise PolicyFileError(
            f"{where}: unknown format_version {ver!r}; supported: {list(SUPPORTED_VERSIONS)}"
        )
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise PolicyFileError(f"{where}: missing key(s) {missing}")
    kind = data["kind"]
    if kind not in KINDS:
        raise PolicyFileError(f"{where}: unknown kind {kind!r}; valid kinds: {sorted(KINDS)}")
    n, N = data["n_dof"], data["n_basis"]
    if not (isinstance(n, int) and isinstance(N, int) and n >= 1 and N >= 1):
        raise PolicyFileError(
            f"{where}: n_dof and n_basis must be positive integers; got {n!r}, {N!r}"
        )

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
            centers=arr("centers", (N,)), widths=arr("widths", (N,)),
            time_scale_=data["time_scale"], fit_time_scale=data["fit_time_scale"],
            duration=data["duration"], gains=dict(gains), alpha_py_=data["alpha_py"],
            alpha_pr_=data["alpha_pr"], integrator_=data.get("integrator", "rk4"),
            info=dict(data.get("info", {}) or {}), **kw,
        )
    except InputError as exc:
        raise PolicyFileError(f"{where}: {exc}") from exc


def load_policy(path: Any) -> Any:
    """Read a policy file written by :meth:`Policy.save`; PolicyFileError if it is invalid."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise PolicyFileError(f"{p}: cannot read policy file: {exc.strerror or exc}") from exc
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PolicyFileError(f"{p}: corrupt policy file (not valid JSON): {exc}") from exc
    return policy_from_dict(data, str(p))
