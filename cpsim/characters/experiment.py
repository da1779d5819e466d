"""Fitting drawn characters and recognising them by the correlation of their weights (ref. [8]).

- :func:`prepare`: low-pass the pen positions (zero-phase Butterworth, FILTER_HZ: the fits
  differentiate twice, and tablet noise would otherwise set the weights) and cut the rest
  before the pen moves and after it stops (speed below TRIM_SPEED_FRACTION of its peak), so
  that the phase of every fit starts with the stroke.
- :func:`fit_sample`: one policy per sample, both pen coordinates as DOFs (``cpsim.fit``).
- :func:`shape_weights`: what a shape-only comparison should compare. A weight multiplies an
  input: dmp's forcing term is sum(Psi w)/sum(Psi) x (g - y0), cp2001's p = w v with v
  proportional to g - y0. So a raw weight is per unit of goal (when a letter starts and ends
  near the same x, as O, U, V, K, g - y0 is small and the weights huge, their sign set by a
  few tenths of a millimetre) and per unit of phase (dmp's late bases act at x ~ 0.02, so
  their weights are 50 times the forcing they make, and noise there dominates the vector).
  We compare each weight times the mean input it multiplies (Psi-weighted over the demo's
  duration: x (g - y0) for dmp, v for cp2001), i.e. the forcing each basis contributes, in
  pen units; the correlation's normalisation then removes the letter's size.
- :func:`correlations`: w_a . w_b / (|w_a| |w_b|) of those vectors (the paper's formula);
  variants: ``"amplitude"`` (weights x g - y0 only) and ``"raw"`` (the weights as fitted).
- :func:`loo`: leave-one-out, each sample goes to the letter whose other samples have the
  highest mean correlation with it.
- :func:`reproduction_error`: rollout against the demo, RMS / range per DOF.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.signal import butter, filtfilt

from cpsim.characters.dataset import CharacterSet
from cpsim.errors import FitWarning, InputError
from cpsim.policy import Policy, fit

#: The policy kinds compared.
KINDS: tuple[str, ...] = ("cp2001", "dmp")
#: Basis functions per DOF and the fit method (the paper's).
N_BASIS, METHOD = 25, "rls"
#: Low-pass cut-off applied before fitting [Hz] (2nd order Butterworth, forward-backward).
FILTER_HZ: float = 10.0
#: Pen speed below this fraction of its peak counts as rest (see :func:`prepare`).
TRIM_SPEED_FRACTION: float = 0.02
#: Samples kept on each side of the moving part by :func:`prepare`.
TRIM_MARGIN: int = 2
#: Rollout step [s]; outputs taken at the samples.
ROLLOUT_DT_S: float = 1e-3
#: Step of the online run that measures the inputs of the weights [s].
INPUT_DT_S: float = 2e-3
#: A sample's fit is flagged when a DOF's reproduction error exceeds this (RMS / range).
WEAK_FIT_NRMSE: float = 0.05
#: Feature variants of :func:`correlations` (the first is the headline).
VARIANTS: tuple[str, ...] = ("forcing", "amplitude", "raw")


def _moving_part(t: np.ndarray, y: np.ndarray) -> tuple[slice, np.ndarray]:
    """The slice of the moving part of a demo and the low-passed positions (all samples)."""
    if len(t) < 2 * TRIM_MARGIN + 4:
        return slice(0, len(t)), y
    rate = (len(t) - 1) / (t[-1] - t[0])
    if FILTER_HZ < 0.5 * rate and len(t) > 9:
        y = filtfilt(*butter(2, FILTER_HZ / (0.5 * rate)), y, axis=0)
    speed = np.linalg.norm(np.gradient(y, t, axis=0), axis=1)
    moving = np.flatnonzero(speed > TRIM_SPEED_FRACTION * speed.max())
    if moving.size == 0:
        return slice(0, len(t)), y
    return slice(max(int(moving[0]) - TRIM_MARGIN, 0),
                 min(int(moving[-1]) + TRIM_MARGIN + 1, len(t))), y


def prepare(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The low-passed moving part of a demo (TRIM_MARGIN samples of rest each side), time
    from 0. Demos too short to filter are only trimmed."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    sl, yf = _moving_part(t, y)
    return t[sl] - t[sl][0], yf[sl]


def recording_window(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The unfiltered recording over the samples :func:`prepare` keeps."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    return y[_moving_part(t, y)[0]]


#: Policy form of the character fits: the paper's. The smooth form (the default, for plans a
#: servo tracks) estimates the demo's derivatives over a window of basis spacings, which rounds
#: the corners of multi-stroke letters: dmp fits 1.63 % of range on average against 0.54 %
#: (seed 0, 260 samples; 12 % of them within 0.5 % against 48 %).
FORM = "paper"


def fit_sample(t: np.ndarray, y: np.ndarray, kind: str) -> Policy:
    """The policy of one (prepared) demo; InputError when the kind cannot represent it (cp2001
    and a coordinate whose start equals its goal, the paper's footnote 1). Its FitWarning is
    not raised: the report lists every sample fitted worse than 5 % (``Policy.fit_error``
    holds the same measure)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FitWarning)
        return fit(t, y, n_basis=N_BASIS, method=METHOD, kind=kind, form=FORM)


