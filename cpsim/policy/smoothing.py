"""Position, velocity and acceleration of a demo by Gaussian-weighted local polynomial fits.

The fit targets of both kinds use derivatives of the demo (cp2001 the velocity, dmp also the
acceleration). Finite differences of a recording amplify its noise: at 100 Hz a 0.3 mrad
noise with 12-bit quantisation gives accelerations of ~15 rad/s^2 where the movement has 4,
and the fitted plan reproduces them as spikes. A local polynomial fit over a window sigma
comparable to the basis' own time resolution removes what no basis could represent anyway
and needs no even sampling or padding at the ends.
"""

from __future__ import annotations

import numpy as np

#: Samples further than this many sigma from the fit point are left out.
_SUPPORT = 4.0
#: Rows solved per batch (bounds the scratch memory to a few MB).
_CHUNK = 2048


def local_poly(t: np.ndarray, y: np.ndarray, sigma: float,
               degree: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(y, y', y'') at every sample of t (T,) for y (T, n), each (T, n), from the weighted
    least-squares polynomial of ``degree`` (>= 2) through the samples within 4 sigma (weights
    exp(-d^2 / 2 sigma^2)).

    Degree 4: with symmetric weights the odd powers drop out of the even derivatives, so y''
    is exact on quintics (a minimum-jerk demo) away from the ends, where a quadratic is
    biased by sigma^2 times the fourth derivative. sigma [s] must be at least the largest
    sample spacing."""
    T = t.shape[0]
    p = degree + 1
    lo = np.searchsorted(t, t - _SUPPORT * sigma, side="left")
    hi = np.searchsorted(t, t + _SUPPORT * sigma, side="right")
    m = int((hi - lo).max())
    out = [np.empty_like(y) for _ in range(3)]
    for a in range(0, T, _CHUNK):
        i = np.arange(a, min(T, a + _CHUNK))
        j = lo[i, None] + np.arange(m)[None, :]
        valid = j < hi[i, None]
        j = np.minimum(j, T - 1)
        d = (t[j] - t[i, None]) / sigma  # in units of sigma: a well-conditioned system
        w = np.where(valid, np.exp(-0.5 * d * d), 0.0)
        # weighted powers w d^k, k = 0 .. 2 degree, by repeated products (no pow)
        pw = np.empty((2 * p - 1,) + d.shape)
        pw[0] = w
        for k in range(1, 2 * p - 1):
            pw[k] = pw[k - 1] * d
        mom = pw.sum(axis=2).T  # (B, 2p - 1)
        A = np.stack([mom[:, r:r + p] for r in range(p)], axis=1)  # (B, p, p)
        rhs = np.matmul(pw[:p].transpose(1, 0, 2), y[j])  # (B, p, n)
        coef = np.linalg.solve(A, rhs)  # (B, p, n), in powers of d / sigma
        out[0][i] = coef[:, 0]
        out[1][i] = coef[:, 1] / sigma
        out[2][i] = 2.0 * coef[:, 2] / sigma**2
    return out[0], out[1], out[2]


def demo_derivatives(t: np.ndarray, y: np.ndarray, sigma: float,
                     degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(y, y', y'') of a demo for the smooth form's fit: :func:`local_poly` with ``sigma`` [s]
    (each kind sets it from its basis' time spacing), at least the largest sample spacing."""
    return local_poly(t, y, max(sigma, float(np.diff(t).max())), degree)
