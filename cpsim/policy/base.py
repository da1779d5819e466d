"""The Policy class shared by both kinds, and the Rollout value it returns.

A policy holds its parameters (weights, basis, gains, start, goal, time scale) and one packed
state buffer for online use (see :mod:`cpsim.policy.kernels`). Subclasses (``cp2001``,
``dmp``) supply the gain vector and the kind-specific goal handling.
"""

from __future__ import annotations

import abc
import warnings
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from cpsim.errors import FitWarning, InputError
from cpsim.limits import MAX_DURATION_S
from cpsim.policy import kernels as K

#: Forms of a policy: "smooth" (default) or "paper", the seed's exact equations. See
#: :mod:`cpsim.policy` for what the smooth form changes and why.
FORMS = ("smooth", "paper")

#: fit_error above this (RMS / range) raises a FitWarning.
FIT_WARN = 0.05
#: Longest step of the rollout that measures fit_error [s].
FIT_ERROR_DT = 1e-2

#: The dtype the kernels take (identity-compared in the hot path of ``step``).
_F64 = np.dtype(np.float64)


@dataclass(frozen=True)
class Rollout:
    """A batch rollout. t: (T,) [s]; y, yd, ydd: (T, n_dof) absolute plan [rad, rad/s, rad/s^2];
    r: (T, n_dof) normalised progress in [0, 1]; s: (T, n_dof) basis phase."""

    t: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    ydd: np.ndarray
    r: np.ndarray
    s: np.ndarray

    def __post_init__(self) -> None:
        T = self.t.shape[0]
        if self.t.ndim != 1:
            raise InputError(f"Rollout.t must have shape (T,); got {self.t.shape}")
        shape = self.y.shape
        for name in ("y", "yd", "ydd", "r", "s"):
            a = getattr(self, name)
            if a.ndim != 2 or a.shape[0] != T or a.shape != shape:
                raise InputError(f"Rollout.{name} must have shape ({T}, n_dof); got {a.shape}")


def as_vector(x: Any, n: int, name: str) -> np.ndarray:
    """x as a finite float (n,) array, or InputError naming ``name``."""
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a numeric array of shape ({n},); got {x!r}") from exc
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise InputError(f"{name} must have shape ({n},) (one value per DOF); got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be finite; got {a}")
    return a.copy()


def check_form(form: Any) -> str:
    """form if it is one of FORMS, else InputError."""
    if form not in FORMS:
        raise InputError(f"form must be one of {', '.join(map(repr, FORMS))}; got {form!r}")
    return form


def positive(x: Any, name: str, allow_zero: bool = False) -> float:
    """x as a float > 0 (or >= 0), or InputError."""
    try:
        v = float(x)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a number; got {x!r}") from exc
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise InputError(f"{name} must be {'>= 0' if allow_zero else '> 0'} and finite; got {x!r}")
    return v


