"""Regression of a policy's weights: incremental weighted RLS, batch LWR, global least squares.

All three fit ``target ~ f(phase) * u`` with f = sum Psi_i w_i / sum Psi_i (eq. 5-6):

- ``rls``: one local model per basis, updated sample by sample with forgetting factor lambda
  (eq. 16, denominator corrected to lambda / Psi_i + u^2 P_i). With lambda = 1 and P_0 = 1/ridge
  it equals ``lwr`` exactly (up to rounding).
- ``lwr``: batch locally weighted regression, w_i = sum Psi_i u t / (ridge + sum Psi_i u^2).
- ``lsq``: global least squares on the normalised mixture (what the rollout actually uses).

Inputs: psi (T, N) activations, u (T, n_dof) input, target (T, n_dof); ``fixed`` (N,) bool marks
weights held at 0 (w_1 in cp2001). Output W (n_dof, N).
"""

from __future__ import annotations

import numpy as np

from cpsim.errors import InputError
from cpsim.policy import kernels

#: Learning methods by name.
METHODS = ("rls", "lwr", "lsq")
#: Default ridge (1 / P_0 for RLS); small enough to be invisible, large enough for u = 0.
DEFAULT_RIDGE = 1e-10
#: Psi_i u^2 below this carries no information: the RLS update is skipped (footnote 1, v = 0).
MIN_WEIGHT = 1e-14


def lwr(psi, u, target, fixed, ridge=DEFAULT_RIDGE):
    """Batch LWR: each local model w_i u fitted with weights Psi_i. Returns (n_dof, N)."""
    num = (u * target).T @ psi
    den = (u * u).T @ psi + ridge
    W = num / den
    W[:, fixed] = 0.0
    return W


def lsq(psi, u, target, fixed, ridge=DEFAULT_RIDGE):
    """Global least squares of target ~ u * (phi @ w), phi = Psi / sum Psi. Returns (n_dof, N)."""
    phi = psi / psi.sum(axis=1, keepdims=True)
    free = ~fixed
    n, N = u.shape[1], psi.shape[1]
    W = np.zeros((n, N))
    scale = ridge * max(1.0, float(np.max(u * u)))
    for j in range(n):
        A = phi[:, free] * u[:, j : j + 1]
        G = A.T @ A
        G[np.diag_indices_from(G)] += scale
        W[j, free] = np.linalg.solve(G, A.T @ target[:, j])
    return W


def rls(psi, u, target, fixed, lam=1.0, ridge=DEFAULT_RIDGE, backend="numba"):
    """Incremental weighted RLS (eq. 16 corrected) with forgetting factor lam in (0, 1]."""
    if not 0.0 < lam <= 1.0:
        raise InputError(f"forgetting factor lam must be in (0, 1]; got {lam!r}")
    fn = kernels.rls_numba if backend == "numba" else kernels.rls_numpy
    return fn(
        np.ascontiguousarray(psi), np.ascontiguousarray(u), np.ascontiguousarray(target),
        float(lam), 1.0 / ridge, np.ascontiguousarray(fixed), MIN_WEIGHT,
    )


def solve(method, psi, u, target, fixed, *, lam=1.0, ridge=DEFAULT_RIDGE, backend="numba"):
    """Dispatch on ``method`` ("rls", "lwr", "lsq")."""
    if method == "rls":
        return rls(psi, u, target, fixed, lam=lam, ridge=ridge, backend=backend)
    if method == "lwr":
        return lwr(psi, u, target, fixed, ridge=ridge)
    if method == "lsq":
        return lsq(psi, u, target, fixed, ridge=ridge)
    raise InputError(f"unknown method {method!r}; valid methods: {', '.join(METHODS)}")
