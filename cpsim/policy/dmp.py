"""The later DMP formulation (kind ``dmp``; Ijspeert, Nakanishi, Schaal), same interface.

In shifted coordinates (start at 0, g = goal - start), per DOF, with k the time scale:

- z' = k (alpha_z (beta_z (g - y) - z) + A f(x) x),   f = sum Psi w / sum Psi
- y' = k z + alpha_py (y~ - y)
- x' = -k alpha_x x / (1 + alpha_pr (y~ - y)^2)        (phase stopping, as eq. 15)

The forcing amplitude A is g - y0, so the movement scales with the goal. For a DOF that
returns to its start (g - y0 ~ 0, which cp2001 cannot represent) A is fixed to the demo's
range at fit time and kept when the goal changes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from cpsim.errors import InputError
from cpsim.policy import basis, learning
from cpsim.policy import kernels as K
from cpsim.policy.base import Policy, check_form
from cpsim.policy.smoothing import demo_derivatives

#: Transformation and canonical system constants (alpha_x: x = exp(-alpha_x) at the demo end).
GAINS = {"alpha_z": 25.0, "beta_z": 6.25, "alpha_x": 4.0}
#: sigma as a multiple of the centre spacing, per method: local models (rls, lwr) want little
#: overlap, the global fit (lsq) a smooth one (measured on the benchmark demo).
WIDTH = {"rls": 0.2, "lwr": 0.2, "lsq": 1.0}
#: Smooth form: window (sigma) of the demo's derivative estimates, in centre time spacings,
#: and the degree of its local fits (4: the acceleration, which enters the fit, is then exact
#: on a minimum-jerk demo away from its ends).
SMOOTH_SPACINGS, SMOOTH_DEGREE = 1.5, 4
#: |g - y0| <= FIXED_RTOL * range + FIXED_ATOL: the amplitude is fixed (a DOF that returns).
FIXED_RTOL, FIXED_ATOL = 1e-2, 1e-9
#: Keyword options of :func:`fit_dmp` besides the gains (listed in error messages).
_OPTIONS = {"lam", "ridge", "width", "alpha_py", "alpha_pr", "time_scale", "backend",
            "integrator", "form"}


@dataclass(eq=False)
class DMPPolicy(Policy):
    """Policy of kind ``dmp`` (see module docstring). ``amplitude`` (n_dof,) and
    ``amplitude_fixed`` (n_dof,) bool describe the forcing scale."""

    kind: ClassVar[str] = "dmp"
    GAINS: ClassVar[dict[str, float]] = GAINS
    _kind_code: ClassVar[int] = 1
    amplitude: Any = None
    amplitude_fixed: Any = None

    def __post_init__(self) -> None:
        n = np.asarray(self.weights_).shape[0]
        self.amplitude = np.asarray(
            np.asarray(self.goal, float) - np.asarray(self.start, float)
            if self.amplitude is None else self.amplitude, dtype=float).reshape(n)
        self.amplitude_fixed = np.asarray(
            np.zeros(n, bool) if self.amplitude_fixed is None else self.amplitude_fixed,
            dtype=bool).reshape(n)
        super().__post_init__()

    def _pack(self) -> None:
        k, G = self.time_scale_, self.gains
        self._P[:] = [k, G["alpha_z"], G["beta_z"], k * G["alpha_x"], self.alpha_py_,
                      self.alpha_pr_, 0.0, 0.0]

    def _init_phase(self, S: np.ndarray) -> None:
        S[K.R_RHO] = 1.0

    def _velocity_state(self, S: np.ndarray, yd: np.ndarray) -> np.ndarray:
        return yd / self._P[0]  # y' = k z

    def _set_goal_rows(self, S: np.ndarray, start: np.ndarray, goal: np.ndarray) -> None:
        super()._set_goal_rows(S, start, goal)
        S[K.R_AMP] = np.where(self.amplitude_fixed, self.amplitude, goal - start)

    def phase(self) -> tuple[np.ndarray, np.ndarray]:
        x = self._S[K.R_RHO]
        return 1.0 - x, x.copy()

    def analytic_phase(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unperturbed (1 - x, x) at times t [s]."""
        x = np.exp(-self._P[3] * np.asarray(t, dtype=float))
        return 1.0 - x, x

    def _extra_to_dict(self) -> dict[str, Any]:
        return {"amplitude": self.amplitude.tolist(),
                "amplitude_fixed": self.amplitude_fixed.tolist()}


def fit_dmp(t, y, *, n_basis=25, method="lsq", lam=1.0, ridge=learning.DEFAULT_RIDGE,
            width=None, alpha_py=10.0, alpha_pr=1000.0, time_scale=None, backend="numba",
            integrator="rk4", form="smooth", **gains: Any) -> DMPPolicy:
    """Fit a dmp policy to a validated demo t (T,), y (T, n_dof) (see :func:`cpsim.policy.fit`)."""
    unknown = set(gains) - set(GAINS)
    if unknown:
        raise InputError(
            f"unknown parameter(s) {sorted(unknown)} for kind 'dmp'; valid: "
            f"{sorted(set(GAINS) | _OPTIONS)}"
        )
    G = {**GAINS, **{k: float(v) for k, v in gains.items()}}
    check_form(form)
    y0, gl = y[0].copy(), y[-1].copy()
    yr = y - y0
    g = gl - y0
    tt = t - t[0]
    T_demo = float(tt[-1])
    k = 1.0 / T_demo if time_scale is None else float(time_scale)
    rng = yr.max(axis=0) - yr.min(axis=0)
    fixed_amp = np.abs(g) <= FIXED_RTOL * rng + FIXED_ATOL
    amp = np.where(fixed_amp, np.where(rng > 0, rng, 1.0), g)
    width = WIDTH.get(method, 1.0) if width is None else width
    c, sig = basis.dmp_basis(n_basis, G["alpha_x"], width)
    if form == "smooth":
        # centres equally spaced in unscaled time over [0, 1]
        yr, yd, ydd = demo_derivatives(tt, yr, SMOOTH_SPACINGS / (k * (n_basis - 1)),
                                        SMOOTH_DEGREE)
    else:
        yd = np.gradient(yr, tt, axis=0, edge_order=2)
        ydd = np.gradient(yd, tt, axis=0, edge_order=2)
    x = np.exp(-k * G["alpha_x"] * tt)
    ftarget = (ydd / k**2 - G["alpha_z"] * (G["beta_z"] * (g - yr) - yd / k)) / amp
    psi = np.exp(-0.5 * (x[:, None] - c[None, :]) ** 2 / sig[None, :] ** 2)
    u = np.repeat(x[:, None], y.shape[1], axis=1)
    W = learning.solve(method, psi, u, ftarget, np.zeros(n_basis, bool), lam=lam, ridge=ridge,
                       backend=backend)
    pol = DMPPolicy(
        weights_=W, start=y0, goal=gl, centers=c, widths=sig, time_scale_=k, duration=T_demo,
        gains=G, alpha_py_=alpha_py, alpha_pr_=alpha_pr, integrator_=integrator,
        backend=backend, info={"method": method, "lam": lam},
        amplitude=amp, amplitude_fixed=fixed_amp, form=form,
    )
    pol._record_fit_error(t, y)
    return pol