@dataclass(eq=False)
class Policy(abc.ABC):
    """A learned movement policy (one goal per DOF). Use :func:`cpsim.policy.fit` to make one.

    Parameters are absolute joint angles (``start``, ``goal``: (n_dof,) [rad]); ``weights`` is
    (n_dof, n_basis). ``time_scale`` multiplies every time constant (alpha) of the plan:
    2.0 runs twice as fast. ``alpha_py`` [1/s] and ``alpha_pr`` [1/rad^2] are the coupling gains
    of eq. (14)-(15); they act only when ``step`` is given ``y_actual``. ``duration`` is the
    demo duration [s] at ``fit_time_scale``.
    """

    kind: ClassVar[str] = ""
    #: Names of the kind's constant gains (saved in JSON), with defaults.
    GAINS: ClassVar[dict[str, float]] = {}

    weights_: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    centers: np.ndarray
    widths: np.ndarray
    time_scale_: float
    duration: float
    gains: dict[str, float]
    alpha_py_: float = 10.0
    alpha_pr_: float = 1000.0
    fit_time_scale: float = 0.0
    integrator_: str = "rk4"
    backend: str = "numba"
    info: dict[str, Any] = field(default_factory=dict)
    form: str = "smooth"
    fit_error_: Any = None

    def __post_init__(self) -> None:
        check_form(self.form)
        if self.fit_error_ is not None:
            self.fit_error_ = np.asarray(self.fit_error_, dtype=float).reshape(-1)
        W = np.ascontiguousarray(self.weights_, dtype=float)
        if W.ndim != 2:
            raise InputError(f"weights must have shape (n_dof, n_basis); got {W.shape}")
        self.weights_ = W
        n, N = W.shape
        self.start = as_vector(self.start, n, "start")
        self.goal = as_vector(self.goal, n, "goal")
        self.centers = as_vector(self.centers, N, "centers")
        self.widths = as_vector(self.widths, N, "widths")
        if np.any(self.widths <= 0):
            raise InputError(f"widths must be > 0; got {self.widths}")
        self.time_scale_ = positive(self.time_scale_, "time_scale")
        if not self.fit_time_scale:
            self.fit_time_scale = self.time_scale_
        self.duration = positive(self.duration, "duration")
        self.alpha_py_ = positive(self.alpha_py_, "alpha_py", allow_zero=True)
        self.alpha_pr_ = positive(self.alpha_pr_, "alpha_pr", allow_zero=True)
        self.gains = {k: positive(self.gains.get(k, d), k) for k, d in self.GAINS.items()}
        self._m = self._check_integrator(self.integrator_)
        if self.backend not in ("numba", "numpy"):
            raise InputError(f"backend must be 'numba' or 'numpy'; got {self.backend!r}")
        if np.any(np.diff(self.centers) < 0):
            raise InputError(f"centers must be ascending; got {self.centers}")
        self._CH = K.basis_table(self.centers, self.widths)
        self._Q = K.new_cache(N, n)
        self._P = np.zeros(8)
        self._pack()
        self._S = np.zeros((K.N_ROWS, n))
        self._views = (self._S[K.R_OY], self._S[K.R_OYD], self._S[K.R_OYDD])
        self._zero = np.zeros(n)
        self._shape = (n,)
        self._bind()
        self.reset()

    def _bind(self) -> None:
        """Pre-bind the kernel and its array arguments: a step then costs one dispatch."""
        self._args = (self._kind_code, self._S, self.weights_, self._CH, self._Q, self._P)
        # the step of each coupling for this kind (compiled: one variant each, see step_kernel)
        if self.backend == "numba":
            n = self.n_dof
            self._free, self._coupled = (K.step_kernel(self._kind_code, c, n) for c in (0, 1))
        else:
            self._free, self._coupled = (K.step_numpy_kernel(self._kind_code, c) for c in (0, 1))
        self._bound = self._args[1:]

    # ------------------------------------------------------------------ fit quality
    @property
    def fit_error(self) -> np.ndarray | None:
        """(n_dof,) reproduction error of the demo at fit time: RMS over the demo's samples
        of (rollout - demo), divided by the DOF's range (None for a policy not fitted here,
        e.g. loaded from a file written before it existed)."""
        return None if self.fit_error_ is None else self.fit_error_.copy()

    def fit_warnings(self, names: Any = None) -> list[str]:
        """One message per DOF whose fit_error exceeds FIT_WARN (names: optional DOF names)."""
        if self.fit_error_ is None:
            return []
        out = []
        for j, e in enumerate(self.fit_error_):
            if not e <= FIT_WARN:  # NaN counts as bad too
                dof = f"DOF {j}" + (f" ({names[j]})" if names is not None else "")
                out.append(f"{self.kind} reproduces {dof} of its demo with an error of "
                           f"{100 * e:.1f} % of its range (> {100 * FIT_WARN:g} %); "
                           + self._fit_advice())
        return out

    def _fit_advice(self) -> str:
        return "try a larger n_basis"

    def fit_report(self, names: Any = None) -> dict[str, Any]:
        """JSON-able {"fit_error": [per DOF] or None, "fit_warnings": [messages]}."""
        fe = None if self.fit_error_ is None else [float(e) for e in self.fit_error_]
        return {"fit_error": fe, "fit_warnings": self.fit_warnings(names)}

    def _record_fit_error(self, t: np.ndarray, y: np.ndarray) -> None:
        """Set fit_error from the demo t (T,), y (T, n_dof) and warn (FitWarning) per bad DOF."""
        # at the demo's own mean sample spacing (at most FIT_ERROR_DT; sub-stepped where the
        # plan needs it): a fraction of a 1 ms rollout's cost, the same error to < 1e-3
        dt = min(FIT_ERROR_DT, float(t[-1] - t[0]) / (len(t) - 1))
        ro = self.rollout(dt=dt, duration=float(t[-1] - t[0]))
        tt = t - t[0]
        yi = np.column_stack([np.interp(tt, ro.t, ro.y[:, j]) for j in range(self.n_dof)])
        rng = np.ptp(y, axis=0)
        rms = np.sqrt(np.mean((yi - y) ** 2, axis=0))
        self.fit_error_ = np.where(rng > 0, rms / np.where(rng > 0, rng, 1.0), rms)
        for msg in self.fit_warnings():
            warnings.warn(msg, FitWarning, stacklevel=4)

    # ------------------------------------------------------------------ parameters
    @property
    def n_dof(self) -> int:
        return self.weights_.shape[0]

    @property
    def n_basis(self) -> int:
        return self.weights_.shape[1]

    @property
    def weights(self) -> np.ndarray:
        """(n_dof, n_basis), read-only view; assign a new array to change it."""
        v = self.weights_.view()
        v.flags.writeable = False
        return v

    @weights.setter
    def weights(self, W: Any) -> None:
        W = np.ascontiguousarray(W, dtype=float)
        if W.shape != self.weights_.shape:
            raise InputError(f"weights must have shape {self.weights_.shape}; got {W.shape}")
        if not np.all(np.isfinite(W)):
            raise InputError("weights must be finite")
        self.weights_ = W
        self._bind()
        self._refresh()

    @property
    def time_scale(self) -> float:
        return self.time_scale_

    @time_scale.setter
    def time_scale(self, k: float) -> None:
        self.time_scale_ = positive(k, "time_scale")
        self._pack()
        self._refresh()

    @property
    def alpha_py(self) -> float:
        return self.alpha_py_

    @alpha_py.setter
    def alpha_py(self, a: float) -> None:
        self.alpha_py_ = positive(a, "alpha_py", allow_zero=True)
        self._pack()

    @property
    def alpha_pr(self) -> float:
        return self.alpha_pr_

    @alpha_pr.setter
    def alpha_pr(self, a: float) -> None:
        self.alpha_pr_ = positive(a, "alpha_pr", allow_zero=True)
        self._pack()

    @property
    def integrator(self) -> str:
        """Integrator of ``step`` and the default of ``rollout``: "euler" or "rk4"."""
        return self.integrator_

    @integrator.setter
    def integrator(self, name: str) -> None:
        self._m = self._check_integrator(name)
        self.integrator_ = name

    def _check_integrator(self, name: str) -> int:
        if name not in K.INTEGRATORS:
            raise InputError(f"unknown integrator {name!r}; valid: {', '.join(K.INTEGRATORS)}")
        return K.INTEGRATORS[name]

    # subclasses: fill self._P and the goal-dependent rows
    _kind_code: ClassVar[int] = 0

    @abc.abstractmethod
    def _pack(self) -> None:
        """Fill the kind's parameter vector ``self._P``."""

    def _set_goal_rows(self, S: np.ndarray, start: np.ndarray, goal: np.ndarray) -> None:
        S[K.R_START] = start
        S[K.R_G] = goal - start

    # ------------------------------------------------------------------ online use
    def _refresh(self) -> None:
        """Recompute the cached basis values and outputs of the online state."""
        self._outputs(self._S, self._zero, 0)

    def _outputs(self, S: np.ndarray, ya: np.ndarray, coupled: int) -> None:
        fn = K.outputs_numba if self.backend == "numba" else K._outputs_numpy
        fn(self._kind_code, S, self.weights_, self._CH, self._Q, self._P, ya, coupled)

    def reset(self, start: Any = None, goal: Any = None) -> None:
        """Begin an online movement from ``start`` towards ``goal`` (absolute, (n_dof,) [rad]);
        each defaults to the fitted one. The state (v, y, r, s) restarts at zero."""
        n = self.n_dof
        st = self.start if start is None else as_vector(start, n, "start")
        gl = self.goal if goal is None else as_vector(goal, n, "goal")
        self._S[:] = 0.0
        self._init_phase(self._S)
        self._set_goal_rows(self._S, st, gl)
        self._refresh()

    def _init_phase(self, S: np.ndarray) -> None:  # noqa: B027 - optional hook, no-op default
        """Set the phase rows of a fresh state (kinds whose phase does not start at 0)."""

    def set_goal(self, goal: Any) -> None:
        """Change the goal mid-movement (absolute, (n_dof,) [rad]). The normalised phase
        (r / g, s) is kept, so timing continues where it was."""
        gl = as_vector(goal, self.n_dof, "goal")
        self._set_goal_rows(self._S, self._S[K.R_START].copy(), gl)
        self._refresh()

    def restart(self, goal: Any) -> None:
        """Begin a new movement towards ``goal`` (absolute, (n_dof,) [rad]) from where the plan
        is now: the phase starts again from its onset, the planned position and velocity carry
        on (the velocity state is set so that the new movement starts at the plan's current
        y'; under coupling, the internal v of a held plan can be far from it). A subgoal of a
        sequence is fed this way (:mod:`cpsim.sim.sequence`); ``set_goal`` keeps the phase."""
        gl = as_vector(goal, self.n_dof, "goal")
        S = self._S
        here, yd, u = S[K.R_OY].copy(), S[K.R_OYD].copy(), S[K.R_U].copy()
        S[:] = 0.0
        self._init_phase(S)
        self._set_goal_rows(S, here, gl)
        S[K.R_U] = u
        self._refresh()  # f at the new phase
        S[K.R_V] = self._velocity_state(S, yd - u)
        self._refresh()

    @abc.abstractmethod
    def _velocity_state(self, S: np.ndarray, yd: np.ndarray) -> np.ndarray:
        """The velocity row (v, or z) whose uncoupled y' is ``yd`` at the phase in S."""

    @property
    def repulsion(self) -> np.ndarray:
        """The extra velocity term u of eq. (2), y' = ... + u [rad/s], (n_dof,): a writable
        view, held over every step until changed (the ``avoid`` coupling sets it each tick;
        where it is 0 nothing is added). ``reset`` sets it to 0."""
        return self._S[K.R_U]

    def step(self, dt: float, y_actual: Any = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance the plan by dt [s] and return desired (y, yd, ydd), each (n_dof,), absolute.

        ``y_actual`` (n_dof,) [rad], the measured position, feeds the coupling (14)-(15); it is
        held over the step. The returned arrays are views into internal buffers, overwritten by
        the next call: copy them to keep them.
        """
        # An infinite (or, through int64 overflow, a huge) dt made the compiled step skip
        # every sub-step and return the previous outputs.
        if not 0.0 < dt <= MAX_DURATION_S:
            raise InputError(f"dt must be > 0 [s]; got {dt!r}; allowed: a step of at most "
                             f"{MAX_DURATION_S:g} s")
        if y_actual is None:
            self._free(*self._bound, float(dt), self._zero, self._m)
        else:
            ya = y_actual
            # fast path: a float64 ndarray of the right shape goes straight to the kernel
            # (a strided view would make numba compile the whole step again for its layout)
            if (ya.__class__ is not np.ndarray or ya.dtype is not _F64 or ya.shape != self._shape
                    or not ya.flags.c_contiguous):
                ya = np.ascontiguousarray(y_actual, dtype=np.float64)
                if ya.shape != self._shape:
                    raise InputError(f"y_actual must have shape ({self.n_dof},); got {ya.shape}")
            if self._coupled(*self._bound, float(dt), ya, self._m):
                raise InputError(f"y_actual must be finite; got {ya} (the state was not advanced)")
        return self._views

    def output(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The current desired (y, yd, ydd) without stepping (views, as returned by ``step``)."""
        return self._views

    def phase(self) -> tuple[np.ndarray, np.ndarray]:
        """(r, s), each (n_dof,): r the normalised progress in [0, 1], s the basis phase."""
        return self._S[K.R_RHO].copy(), self._S[K.R_S].copy()

    def state(self) -> np.ndarray:
        """Copy of the internal (v, y, rho, s) rows, (4, n_dof); y shifted to a zero start."""
        return self._S[:4].copy()

    # ------------------------------------------------------------------ batch
    def rollout(
        self, dt: float = 0.001, duration: float | None = None, goal: Any = None,
        start: Any = None, integrator: str | None = None,
    ) -> Rollout:
        """Integrate the uncoupled plan from ``start`` to ``goal`` (absolute, default the fitted
        ones) for ``duration`` [s] (default: the demo duration at the current time scale) with
        step dt [s]. Does not touch the online state."""
        dt = positive(dt, "dt")
        if duration is None:
            duration = self.duration * self.fit_time_scale / self.time_scale_
        duration = positive(duration, "duration", allow_zero=True)
        m = self._check_integrator(integrator or self.integrator)
        n_steps = int(round(duration / dt))
        n = self.n_dof
        st = self.start if start is None else as_vector(start, n, "start")
        gl = self.goal if goal is None else as_vector(goal, n, "goal")
        S = np.zeros((K.N_ROWS, n))
        self._init_phase(S)
        self._set_goal_rows(S, st, gl)
        out = [np.empty((n_steps + 1, n)) for _ in range(5)]
        fn = K.rollout_numba if self.backend == "numba" else K.rollout_numpy
        fn(self._kind_code, S, self.weights_, self._CH, K.new_cache(self.n_basis, n), self._P, dt,
           n_steps, m, *out)
        return Rollout(np.arange(n_steps + 1) * dt, *out)

    @abc.abstractmethod
    def analytic_phase(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unperturbed (r, s) at times t [s], each (T,) (same for every DOF)."""

    # ------------------------------------------------------------------ persistence
    def to_dict(self) -> dict[str, Any]:
        """Every parameter as JSON-able data (see :mod:`cpsim.policy.io`)."""
        return {
            "kind": self.kind,
            "n_dof": self.n_dof,
            "n_basis": self.n_basis,
            "weights": self.weights_.tolist(),
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            "centers": self.centers.tolist(),
            "widths": self.widths.tolist(),
            "time_scale": self.time_scale_,
            "fit_time_scale": self.fit_time_scale,
            "duration": self.duration,
            "alpha_py": self.alpha_py_,
            "alpha_pr": self.alpha_pr_,
            "gains": dict(self.gains),
            "integrator": self.integrator_,
            "form": self.form,
            "fit_error": None if self.fit_error_ is None else self.fit_error_.tolist(),
            "extra": self._extra_to_dict(),
            "info": self.info,
        }

    def _extra_to_dict(self) -> dict[str, Any]:
        return {}

    def save(self, path: Any) -> None:
        """Write the policy as JSON (every parameter, kind, format_version)."""
        from cpsim.policy.io import save_policy

        save_policy(self, path)
