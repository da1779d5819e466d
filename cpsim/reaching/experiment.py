"""The computations of seed §4.2.2-4.2.5 on a reaching dataset.

- :func:`fit_all`: one policy per trial (4 DOFs x N basis functions, seed §4.2.2) and
  :func:`fit_errors`, the normalised RMS error of each fit's rollout.
- :func:`prediction_grid`: goal modulation (seed §4.2.3). A policy fitted at a source target
  keeps its weights, gets the start and final posture of another trial as start and goal,
  and is scored by :func:`velocity_error`.
- :func:`correlation_grid`: the averaged weight correlation of seed §4.2.4,
  sum_ij w_a^i . w_b^j / (9 |w_a^i| |w_b^j|), for every pair of targets.
- :func:`neighbour_ratios`, :func:`classification`: the vertical-vs-horizontal comparison
  and leave-one-out classification by highest correlation.
- :func:`physical_replay`: the policy fitted at one target drives the simulated humanoid's
  right arm to all 25 targets (seed §4.2.5, Fig. 8), goals from IK on each target.
"""

from __future__ import annotations

import tempfile
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cpsim.errors import FitWarning
from cpsim.policy import Policy, fit
from cpsim.reaching.dataset import Dataset, Trial

#: The five test policies of seed Fig. 3/5 (boxed targets): the centre and the four
#: diagonal neighbours <+-20, +-20> cm; each is fitted to repetition SOURCE_REP.
SOURCES_CM: tuple[tuple[float, float], ...] = ((0.0, 0.0), (-20.0, -20.0), (20.0, -20.0),
                                               (-20.0, 20.0), (20.0, 20.0))
#: Repetition whose fit is a source policy.
SOURCE_REP: int = 0
#: Integration step of the rollouts [s]; outputs are taken at the 100 Hz samples.
ROLLOUT_DT_S: float = 1e-3
#: Target whose policy drives the physical replay, and the replay's duration [s].
PHYSICAL_SOURCE_CM: tuple[float, float] = (0.0, 0.0)
PHYSICAL_DURATION_S: float = 6.0

Progress = Callable[[str], None]


@dataclass(frozen=True)
class Config:
    """Parameters of the experiment (defaults: the paper's, seed §2 and §4.2)."""

    n_basis: int = 25
    method: str = "rls"
    kind: str = "cp2001"
    #: the paper's equations (cpsim.policy's smooth form is for the testbed's scenarios)
    form: str = "paper"
    sources_cm: tuple[tuple[float, float], ...] = SOURCES_CM
    source_rep: int = SOURCE_REP
    physical: bool = True
    physical_source_cm: tuple[float, float] = PHYSICAL_SOURCE_CM
    physical_duration_s: float = PHYSICAL_DURATION_S


def _quiet(_: str) -> None:
    pass


def fit_all(ds: Dataset, cfg: Config = Config()) -> list[Policy]:
    """One policy per trial of ``ds`` (same order)."""
    # the experiment reports every fit's error itself (fit_errors); no FitWarning per trial
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FitWarning)
        return [fit(tr.t, tr.y, n_basis=cfg.n_basis, method=cfg.method, kind=cfg.kind,
                    form=cfg.form) for tr in ds.trials]


def predict(pol: Policy, tr: Trial) -> np.ndarray:
    """Rollout (T, 4) of ``pol`` from the trial's first sample to its last, at its samples."""
    dt_rec = float(tr.t[1] - tr.t[0])
    sub = int(round(dt_rec / ROLLOUT_DT_S))
    ro = pol.rollout(dt=dt_rec / sub, duration=float(tr.t[-1] - tr.t[0]), start=tr.y[0],
                     goal=tr.y[-1])
    return ro.y[::sub][: len(tr.t)]


def nrmse(y_rec: np.ndarray, y_hat: np.ndarray) -> np.ndarray:
    """RMS error / (max - min) of the recording, per DOF (n_dof,)."""
    rng = y_rec.max(axis=0) - y_rec.min(axis=0)
    return np.sqrt(((y_hat - y_rec) ** 2).mean(axis=0)) / rng


def fit_errors(ds: Dataset, policies: Sequence[Policy]) -> np.ndarray:
    """(n_trials, n_dof) NRMSE of each policy's own rollout against its trial."""
    return np.array([nrmse(tr.y, predict(p, tr))
                     for tr, p in zip(ds.trials, policies, strict=True)])