def try_fit(t: np.ndarray, y: np.ndarray, kind: str) -> tuple[Policy | None, str]:
    """:func:`fit_sample`, or (None, the reason) when the kind refuses the demo."""
    try:
        return fit_sample(t, y, kind), ""
    except InputError as e:
        return None, str(e)


def amplitude(pol: Policy) -> np.ndarray:
    """(n_dof,) the factor a DOF's weights are per unit of: dmp's forcing amplitude, cp2001's
    g - y0."""
    amp = getattr(pol, "amplitude", None)
    return np.asarray(amp if amp is not None else pol.goal - pol.start, float)


def basis_inputs(pol: Policy) -> np.ndarray:
    """(n_dof, n_basis) the Psi-weighted mean, over the demo's duration, of the input each
    weight multiplies (cp2001: v; dmp: x (g - y0)), from an online run of the policy."""
    n = max(int(round(pol.duration * pol.fit_time_scale / pol.time_scale / INPUT_DT_S)), 1)
    c, w = np.asarray(pol.centers), np.asarray(pol.widths)
    amp = amplitude(pol)
    num = np.zeros((pol.n_dof, pol.n_basis))
    den = np.zeros(pol.n_basis)
    pol.reset()
    for _ in range(n):
        pol.step(INPUT_DT_S)
        phase = pol.phase()[1]
        u = pol.state()[0] if pol.kind == "cp2001" else phase * amp
        psi = np.exp(-0.5 * (phase[:, None] - c[None, :]) ** 2 / w[None, :] ** 2)
        num += psi * u[:, None]
        den += psi.mean(axis=0)
    pol.reset()
    return num / np.maximum(den, 1e-300)[None, :]


def shape_weights(pol: Policy, variant: str = "forcing") -> np.ndarray:
    """(n_dof * n_basis,) the weights prepared for a shape-only comparison (module docstring):
    "forcing" (x :func:`basis_inputs`), "amplitude" (x g - y0) or "raw"."""
    W = np.asarray(pol.weights, float)
    if variant == "forcing":
        return (W * basis_inputs(pol)).ravel()
    if variant == "amplitude":
        return (W * amplitude(pol)[:, None]).ravel()
    if variant == "raw":
        return W.ravel()
    raise InputError(f"unknown weight variant {variant!r}; valid: {', '.join(VARIANTS)}")


def correlations(features: Sequence[np.ndarray]) -> np.ndarray:
    """(n, n) w_a . w_b / (|w_a| |w_b|) of the feature vectors (:func:`shape_weights`)."""
    W = np.array(features, float)
    n = np.linalg.norm(W, axis=1, keepdims=True)
    U = W / np.where(n > 0, n, 1.0)
    return U @ U.T


