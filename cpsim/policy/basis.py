"""Phase solutions and basis placement for both policy kinds.

cp2001: with the normalised progress rho = r / g, the unperturbed phase of eq. (4) is
rho(t) = 1 - exp(-alpha_r t) and s solves s' = alpha_s (-s + (1 - s) b (1 - rho)^2), which does
not depend on g. s rises quickly from 0 to a peak near b / (1 + b) and then decays to 0. The
centres are placed equally spaced *in time* along that decay, from c_N (0.92) down to c_1
(0.2), by tabulating s(t) once (RK4, fine step) and inverting it. A time-scaled phase is the
same curve at k t (k the time scale), so one table serves every policy.

dmp: x(t) = exp(-alpha_x t); centres equally spaced in time over [0, 1] (unscaled).

Widths: sigma_i = width * (local centre spacing), the spacing being the mean of the gaps to
the neighbours (one-sided at the ends).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

#: Step of the tabulated unscaled cp2001 phase [s at time scale 1].
_TABLE_DT = 1e-3
#: End of the table [s at time scale 1]; s < 1e-12 long before.
_TABLE_END = 25.0


def cp2001_s0(phase: str, b: float) -> float:
    """Initial s of a cp2001 phase: 0 in the paper's form, b / (1 + b) in the smooth one.

    b / (1 + b) is the fixed point of eq. (4) at rho = 0, so there s' = 0 and s starts on its
    decaying branch: the paper's s instead rises from 0 to ~0.92 in ~0.1 s (unscaled), sweeping
    every basis while v is already nonzero, which spikes the planned acceleration at onset."""
    if phase == "paper":
        return 0.0
    if phase == "smooth":
        return b / (1.0 + b)
    raise ValueError(f"unknown phase {phase!r}")


@lru_cache(maxsize=8)
def cp2001_phase_table(alpha_r: float, alpha_s: float, b: float,
                       s0: float = 0.0) -> tuple[np.ndarray, ...]:
    """Tabulated unscaled s(t) and s'(t) of eq. (4) (time scale 1) from s(0) = s0:
    (t, s, ds), each (M,)."""
    n = int(round(_TABLE_END / _TABLE_DT))
    t = np.arange(n + 1) * _TABLE_DT
    s = np.zeros(n + 1)
    s[0] = s0

    def rhs(tt: float, ss: float) -> float:
        q = np.exp(-alpha_r * tt)
        return alpha_s * (-ss + (1.0 - ss) * b * q * q)

    h = _TABLE_DT
    x = s0
    for i in range(n):
        tt = t[i]
        k1 = rhs(tt, x)
        k2 = rhs(tt + 0.5 * h, x + 0.5 * h * k1)
        k3 = rhs(tt + 0.5 * h, x + 0.5 * h * k2)
        k4 = rhs(tt + h, x + h * k3)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        s[i + 1] = x
    q = np.exp(-alpha_r * t)
    ds = alpha_s * (-s + (1.0 - s) * b * q * q)
    for a in (t, s, ds):
        a.flags.writeable = False
    return t, s, ds


def cp2001_phase(tk: np.ndarray, alpha_r: float, alpha_s: float, b: float,
                 s0: float = 0.0) -> np.ndarray:
    """Unperturbed s at scaled times tk = k t (cubic Hermite on the table). tk: (T,) -> (T,)."""
    t, s, ds = cp2001_phase_table(alpha_r, alpha_s, b, s0)
    tk = np.clip(np.asarray(tk, dtype=float), 0.0, t[-1] - _TABLE_DT)
    i = np.minimum((tk / _TABLE_DT).astype(np.int64), len(t) - 2)
    u = (tk - t[i]) / _TABLE_DT
    h00 = (1 + 2 * u) * (1 - u) ** 2
    h10 = u * (1 - u) ** 2
    h01 = u * u * (3 - 2 * u)
    h11 = u * u * (u - 1)
    return h00 * s[i] + h10 * _TABLE_DT * ds[i] + h01 * s[i + 1] + h11 * _TABLE_DT * ds[i + 1]


@lru_cache(maxsize=64)
def cp2001_decay_time(value: float, alpha_r: float, alpha_s: float, b: float,
                      s0: float = 0.0) -> float:
    """Unscaled time at which s, past its peak, falls to ``value`` (clamped to the peak)."""
    t, s, _ = cp2001_phase_table(alpha_r, alpha_s, b, s0)
    ip = int(np.argmax(s))
    if value >= s[ip]:
        return float(t[ip])
    tail_t, tail_s = t[ip:], s[ip:]
    # tail_s is decreasing: interpolate t against reversed s, then polish with Newton.
    tt = float(np.interp(value, tail_s[::-1], tail_t[::-1]))
    for _ in range(3):
        sv = float(cp2001_phase(np.array([tt]), alpha_r, alpha_s, b, s0)[0])
        q = np.exp(-alpha_r * tt)
        d = alpha_s * (-sv + (1 - sv) * b * q * q)
        tt -= (sv - value) / d
    return tt


def _widths(c: np.ndarray, width: float) -> np.ndarray:
    gaps = np.abs(np.diff(c))
    if len(c) == 1:
        return np.array([width])
    spacing = np.empty(len(c))
    spacing[0], spacing[-1] = gaps[0], gaps[-1]
    spacing[1:-1] = 0.5 * (gaps[:-1] + gaps[1:])
    return width * spacing


def cp2001_basis(
    n_basis: int, alpha_r: float, alpha_s: float, b: float, c_first: float = 0.2,
    c_last: float = 0.92, width: float = 1.0, s0: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Centres (ascending, c_1 = c_first ... c_N = min(c_last, peak)) and widths sigma, (N,)."""
    t_last = cp2001_decay_time(c_last, alpha_r, alpha_s, b, s0)
    t_first = cp2001_decay_time(c_first, alpha_r, alpha_s, b, s0)
    times = np.linspace(t_first, t_last, n_basis)
    c = cp2001_phase(times, alpha_r, alpha_s, b, s0)
    c[0] = c_first
    return c, _widths(c, width)


def dmp_basis(n_basis: int, alpha_x: float, width: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Centres x = exp(-alpha_x t_i), t_i equally spaced in [0, 1] (ascending), and widths."""
    c = np.exp(-alpha_x * np.linspace(1.0, 0.0, n_basis))
    return c, _widths(c, width)