def velocity_error(t: np.ndarray, y_rec: np.ndarray, y_pred: np.ndarray) -> float:
    """The error measure of seed §4.2.3 for one trial.

    sum over DOFs of mean over samples ((v_rec - v_pred) / (max v_rec - min v_rec))^2, with
    velocities by central differences at the 100 Hz samples. The paper writes a sum over
    samples; we take the mean so that trials of different lengths weigh the same (a factor
    of about 200 on the paper's numbers, which are not printed).
    """
    v_rec = np.gradient(y_rec, t, axis=0)
    v_pred = np.gradient(y_pred, t, axis=0)
    span = v_rec.max(axis=0) - v_rec.min(axis=0)
    return float((((v_rec - v_pred) / span) ** 2).mean(axis=0).sum())


def source_indices(ds: Dataset, cfg: Config) -> list[int]:
    """Trial index of each source policy."""
    out = []
    for lab in cfg.sources_cm:
        ti = ds.target_index(lab)
        out.append(next(k for k, tr in enumerate(ds.trials)
                        if tr.target_index == ti and tr.rep == cfg.source_rep))
    return out


def prediction_grid(ds: Dataset, policies: Sequence[Policy], cfg: Config = Config(),
                    progress: Progress = _quiet) -> tuple[np.ndarray, np.ndarray]:
    """(n_sources, 25) error of each source policy as a predictor of each target's trials
    (mean over the repetitions; NaN for a target not in ``ds``), and (n_sources, n_trials)."""
    src = source_indices(ds, cfg)
    n_t = len(ds.labels_cm)
    per_trial = np.empty((len(src), len(ds.trials)))
    for a, k in enumerate(src):
        progress(f"prediction: policy fitted at {cfg.sources_cm[a]} cm")
        for b, tr in enumerate(ds.trials):
            per_trial[a, b] = velocity_error(tr.t, tr.y, predict(policies[k], tr))
    grid = np.full((len(src), n_t), np.nan)
    tix = np.array([tr.target_index for tr in ds.trials])
    for i in np.unique(tix):
        grid[:, i] = per_trial[:, tix == i].mean(axis=1)
    return grid, per_trial


def weight_matrix(policies: Sequence[Policy]) -> np.ndarray:
    """(n_trials, n_dof * n_basis) unit-normalised weight vectors."""
    W = np.array([np.asarray(p.weights, float).ravel() for p in policies])
    n = np.linalg.norm(W, axis=1, keepdims=True)
    return W / np.where(n > 0, n, 1.0)


def trial_correlations(policies: Sequence[Policy]) -> np.ndarray:
    """(n_trials, n_trials) normalised correlations w_a . w_b / (|w_a| |w_b|)."""
    U = weight_matrix(policies)
    return U @ U.T


def correlation_grid(ds: Dataset, policies: Sequence[Policy]) -> np.ndarray:
    """(25, 25) averaged correlation of seed §4.2.4 between targets (all rep pairs, the 3 x 3
    including a trial with itself on the diagonal, as the paper's formula is written); NaN for
    targets not in ``ds``. Symmetric."""
    C = trial_correlations(policies)
    tix = np.array([tr.target_index for tr in ds.trials])
    n_t = len(ds.labels_cm)
    G = np.full((n_t, n_t), np.nan)
    present = np.unique(tix)
    for a in present:
        for b in present:
            G[a, b] = C[np.ix_(tix == a, tix == b)].mean()
    return G


def neighbours(labels: np.ndarray, i: int) -> tuple[list[int], list[int]]:
    """Indices of the targets 20 cm above/below (vertical) and left/right (horizontal) of i."""
    h, v = labels[i]
    vert = [j for j, (hh, vv) in enumerate(labels) if hh == h and abs(vv - v) == 20]
    hor = [j for j, (hh, vv) in enumerate(labels) if vv == v and abs(hh - h) == 20]
    return vert, hor


