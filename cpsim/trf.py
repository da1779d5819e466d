"""Bounded nonlinear least squares: the trust-region reflective method, in numpy alone.

A line-for-line port of ``scipy.optimize.least_squares(method="trf", tr_solver="exact",
loss="linear", x_scale=1.0)`` with bounds (scipy 1.17, ``scipy/optimize/_lsq/trf.py`` and
``common.py``, BSD-3-Clause, Copyright (c) 2001-2002 Enthought, Inc. and 2003-2024 SciPy
Developers), for the small dense problems of :mod:`cpsim.ik`. Why a port: importing
scipy.optimize costs a run ~38 MB of resident memory (scipy.linalg, sparse, special come
with it) for one solver of a few lines. Same operations in the same order, and numpy's SVD
is the same LAPACK routine (gesdd) as scipy.linalg's, so it takes the same steps: tests/
test_ik.py compares its solutions with scipy's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from math import copysign

import numpy as np
from numpy.linalg import norm

_EPS = np.finfo(float).eps


@dataclass(frozen=True)
class TrfResult:
    """x: the solution; nfev, njev: residual and Jacobian evaluations; status: scipy's
    (0 max_nfev reached, 1 gtol, 2 ftol, 3 xtol, 4 ftol and xtol)."""

    x: np.ndarray
    nfev: int
    njev: int
    status: int


def least_squares_trf(fun: Callable[[np.ndarray], np.ndarray],
                      jac: Callable[[np.ndarray], np.ndarray], x0: np.ndarray,
                      lb: np.ndarray, ub: np.ndarray, *, ftol: float, xtol: float,
                      gtol: float, max_nfev: int) -> TrfResult:
    """Minimise ``0.5 |fun(x)|^2`` subject to ``lb <= x <= ub`` (finite, ``lb < ub``) from
    ``x0`` (within the bounds); ``jac`` gives the (m, n) Jacobian of ``fun``."""
    x0 = _strictly_feasible(np.array(x0, dtype=float), lb, ub, 1e-10)
    f = np.atleast_1d(fun(x0.copy()))
    J = np.atleast_2d(jac(x0.copy())).astype(float)
    x, nfev, njev = x0.copy(), 1, 1
    m, n = J.shape
    cost = 0.5 * np.dot(f, f)
    g = J.T.dot(f)

    v, dv = _cl_scaling(x, g, lb, ub)
    Delta = norm(x0 / v**0.5)
    if Delta == 0:
        Delta = 1.0
    f_augmented = np.zeros(m + n)
    J_augmented = np.empty((m + n, n))
    alpha = 0.0  # the Levenberg-Marquardt parameter
    status = None
    while True:
        v, dv = _cl_scaling(x, g, lb, ub)
        g_norm = norm(g * v, ord=np.inf)
        if g_norm < gtol:
            status = 1
        if status is not None or nfev == max_nfev:
            break
        d = v**0.5
        diag_h = g * dv
        g_h = d * g
        f_augmented[:m] = f
        J_augmented[:m] = J * d
        J_h = J_augmented[:m]
        J_augmented[m:] = np.diag(diag_h**0.5)
        U, s, V = np.linalg.svd(J_augmented, full_matrices=False)
        # In scipy's memory order (Fortran): the products below then sum in the same order.
        U, V = np.asfortranarray(U), np.asfortranarray(V).T
        uf = U.T.dot(f_augmented)
        theta = max(0.995, 1 - g_norm)  # how far steps stay back from the bounds

        actual_reduction = -1
        while actual_reduction <= 0 and nfev < max_nfev:
            p_h, alpha = _solve_lsq_trust_region(n, m, uf, s, V, Delta, alpha)
            p = d * p_h
            step, step_h, predicted_reduction = _select_step(
                x, J_h, diag_h, g_h, p, p_h, d, Delta, lb, ub, theta)
            x_new = _strictly_feasible(x + step, lb, ub, 0.0)
            f_new = np.atleast_1d(fun(x_new.copy()))
            nfev += 1
            step_h_norm = norm(step_h)
            if not np.all(np.isfinite(f_new)):
                Delta = 0.25 * step_h_norm
                continue
            cost_new = 0.5 * np.dot(f_new, f_new)
            actual_reduction = cost - cost_new
            Delta_new, ratio = _update_tr_radius(Delta, actual_reduction, predicted_reduction,
                                                 step_h_norm, step_h_norm > 0.95 * Delta)
            status = _termination(actual_reduction, cost, norm(step), norm(x), ratio,
                                  ftol, xtol)
            if status is not None:
                break
            alpha *= Delta / Delta_new
            Delta = Delta_new
        if actual_reduction > 0:
            x, f, cost = x_new, f_new, cost_new
            J = np.atleast_2d(jac(x.copy())).astype(float)
            njev += 1
            g = J.T.dot(f)
    return TrfResult(x=x, nfev=nfev, njev=njev, status=0 if status is None else status)


def _select_step(x, J_h, diag_h, g_h, p, p_h, d, Delta, lb, ub, theta):  # noqa: ANN001, ANN202
    """The best of the trust-region step (kept strictly inside), its reflection at the first
    bound it hits, and the scaled anti-gradient (the Trust Region Reflective choice)."""
    if _in_bounds(x + p, lb, ub):
        return p, p_h, -_evaluate_quadratic(J_h, g_h, p_h, diag_h)
    p_stride, hits = _step_size_to_bound(x, p, lb, ub)
    r_h = np.copy(p_h)
    r_h[hits.astype(bool)] *= -1
    r = d * r_h
    p *= p_stride
    p_h *= p_stride
    x_on_bound = x + p
    _, to_tr = _intersect_trust_region(p_h, r_h, Delta)
    to_bound, _ = _step_size_to_bound(x_on_bound, r, lb, ub)
    r_stride = min(to_bound, to_tr)
    if r_stride > 0:
        r_stride_l = (1 - theta) * p_stride / r_stride
        r_stride_u = theta * to_bound if r_stride == to_bound else to_tr
    else:
        r_stride_l, r_stride_u = 0, -1
    if r_stride_l <= r_stride_u:
        a, b, c = _quadratic_1d(J_h, g_h, r_h, diag_h, s0=p_h)
        r_stride, r_value = _minimize_quadratic_1d(a, b, r_stride_l, r_stride_u, c=c)
        r_h *= r_stride
        r_h += p_h
        r = r_h * d
    else:
        r_value = np.inf
    p *= theta
    p_h *= theta
    p_value = _evaluate_quadratic(J_h, g_h, p_h, diag_h)
    ag_h = -g_h
    ag = d * ag_h
    to_tr = Delta / norm(ag_h)
    to_bound, _ = _step_size_to_bound(x, ag, lb, ub)
    ag_stride = theta * to_bound if to_bound < to_tr else to_tr
    a, b = _quadratic_1d(J_h, g_h, ag_h, diag_h)
    ag_stride, ag_value = _minimize_quadratic_1d(a, b, 0, ag_stride)
    ag_h *= ag_stride
    ag *= ag_stride
    if p_value < r_value and p_value < ag_value:
        return p, p_h, -p_value
    if r_value < p_value and r_value < ag_value:
        return r, r_h, -r_value
    return ag, ag_h, -ag_value


def _solve_lsq_trust_region(n, m, uf, s, V, Delta, initial_alpha,  # noqa: ANN001, ANN202
                            rtol=0.01, max_iter=10):
    """Solve min |J p + f|^2 with |p| <= Delta from the SVD of J (More's method)."""
    def phi_and_derivative(alpha):  # noqa: ANN001, ANN202
        denom = s**2 + alpha
        p_norm = norm(suf / denom)
        return p_norm - Delta, -np.sum(suf ** 2 / denom**3) / p_norm

    suf = s * uf
    full_rank = s[-1] > _EPS * m * s[0] if m >= n else False
    if full_rank:
        p = -V.dot(uf / s)
        if norm(p) <= Delta:
            return p, 0.0
    alpha_upper = norm(suf) / Delta
    if full_rank:
        phi, phi_prime = phi_and_derivative(0.0)
        alpha_lower = -phi / phi_prime
    else:
        alpha_lower = 0.0
    if initial_alpha is None or not full_rank and initial_alpha == 0:
        alpha = max(0.001 * alpha_upper, (alpha_lower * alpha_upper)**0.5)
    else:
        alpha = initial_alpha
    for _ in range(max_iter):
        if alpha < alpha_lower or alpha > alpha_upper:
            alpha = max(0.001 * alpha_upper, (alpha_lower * alpha_upper)**0.5)
        phi, phi_prime = phi_and_derivative(alpha)
        if phi < 0:
            alpha_upper = alpha
        ratio = phi / phi_prime
        alpha_lower = max(alpha_lower, alpha - ratio)
        alpha -= (phi + Delta) * ratio / Delta
        if np.abs(phi) < rtol * Delta:
            break
    p = -V.dot(suf / (s**2 + alpha))
    p *= Delta / norm(p)  # exactly on the trust-region boundary
    return p, alpha


def _intersect_trust_region(x, s, Delta):  # noqa: ANN001, ANN202
    """The two t with |x + t s| = Delta (x inside), smaller first."""
    a = np.dot(s, s)
    if a == 0:
        raise ValueError("`s` is zero.")
    b = np.dot(x, s)
    c = np.dot(x, x) - Delta**2
    if c > 0:
        raise ValueError("`x` is not within the trust region.")
    d = np.sqrt(b * b - a * c)
    q = -(b + copysign(d, b))  # avoids the loss of significance of the textbook formula
    t1, t2 = q / a, c / q
    return (t1, t2) if t1 < t2 else (t2, t1)


def _update_tr_radius(Delta, actual_reduction, predicted_reduction,  # noqa: ANN001, ANN202
                      step_norm, bound_hit):
    if predicted_reduction > 0:
        ratio = actual_reduction / predicted_reduction
    elif predicted_reduction == actual_reduction == 0:
        ratio = 1
    else:
        ratio = 0
    if ratio < 0.25:
        Delta = 0.25 * step_norm
    elif ratio > 0.75 and bound_hit:
        Delta *= 2.0
    return Delta, ratio


def _quadratic_1d(J, g, s, diag, s0=None):  # noqa: ANN001, ANN202
    """Coefficients of f(t) = 0.5 |J (s0 + s t)|^2 + g (s0 + s t) (+ the diagonal term):
    (a, b) without s0, (a, b, c) with it."""
    v = J.dot(s)
    a = np.dot(v, v)
    a += np.dot(s * diag, s)
    a *= 0.5
    b = np.dot(g, s)
    if s0 is None:
        return a, b
    u = J.dot(s0)
    b += np.dot(u, v)
    c = 0.5 * np.dot(u, u) + np.dot(g, s0)
    b += np.dot(s0 * diag, s)
    c += 0.5 * np.dot(s0 * diag, s0)
    return a, b, c


def _minimize_quadratic_1d(a, b, lb, ub, c=0):  # noqa: ANN001, ANN202
    t = [lb, ub]
    if a != 0:
        extremum = -0.5 * b / a
        if lb < extremum < ub:
            t.append(extremum)
    t = np.asarray(t)
    y = t * (a * t + b) + c
    i = np.argmin(y)
    return t[i], y[i]


def _evaluate_quadratic(J, g, s, diag):  # noqa: ANN001, ANN202
    Js = J.dot(s)
    q = np.dot(Js, Js)
    q += np.dot(s * diag, s)
    return 0.5 * q + np.dot(s, g)


def _in_bounds(x, lb, ub):  # noqa: ANN001, ANN202
    return np.all((x >= lb) & (x <= ub))


def _step_size_to_bound(x, s, lb, ub):  # noqa: ANN001, ANN202
    """The step t along s to the nearest bound, and which bounds it hits (+-1, 0)."""
    non_zero = np.nonzero(s)
    s_non_zero = s[non_zero]
    steps = np.empty_like(x)
    steps.fill(np.inf)
    with np.errstate(over="ignore"):
        steps[non_zero] = np.maximum((lb - x)[non_zero] / s_non_zero,
                                     (ub - x)[non_zero] / s_non_zero)
    min_step = np.min(steps)
    return min_step, np.equal(steps, min_step) * np.sign(s).astype(int)


def _active(x, lb, ub, rtol):  # noqa: ANN001, ANN202
    active = np.zeros_like(x, dtype=int)
    if rtol == 0:
        active[x <= lb] = -1
        active[x >= ub] = 1
        return active
    lower_dist, upper_dist = x - lb, ub - x
    lower_threshold = rtol * np.maximum(1, np.abs(lb))
    upper_threshold = rtol * np.maximum(1, np.abs(ub))
    active[np.isfinite(lb) & (lower_dist <= np.minimum(upper_dist, lower_threshold))] = -1
    active[np.isfinite(ub) & (upper_dist <= np.minimum(lower_dist, upper_threshold))] = 1
    return active


def _strictly_feasible(x, lb, ub, rstep):  # noqa: ANN001, ANN202
    """x moved off the bounds it is on: by ``rstep`` relative, or one ulp for rstep = 0."""
    x_new = x.copy()
    active = _active(x, lb, ub, rstep)
    lower, upper = np.equal(active, -1), np.equal(active, 1)
    if rstep == 0:
        x_new[lower] = np.nextafter(lb[lower], ub[lower])
        x_new[upper] = np.nextafter(ub[upper], lb[upper])
    else:
        x_new[lower] = lb[lower] + rstep * np.maximum(1, np.abs(lb[lower]))
        x_new[upper] = ub[upper] - rstep * np.maximum(1, np.abs(ub[upper]))
    tight = (x_new < lb) | (x_new > ub)
    x_new[tight] = 0.5 * (lb[tight] + ub[tight])
    return x_new


def _cl_scaling(x, g, lb, ub):  # noqa: ANN001, ANN202
    """Coleman-Li scaling vector v and its derivative dv."""
    v = np.ones_like(x)
    dv = np.zeros_like(x)
    mask = (g < 0) & np.isfinite(ub)
    v[mask] = ub[mask] - x[mask]
    dv[mask] = -1
    mask = (g > 0) & np.isfinite(lb)
    v[mask] = x[mask] - lb[mask]
    dv[mask] = 1
    return v, dv


def _termination(dF, F, dx_norm, x_norm, ratio, ftol, xtol):  # noqa: ANN001, ANN202
    ftol_ok = dF < ftol * F and ratio > 0.25
    xtol_ok = dx_norm < xtol * (xtol + x_norm)
    if ftol_ok and xtol_ok:
        return 4
    if ftol_ok:
        return 2
    if xtol_ok:
        return 3
    return None
