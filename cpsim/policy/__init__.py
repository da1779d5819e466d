"""Control policies learned from a demonstration (seed §2-3) and their learning rules.

Public names: :func:`fit`, :class:`Policy`, :class:`Rollout`, :func:`load_policy`,
:func:`similarity`, :func:`classify`, :func:`min_jerk`. Two kinds share one interface:
``cp2001`` (the paper's policy, default) and ``dmp`` (the later formulation). The maths
imports numpy and numba only.

Choices worth knowing (each measured or argued in the module named):

- Two forms, ``form="smooth"`` (default) and ``"paper"`` (the seed's exact equations, used to
  reproduce its figures; a policy file without ``form`` is the paper's). The paper's cp2001
  phase s rises from 0 to ~0.92 in ~0.1 s (unscaled) and so sweeps every basis while v is
  already nonzero: 4-9x the demo's peak acceleration at onset on a minimum-jerk demo, 330 rad/s^2
  at the elbow on ``reach_human``. The smooth form starts s at b / (1 + b), the fixed point
  of eq. (4) at rho = 0, so it only decays, with sigma = 0.7 x centre spacing. Both kinds
  then take the demo's derivatives from local polynomial fits over about one basis spacing
  (:mod:`.smoothing`): double differences of a 12-bit recording put spikes of 30x the
  demo's acceleration into the dmp plan. Measured: plan / demo peak acceleration <= 2 on
  minimum-jerk demos and on all 75 reaches of ``cpsim.reaching`` (bench rows
  ``plan acc / demo peak ...``).
- Phase in normalised form rho = r / g (cp2001): g = 0 stays defined; ``set_goal`` keeps rho
  and s, so timing continues where it was (:mod:`.cp2001`).
- Fit time scale: s has decayed to the last centre c_1 = 0.2 when the demo settles within 1 %
  of its goal (``s_end``, ``reach_tol``); basis widths sigma = 0.5 x centre spacing
  (cp2001, paper form; 0.7 smooth), 0.2 (dmp, rls/lwr) or 1.0 (dmp, lsq), picked on the
  benchmark demo.
- RLS: eq. (16) with the corrected denominator and the weighted gain Psi_i P u e (without
  Psi_i in the gain lambda = 1 would not equal LWR), in a cancellation-free form
  (:mod:`.learning`, :mod:`.kernels`).
- ``ydd`` is the derivative of the plan with the coupling term's derivative dropped (the
  policy does not know the actual velocity); alpha_py is a feedback gain and is not
  multiplied by ``time_scale`` (:mod:`.kernels`).
- Each DOF has its own phase (eq. 15 is per DOF); without coupling the phases coincide and
  the step kernel computes the exponentials once for all DOFs.
"""

from __future__ import annotations

from typing import Any

from cpsim.errors import InputError
from cpsim.policy.base import FIT_WARN, Policy, Rollout
from cpsim.policy.cp2001 import CP2001Policy, fit_cp2001
from cpsim.policy.demo import min_jerk
from cpsim.policy.dmp import DMPPolicy, fit_dmp
from cpsim.policy.io import FORMAT_VERSION, load_policy
from cpsim.policy.learning import METHODS
from cpsim.policy.similarity import classify, similarity
from cpsim.policy.validate import check_demo

#: Policy kinds by name.
KINDS: dict[str, type[Policy]] = {"cp2001": CP2001Policy, "dmp": DMPPolicy}
_FITTERS = {"cp2001": fit_cp2001, "dmp": fit_dmp}


def fit(t: Any, y: Any, *, n_basis: int = 25, method: str = "rls", kind: str = "cp2001",
        **params: Any) -> Policy:
    """Learn a policy from a demonstration.

    t: (T,) [s], strictly increasing, any sampling rate; y: (T, n_dof) absolute joint angles
    [rad]. The demo is shifted to a zero start, the goal is its last sample, the time scale
    is chosen so that the phase has decayed when the demo reaches its goal, and the weights
    are fitted with ``method``: "rls" (weighted RLS, forgetting factor ``lam``, default 1),
    "lwr" (batch locally weighted regression) or "lsq" (global least squares).
    Other ``params``: the kind's gains (cp2001: alpha_v, alpha_y, alpha_r, alpha_s, beta, b;
    dmp: alpha_z, beta_z, alpha_x), ``alpha_py``, ``alpha_pr``, ``time_scale``, ``ridge``,
    ``width``, ``integrator``, ``backend`` ("numba" | "numpy"), ``form`` ("smooth" | "paper").

    The returned policy's ``fit_error`` (n_dof,) is its reproduction error of the demo, RMS over
    range; a DOF above FIT_WARN (5 %) raises a :class:`cpsim.FitWarning` naming it.

    Raises InputError for bad data (NaN/inf, non-increasing t, too few samples, wrong shapes),
    unknown names, and under cp2001 a DOF whose start equals its goal.
    """
    if kind not in KINDS:
        raise InputError(f"unknown policy kind {kind!r}; valid kinds: {', '.join(KINDS)}")
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; valid methods: {', '.join(METHODS)}")
    if not isinstance(n_basis, int) or isinstance(n_basis, bool) or n_basis < 2:
        raise InputError(f"n_basis must be an integer >= 2; got {n_basis!r}")
    t, y = check_demo(t, y)
    return _FITTERS[kind](t, y, n_basis=n_basis, method=method, **params)


__all__ = [
    "FIT_WARN", "FORMAT_VERSION", "KINDS", "CP2001Policy", "DMPPolicy", "Policy", "Rollout",
    "classify",
    "fit", "load_policy", "min_jerk", "similarity",
]