def neighbour_ratios(ds: Dataset, pred: np.ndarray, corr: np.ndarray,
                     cfg: Config = Config()) -> dict[str, Any]:
    """Mean over the sources of the vertical neighbours' value over the horizontal ones'.

    Returns the two ratios (prediction error: < 1 means vertical neighbours are predicted
    better; correlation: > 1 means they correlate more) and the per-source values.
    """
    rows = []
    pv, ph, cv, ch = [], [], [], []
    for a, lab in enumerate(cfg.sources_cm):
        i = ds.target_index(lab)
        vert, hor = neighbours(ds.labels_cm, i)
        vert = [j for j in vert if np.isfinite(pred[a, j])]
        hor = [j for j in hor if np.isfinite(pred[a, j])]
        if not vert or not hor:
            continue
        r = {"source_cm": list(lab),
             "prediction_error_vertical": float(np.mean(pred[a, vert])),
             "prediction_error_horizontal": float(np.mean(pred[a, hor])),
             "correlation_vertical": float(np.mean(corr[i, vert])),
             "correlation_horizontal": float(np.mean(corr[i, hor]))}
        rows.append(r)
        pv.append(r["prediction_error_vertical"])
        ph.append(r["prediction_error_horizontal"])
        cv.append(r["correlation_vertical"])
        ch.append(r["correlation_horizontal"])
    if not rows:
        return {"prediction_error_vertical_over_horizontal": None,
                "correlation_vertical_over_horizontal": None, "per_source": []}
    pr = float(np.mean(pv) / np.mean(ph))
    cr = float(np.mean(cv) / np.mean(ch))
    return {
        "prediction_error_vertical_over_horizontal": pr,
        "correlation_vertical_over_horizontal": cr,
        "sources_with_vertical_better_prediction":
            int(sum(a < b for a, b in zip(pv, ph, strict=True))),
        "sources_with_vertical_higher_correlation":
            int(sum(a > b for a, b in zip(cv, ch, strict=True))),
        "n_sources": len(rows),
        "agrees_with_paper": {"prediction_error": pr < 1.0, "correlation": cr > 1.0},
        "per_source": rows,
    }


def column_group(h_cm: float) -> str:
    """'right' (h < 0, the robot's right), 'centre' (h = 0) or 'left' (h > 0)."""
    return "centre" if h_cm == 0 else ("left" if h_cm > 0 else "right")


def classification(ds: Dataset, policies: Sequence[Policy]) -> dict[str, Any]:
    """Leave-one-out: each trial goes to the target whose other trials have the highest mean
    weight correlation with it; scored for the target and for its column group."""
    C = trial_correlations(policies)
    tix = np.array([tr.target_index for tr in ds.trials])
    n = len(ds.trials)
    labels = ds.labels_cm
    hit_t = hit_g = hit_c = 0
    predicted = []
    for k in range(n):
        best, best_score = -1, -np.inf
        for i in np.unique(tix):
            m = (tix == i)
            m[k] = False
            if not m.any():
                continue
            s = float(C[k, m].mean())
            if s > best_score:
                best, best_score = int(i), s
        predicted.append(best)
        hit_t += best == tix[k]
        hit_c += labels[best, 0] == labels[tix[k], 0]
        hit_g += column_group(labels[best, 0]) == column_group(labels[tix[k], 0])
    n_targets = len(np.unique(tix))
    n_cols = len({labels[i, 0] for i in np.unique(tix)})
    groups = [column_group(labels[i, 0]) for i in tix]
    group_share = np.array([groups.count(g) for g in set(groups)], float) / n
    return {
        "accuracy": {"target": hit_t / n, "column": hit_g / n, "exact_column": hit_c / n},
        # chance: a guess drawn with the trials' own label frequencies
        "chance": {"target": 1.0 / n_targets, "exact_column": 1.0 / n_cols,
                   "column": float((group_share**2).sum())},
        "column_groups": "right: h < 0, centre: h = 0, left: h > 0 (h to the robot's left)",
        "predicted_target_index": predicted,
    }


