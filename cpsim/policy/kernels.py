"""Numerical kernels of both policy kinds: pure numpy functions and their numba twins.

Every kernel works on one packed state buffer ``S`` of shape ``(N_ROWS, n_dof)`` so that a
compiled call unboxes few arrays (the call overhead, not the maths, dominates a 4-DOF step):

====  =====================  ==========================
row   cp2001                 dmp
====  =====================  ==========================
0     v   (eq. 1)            z  (scaled velocity)
1     y   (shifted plan)     y  (shifted plan)
2     rho = r / g (eq. 4)    x  (exponential phase)
3     s   (eq. 4)            unused
4     f(s) at current s      f(x) at current x
5     df/ds at current s     df/dx at current x
6     g   (goal - start)     g  (goal - start)
7     start (absolute)       start (absolute)
8     unused                 A  (forcing amplitude)
9-11  y, yd, ydd output (absolute position)
12    u  repulsion [rad/s]   u  (added to y', see below)
====  =====================  ==========================

Row 12 is an extra velocity term of eq. (2), y' = ... + u, set from outside and held over a
step (the potential-field ``avoid`` coupling, :mod:`cpsim.sim.avoid`). Where u is exactly 0 it
is not added at all, so a policy without it steps bit for bit as before.

``P`` packs the scalar gains, already multiplied by the time scale:
cp2001 ``[a_v, a_y, a_r, a_s, beta, b, a_py, a_pr]``;
dmp ``[k, a_z, beta_z, a_x, a_py, a_pr, 0, 0]``.
``CH`` is ``(4, n_basis)`` from :func:`basis_table`: centres, ``h = 1 / (2 sigma^2)`` and
the running minima of h used to bound the skipped terms. ``W`` is ``(n_dof, n_basis)``.
``Q`` is a ``(4 + k, 2 n_basis + 4)`` scratch cache of basis terms, then k rows of scratch for
:func:`step_numba` (see :func:`new_cache`).

Integrators: ``EULER`` (explicit, order 1) and ``RK4`` (classical, order 4). Either takes the
state at t to t + dt using the phase at t; the actual position ``ya`` is held over the step.
The derivative outputs are those of the new state; the derivative of the coupling term in
the acceleration is dropped because the policy does not know the actual velocity. A dt
longer than the plan's fastest mode allows is split into equal sub-steps (:func:`n_substeps`),
so a coarse control rate still integrates the same plan.
"""

from __future__ import annotations

import math
import types as pytypes
from typing import Any

import numpy as np
from llvmlite import ir
from numba import njit, typeof, types
from numba.core import cgutils
from numba.core.cpu import CPUTargetOptions
from numba.extending import intrinsic

#: Integrator codes passed to the kernels.
EULER, RK4 = 0, 1
#: Integrator names accepted by the public API, mapped to codes.
INTEGRATORS = {"euler": EULER, "rk4": RK4}
#: Rows of the packed state buffer (see the module docstring).
N_ROWS = 13
R_V, R_Y, R_RHO, R_S, R_F, R_DF, R_G, R_START, R_AMP, R_OY, R_OYD, R_OYDD, R_U = range(13)


#: Largest step, as a multiple of 1 / (fastest rate of the plan), that the integrators take:
#: a longer dt is split into equal sub-steps (RK4 is stable to 2.8 and Euler to 2 times that,
#: both far from accurate there; 0.5 keeps every 1 kHz scenario at one step).
MAX_RATE_STEP = 0.5


def n_substeps(kind, P, dt, coupled):
    """Sub-steps of one step of length dt: ceil(dt * rate / MAX_RATE_STEP), at least 1.

    The rate bounds the stiffest linear mode of the plan. cp2001: the phase s at its onset,
    a_s (1 + b), and a_v; dmp: the transformation system k a_z and the phase a_x; coupled, also
    a_py (the plan's pull towards the held actual position)."""
    if kind == 0:
        rate = max(P[3] * (1.0 + P[5]), P[0])
        if coupled:
            rate = max(rate, P[6])
    else:
        rate = max(P[0] * P[1], P[3])
        if coupled:
            rate = max(rate, P[4])
    x = dt * rate / MAX_RATE_STEP
    if x <= 1.0:
        return 1
    return int(math.ceil(x))