def loo(C: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Leave-one-out prediction (n,): for each sample the label whose other samples have the
    highest mean correlation with it."""
    labels = np.asarray(labels)
    classes = np.unique(labels)
    n = len(labels)
    pred = np.empty(n, labels.dtype)
    for k in range(n):
        best, best_s = classes[0], -np.inf
        for c in classes:
            m = labels == c
            m[k] = False
            if m.any() and (s := float(C[k, m].mean())) > best_s:
                best, best_s = c, s
        pred[k] = best
    return pred


def rollout_at(pol: Policy, t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The policy's own rollout (start and goal from the demo) at the demo's samples."""
    dt_rec = float(t[1] - t[0])
    sub = max(int(round(dt_rec / ROLLOUT_DT_S)), 1)
    ro = pol.rollout(dt=dt_rec / sub, duration=float(t[-1] - t[0]), start=pol.start,
                     goal=pol.goal)
    yi = ro.y[::sub][: len(t)]
    if len(yi) < len(t):  # an uneven sampling: interpolate
        yi = np.column_stack([np.interp(t - t[0], ro.t, ro.y[:, j]) for j in range(y.shape[1])])
    return yi


def reproduction_error(pol: Policy, t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(n_dof,) RMS(rollout - y) / (max - min of y) per DOF; the rollout goes from the fitted
    start to the fitted goal, at the samples t (y: the demo, or the recording over it)."""
    rng = np.ptp(y, axis=0)
    return np.sqrt(((rollout_at(pol, t, y) - y) ** 2).mean(axis=0)) / np.where(rng > 0, rng, 1.0)


@dataclass
class KindResult:
    """Everything computed for one policy kind. A sample the kind refused to fit has policy
    None, NaN errors, prediction -1 (counted as wrong) and is left out of the library."""

    kind: str
    policies: list[Policy | None]
    refused: list[str]           # the reason per sample, "" when fitted
    nrmse: np.ndarray            # (n_samples, 2) against the prepared demo
    nrmse_recording: np.ndarray  # (n_samples, 2) against the unfiltered recording
    predicted: dict[str, np.ndarray]  # variant -> (n_samples,) letter index, -1: refused
    confusion: np.ndarray        # (n_letters, n_letters + 1), headline; last column: refused


@dataclass
class Results:
    cs: CharacterSet
    prepared: list[tuple[np.ndarray, np.ndarray]]
    kinds: dict[str, KindResult]
    timings: dict[str, float]


def _loo_fitted(pols: Sequence[Policy | None], labels: np.ndarray, variant: str) -> np.ndarray:
    ok = np.array([p is not None for p in pols])
    pred = np.full(len(pols), -1)
    if ok.sum() >= 2:
        F = [shape_weights(p, variant) for p in pols if p is not None]
        pred[ok] = loo(correlations(F), labels[ok])
    return pred


def run_kind(cs: CharacterSet, prepared: Sequence[tuple[np.ndarray, np.ndarray]],
             kind: str, windows: Sequence[np.ndarray] | None = None) -> KindResult:
    """Fit every prepared sample with ``kind``, measure the fits, classify leave-one-out.
    ``windows``: the unfiltered recording over each prepared demo's samples."""
    labels = cs.labels()
    fits = [try_fit(t, y, kind) for t, y in prepared]
    pols = [p for p, _ in fits]
    nan = np.full(2, np.nan)
    err = np.array([reproduction_error(p, t, y) if p is not None else nan
                    for p, (t, y) in zip(pols, prepared, strict=True)])
    windows = windows or [y for _, y in prepared]
    err_rec = np.array([reproduction_error(p, t, w) if p is not None else nan
                        for p, (t, y), w in zip(pols, prepared, windows, strict=True)])
    pred = {v: _loo_fitted(pols, labels, v) for v in VARIANTS}
    n = len(cs.letters)
    M = np.zeros((n, n + 1), int)
    np.add.at(M, (labels, np.where(pred[VARIANTS[0]] < 0, n, pred[VARIANTS[0]])), 1)
    return KindResult(kind=kind, policies=pols, refused=[r for _, r in fits], nrmse=err,
                      nrmse_recording=err_rec, predicted=pred, confusion=M)


def run_experiment(cs: CharacterSet, kinds: Sequence[str] = KINDS,
                   progress: Any = None) -> Results:
    import time

    show = progress or (lambda _m: None)
    t0 = time.perf_counter()
    prepared = [prepare(s.t, s.y) for s in cs.samples]
    windows = [recording_window(s.t, s.y) for s in cs.samples]
    out: dict[str, KindResult] = {}
    tm: dict[str, float] = {}
    for kind in kinds:
        t1 = time.perf_counter()
        show(f"fitting {len(prepared)} samples ({kind}, {METHOD}, N = {N_BASIS}) and "
             "classifying them leave-one-out")
        out[kind] = run_kind(cs, prepared, kind, windows)
        tm[f"{kind}_s"] = time.perf_counter() - t1
    tm["experiment_s"] = time.perf_counter() - t0
    return Results(cs=cs, prepared=prepared, kinds=out, timings=tm)