def physical_replay(ds: Dataset, policies: Sequence[Policy], cfg: Config = Config(),
                    progress: Progress = _quiet, workdir: str | Path | None = None,
                    log_dir: str | Path | None = None,
                    log_targets: Sequence[tuple[float, float]] = ()) -> dict[str, Any]:
    """Drive the humanoid with the policy fitted at ``cfg.physical_source_cm`` to all targets.

    Each run: the robot starts at home, the goal comes from IK on the target (the scenario
    runner's), computed-torque control at 1 kHz tracks the plan. Returns per-target metrics.
    The runs to ``log_targets`` (labels in cm) are saved as ``log_dir/<h>_<v>/log.npz`` for
    ``cpsim render LOG... --side-by-side``.
    """
    from cpsim.scenario import scenario_from_dict
    from cpsim.sim import run, save_log

    i_src = ds.target_index(cfg.physical_source_cm)
    k = next(j for j, tr in enumerate(ds.trials)
             if tr.target_index == i_src and tr.rep == cfg.source_rep)
    tmp = None
    if workdir is None:
        tmp = tempfile.TemporaryDirectory()
        workdir = tmp.name
    path = Path(workdir) / "policy_source.json"
    policies[k].save(path)
    rows = []
    t0 = time.perf_counter()
    for i in sorted({tr.target_index for tr in ds.trials}):
        h, v = (float(x) for x in ds.labels_cm[i])
        sc = scenario_from_dict({
            "run": {"name": f"replay_{h:g}_{v:g}", "duration_s": cfg.physical_duration_s},
            "policy": {"source": "file", "file": str(path.resolve()),
                       "joints": list(ds.joints), "target": [h, v]},
        }, source="<reproduce>")
        res = run(sc)
        if log_dir is not None and any(abs(h - a) + abs(v - b) < 1e-6 for a, b in log_targets):
            d = Path(log_dir) / f"{h:g}_{v:g}"
            d.mkdir(parents=True, exist_ok=True)
            save_log(res, d / "log.npz")
        m = res.metrics
        rows.append({
            "target_cm": [h, v],
            "hand_final_error_m": m.get("hand_final_error_m"),
            "tracking_rms_rad": m.get("tracking_rms_rad"),
            "tracking_max_rad": m.get("tracking_max_rad"),
            "goal_error_rad": m.get("goal_error_rad"),
            "time_to_goal_s": m.get("time_to_goal_s"),
            "peak_torque_nm": m.get("peak_torque_nm"),
            "diverged": m.get("diverged"),
        })
        progress(f"physical replay: target ({h:g}, {v:g}) cm, hand error "
                 f"{1e3 * (m.get('hand_final_error_m') or float('nan')):.1f} mm")
    if tmp is not None:
        tmp.cleanup()
    hand = np.array([r["hand_final_error_m"] for r in rows], float)
    track = np.array([r["tracking_rms_rad"] for r in rows], float)
    return {
        "source_cm": list(cfg.physical_source_cm),
        "duration_s": cfg.physical_duration_s,
        "per_target": rows,
        "hand_final_error_m": {"min": float(np.nanmin(hand)), "median": float(np.nanmedian(hand)),
                               "max": float(np.nanmax(hand))},
        "tracking_rms_rad": {"min": float(np.nanmin(track)), "max": float(np.nanmax(track))},
        "wall_time_s": time.perf_counter() - t0,
    }


def per_joint_correlation_grid(ds: Dataset, policies: Sequence[Policy]) -> np.ndarray:
    """(25, 25) averaged correlation as :func:`correlation_grid`, but with each joint's weight
    vector normalised separately and the joints' correlations averaged (a named variant, not the
    paper's formula: one joint cannot carry most of the norm)."""
    W = np.array([np.asarray(p.weights, float) for p in policies])
    n = np.linalg.norm(W, axis=2, keepdims=True)
    U = W / np.where(n > 0, n, 1.0)
    C = np.einsum("adk,bdk->ab", U, U) / W.shape[1]
    tix = np.array([tr.target_index for tr in ds.trials])
    G = np.full((len(ds.labels_cm),) * 2, np.nan)
    for a in np.unique(tix):
        for b in np.unique(tix):
            G[a, b] = C[np.ix_(tix == a, tix == b)].mean()
    return G


def seed_findings(ds: Dataset, policies: Sequence[Policy], fit_nrmse: np.ndarray,
                  pred: np.ndarray, corr: np.ndarray, cls: dict[str, Any],
                  cfg: Config = Config()) -> dict[str, Any]:
    """The findings of one dataset seed, as one row of ``over_seeds`` (see
    :mod:`cpsim.reaching.stats`)."""
    nb = neighbour_ratios(ds, pred, corr, cfg)
    nbj = neighbour_ratios(ds, pred, per_joint_correlation_grid(ds, policies), cfg)
    return {
        "seed": int(ds.seed), "fit_nrmse_mean": float(fit_nrmse.mean()),
        "fit_nrmse_max": float(fit_nrmse.max()),
        "prediction_error_vertical_over_horizontal":
            nb["prediction_error_vertical_over_horizontal"],
        "correlation_vertical_over_horizontal": nb["correlation_vertical_over_horizontal"],
        "correlation_per_joint_normalised_vertical_over_horizontal":
            nbj["correlation_vertical_over_horizontal"],
        "classification_target": cls["accuracy"]["target"],
        "classification_column": cls["accuracy"]["column"],
        "chance_target": cls["chance"]["target"],
        "chance_column": cls["chance"]["column"],
    }


