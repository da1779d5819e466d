"""report.json and report.md of the reaching reproduction (seed §4.2)."""

from __future__ import annotations

import json
import platform
from pathlib import Path
from typing import Any

import numpy as np

from cpsim.reaching import dataset as D
from cpsim.reaching.experiment import (
    Results,
    neighbour_ratios,
    per_joint_correlation_grid,
    seed_findings,
    trial_correlations,
)
from cpsim.reaching.stats import FINDINGS, summarise


def _late_weight_share(res: Results, n_late: int = 5) -> float:
    """Mean share of |w|^2 carried by the n_late bases active at the end of the movement
    (small s, where v -> 0 and the local models w_i v are singular, seed footnote 1)."""
    shares = []
    for p in res.policies:
        W = np.asarray(p.weights, float)
        c = np.asarray(p.centers)
        late = np.argsort(c)[1 : 1 + n_late]  # smallest centres, w_1 is held at 0
        shares.append(float((W[:, late] ** 2).sum() / (W**2).sum()))
    return float(np.mean(shares))


def _ratio(res: Results, G: np.ndarray) -> float | None:
    nb = neighbour_ratios(res.ds, res.prediction, G, res.cfg)
    return nb["correlation_vertical_over_horizontal"]


def over_seeds(res: Results) -> dict[str, Any]:
    """The over_seeds block: this run's seed first, then the other seeds."""
    first = seed_findings(res.ds, res.policies, res.fit_nrmse, res.prediction, res.correlation,
                          res.classification, res.cfg)
    return summarise([first, *res.seeds])


def _nan_to_none(x: Any) -> Any:
    if isinstance(x, float) and not np.isfinite(x):
        return None
    if isinstance(x, list):
        return [_nan_to_none(v) for v in x]
    return x