# --------------------------------------------------------------------------- numpy twins
def basis_numpy(s: np.ndarray, W: np.ndarray, CH: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normalised basis mixture f(s) = sum Psi_i w_i / sum Psi_i (eq. 5, 7) and df/ds, per DOF.

    s: (n_dof,) phase; W: (n_dof, n_basis); CH: rows 0-1 of :func:`basis_table`. Returns two
    (n_dof,) arrays.
    """
    d = s[:, None] - CH[0][None, :]
    a = CH[1][None, :] * d * d
    psi = np.exp(-(a - a.min(axis=1, keepdims=True)))
    dpsi = -2.0 * CH[1][None, :] * d * psi
    sp = psi.sum(axis=1)
    f = (psi * W).sum(axis=1) / sp
    df = ((dpsi * W).sum(axis=1) - f * dpsi.sum(axis=1)) / sp
    return f, df


def _with_u(dy, u):
    """dy + u where u is not 0 (elsewhere dy untouched, bit for bit: -0.0 stays -0.0)."""
    return np.where(u != 0.0, dy + u, dy)


def _cp_rhs_numpy(v, y, rho, s, f, df, g, e, P, u):
    a_v, a_y, a_r, a_s, beta, b, a_py, a_pr = P[:8]
    dv = a_v * (beta * (g - y) - v)
    dy = _with_u(a_y * (f + 1.0) * v + a_py * e, u)
    drho = a_r * (1.0 - rho) / (1.0 + a_pr * e * e)
    q = 1.0 - rho
    ds = a_s * (-s + (1.0 - s) * b * q * q)
    return dv, dy, drho, ds


def _dmp_rhs_numpy(z, y, x, f, g, amp, e, P, u):
    k, a_z, b_z, a_x, a_py, a_pr = P[:6]
    dz = k * (a_z * (b_z * (g - y) - z) + amp * f * x)
    dy = _with_u(k * z + a_py * e, u)
    dx = -a_x * x / (1.0 + a_pr * e * e)
    return dz, dy, dx


def _outputs_numpy(kind: int, S, W, CH, Q, P, ya, coupled):
    """Evaluate f, df at the current phase and write the output rows (in place)."""
    if kind == 0:
        f, df = basis_numpy(S[R_S], W, CH)
    else:
        f, df = basis_numpy(S[R_RHO], W, CH)
    S[R_F] = f
    S[R_DF] = df
    e = (ya - S[R_START] - S[R_Y]) if coupled else np.zeros_like(S[R_Y])
    if kind == 0:
        v, y, rho, s, g = S[R_V], S[R_Y], S[R_RHO], S[R_S], S[R_G]
        dv, dy, drho, ds = _cp_rhs_numpy(v, y, rho, s, f, df, g, e, P, S[R_U])
        ydd = P[1] * (df * ds * v + (f + 1.0) * dv)
    else:
        z, y, x, g, amp = S[R_V], S[R_Y], S[R_RHO], S[R_G], S[R_AMP]
        dz, dy, dx = _dmp_rhs_numpy(z, y, x, f, g, amp, e, P, S[R_U])
        ydd = P[0] * dz
    S[R_OY] = S[R_START] + S[R_Y]
    S[R_OYD] = dy
    S[R_OYDD] = ydd


def step_numpy(kind: int, S, W, CH, Q, P, dt: float, ya, coupled: int, method: int) -> int:
    """Pure-numpy twin of :func:`step_numba`: advance S by dt in place (kind 0 cp2001, 1 dmp)."""
    if coupled and not np.all(np.isfinite(ya)):
        return 1
    n_sub = n_substeps(kind, P, dt, coupled)
    h = dt / n_sub
    for m in range(n_sub):
        if m > 0:
            _outputs_numpy(kind, S, W, CH, Q, P, ya, coupled)
        _substep_numpy(kind, S, W, CH, P, h, ya, coupled, method)
    _outputs_numpy(kind, S, W, CH, Q, P, ya, coupled)
    return 0


def _substep_numpy(kind, S, W, CH, P, dt, ya, coupled, method) -> None:
    """One integrator step of S by dt in place, from f at the current phase (row R_F)."""
    e = (ya - S[R_START] - S[R_Y]) if coupled else np.zeros_like(S[R_Y])
    if kind == 0:
        g = S[R_G]

        def rhs(v, y, rho, s, f=None, df=None):
            if f is None:
                f, df = basis_numpy(s, W, CH)
            ee = (ya - S[R_START] - y) if coupled else e
            return _cp_rhs_numpy(v, y, rho, s, f, df, g, ee, P, S[R_U])

        X = [S[R_V].copy(), S[R_Y].copy(), S[R_RHO].copy(), S[R_S].copy()]
        k1 = rhs(*X, S[R_F], S[R_DF])
        if method == EULER:
            new = [X[i] + dt * k1[i] for i in range(4)]
        else:
            k2 = rhs(*[X[i] + 0.5 * dt * k1[i] for i in range(4)])
            k3 = rhs(*[X[i] + 0.5 * dt * k2[i] for i in range(4)])
            k4 = rhs(*[X[i] + dt * k3[i] for i in range(4)])
            new = [X[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) for i in range(4)]
        S[R_V], S[R_Y], S[R_RHO], S[R_S] = new
    else:
        g, amp = S[R_G], S[R_AMP]

        def rhs(z, y, x, f=None):
            if f is None:
                f, _ = basis_numpy(x, W, CH)
            ee = (ya - S[R_START] - y) if coupled else e
            return _dmp_rhs_numpy(z, y, x, f, g, amp, ee, P, S[R_U])

        X = [S[R_V].copy(), S[R_Y].copy(), S[R_RHO].copy()]
        k1 = rhs(*X, S[R_F])
        if method == EULER:
            new = [X[i] + dt * k1[i] for i in range(3)]
        else:
            k2 = rhs(*[X[i] + 0.5 * dt * k1[i] for i in range(3)])
            k3 = rhs(*[X[i] + 0.5 * dt * k2[i] for i in range(3)])
            k4 = rhs(*[X[i] + dt * k3[i] for i in range(3)])
            new = [X[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) for i in range(3)]
        S[R_V], S[R_Y], S[R_RHO] = new


def step_numpy_kernel(kind: int, coupled: int) -> Any:
    """:func:`step_numpy` for one kind and coupling, with the signature of
    :func:`step_kernel`'s variants: ``step(S, W, CH, Q, P, dt, ya, method)``."""

    def step(S, W, CH, Q, P, dt, ya, method):
        return step_numpy(kind, S, W, CH, Q, P, dt, ya, coupled, method)

    return step


def rollout_numpy(kind, S, W, CH, Q, P, dt, n_steps, method, Y, YD, YDD, R, SS) -> None:
    """Pure-numpy twin of :func:`rollout_numba`: fill (n_steps + 1, n_dof) outputs, uncoupled."""
    ya = np.zeros(S.shape[1])
    _outputs_numpy(kind, S, W, CH, Q, P, ya, 0)
    for i in range(n_steps + 1):
        if i > 0:
            step_numpy(kind, S, W, CH, Q, P, dt, ya, 0, method)
        Y[i] = S[R_OY]
        YD[i] = S[R_OYD]
        YDD[i] = S[R_OYDD]
        if kind == 0:
            R[i] = S[R_RHO]
            SS[i] = S[R_S]
        else:
            R[i] = 1.0 - S[R_RHO]
            SS[i] = S[R_RHO]


def velocity_from_demo_numpy(t, y, g, a_v, beta):
    """v of eq. (1) driven by the demo y, exact for y linear between samples.

    t: (T,) s; y: (T, n_dof) shifted demo; g: (n_dof,). Returns v (T, n_dof) with v[0] = 0.
    """
    T = t.shape[0]
    v = np.zeros_like(y)
    for k in range(T - 1):
        h = t[k + 1] - t[k]
        E = math.exp(-a_v * h)
        m = (y[k + 1] - y[k]) / h
        v[k + 1] = E * v[k] + beta * (g - y[k]) * (1.0 - E) - beta * m * (h - (1.0 - E) / a_v)
    return v


def rls_numpy(psi, u, target, lam, p0, w_fixed, min_weight):
    """Weighted RLS with forgetting factor (eq. 16, denominator lambda/Psi_i + u^2 P_i).

    Per basis i: P <- (P - (P u)^2 / (lambda/Psi_i + u^2 P)) / lambda = P / (lambda + Psi_i u^2 P)
    (same value, no cancellation when P_0 is large) and w <- w + Psi_i P u (target - w u), the
    weighted-RLS gain (Schaal & Atkeson's RFWR), which makes lambda = 1 equal to batch LWR.

    psi: (T, N) basis activations; u: (T, n_dof) input; target: (T, n_dof).
    w_fixed: (N,) bool, weights held at 0. Updates with Psi_i u^2 < min_weight are skipped
    (no information, and forgetting alone would inflate P). Returns W (n_dof, N).
    """
    T, N = psi.shape
    n = u.shape[1]
    W = np.zeros((n, N))
    Pm = np.full((n, N), p0)
    free = ~w_fixed
    for k in range(T):
        ps = psi[k][None, :]
        uk = u[k][:, None]
        upd = (ps * uk * uk >= min_weight) & free[None, :]
        safe = np.where(upd, ps, 1.0)
        # (P - (P u)^2 / (lam/Psi + u^2 P)) / lam, in the cancellation-free form
        Pn = Pm / (lam + safe * uk * uk * Pm)
        Pm = np.where(upd, Pn, Pm)
        e = target[k][:, None] - W * uk
        W = np.where(upd, W + safe * Pm * uk * e, W)
    return W


def step_scratch_size(n_dof: int, n_basis: int) -> int:
    """Floats of scratch one :func:`step_numba` takes: the RK4 stage rows and the basis scratch."""
    return n_dof * (_T_ROWS + n_basis + 2)


def new_cache(n_basis: int, n_dof: int = 0) -> np.ndarray:
    """Scratch cache of basis terms for the numba kernels: 4 slots, keys start as NaN (miss),
    then the rows that hold :func:`step_numba`'s scratch for n_dof DOFs (none for n_dof = 0:
    such a cache serves outputs_numba only). The step takes its scratch here rather than
    allocating it, so that it runs without reference counting (see _NO_RC)."""
    width = 2 * n_basis + 4
    Q = np.zeros((4 + -(-step_scratch_size(n_dof, n_basis) // width), width))
    Q[:4, 0] = np.nan
    return Q


# --------------------------------------------------------------------------- numba twins
#: Options of the compiled helpers that take arrays but never allocate one: no reference
#: counting. Numba increments and decrements the count of every array argument on entry and exit
#: (two calls and an atomic operation each, more than the arithmetic of a DOF), in functions
#: called per DOF and per RK stage. (``_nrt`` is one of numba's target options; if a numba
#: drops it, the helpers simply count references again.)
_NO_RC = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}
#: Options of the helpers that only compiled code calls: no reference counting, and no
#: wrappers for calls from Python or C (numba builds, optimises and caches two per function).
_INNER = {**_NO_RC, "no_cpython_wrapper": True, "no_cfunc_wrapper": True}

#: Basis terms whose exponent exceeds the smallest one by more than this are skipped:
#: exp(-40) ~ 4e-18 is below rounding of the normalised mixture, so the result is unchanged.
SKIP_EXPONENT = 40.0


@intrinsic
def _i64_as_f64(typingctx, i):
    """The bits of an int64 read as a float64 (to build 2^n without a call)."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return sig, codegen


_LOG2E = 1.4426950408889634
#: ln 2 split in two (Cody and Waite): n * _LN2_HI is exact for |n| < 2^11.
_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10


@intrinsic
def _fma(typingctx, a, b, c):
    """a * b + c rounded once (llvm.fma: the same result wherever it is compiled)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True, error_model="numpy", inline="always")
def _exp_neg(a):
    """exp(-a) for 0 <= a <= SKIP_EXPONENT (a little below 0 is fine too), within one ulp of
    ``math.exp`` (it differs from it in the last bit for some arguments). Plain arithmetic
    and no call, so loops of it vectorise: ``math.exp`` calls libm per element.
    Cody-Waite reduction to |r| <= ln2 / 2, the Taylor series of e^r to r^13 (truncation
    below 4e-18 relative) by Horner with fused multiply-adds, and 2^n from its bits."""
    x = -a
    nf = np.floor(x * _LOG2E + 0.5)
    r = _fma(-nf, _LN2_HI, x) - nf * _LN2_LO  # = (x - nf _LN2_HI) - ..., that product exact
    p = 1.0 / 6227020800.0
    p = _fma(p, r, 1.0 / 479001600.0)
    p = _fma(p, r, 1.0 / 39916800.0)
    p = _fma(p, r, 1.0 / 3628800.0)
    p = _fma(p, r, 1.0 / 362880.0)
    p = _fma(p, r, 1.0 / 40320.0)
    p = _fma(p, r, 1.0 / 5040.0)
    p = _fma(p, r, 1.0 / 720.0)
    p = _fma(p, r, 1.0 / 120.0)
    p = _fma(p, r, 1.0 / 24.0)
    p = _fma(p, r, 1.0 / 6.0)
    p = _fma(p, r, 0.5)
    p = _fma(p, r, 1.0)
    p = _fma(p, r, 1.0)
    return p * _i64_as_f64((np.int64(nf) + 1023) << 52)


_n_substeps = njit(cache=True, error_model="numpy", inline="always")(n_substeps)


@njit(cache=True, error_model="numpy", **_NO_RC)
def _basis_range(s, CH, guess):
    """(i0, i1, amin, lo): an index range [i0, i1) holding every basis term at s whose exponent
    a_i = h_i (s - c_i)^2 is within SKIP_EXPONENT of the smallest, and that smallest exponent
    amin (over all terms, as in :func:`basis_numpy`; see :func:`_fill_slot`).

    Walk outwards from the centres that bracket s. All terms beyond the walk's current end
    lie further from s and have h >= the running minimum of h from that end outwards
    (CH rows 2 and 3), so ``hmin d^2`` bounds their exponents from below: once that bound
    exceeds amin + SKIP_EXPONENT the rest is skipped. This holds for any widths and any s,
    also outside the centres (a local search for amin can skip the whole range there).

    The bracket lo (also returned) is the last centre <= s, clamped to [0, N - 2] (0 for NaN):
    by bisection if ``guess`` < 0, else by a local search from it (the bracket of a nearby
    phase), which finds the same index in fewer dependent loads when the guess is close.
    (Callers pass guess as a run-time int64, never a literal: numba compiles a version of its
    own for each literal argument.)"""
    N = CH.shape[1]
    if guess < 0 or N < 3:
        lo, hi = 0, N - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if CH[0, mid] <= s:
                lo = mid
            else:
                hi = mid
    else:
        lo = min(guess, N - 2)
        while lo < N - 2 and CH[0, lo + 1] <= s:
            lo += 1
        while lo > 0 and not CH[0, lo] <= s:
            lo -= 1
        hi = lo + 1
    d = s - CH[0, lo]
    amin = CH[1, lo] * d * d
    d = s - CH[0, hi]
    a = CH[1, hi] * d * d
    if a < amin:
        amin = a
    i0 = lo
    while i0 > 0:
        d = s - CH[0, i0 - 1]
        dd = d * d
        if CH[2, i0 - 1] * dd - amin > SKIP_EXPONENT:
            break
        a = CH[1, i0 - 1] * dd
        if a < amin:
            amin = a
        i0 -= 1
    i1 = hi + 1
    while i1 < N:
        d = s - CH[0, i1]
        dd = d * d
        if CH[3, i1] * dd - amin > SKIP_EXPONENT:
            break
        a = CH[1, i1] * dd
        if a < amin:
            amin = a
        i1 += 1
    return i0, i1, amin, lo


def basis_table(centers: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """CH (4, N) for the kernels: centres (ascending), h = 1 / (2 sigma^2), and the running
    minimum of h from the left end (row 2) and from the right end (row 3)."""
    c = np.asarray(centers, dtype=float)
    h = 0.5 / np.asarray(widths, dtype=float) ** 2
    return np.ascontiguousarray(np.stack(
        [c, h, np.minimum.accumulate(h), np.minimum.accumulate(h[::-1])[::-1]]))


@njit(cache=True, error_model="numpy", **_INNER)
def _fill_slot(s, CH, Q, slot, with_df=True):
    """Normalised basis terms at s into Q[slot]: key s, phi_i, chi_i = dPsi_i / sum Psi and
    sum chi over the index range [i0, i1) of terms not skipped (stored in the slot too).
    ``with_df=False`` skips chi (the slot then serves f only: the RK4 stage slots 0-2, whose
    df is never used); phi is computed the same way either way.

    Centres are sorted ascending, so the terms that matter lie in one index run around s:
    find it by bisection and grow it while the skipped terms' exponents could still be
    within SKIP_EXPONENT of the smallest one (:func:`_basis_range`)."""
    N = CH.shape[1]
    i0, i1, amin, _ = _basis_range(s, CH, N - N - 1)  # no guess (a run-time -1)
    sp = 0.0
    for i in range(i0, i1):
        d = s - CH[0, i]
        a = CH[1, i] * d * d - amin
        p = math.exp(-a) if a <= SKIP_EXPONENT else 0.0
        sp += p
        Q[slot, 1 + i] = p
        if with_df:
            Q[slot, 1 + N + i] = -2.0 * CH[1, i] * d * p
    inv = 1.0 / sp
    sx = 0.0
    if with_df:
        for i in range(i0, i1):
            Q[slot, 1 + i] *= inv
            c = Q[slot, 1 + N + i] * inv
            Q[slot, 1 + N + i] = c
            sx += c
    else:
        for i in range(i0, i1):
            Q[slot, 1 + i] *= inv
    Q[slot, 1 + 2 * N] = sx
    Q[slot, 2 + 2 * N] = i0
    Q[slot, 3 + 2 * N] = i1
    Q[slot, 0] = s


@njit(cache=True, error_model="numpy", inline="always")
def _gains(P):
    """P's 8 gains as a tuple of floats, for the per-DOF helpers below: an array passed to an
    inlined function costs a reference-count increment and decrement per call (an atomic
    operation and two calls, more than the arithmetic of a DOF), a tuple of floats nothing."""
    return P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7]


@njit(cache=True, error_model="numpy", inline="always")
def _cp_rhs1(v, y, rho, s, f, g, e, gp, u):
    dv = gp[0] * (gp[4] * (g - y) - v)
    dy = gp[1] * (f + 1.0) * v + gp[6] * e
    if u != 0.0:  # the avoid term (row R_U); skipped when 0, so the sum is unchanged
        dy += u
    drho = gp[2] * (1.0 - rho) / (1.0 + gp[7] * e * e)
    q = 1.0 - rho
    ds = gp[3] * (-s + (1.0 - s) * gp[5] * q * q)
    return dv, dy, drho, ds


@njit(cache=True, error_model="numpy", inline="always")
def _dmp_rhs1(z, y, x, f, g, amp, e, gp, u):
    dz = gp[0] * (gp[1] * (gp[2] * (g - y) - z) + amp * f * x)
    dy = gp[0] * z + gp[4] * e
    if u != 0.0:
        dy += u
    dx = -gp[3] * x / (1.0 + gp[5] * e * e)
    return dz, dy, dx


@njit(cache=True, error_model="numpy", inline="always")
def _outputs_rows(kind, S, P, ya, coupled, sx, shared):
    """Write the output rows of every DOF from f (row R_F) and the df sum (row R_DF): df is
    that sum minus f sx for a shared phase's slot sums, the sum itself otherwise."""
    gp = _gains(P)
    for j in range(S.shape[1]):
        f = S[R_F, j]
        df = S[R_DF, j] - f * sx if shared else S[R_DF, j]
        g = S[R_G, j]
        st = S[R_START, j]
        y = S[R_Y, j]
        e = (ya[j] - st - y) if coupled else 0.0
        if kind == 0:
            v, rho, s = S[R_V, j], S[R_RHO, j], S[R_S, j]
            dv, dy, drho, ds = _cp_rhs1(v, y, rho, s, f, g, e, gp, S[R_U, j])
            ydd = gp[1] * (df * ds * v + (f + 1.0) * dv)
        else:
            z, x = S[R_V, j], S[R_RHO, j]
            dz, dy, dx = _dmp_rhs1(z, y, x, f, g, S[R_AMP, j], e, gp, S[R_U, j])
            ydd = gp[0] * dz
        S[R_DF, j] = df
        S[R_OY, j] = st + y
        S[R_OYD, j] = dy
        S[R_OYDD, j] = ydd


@njit(cache=True, error_model="numpy", inline="always")
def _all_equal(x):
    """True when every entry of x equals x[0] (the DOFs share a phase: always, uncoupled)."""
    v = x[0]
    for j in range(1, x.shape[0]):
        if x[j] != v:
            return False
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _row_equal(A, r):
    """:func:`_all_equal` of row r of A (without making a view of it: in a function that
    counts references, a view costs two counting calls)."""
    v = A[r, 0]
    for j in range(1, A.shape[1]):
        if A[r, j] != v:
            return False
    return True


@njit(cache=True, error_model="numpy", **_NO_RC)
def _basis_dofs(ph, W, CH, B, with_df, F, DF):
    """f (and df if with_df) at its own phase ph[j] for every DOF j, into F (and DF).

    The values are those of :func:`_fill_slot`'s terms, DOF by DOF (same range, same sums in
    the same order, :func:`_exp_neg` for the exponentials), bit for bit. Phases close together
    (the usual case: the coupling slows each DOF a little differently) take
    :func:`_basis_dofs_union`, whose loops run across the DOFs and vectorise; where it cannot
    prove its result the same, the DOF-by-DOF loop below. B: scratch of at least n (N + 2)
    floats."""
    n = ph.shape[0]
    N = CH.shape[1]
    if B.shape[0] < n * (N + 2):
        raise ValueError("_basis_dofs: scratch B shorter than n_dof (n_basis + 2)")
    # with_df is a run-time bool (the callers do not pass literals, each of which would
    # compile a version of its own of this function and of the union path)
    if _UNION:  # a constant: the narrow variant (_basis_dofs_narrow) has no union path at all
        if n >= UNION_MIN_DOFS and _basis_dofs_union(ph, W, CH, B, with_df is not False, F, DF):
            return
    # DOF by DOF: the terms are those of :func:`_fill_slot` (same range, same sums in the same
    # order), but the exponentials of all DOFs go through one long loop of :func:`_exp_neg`,
    # which vectorises. B: the exponents, then each DOF's range.
    o0, o1 = n * N, n * N + n
    k = 0
    lo = N - N - 1  # no guess for the first DOF (a run-time -1, see _basis_range)
    for j in range(n):
        s = ph[j]
        i0, i1, amin, lo = _basis_range(s, CH, lo)  # the previous DOF's bracket as the guess
        B[o0 + j] = i0
        B[o1 + j] = i1
        for i in range(i0, i1):
            d = s - CH[0, i]
            B[k] = CH[1, i] * d * d - amin
            k += 1
    for m in range(k):
        a = B[m]
        B[m] = _exp_neg(a) if a <= SKIP_EXPONENT else 0.0
    k = 0
    for j in range(n):
        s = ph[j]
        i0, i1 = int(B[o0 + j]), int(B[o1 + j])
        sp = 0.0
        for i in range(i1 - i0):
            sp += B[k + i]
        inv = 1.0 / sp
        f = 0.0
        if with_df:
            dfa = 0.0
            sx = 0.0
            for i in range(i0, i1):
                p = B[k + i - i0]
                d = s - CH[0, i]
                c = (-2.0 * CH[1, i] * d * p) * inv
                sx += c
                w = W[j, i]
                f += (p * inv) * w
                dfa += c * w
            F[j] = f
            DF[j] = dfa - f * sx
        else:
            for i in range(i0, i1):
                f += (B[k + i - i0] * inv) * W[j, i]
            F[j] = f
        k += i1 - i0


#: Fewest DOFs for which :func:`_basis_dofs_union` is tried (below, the loops across DOFs
#: are too short to gain from vectorising). A policy with fewer DOFs steps with the narrow
#: variants (:data:`WIDE`), which do not even compile the union path (2-3 s of a first run).
UNION_MIN_DOFS = 8
#: Whether :func:`_basis_dofs` tries the union path (False in its narrow variant only).
_UNION = True
#: Half-width of the band around SKIP_EXPONENT, relative to (1 + the smallest exponent), in
#: which :func:`_basis_dofs_union` gives up (see there): far above the few ulps by which the
#: exponent's two roundings h (d d) and (h d) d can differ.
_EDGE_BAND = 1e-12


@njit(cache=True, error_model="numpy", **_NO_RC)
def _amin_rows(PH, LO, AM, CH, i0, i1):
    """AM[j] = min(AM[j], exponent of term i at PH[j]) over rows [i0, i1), in the walk's
    roundings (:func:`_basis_range`): (h d) d at the DOF's bracket LO[j], LO[j] + 1, h (d d)
    elsewhere."""
    for i in range(i0, i1):
        c = CH[0, i]
        h = CH[1, i]
        fi = float(i)
        for j in range(PH.shape[0]):
            d = PH[j] - c
            lj = LO[j]
            a = h * d * d if (lj == fi) | (lj + 1.0 == fi) else h * (d * d)
            m = AM[j]
            AM[j] = a if a < m else m


@njit(cache=True, error_model="numpy", **_NO_RC)
def _n_not_above(PH, AM, c, hm, excess):
    """How many lanes j the bound hm (PH[j] - c)^2 does not exceed AM[j] + excess in both
    roundings, h (d d) and (h d) d."""
    bad = 0
    for j in range(PH.shape[0]):
        d = PH[j] - c
        m = AM[j]
        bad += 0 if (hm * (d * d) - m > excess) & (hm * d * d - m > excess) else 1
    return bad


@njit(cache=True, error_model="numpy", **_NO_RC)
def _basis_dofs_union(ph, W, CH, B, with_df, F, DF):
    """The DOF-by-DOF values of :func:`_basis_dofs`, bit for bit, over one index range
    U = [u0, u1) shared by all DOFs (rows: basis terms, columns: DOFs, so the loops run across
    the DOFs); returns False, having written nothing to F or DF, where it cannot show them
    equal.

    U is the union of the ranges of the smallest and the largest phase. It must hold every
    DOF's smallest exponent amin_j and every term that DOF's own range gives a non-zero value;
    extra terms must be exactly 0 (adding +0.0 leaves each sum as it is, so the sums in
    ascending i are those of the DOF's own range):

    - amin_j is the minimum over U of the walk's exponents ((h d) d at the bracket, h (d d)
      elsewhere; :func:`_basis_range`). Every term outside U exceeds it by more than
      SKIP_EXPONENT in both roundings, shown at the edges of U by the walk's own bound
      (running minimum of h from that end, nearest centre outside U): so no term outside U
      is smaller, nor gives a non-zero value.
    - A term in U outside the DOF's own range has h (d d) - amin_j > SKIP_EXPONENT (the walk
      stopped before it). It is 0 here too unless its exponent (h d) d - amin_j, which the
      value uses, rounds to within a few ulps of SKIP_EXPONENT: any exponent that close
      (within _EDGE_BAND) sends the call back to the DOF-by-DOF loop.

    The amin_j search takes the bracket rows alone where a bound shows the rest larger, and
    U is padded to lanes of 8 (see below). Needs finite W (as the DOF-by-DOF sums do: a
    skipped term there is also 0 times w)."""
    n = ph.shape[0]
    N = CH.shape[1]
    if N < 3:
        return False
    # the extreme phases, four DOFs at a time (four short chains, not one long one)
    bad = 0
    mn0 = mn1 = mn2 = mn3 = mx0 = mx1 = mx2 = mx3 = ph[0]
    for j in range(n):
        bad += 0 if abs(ph[j]) < 1e100 else 1  # NaN and inf included
    if bad:
        return False
    for j in range(0, n - 3, 4):
        mn0 = min(mn0, ph[j])
        mn1 = min(mn1, ph[j + 1])
        mn2 = min(mn2, ph[j + 2])
        mn3 = min(mn3, ph[j + 3])
        mx0 = max(mx0, ph[j])
        mx1 = max(mx1, ph[j + 1])
        mx2 = max(mx2, ph[j + 2])
        mx3 = max(mx3, ph[j + 3])
    for j in range(n - n % 4, n):
        mn0 = min(mn0, ph[j])
        mx0 = max(mx0, ph[j])
    smin = min(min(mn0, mn1), min(mn2, mn3))
    smax = max(max(mx0, mx1), max(mx2, mx3))
    u0, _, _, lo0 = _basis_range(smin, CH, N - N - 1)  # no guess (a run-time -1)
    _, u1, _, lo1 = _basis_range(smax, CH, lo0)
    nk = u1 - u0
    # The loops across DOFs run over n8 >= n lanes, a multiple of 8 where the scratch has room
    # (the vectorised loop's stride: no scalar remainder per row), the extra lanes copies of
    # the last DOF. Scratch, from the end of B: PH the phases; AM amin; LO the bracket, then
    # the band's lower end, then 1 / sum; SP the sum; from the start, E (nk, n8) the values.
    L = B.shape[0]
    n8 = -(-n // 8) * 8
    if (nk + 4) * n8 > L:
        n8 = n
        if (nk + 4) * n8 > L:
            return False
    PH = B[L - n8:L]
    AM = B[L - 2 * n8:L - n8]
    LO = B[L - 3 * n8:L - 2 * n8]
    SP = B[L - 4 * n8:L - 3 * n8]
    for j in range(n8):
        PH[j] = ph[min(j, n - 1)]
    E = B[:nk * n8].reshape((nk, n8))
    # each DOF's bracket: the last centre <= s, between the extreme phases' brackets
    for j in range(n8):
        LO[j] = lo0
    for i in range(lo0 + 1, lo1 + 1):
        c = CH[0, i]
        for j in range(n8):
            LO[j] += 1.0 if c <= PH[j] else 0.0
    # amin_j: the smallest exponent lies in the bracket rows [lo0, lo1 + 1] unless a term
    # outside them is smaller; their bound (as in _basis_range: running minimum of h from that
    # end, nearest centre) shows none is, else the other rows of U are taken too
    b0, b1 = lo0, lo1 + 2
    for j in range(n8):
        AM[j] = np.inf
    _amin_rows(PH, LO, AM, CH, b0, b1)
    bad = 0
    if b0 > u0:
        bad += _n_not_above(PH, AM, CH[0, b0 - 1], CH[2, b0 - 1], 0.0)
    if b1 < u1:
        bad += _n_not_above(PH, AM, CH[0, b1], CH[3, b1], 0.0)
    if bad:
        _amin_rows(PH, LO, AM, CH, u0, b0)
        _amin_rows(PH, LO, AM, CH, b1, u1)
    # every term outside U: more than SKIP_EXPONENT above amin_j, in both roundings
    bad = 0
    for j in range(n8):
        bad += 0 if AM[j] < 1e100 else 1
    if u0 > 0:
        bad += _n_not_above(PH, AM, CH[0, u0 - 1], CH[2, u0 - 1], SKIP_EXPONENT)
    if u1 < N:
        bad += _n_not_above(PH, AM, CH[0, u1], CH[3, u1], SKIP_EXPONENT)
    if bad:
        return False
    for j in range(n8):
        LO[j] = SKIP_EXPONENT - _EDGE_BAND * (1.0 + AM[j])
        SP[j] = 0.0
    for r in range(nk):
        i = u0 + r
        c = CH[0, i]
        h = CH[1, i]
        for j in range(n8):
            d = PH[j] - c
            a = h * d * d - AM[j]
            bad += 1 if (a <= SKIP_EXPONENT) & (a > LO[j]) else 0
            p = _exp_neg(a) if a <= SKIP_EXPONENT else 0.0
            E[r, j] = p
            SP[j] += p
    if bad:
        return False
    for j in range(n8):
        LO[j] = 1.0 / SP[j]
    # the sums with W, DOF by DOF (a row of W is contiguous; each DOF's sums are serial
    # chains in ascending i, independent of the other DOFs')
    if with_df:
        # two DOFs at a time (six independent chains)
        j = 0
        while j < n:
            j1 = min(j + 1, n - 1)  # the last DOF twice when n is odd
            inv0, inv1 = LO[j], LO[j1]
            s0, s1 = PH[j], PH[j1]
            f0 = f1 = dfa0 = dfa1 = sx0 = sx1 = 0.0
            for r in range(nk):
                i = u0 + r
                c = CH[0, i]
                m2h = -2.0 * CH[1, i]
                p0 = E[r, j]
                p1 = E[r, j1]
                cc0 = (m2h * (s0 - c) * p0) * inv0
                cc1 = (m2h * (s1 - c) * p1) * inv1
                sx0 += cc0
                sx1 += cc1
                w0 = W[j, i]
                w1 = W[j1, i]
                f0 += (p0 * inv0) * w0
                f1 += (p1 * inv1) * w1
                dfa0 += cc0 * w0
                dfa1 += cc1 * w1
            F[j] = f0
            DF[j] = dfa0 - f0 * sx0
            F[j1] = f1
            DF[j1] = dfa1 - f1 * sx1
            j += 2
    else:
        # four DOFs at a time: four independent chains in flight
        j = 0
        while j + 3 < n:
            i0, i1, i2, i3 = LO[j], LO[j + 1], LO[j + 2], LO[j + 3]
            f0 = f1 = f2 = f3 = 0.0
            for r in range(nk):
                i = u0 + r
                f0 += (E[r, j] * i0) * W[j, i]
                f1 += (E[r, j + 1] * i1) * W[j + 1, i]
                f2 += (E[r, j + 2] * i2) * W[j + 2, i]
                f3 += (E[r, j + 3] * i3) * W[j + 3, i]
            F[j], F[j + 1], F[j + 2], F[j + 3] = f0, f1, f2, f3
            j += 4
        while j < n:
            inv = LO[j]
            f = 0.0
            for r in range(nk):
                f += (E[r, j] * inv) * W[j, u0 + r]
            F[j] = f
            j += 1
    return True


#: Rows of the stage-major scratch buffer: stage derivative k (4), the RK4 sum (4),
#: stage phase and stage f. dmp uses the first 3 of each group.
_T_K, _T_ACC, _T_PH, _T_F, _T_ROWS = 0, 4, 8, 9, 10


@njit(cache=True, error_model="numpy", **_INNER)
def _basis_f_all(T, W, CH, Q, slot, B):
    """f at phase T[_T_PH, j] for every DOF j into T[_T_F] (an RK4 stage slot, f only). A
    shared phase fills the slot once and leaves a plain dot product per DOF; distinct phases go
    through :func:`_basis_dofs`."""
    ph, out = T[_T_PH], T[_T_F]
    n = ph.shape[0]
    if n == 0:
        return
    if _all_equal(ph):
        s = ph[0]
        if Q[slot, 0] != s:
            # with_df a run-time False: with a literal, _fill_slot compiles a version of its own
            _fill_slot(s, CH, Q, slot, n < 0)
        N = CH.shape[1]
        i0, i1 = int(Q[slot, 2 + 2 * N]), int(Q[slot, 3 + 2 * N])
        # basis-outer, DOF-inner: the DOFs' sums are independent (each in the order of
        # the slot's DOF loop, i ascending from 0.0)
        for j in range(n):
            out[j] = 0.0
        for i in range(i0, i1):
            p = Q[slot, 1 + i]
            for j in range(n):
                out[j] += p * W[j, i]
    else:
        _basis_dofs(ph, W, CH, B, n < 0, out, out)  # with_df a run-time False (see above)


@njit(cache=True, error_model="numpy", **_INNER)
def _step_cp_all(S, W, CH, Q, P, dt, ya, coupled, method, T, B):
    """cp2001 step, stage-major: each stage is one loop over the DOFs (same arithmetic, in the
    same order per DOF, in every stepping path). T: (_T_ROWS, n) scratch (RK4); B: see
    :func:`_basis_dofs`."""
    n = S.shape[1]
    gp = _gains(P)
    if method == EULER:
        for j in range(n):
            v, y, rho, s = S[R_V, j], S[R_Y, j], S[R_RHO, j], S[R_S, j]
            e = (ya[j] - S[R_START, j] - y) if coupled else 0.0
            kv, ky, kr, ks = _cp_rhs1(v, y, rho, s, S[R_F, j], S[R_G, j], e, gp, S[R_U, j])
            S[R_V, j] = v + dt * kv
            S[R_Y, j] = y + dt * ky
            S[R_RHO, j] = rho + dt * kr
            S[R_S, j] = s + dt * ks
        return
    for j in range(n):
        v, y, rho, s = S[R_V, j], S[R_Y, j], S[R_RHO, j], S[R_S, j]
        e = (ya[j] - S[R_START, j] - y) if coupled else 0.0
        kv, ky, kr, ks = _cp_rhs1(v, y, rho, s, S[R_F, j], S[R_G, j], e, gp, S[R_U, j])
        T[0, j] = kv
        T[1, j] = ky
        T[2, j] = kr
        T[3, j] = ks
        T[4, j] = kv
        T[5, j] = ky
        T[6, j] = kr
        T[7, j] = ks
    h = 0.5 * dt
    for m in range(3):
        c = h if m < 2 else dt
        wgt = 2.0 if m < 2 else 1.0
        for j in range(n):
            T[_T_PH, j] = S[R_S, j] + c * T[3, j]
        _basis_f_all(T, W, CH, Q, m, B)
        for j in range(n):
            y2 = S[R_Y, j] + c * T[1, j]
            e = (ya[j] - S[R_START, j] - y2) if coupled else 0.0
            kv, ky, kr, ks = _cp_rhs1(
                S[R_V, j] + c * T[0, j],
                y2,
                S[R_RHO, j] + c * T[2, j],
                T[_T_PH, j],
                T[_T_F, j],
                S[R_G, j],
                e,
                gp,
                S[R_U, j],
            )
            T[0, j] = kv
            T[1, j] = ky
            T[2, j] = kr
            T[3, j] = ks
            T[4, j] = T[4, j] + wgt * kv
            T[5, j] = T[5, j] + wgt * ky
            T[6, j] = T[6, j] + wgt * kr
            T[7, j] = T[7, j] + wgt * ks
    c6 = dt / 6.0
    for j in range(n):
        S[R_V, j] += c6 * T[4, j]
        S[R_Y, j] += c6 * T[5, j]
        S[R_RHO, j] += c6 * T[6, j]
        S[R_S, j] += c6 * T[7, j]


@njit(cache=True, error_model="numpy", **_INNER)
def _step_dmp_all(S, W, CH, Q, P, dt, ya, coupled, method, T, B):
    """dmp step, stage-major (see :func:`_step_cp_all`)."""
    n = S.shape[1]
    gp = _gains(P)
    if method == EULER:
        for j in range(n):
            z, y, x = S[R_V, j], S[R_Y, j], S[R_RHO, j]
            e = (ya[j] - S[R_START, j] - y) if coupled else 0.0
            kz, ky, kx = _dmp_rhs1(z, y, x, S[R_F, j], S[R_G, j], S[R_AMP, j], e, gp, S[R_U, j])
            S[R_V, j] = z + dt * kz
            S[R_Y, j] = y + dt * ky
            S[R_RHO, j] = x + dt * kx
        return
    for j in range(n):
        z, y, x = S[R_V, j], S[R_Y, j], S[R_RHO, j]
        e = (ya[j] - S[R_START, j] - y) if coupled else 0.0
        kz, ky, kx = _dmp_rhs1(z, y, x, S[R_F, j], S[R_G, j], S[R_AMP, j], e, gp, S[R_U, j])
        T[0, j] = kz
        T[1, j] = ky
        T[2, j] = kx
        T[4, j] = kz
        T[5, j] = ky
        T[6, j] = kx
    h = 0.5 * dt
    for m in range(3):
        c = h if m < 2 else dt
        wgt = 2.0 if m < 2 else 1.0
        for j in range(n):
            T[_T_PH, j] = S[R_RHO, j] + c * T[2, j]
        _basis_f_all(T, W, CH, Q, m, B)
        for j in range(n):
            y2 = S[R_Y, j] + c * T[1, j]
            e = (ya[j] - S[R_START, j] - y2) if coupled else 0.0
            kz, ky, kx = _dmp_rhs1(
                S[R_V, j] + c * T[0, j], y2, T[_T_PH, j], T[_T_F, j], S[R_G, j], S[R_AMP, j], e, gp,
                S[R_U, j],
            )
            T[0, j] = kz
            T[1, j] = ky
            T[2, j] = kx
            T[4, j] = T[4, j] + wgt * kz
            T[5, j] = T[5, j] + wgt * ky
            T[6, j] = T[6, j] + wgt * kx
    c6 = dt / 6.0
    for j in range(n):
        S[R_V, j] += c6 * T[4, j]
        S[R_Y, j] += c6 * T[5, j]
        S[R_RHO, j] += c6 * T[6, j]


def _rebound(disp, name: str, **callees):
    """The compiled function ``disp`` again, under its own ``name`` (numba keys its cache
    files on the name), with the module globals ``callees`` replaced: the same code, calling
    other compiled functions (or reading other constants)."""
    f = disp.py_func
    g = pytypes.FunctionType(f.__code__, {**f.__globals__, **callees}, name, f.__defaults__,
                             f.__closure__)
    g.__qualname__, g.__doc__, g.__module__ = name, f.__doc__, f.__module__
    options = {k: v for k, v in disp.targetoptions.items() if k != "nopython"}
    return njit(cache=True, **options)(g)


# The narrow variants, for policies of fewer than UNION_MIN_DOFS DOFs: the same code without
# the union path (see _UNION), so that their first compile does not pay for it.
_basis_dofs_narrow = _rebound(_basis_dofs, "_basis_dofs_narrow", _UNION=False)
_basis_f_all_narrow = _rebound(_basis_f_all, "_basis_f_all_narrow",
                               _basis_dofs=_basis_dofs_narrow)
_step_cp_all_narrow = _rebound(_step_cp_all, "_step_cp_all_narrow",
                               _basis_f_all=_basis_f_all_narrow)
_step_dmp_all_narrow = _rebound(_step_dmp_all, "_step_dmp_all_narrow",
                                _basis_f_all=_basis_f_all_narrow)


def wide(n_dof: int) -> int:
    """1 when a policy of n_dof DOFs steps with the wide variants (the union path), else 0."""
    return 1 if n_dof >= UNION_MIN_DOFS else 0


#: Names of the kind codes, for the names of the compiled variants.
KIND_NAMES = ("cp2001", "dmp")


def _variant(py_func, name: str, **options):
    """A compiled, cached variant of the closure ``py_func`` under its own name (numba keys
    its cache files on the name, and a closure's cache entries on the pickles of its
    variables). The variables must be ints: numba compiles them as constants, and their
    pickles are the same in every process (a dispatcher's is not: its cache would never hit)."""
    cells = py_func.__closure__ or ()
    if not all(type(c.cell_contents) is int for c in cells):
        raise TypeError(f"{name}: a compiled variant may close over ints only")
    py_func.__name__ = py_func.__qualname__ = name
    return njit(cache=True, error_model="numpy", **options)(py_func)


def _make_outputs(kind: int, wide: int):
    def outputs(S, W, CH, Q, P, ya, coupled, B):
        """The output rows of every DOF. A phase shared by every DOF fills slot 3 once; the
        DOFs' sums then run basis-outer, DOF-inner (each in the order of a single DOF's sum, so
        the values are the same); distinct phases go through :func:`_basis_dofs`. B: the basis
        scratch (see :func:`_basis_dofs`). One compiled copy per kind (a constant here), for
        both couplings: this runs once per step, its DOF loop is not where the time goes."""
        n = S.shape[1]
        if n == 0:
            return
        r = R_S if kind == 0 else R_RHO
        shared = _row_equal(S, r)
        sx = 0.0
        if not shared:
            # with_df a run-time True: the stages' calls (False) share its compiled version
            if wide:
                _basis_dofs(S[r], W, CH, B, n >= 0, S[R_F], S[R_DF])
            else:
                _basis_dofs_narrow(S[r], W, CH, B, n >= 0, S[R_F], S[R_DF])
        else:
            s = S[r, 0]
            if Q[3, 0] != s:
                _fill_slot(s, CH, Q, n - n + 3, n >= 0)  # slot 3, with df: run-time values
            N = CH.shape[1]
            i0, i1 = int(Q[3, 2 + 2 * N]), int(Q[3, 3 + 2 * N])
            sx = Q[3, 1 + 2 * N]
            for j in range(n):
                S[R_F, j] = 0.0
                S[R_DF, j] = 0.0
            for i in range(i0, i1):
                p = Q[3, 1 + i]
                c = Q[3, 1 + N + i]
                for j in range(n):
                    w = W[j, i]
                    S[R_F, j] += p * w
                    S[R_DF, j] += c * w
        _outputs_rows(kind, S, P, ya, coupled, sx, shared)

    return _variant(outputs, f"outputs_{KIND_NAMES[kind]}{'' if wide else '_narrow'}",
                    **_NO_RC)


#: The stepper of each (kind code, wide).
STEPPERS = {(0, 1): _step_cp_all, (1, 1): _step_dmp_all,
            (0, 0): _step_cp_all_narrow, (1, 0): _step_dmp_all_narrow}
#: The compiled outputs of each (kind code, wide): ``outputs(S, W, CH, Q, P, ya, coupled, B)``
#: (coupled a run-time int; B the basis scratch, at least n_dof (n_basis + 2) floats).
_OUTPUTS = {(k, w): _make_outputs(k, w) for k in (0, 1) for w in (0, 1)}
_outputs_cp2001, _outputs_dmp = _OUTPUTS[0, 1], _OUTPUTS[1, 1]
_outputs_cp2001_narrow, _outputs_dmp_narrow = _OUTPUTS[0, 0], _OUTPUTS[1, 0]


@intrinsic
def _call_at(typingctx, addr, args):
    """Call the numba-compiled function (returning None) at address ``addr`` with the tuple
    ``args``, as numba calls a compiled callee, its errors passed on. The callee is not linked
    into the caller: numba re-optimises and re-emits every linked callee in every caller, which
    made the step's code most of a first run's compile, once in each kernel that embeds it.
    The address must be of the callee compiled for these argument types
    (:func:`step_addresses`): nothing checks it here. (Array flags and literal ints do not
    change how numba passes an argument, only an array's ndim and dtype do.)"""
    if not isinstance(addr, types.Integer) or not isinstance(args, types.BaseTuple):
        return None

    def codegen(context, builder, signature, llargs):
        argtys = list(args.types)
        vals = cgutils.unpack_tuple(builder, llargs[1], len(argtys))
        fnty = context.call_conv.get_function_type(types.none, argtys)
        fn = builder.inttoptr(llargs[0], fnty.as_pointer())
        status, _ = context.call_conv.call_function(builder, fn, types.none, argtys, vals)
        with cgutils.if_unlikely(builder, status.is_error):
            context.call_conv.return_status_propagate(builder, status)
        return context.get_dummy_value()

    return types.none(addr, args), codegen


_ADDRESSES: dict = {}


def _address(disp, sig: tuple) -> int:
    """Address of ``disp`` compiled for ``sig`` (compiled, or loaded from the cache, once)."""
    key = (disp, sig)
    if key not in _ADDRESSES:
        disp.compile(sig)
        cres = disp.overloads[sig]
        _ADDRESSES[key] = cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)
    return _ADDRESSES[key]


def step_addresses(kind: int, coupled, S, W, CH, Q, P, ya) -> tuple[int, int]:
    """(stepper, outputs): the addresses of the compiled stepper of ``kind`` and ``coupled``
    and of the outputs of ``kind``, for the argument types :func:`_step_body` calls them with
    when its arrays are S, W, CH, Q, P (the policy's) and an actual position of ya's type (an
    array, or its numba type). The scratch views of Q it makes are C-contiguous like Q."""
    arrays = (S, W, CH, Q, P)
    for a in arrays:
        if not (a.dtype == np.float64 and a.flags.c_contiguous):
            raise ValueError("step_addresses: the policy arrays must be C-contiguous float64")
    ts = tuple(typeof(a) for a in arrays)
    t_ya = ya if isinstance(ya, types.Array) else typeof(ya)
    if not (t_ya.ndim == 1 and t_ya.layout == "C" and t_ya.dtype == types.float64):
        raise ValueError("step_addresses: ya must be a C-contiguous float64 vector")
    T = ts[3].copy(ndim=2, layout="C")  # Q's views: its RK4 rows and its basis scratch
    B = ts[3].copy(ndim=1, layout="C")
    c = 1 if coupled else 0
    key = int(kind), wide(S.shape[1])
    fs = _address(STEPPERS[key], (*ts, types.float64, t_ya, types.literal(c), types.int64, T, B))
    fo = _address(_OUTPUTS[key], (*ts, t_ya, types.int64, B))
    return fs, fo


@njit(cache=True, error_model="numpy", inline="always")
def _step_body(kind, S, W, CH, Q, P, dt, ya, coupled, method, via, fs, fo, wide=1):
    """Advance the packed state S by dt in place and write the outputs (see the module
    docstring). Returns 0, or 1 without touching S when a coupled ``ya`` holds NaN or inf.

    Stage-major: each integrator stage is one loop over the DOFs, so the DOFs' dependency
    chains overlap. DOFs that share a phase (uncoupled) share one fill of the basis terms;
    otherwise the exponentials of all DOFs run in one vectorised loop (:func:`_basis_dofs`).

    The scratch (the RK4 rows and the basis scratch) is rows 4... of Q (:func:`new_cache`
    with n_dof), not an allocation: so the step compiles without reference counting, which
    its views and helpers would otherwise pay per stage.

    kind, coupled and via are constants where this is inlined (:func:`step_kernel`'s variants,
    the rollouts, the loop's tick kernels): numba drops the other kind's code before typing,
    and the steppers compile for that coupling alone (as a run-time value it makes the DOF
    loops several times slower). So a run compiles the steppers it uses and nothing else.
    The stepper and the outputs are calls, not inlined: numba's inlining copies the callee's
    IR per call site (seconds for the steppers). With via = 1 they are called at the addresses
    fs, fo (:func:`step_addresses`) rather than linked in, so that the kernels that hold this
    (the rollout, the tick) do not optimise and emit their code again; LLVM did not inline
    them into the kernels anyway, so the step runs the same code either way."""
    n = S.shape[1]
    if coupled:
        for j in range(n):
            if not math.isfinite(ya[j]):
                return 1
    # the scratch, in Q: the RK4 rows, and the basis scratch unless every stage will share
    # one phase (uncoupled, and the phase rows equal across DOFs)
    nt = _T_ROWS * n if method == RK4 else 0
    shared = (not coupled and n > 0 and _row_equal(S, R_RHO)
              and (kind != 0 or _row_equal(S, R_S)))
    nb = 0 if shared else n * (CH.shape[1] + 2)
    w = Q.shape[1]
    if (Q.shape[0] - 4) * w < nt + nb:
        raise ValueError("step_numba: Q has no room for the step's scratch; make it with "
                         "new_cache(n_basis, n_dof)")
    buf = Q.reshape(Q.shape[0] * w)[4 * w:4 * w + nt + nb]
    T = buf[:nt].reshape((_T_ROWS, nt // _T_ROWS))
    B = buf[nt:]
    # a dt too long for the plan's fastest mode is split into equal sub-steps (one, h = dt,
    # at every rate the shipped scenarios use)
    n_sub = _n_substeps(kind, P, dt, coupled)
    h = dt / n_sub
    # the outputs after every sub-step give the next one its f at the current phase, and
    # the last the result
    for _m in range(n_sub):
        if via:  # the stepper and the outputs at their addresses fs, fo (see _call_at)
            _call_at(fs, (S, W, CH, Q, P, h, ya, coupled, method, T, B))
            _call_at(fo, (S, W, CH, Q, P, ya, n - n + coupled, B))  # a run-time coupled
        elif kind == 0 and wide:
            _step_cp_all(S, W, CH, Q, P, h, ya, coupled, method, T, B)
            _outputs_cp2001(S, W, CH, Q, P, ya, n - n + coupled, B)
        elif kind == 0:
            _step_cp_all_narrow(S, W, CH, Q, P, h, ya, coupled, method, T, B)
            _outputs_cp2001_narrow(S, W, CH, Q, P, ya, n - n + coupled, B)
        elif wide:
            _step_dmp_all(S, W, CH, Q, P, h, ya, coupled, method, T, B)
            _outputs_dmp(S, W, CH, Q, P, ya, n - n + coupled, B)
        else:
            _step_dmp_all_narrow(S, W, CH, Q, P, h, ya, coupled, method, T, B)
            _outputs_dmp_narrow(S, W, CH, Q, P, ya, n - n + coupled, B)
    return 0


def _make_step(kind: int, coupled: int, wide: int):
    def step(S, W, CH, Q, P, dt, ya, method):
        return _step_body(kind, S, W, CH, Q, P, dt, ya, coupled, method, 0, 0, 0, wide)

    return _variant(step, f"step_{KIND_NAMES[kind]}_{'coupled' if coupled else 'free'}"
                    f"{'' if wide else '_narrow'}", **_NO_RC)


_COUPLINGS = (0, 1)
#: The compiled step of each (kind, coupled, wide): ``step(S, W, CH, Q, P, dt, ya, method)``.
#: Each compiles on its first call, for its kind, coupling and width alone (a first run waits
#: for the variants it uses only).
_STEPS = {(k, c, w): _make_step(k, c, w) for k in range(len(KIND_NAMES)) for c in _COUPLINGS
          for w in (0, 1)}


def _make_rollout(kind: int):
    def rollout(S, W, CH, Q, P, dt, n_steps, method, ya, B, fs, fo, Y, YD, YDD, R, SS):
        """Uncoupled batch rollout: fill the (n_steps + 1, n_dof) outputs; row 0 is the start.
        Steps as the uncoupled online step does (:func:`_step_body`, the same values). ya: the
        (n_dof,) actual position (never read, uncoupled); B: the outputs' basis scratch; fs, fo:
        :func:`step_addresses` (the stepper and outputs are called there, not linked in).
        Allocates nothing, so it compiles without reference counting (see _NO_RC)."""
        n = S.shape[1]
        _call_at(fo, (S, W, CH, Q, P, ya, n - n, B))  # a run-time coupled: outputs has one copy
        for i in range(n_steps + 1):
            if i > 0:
                _step_body(kind, S, W, CH, Q, P, dt, ya, 0, method, 1, fs, fo)
            for j in range(n):
                Y[i, j] = S[R_OY, j]
                YD[i, j] = S[R_OYD, j]
                YDD[i, j] = S[R_OYDD, j]
                if kind == 0:
                    R[i, j] = S[R_RHO, j]
                    SS[i, j] = S[R_S, j]
                else:
                    R[i, j] = 1.0 - S[R_RHO, j]
                    SS[i, j] = S[R_RHO, j]

    return _variant(rollout, f"rollout_{KIND_NAMES[kind]}", **_NO_RC)


#: The compiled uncoupled rollout of each kind (see :func:`rollout_numba`).
_ROLLOUTS = tuple(_make_rollout(k) for k in range(len(KIND_NAMES)))


def step_kernel(kind: int, coupled, n_dof: int) -> Any:
    """The compiled step of one kind (0 cp2001, 1 dmp) and coupling for n_dof DOFs (the wide
    or the narrow variant, see :func:`wide`; :func:`step_numba`)."""
    return _STEPS[int(kind), 1 if coupled else 0, wide(n_dof)]


def rollout_kernel(kind: int) -> Any:
    """The compiled rollout of one kind (see :func:`rollout_numba`)."""
    return _ROLLOUTS[int(kind)]


def outputs_numba(kind, S, W, CH, Q, P, ya, coupled) -> None:
    """Evaluate f, df at the current phase and the output rows, in place (after a reset): the
    compiled outputs of ``kind``, its basis scratch allocated here (once per reset, not per
    step)."""
    _OUTPUTS[int(kind), wide(S.shape[1])](S, W, CH, Q, P, ya, 1 if coupled else 0,
                                          np.empty(S.shape[1] * (CH.shape[1] + 2)))


def step_numba(kind, S, W, CH, Q, P, dt, ya, coupled, method) -> int:
    """Advance the packed state S by dt in place and write the outputs (see module docstring
    and :func:`_step_body`): the compiled variant of ``kind`` and ``coupled``
    (:func:`step_kernel`; callers that step often hold the variant itself)."""
    return step_kernel(kind, coupled, S.shape[1])(S, W, CH, Q, P, dt, ya, method)


def rollout_numba(kind, S, W, CH, Q, P, dt, n_steps, method, Y, YD, YDD, R, SS) -> None:
    """Uncoupled batch rollout: fill the (n_steps + 1, n_dof) outputs; row 0 is the start (the
    compiled variant of ``kind``, :func:`rollout_kernel`)."""
    n = S.shape[1]
    ya = np.zeros(n)
    fs, fo = step_addresses(kind, 0, S, W, CH, Q, P, ya)
    rollout_kernel(kind)(S, W, CH, Q, P, dt, n_steps, method, ya,
                         np.empty(n * (CH.shape[1] + 2)), fs, fo, Y, YD, YDD, R, SS)


# The fit kernels write into arrays their Python wrappers allocate: a kernel that allocates
# compiles numba's np.zeros / np.full as well, a third of its compile on a first run.
def velocity_from_demo_numba(t, y, g, a_v, beta):
    """Numba twin of :func:`velocity_from_demo_numpy`."""
    v = np.zeros(y.shape)
    _velocity_from_demo_into(t, y, g, float(a_v), float(beta), v)
    return v


@njit(cache=True, error_model="numpy", **_NO_RC)
def _velocity_from_demo_into(t, y, g, a_v, beta, v):
    T, n = y.shape
    for k in range(T - 1):
        h = t[k + 1] - t[k]
        E = math.exp(-a_v * h)
        c2 = h - (1.0 - E) / a_v
        for j in range(n):
            m = (y[k + 1, j] - y[k, j]) / h
            v[k + 1, j] = E * v[k, j] + beta * (g[j] - y[k, j]) * (1.0 - E) - beta * m * c2


def rls_numba(psi, u, target, lam, p0, w_fixed, min_weight):
    """Numba twin of :func:`rls_numpy`."""
    W = np.zeros((u.shape[1], psi.shape[1]))
    Pm = np.full(W.shape, float(p0))
    _rls_into(psi, u, target, float(lam), w_fixed, float(min_weight), W, Pm)
    return W


@njit(cache=True, error_model="numpy", **_NO_RC)
def _rls_into(psi, u, target, lam, w_fixed, min_weight, W, Pm):
    T, N = psi.shape
    n = u.shape[1]
    for k in range(T):
        for j in range(n):
            uk = u[k, j]
            for i in range(N):
                ps = psi[k, i]
                if w_fixed[i] or ps * uk * uk < min_weight:
                    continue
                p = Pm[j, i]
                p = p / (lam + ps * uk * uk * p)
                Pm[j, i] = p
                W[j, i] = W[j, i] + ps * p * uk * (target[k, j] - W[j, i] * uk)