def findings_for_seed(seed: int, cfg: Config = Config()) -> dict[str, Any]:
    """Make the dataset of ``seed`` and compute its findings (no physical replay); a top-level
    function so that a process pool can run it."""
    from cpsim.reaching.dataset import make_dataset

    ds = make_dataset(int(seed), fk_stride=0)
    pols = fit_all(ds, cfg)
    err = fit_errors(ds, pols)
    pred, _ = prediction_grid(ds, pols, cfg)
    return seed_findings(ds, pols, err, pred, correlation_grid(ds, pols),
                         classification(ds, pols), cfg)


def start_seeds(seeds: Sequence[int], cfg: Config = Config(), workers: int | None = None):
    """Start :func:`findings_for_seed` for each seed in a pool of worker processes (default:
    one per core, at most one per seed). Returns (pool, futures); collect with
    :func:`collect_seeds`. Start it before other work so that both cores are busy."""
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor

    n = min(len(seeds), workers or os.cpu_count() or 1)
    if n < 1:
        return None, []
    # spawn: the parent may hold MuJoCo / numba threads, which fork does not copy safely
    pool = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"))
    return pool, [pool.submit(findings_for_seed, int(s), cfg) for s in seeds]


def collect_seeds(pool, futures, progress: Progress = _quiet) -> list[dict[str, Any]]:
    """The rows of :func:`start_seeds`, in seed order."""
    rows = []
    try:
        for f in futures:
            rows.append(f.result())
            progress(f"over seeds: dataset seed {rows[-1]['seed']} done")
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return rows


def seed_robustness(seeds: Sequence[int], cfg: Config = Config(),
                    progress: Progress = _quiet, workers: int | None = None
                    ) -> list[dict[str, Any]]:
    """:func:`findings_for_seed` for each seed (no physical replay), in a process pool."""
    return collect_seeds(*start_seeds(seeds, cfg, workers), progress)


@dataclass
class Results:
    """Everything :func:`run_experiment` computes (arrays in target / trial order)."""

    ds: Dataset
    cfg: Config
    policies: list[Policy]
    fit_nrmse: np.ndarray
    prediction: np.ndarray
    prediction_per_trial: np.ndarray
    correlation: np.ndarray
    neighbours: dict[str, Any]
    classification: dict[str, Any]
    physical: dict[str, Any] | None
    timings: dict[str, float] = field(default_factory=dict)
    seeds: list[dict[str, Any]] = field(default_factory=list)


def run_experiment(ds: Dataset, cfg: Config = Config(), progress: Progress = _quiet,
                   workdir: str | Path | None = None, log_dir: str | Path | None = None,
                   log_targets: Sequence[tuple[float, float]] = ()) -> Results:
    """All of seed §4.2.2-4.2.5 on ``ds``."""
    tm: dict[str, float] = {}
    t0 = time.perf_counter()
    progress(f"fitting {len(ds.trials)} movements ({cfg.kind}, {cfg.method}, N = {cfg.n_basis})")
    pols = fit_all(ds, cfg)
    tm["fit_all_s"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    err = fit_errors(ds, pols)
    tm["fit_errors_s"] = time.perf_counter() - t1
    progress(f"fit NRMSE: mean {err.mean():.4f}, max {err.max():.4f}")
    t1 = time.perf_counter()
    pred, per = prediction_grid(ds, pols, cfg, progress)
    tm["prediction_s"] = time.perf_counter() - t1
    corr = correlation_grid(ds, pols)
    nb = neighbour_ratios(ds, pred, corr, cfg)
    cls = classification(ds, pols)
    phys = None
    if cfg.physical:
        t1 = time.perf_counter()
        phys = physical_replay(ds, pols, cfg, progress, workdir, log_dir, log_targets)
        tm["physical_s"] = time.perf_counter() - t1
    tm["experiment_s"] = time.perf_counter() - t0
    return Results(ds=ds, cfg=cfg, policies=pols, fit_nrmse=err, prediction=pred,
                   prediction_per_trial=per, correlation=corr, neighbours=nb,
                   classification=cls, physical=phys, timings=tm)