def build_report(res: Results, timings: dict[str, float] | None = None) -> dict[str, Any]:
    """The report as a JSON-able dict (keys listed in issue 6 plus method and parameters)."""
    ds, cfg = res.ds, res.cfg
    src_idx = [ds.target_index(s) for s in cfg.sources_cm]
    nb = res.neighbours
    disp = np.array([np.abs(tr.y[-1] - tr.y[0]) for tr in ds.trials])
    C_trial = trial_correlations(res.policies)
    same = [C_trial[a, b] for a in range(len(ds.trials)) for b in range(a + 1, len(ds.trials))
            if ds.trials[a].target_index == ds.trials[b].target_index]
    per_joint_G = per_joint_correlation_grid(res.ds, res.policies)
    late = _late_weight_share(res)
    pr = nb.get("prediction_error_vertical_over_horizontal")
    cr = nb.get("correlation_vertical_over_horizontal")
    why = []
    if pr is not None and pr >= 1.0:
        why.append("prediction: horizontal neighbours are predicted as well as or better than "
                   "vertical ones in this synthetic data")
    if cr is not None and cr <= 1.0:
        why.append(
            "correlation: the paper's whole-vector normalisation lets a few large weights "
            "decide; they sit on the bases active at the end of the movement (mean share of "
            f"|w|^2 in those 5 bases: {late:.2f}), where v -> 0 and the local models w_i v are "
            "near-singular (seed footnote 1), so small differences in how a DOF settles on "
            "its goal change them a lot. SAA and HR change sign across the grid and move "
            "non-monotonically (the reach starts with the arm hanging), so their path relative "
            "to g, which the weights encode, differs between repetitions and neighbours. "
            f"Repetitions of one target correlate only {np.mean(same):.2f} on average. With "
            "each DOF's weights normalised separately (a diagnostic, not the paper's formula) "
            f"the ratio is {_ratio(res, per_joint_G):.2f}. See docs/reaching.md for what "
            "drives it in this synthetic data.")
    worst = [int(x) for x in np.unravel_index(res.fit_nrmse.argmax(), res.fit_nrmse.shape)]
    seeds = over_seeds(res)
    if seeds["n"] > 1:
        p, c = (seeds[k] for k in ("prediction_error_vertical_over_horizontal",
                                   "correlation_vertical_over_horizontal"))
        summary = (
            f"over {seeds['n']} dataset seeds the prediction-error ratio is < 1 in "
            f"{p['n_agreeing']} (median {p['median']:.2f}, 95 % CI {p['ci95'][0]:.2f}-"
            f"{p['ci95'][1]:.2f}) and the correlation ratio > 1 in {c['n_agreeing']} (median "
            f"{c['median']:.2f}, 95 % CI {c['ci95'][0]:.2f}-{c['ci95'][1]:.2f})")
        if cr is not None and cr <= 1.0:
            why.append("this seed is one of the draws without the effect: " + summary
                       + "; with 3 repetitions per target the correlation finding is weak "
                       "relative to the trial-to-trial variability (end-posture variability "
                       "decorrelates most, see docs/reaching.md)")
    else:
        summary = "one seed only"
    report: dict[str, Any] = {
        "paper": "Ijspeert, Nakanishi, Schaal: Nonlinear dynamical systems for imitation with "
                 "humanoid robots (2001), section 4.2",
        "dataset": {
            "seed": ds.seed,
            "n_trials": len(ds.trials),
            "n_targets": int(len({tr.target_index for tr in ds.trials})),
            "repetitions": D.N_REPS,
            "rate_hz": ds.rate_hz,
            "joints": list(ds.joints),
            "duration_s": {"min": float(min(tr.t[-1] for tr in ds.trials)),
                           "max": float(max(tr.t[-1] for tr in ds.trials))},
            "movement_time_s": {"min": float(min(tr.movement_s for tr in ds.trials)),
                                "max": float(max(tr.movement_s for tr in ds.trials))},
            "min_displacement_rad": dict(zip(ds.joints, disp.min(axis=0).round(4).tolist(),
                                             strict=True)),
            "parameters": {
                "adc_bits": D.ADC_BITS, "noise_rad": D.NOISE_RAD,
                "movement_time_s": f"({D.MT_A_S} + {D.MT_B_S_PER_M} * path length [m]) * "
                                   f"lognormal(sd {D.MT_SPREAD})",
                "onset_s": list(D.ONSET_S), "rest_end_s": list(D.REST_END_S),
                "curvature": {"mean": D.CURVATURE_MEAN, "sd": D.CURVATURE_SD,
                              "direction_sd_deg": float(np.rad2deg(D.CURVATURE_DIR_SD))},
                "end_scatter_m": D.END_SCATTER_M,
                "elbow_elevation_deg": {"psi0": float(np.rad2deg(D.PSI0_RAD)),
                                        "per_v40": float(np.rad2deg(D.PSI_V_RAD)),
                                        "per_h40": float(np.rad2deg(D.PSI_H_RAD)),
                                        "sd": float(np.rad2deg(D.PSI_SD_RAD))},
                "swivel_excursion_cost": D.SWIVEL_COST,
            },
        },
        "policy": {"kind": cfg.kind, "method": cfg.method, "n_basis": cfg.n_basis,
                   "parameters_per_movement": cfg.n_basis * len(ds.joints),
                   "gains": res.policies[0].gains if res.policies else {}},
        "fit": {
            "nrmse_mean": float(res.fit_nrmse.mean()),
            "nrmse_max": float(res.fit_nrmse.max()),
            "nrmse_median": float(np.median(res.fit_nrmse)),
            "nrmse_mean_per_dof": dict(zip(ds.joints, res.fit_nrmse.mean(axis=0).tolist(),
                                           strict=True)),
            "worst": {"trial": worst[0], "dof": ds.joints[worst[1]]},
            "definition": "per movement and DOF: RMS(rollout - recording) / (max - min of the "
                          "recording); rollout of the fitted policy with its own start and goal "
                          "at 1 ms, compared at the 100 Hz samples; over 75 x 4 values",
        },
        "prediction_error": {
            "sources": [list(s) for s in cfg.sources_cm],
            "source_rep": cfg.source_rep,
            "targets": ds.labels_cm.tolist(),
            "matrix": [_nan_to_none(r) for r in res.prediction.tolist()],
            "definition": "sum over the 4 DOFs of mean over samples ((v_rec - v_pred) / "
                          "(max v_rec - min v_rec))^2, averaged over the 3 repetitions of the "
                          "target; the source policy keeps its weights and gets the trial's "
                          "first sample as start and last sample as goal",
        },
        "correlation": {
            "sources": [list(s) for s in cfg.sources_cm],
            "targets": ds.labels_cm.tolist(),
            "matrix": [_nan_to_none(res.correlation[i].tolist()) for i in src_idx],
            "full": [_nan_to_none(r) for r in res.correlation.tolist()],
            "same_target_pairs_mean": float(np.mean(same)) if same else None,
            "definition": "sum_{i,j=1..3} (1/9) w_a^i . w_b^j / (|w_a^i| |w_b^j|), w the 100 "
                          "weights of a movement (4 DOFs x 25)",
        },
        "neighbours": {
            **{k: v for k, v in nb.items()},
            "correlation_per_dof_normalised_vertical_over_horizontal": _ratio(res, per_joint_G),
            "late_basis_weight_share": late,
            "paper": "vertical neighbours are predicted better (error ratio < 1) and correlate "
                     "more (correlation ratio > 1) than horizontal ones",
            "why_not": why,
            "summary": summary,
        },
        "classification": res.classification,
        "over_seeds": seeds,
        "physical": res.physical,
        "timings_s": {**res.timings, **(timings or {})},
        "machine": {"python": platform.python_version(), "platform": platform.platform()},
    }
    return report


