"""The control policy of Ijspeert et al. 2002 (kind ``cp2001``), eq. (1)-(8), (14)-(15).

In shifted coordinates (start at 0, g = goal - start), per DOF:

- v' = a_v (beta (g - y) - v)                                   (1)
- y' = a_y (f(s) + 1) v + alpha_py (y~ - y),  f = sum Psi w / sum Psi   (8, 14)
- rho' = a_r (1 - rho) / (1 + alpha_pr (y~ - y)^2),  rho = r / g       (4, 15)
- s' = a_s (-s + (1 - s) b (1 - rho)^2)                          (4)

with a_* = time_scale * alpha_*. Writing r in normalised form rho = r / g keeps g = 0 defined
(the policy then stays at its start) and makes the phase independent of g.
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
from cpsim.policy.validate import reach_time

#: Paper constants (Fig. 1) [1/s except beta, b].
GAINS = {"alpha_v": 4.0, "alpha_y": 0.2, "alpha_r": 1.6, "alpha_s": 5.0, "beta": 5.0, "b": 15.0}
#: Basis placement: first and last centre in s, and sigma as a multiple of the centre spacing.
C_FIRST, C_LAST, WIDTH = 0.2, 0.92, 0.5
#: s reached when the demo reaches its goal (the last centre, c_1); sets the fit's time scale.
S_END = 0.2
#: The demo has "reached its goal" once every DOF stays within this fraction of |g - y0|.
REACH_TOL = 0.01
#: A DOF with |g - y0| <= DEGENERATE_RTOL * range + DEGENERATE_ATOL counts as returning to start.
DEGENERATE_RTOL, DEGENERATE_ATOL = 1e-3, 1e-9
#: sigma as a multiple of the centre spacing in the paper's form and in the smooth one (wider
#: in the smooth one: its plan then stays within 2x the demo's peak acceleration on all 75
#: reaches of cpsim.reaching, which 0.5 misses on 1 DOF of 300).
WIDTH_FORM = {"paper": WIDTH, "smooth": 0.7}
#: Smooth form: window (sigma) of the demo's velocity estimate, in centre time spacings, and
#: the degree of its local fits (2: the strongest noise suppression; the velocity alone
#: enters the fit).
SMOOTH_SPACINGS, SMOOTH_DEGREE = 1.0, 2
#: Keyword options of :func:`fit_cp2001` besides the gains (listed in error messages).
_OPTIONS = {"lam", "ridge", "s_end", "reach_tol", "width", "c_first", "c_last", "alpha_py",
            "alpha_pr", "time_scale", "backend", "integrator", "form"}


def critically_damped(t: np.ndarray, g: np.ndarray, omega: float) -> tuple[np.ndarray, ...]:
    """Analytic (y, yd, ydd) of eq. (1)-(2) with w = 0, from rest at y = 0, each (T, n_dof).

    With w = 0, y'' = a_y a_v beta (g - y) - a_v y'; alpha_v beta alpha_y = (alpha_v / 2)^2 makes
    it critically damped with omega = alpha_v / 2 (times the time scale):
    y = g (1 - (1 + omega t) e^(-omega t)). t: (T,) [s]; g: (n_dof,) goal - start.
    """
    t = np.asarray(t, dtype=float)[:, None]
    e = np.exp(-omega * t)
    return (g * (1.0 - (1.0 + omega * t) * e), g * omega**2 * t * e,
            g * omega**2 * (1.0 - omega * t) * e)


@dataclass(eq=False)
class CP2001Policy(Policy):
    """Policy of kind ``cp2001`` (see module docstring)."""

    kind: ClassVar[str] = "cp2001"
    GAINS: ClassVar[dict[str, float]] = GAINS
    _kind_code: ClassVar[int] = 0

    @property
    def s0(self) -> float:
        """Initial s of every movement (0 in the paper's form, b / (1 + b) in the smooth one)."""
        return basis.cp2001_s0(self.form, self.gains["b"])

    def _init_phase(self, S: np.ndarray) -> None:
        S[K.R_S] = self.s0

    def _velocity_state(self, S: np.ndarray, yd: np.ndarray) -> np.ndarray:
        # y' = alpha_y (f(s) + 1) v (eq. 8); f + 1 > 0 for a stable policy
        den = self._P[1] * (S[K.R_F] + 1.0)
        return np.where(np.abs(den) > 1e-12, yd / np.where(np.abs(den) > 1e-12, den, 1.0), 0.0)

    def _fit_advice(self) -> str:
        # p = w v cannot move a DOF whose net move is small against its range (footnote 1)
        return 'kind = "dmp" represents such a DOF (e.g. one that moves out and back)'

    def _pack(self) -> None:
        k, G = self.time_scale_, self.gains
        self._P[:] = [
            k * G["alpha_v"], k * G["alpha_y"], k * G["alpha_r"], k * G["alpha_s"],
            G["beta"], G["b"], self.alpha_py_, self.alpha_pr_,
        ]

    def analytic_phase(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unperturbed (rho, s) at times t [s]: rho = 1 - exp(-a_r t), s from the phase table."""
        G, k = self.gains, self.time_scale_
        tk = k * np.asarray(t, dtype=float)
        s = basis.cp2001_phase(tk, G["alpha_r"], G["alpha_s"], G["b"], self.s0)
        return 1.0 - np.exp(-G["alpha_r"] * tk), s

    def lyapunov(self, r_tilde: np.ndarray, s: np.ndarray, g: float) -> np.ndarray:
        """V of eq. (10) with the scaled gains; r_tilde = r - g (not normalised), s, g scalar."""
        a_r, a_s, b = self._P[2], self._P[3], self._P[5]
        return r_tilde**2 / (2 * a_r) + 2 * g**4 / (a_s * b**2) * s**2 + r_tilde**4 / (4 * a_r)


def fit_cp2001(t, y, *, n_basis=25, method="rls", lam=1.0, ridge=learning.DEFAULT_RIDGE,
               s_end=S_END, reach_tol=REACH_TOL, width=None, c_first=C_FIRST, c_last=C_LAST,
               alpha_py=10.0, alpha_pr=1000.0, time_scale=None, backend="numba",
               integrator="rk4", form="smooth", **gains: Any) -> CP2001Policy:
    """Fit a cp2001 policy to a demo t (T,), y (T, n_dof); see :func:`cpsim.policy.fit`."""
    unknown = set(gains) - set(GAINS)
    if unknown:
        raise InputError(
            f"unknown parameter(s) {sorted(unknown)} for kind 'cp2001'; valid: "
            f"{sorted(set(GAINS) | _OPTIONS)}"
        )
    G = {**GAINS, **{k: float(v) for k, v in gains.items()}}
    check_form(form)
    s0 = basis.cp2001_s0(form, G["b"])
    y0, gl = y[0].copy(), y[-1].copy()
    yr = y - y0
    g = gl - y0
    rng = yr.max(axis=0) - yr.min(axis=0)
    bad = np.abs(g) <= DEGENERATE_RTOL * rng + DEGENERATE_ATOL
    if bad.any():
        j = int(np.argmax(bad))
        raise InputError(
            f"cp2001 cannot represent DOF {j}: its start equals its goal "
            f"(|goal - start| = {abs(g[j]):.3g} rad for a range of {rng[j]:.3g} rad). With "
            "p = w*v the policy cannot move a DOF while v = 0 (the paper's footnote 1); "
            "use kind='dmp', which can"
        )
    if not 0.0 < s_end < c_last:
        raise InputError(f"s_end must be in (0, c_last={c_last}); got {s_end!r}")
    tt = t - t[0]
    if time_scale is None:
        t_reach = reach_time(t, y, reach_tol)
        time_scale = basis.cp2001_decay_time(s_end, G["alpha_r"], G["alpha_s"], G["b"],
                                             s0) / t_reach
    k = float(time_scale)
    width = WIDTH_FORM[form] if width is None else width
    c, sig = basis.cp2001_basis(n_basis, G["alpha_r"], G["alpha_s"], G["b"], c_first, c_last,
                                width, s0)
    if form == "smooth":
        t_first = basis.cp2001_decay_time(c_first, G["alpha_r"], G["alpha_s"], G["b"], s0)
        t_last = basis.cp2001_decay_time(c_last, G["alpha_r"], G["alpha_s"], G["b"], s0)
        spacing = (t_first - t_last) / ((n_basis - 1) * k)
        yr, yd, _ = demo_derivatives(tt, yr, SMOOTH_SPACINGS * spacing, SMOOTH_DEGREE)
    else:
        yd = np.gradient(yr, tt, axis=0, edge_order=2)
    vel = K.velocity_from_demo_numba if backend == "numba" else K.velocity_from_demo_numpy
    v = vel(np.ascontiguousarray(tt), np.ascontiguousarray(yr), g, k * G["alpha_v"], G["beta"])
    s = basis.cp2001_phase(k * tt, G["alpha_r"], G["alpha_s"], G["b"], s0)
    psi = np.exp(-0.5 * (s[:, None] - c[None, :]) ** 2 / sig[None, :] ** 2)
    target = yd / (k * G["alpha_y"]) - v
    fixed = np.zeros(n_basis, dtype=bool)
    fixed[0] = True  # w_1 = 0 so that alpha_inf = alpha_y (seed §3)
    W = learning.solve(method, psi, v, target, fixed, lam=lam, ridge=ridge, backend=backend)
    pol = CP2001Policy(
        weights_=W, start=y0, goal=gl, centers=c, widths=sig, time_scale_=k,
        duration=float(tt[-1]), gains=G, alpha_py_=alpha_py, alpha_pr_=alpha_pr,
        integrator_=integrator, backend=backend, info={"method": method, "lam": lam},
        form=form,
    )
    pol._record_fit_error(t, y)
    return pol
