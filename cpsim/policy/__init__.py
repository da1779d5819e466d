"""Control policies learned from a demonstration (seed §2-3) and their learning rules.

Public names: :func:`fit`, :class:`Policy`, :class:`Rollout`, :func:`load_policy`,
:func:`similarity`, :func:`classify`, :func:`min_jerk`. Two kinds share one interface:
``cp2001`` (the paper's policy, default) and ``dmp`` (the later formulation). The maths
imports numpy and numba only.
"""

from __future__ import annotations

from typing import Any

from cpsim.errors import InputError
from cpsim.policy.base import Policy, Rollout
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
    ``width``, ``integrator``, ``backend`` ("numba" | "numpy").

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
    "FORMAT_VERSION", "KINDS", "CP2001Policy", "DMPPolicy", "Policy", "Rollout", "classify",
    "fit", "load_policy", "min_jerk", "similarity",
]