def _grid_table(values: list[float | None], labels: np.ndarray, fmt: str = "{:.3f}") -> str:
    hs = sorted({float(h) for h in labels[:, 0]})
    vs = sorted({float(v) for v in labels[:, 1]}, reverse=True)
    lut = {(float(h), float(v)): x for (h, v), x in zip(labels, values, strict=True)}
    lines = ["| v \\ h | " + " | ".join(f"{h:g}" for h in hs) + " |",
             "|---|" + "---|" * len(hs)]
    for v in vs:
        cells = [("-" if lut.get((h, v)) is None else fmt.format(lut[(h, v)])) for h in hs]
        lines.append(f"| **{v:g}** | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _over_seeds_md(sr: dict[str, Any], figures: dict[str, Path]) -> list[str]:
    """The over-seeds table, the per-seed plots and the per-seed rows."""
    if sr["n"] <= 1:
        return []
    L = [f"\n### Over {sr['n']} dataset seeds (seeds {sr['seeds'][0]}-{sr['seeds'][-1]})\n",
         f"Method: {sr['method']}. The headline is the paper's formula; the per-joint-normalised "
         "correlation is a named variant (see docs/reaching.md).\n",
         "| finding | paper's side | median | 95 % CI | seeds agreeing | sign test p |",
         "|---|---|---|---|---|---|"]
    for f in FINDINGS:
        v = sr.get(f.key)
        if v is None:
            continue
        name = f.key if f.headline else f"{f.key} (variant)"
        L.append(f"| {name} | {v['paper_side']} | {v['median']:.3f} | {v['ci95'][0]:.3f}-"
                 f"{v['ci95'][1]:.3f} | {v['n_agreeing']}/{sr['n']} "
                 f"({v['fraction_agreeing']:.2f}) | {v['sign_test_p']:.2g} |")
    L.append("")
    for f in FINDINGS:
        p = figures.get(f"seeds_{f.key}")
        if p is not None:
            L.append(f"![{f.key} per seed]({Path(p).name})")
    L.append("\n| seed | fit NRMSE mean | max | pred. err. V/H | corr. V/H | corr. V/H per joint "
             "| class. target | class. column |\n|---|---|---|---|---|---|---|---|")

    def g(x: float | None) -> str:
        return "-" if x is None else f"{x:.2f}"

    for r in sr["per_seed"]:
        L.append(f"| {r['seed']} | {r['fit_nrmse_mean']:.4f} | {r['fit_nrmse_max']:.3f} | "
                 f"{g(r['prediction_error_vertical_over_horizontal'])} | "
                 f"{g(r['correlation_vertical_over_horizontal'])} | "
                 f"{g(r['correlation_per_joint_normalised_vertical_over_horizontal'])} | "
                 f"{r['classification_target']:.2f} | {r['classification_column']:.2f} |")
    return L


def write_report(res: Results, out: str | Path, figures: dict[str, Path],
                 timings: dict[str, float] | None = None) -> tuple[Path, Path]:
    """Write report.json and report.md into ``out``."""
    out = Path(out)
    rep = build_report(res, timings)
    (out / "report.json").write_text(json.dumps(rep, indent=1, default=float))
    labels = res.ds.labels_cm
    nb = rep["neighbours"]
    f = rep["fit"]
    cls = rep["classification"]["accuracy"]
    L: list[str] = []
    L.append("# Reaching experiment (seed §4.2): reproduction report\n")
    L.append(f"Generated by `cpsim reproduce`; dataset seed {res.ds.seed}, "
             f"{len(res.ds.trials)} movements, policy kind `{res.cfg.kind}`, "
             f"fit `{res.cfg.method}`, "
             f"N = {res.cfg.n_basis} basis functions per DOF. Numbers are in `report.json`.\n")
    L.append("## Method\n")
    L.append(
        "- **Data**: synthetic human-like reaches (the Sensuit recordings are not public): "
        "minimum-jerk fingertip paths from the home posture to each of the 25 targets, bowed "
        f"away from the shoulder by {D.CURVATURE_MEAN:.0%} of their length, elbow swivel angle "
        "after Kang et al. (2002, 2005), closed-form IK to SFE, SAA, HR, EB, sensor noise and "
        "12-bit quantisation, 100 Hz, 3 repetitions with seeded variability (duration, onset, "
        "curvature, end posture). See `docs/reaching.md`.\n"
        "- **Fit** (§4.2.2): one policy per movement, 4 independent DOFs x 25 weights, fitted "
        "by RLS (λ = 1) with w_1 = 0, time scale from the movement's reach time.\n"
        "- **Goal modulation** (§4.2.3): the five source policies (the centre and "
        "<±20, ±20>, fitted to repetition "
        f"{res.cfg.source_rep}) keep their weights and get each trial's first and last sample "
        "as start and goal; error = sum over DOFs of mean over samples of the squared velocity "
        "error normalised by the recorded velocity range, averaged over 3 repetitions (the "
        "paper writes a sum over samples; the mean makes trials of different lengths "
        "comparable).\n"
        "- **Correlation** (§4.2.4): Σ_ij (1/9) w_a^i·w_b^j / (|w_a^i||w_b^j|) over the 100 "
        "weights of a movement.\n"
        "- **Classification**: leave-one-out, each movement goes to the target whose other "
        "movements have the highest mean correlation with it; columns grouped as right "
        "(h < 0), centre, left (h > 0).\n"
        "- **Physical replay** (§4.2.5, Fig. 8): the policy fitted at "
        f"<{res.cfg.physical_source_cm[0]:g},{res.cfg.physical_source_cm[1]:g}> drives the "
        "simulated humanoid's right arm (computed-torque control at 1 kHz, coupling on) to all "
        f"25 targets for {res.cfg.physical_duration_s:g} s; goals by the scenario runner's IK.\n")
    L.append("## Figures\n")
    captions = {
        "fig1": "Fig. 1: state variables with hand-set weights (g = 2).",
        "fig2": "Fig. 2: the same with the actual position held at 0 from 0.6 to 1.0 s.",
        "fig3": "Fig. 3: the grid with five typical trajectories (boxed: the sources).",
        "fig4": "Fig. 4: recorded (dotted) and fitted (continuous) angles, reach to <0,0>.",
        "fig5": "Fig. 5: prediction error of the five source policies.",
        "fig6": "Fig. 6: the reach to <-20,0> predicted by the policy of <-20,-20>.",
        "fig7": "Fig. 7: averaged weight correlation with the five sources.",
        "fig8": "Fig. 8: final hand error of the humanoid replay.",
    }
    for k, p in figures.items():
        if k.startswith("seeds_"):
            continue
        L.append(f"![{captions.get(k, k)}]({Path(p).name})\n\n*{captions.get(k, k)}*\n")
    L.append("## Numbers\n")
    L.append(f"- Fit NRMSE over 75 x 4 DOFs: mean **{f['nrmse_mean']:.4f}**, median "
             f"{f['nrmse_median']:.4f}, max **{f['nrmse_max']:.4f}** (trial {f['worst']['trial']}, "
             f"{f['worst']['dof']}).")
    L.append(f"- Neighbours, vertical over horizontal: prediction error "
             f"**{nb['prediction_error_vertical_over_horizontal']:.3f}** (paper: < 1; "
             f"{nb.get('sources_with_vertical_better_prediction')}/{nb.get('n_sources')} sources "
             f"agree), correlation **{nb['correlation_vertical_over_horizontal']:.3f}** "
             f"(paper: > 1; {nb.get('sources_with_vertical_higher_correlation')}/"
             f"{nb.get('n_sources')} sources agree).")
    for w in nb["why_not"]:
        L.append(f"  - Why not: {w}")
    L.append(f"- Leave-one-out classification: target **{cls['target']:.3f}** (chance "
             f"{rep['classification']['chance']['target']:.3f}), column group "
             f"**{cls['column']:.3f}**, exact column {cls['exact_column']:.3f}.")
    if res.physical:
        ph = res.physical
        L.append(f"- Physical replay: final hand error {1e3 * ph['hand_final_error_m']['min']:.2f}"
                 f"-{1e3 * ph['hand_final_error_m']['max']:.2f} mm (median "
                 f"{1e3 * ph['hand_final_error_m']['median']:.2f} mm), tracking RMS "
                 f"{ph['tracking_rms_rad']['min']:.2e}-{ph['tracking_rms_rad']['max']:.2e} rad.")
    L.extend(_over_seeds_md(rep["over_seeds"], figures))
    if res.physical:
        L.append("\nLogs of the replays to the five source targets are in "
                 "`replay/<h>_<v>/log.npz`; a montage: "
                 "`cpsim render replay/*/log.npz --side-by-side --out montage.mp4`.\n")
    L.append("\n### Prediction error (rows: sources)\n")
    for a, s in enumerate(res.cfg.sources_cm):
        L.append(f"Source <{s[0]:g},{s[1]:g}>:\n")
        L.append(_grid_table(rep["prediction_error"]["matrix"][a], labels) + "\n")
    L.append("### Correlation (rows: sources)\n")
    for a, s in enumerate(res.cfg.sources_cm):
        L.append(f"Source <{s[0]:g},{s[1]:g}>:\n")
        L.append(_grid_table(rep["correlation"]["matrix"][a], labels) + "\n")
    if res.physical:
        L.append("### Physical replay, final hand error [mm]\n")
        vals = [1e3 * r["hand_final_error_m"] for r in res.physical["per_target"]]
        lab = np.array([r["target_cm"] for r in res.physical["per_target"]], float)
        L.append(_grid_table(vals, lab, "{:.2f}") + "\n")
    L.append("## Parameters\n")
    L.append("```json\n" + json.dumps({"dataset": rep["dataset"]["parameters"],
                                       "policy": rep["policy"]}, indent=1) + "\n```\n")
    tm = rep["timings_s"]
    L.append("## Timings [s]\n")
    L.append(", ".join(f"{k} {v:.2f}" for k, v in tm.items()) + "\n")
    (out / "report.md").write_text("\n".join(L))
    return out / "report.json", out / "report.md"
