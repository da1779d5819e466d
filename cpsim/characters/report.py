"""report.json and report.md of the character experiment."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from cpsim.characters import dataset as D
from cpsim.characters import experiment as E
from cpsim.characters.experiment import Results

#: The dmp target of the issue: reproduction within this RMS / range.
DMP_TARGET_NRMSE: float = 0.005


def _f(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)


def _weak_fits(res: Results, kind: str) -> list[dict[str, Any]]:
    """Samples whose reproduction error exceeds WEAK_FIT_NRMSE in a DOF, or which the kind
    refused, with how close start and goal are in each coordinate."""
    kr = res.kinds[kind]
    rows = []
    for k, s in enumerate(res.cs.samples):
        _, y = res.prepared[k]
        rng = np.ptp(y, axis=0)
        closure = (np.abs(y[-1] - y[0]) / np.where(rng > 0, rng, 1.0)).round(4).tolist()
        e = kr.nrmse[k]
        if kr.refused[k] or np.nanmax(e) > E.WEAK_FIT_NRMSE:
            rows.append({"sample": k, "letter": s.letter, "index": s.index,
                         "nrmse": [_f(v) for v in e], "goal_minus_start_over_range": closure,
                         "refused": kr.refused[k] or None})
    return rows


def _kind_block(res: Results, kind: str) -> dict[str, Any]:
    kr = res.kinds[kind]
    lab = res.cs.labels()
    acc = {v: float((p == lab).mean()) for v, p in kr.predicted.items()}
    sample_max = np.array([np.max(e) if np.all(np.isfinite(e)) else np.nan for e in kr.nrmse])
    worst_k = int(np.nanargmax(sample_max))
    per_letter = {}
    for i, L in enumerate(res.cs.letters):
        m = lab == i
        per_letter[L] = {"loo_accuracy": float((kr.predicted["forcing"][m] == i).mean()),
                         "nrmse_mean": _f(np.nanmean(kr.nrmse[m])),
                         "nrmse_max": _f(np.nanmax(kr.nrmse[m]))}
    return {
        "loo_accuracy": acc["forcing"],
        "loo_accuracy_variants": {"amplitude": acc["amplitude"], "raw_weights": acc["raw"]},
        "nrmse_mean": _f(np.nanmean(kr.nrmse)),
        "nrmse_median": _f(np.nanmedian(kr.nrmse)),
        "nrmse_max": _f(np.nanmax(kr.nrmse)),
        "nrmse_worst": {"sample": worst_k, "letter": res.cs.samples[worst_k].letter,
                        "index": res.cs.samples[worst_k].index},
        "nrmse_recording_mean": _f(np.nanmean(kr.nrmse_recording)),
        "nrmse_recording_max": _f(np.nanmax(kr.nrmse_recording)),
        "fraction_samples_within_0p5pct": float(np.mean(sample_max[np.isfinite(sample_max)]
                                                        <= DMP_TARGET_NRMSE)),
        "fraction_samples_above_5pct": float(np.mean(sample_max[np.isfinite(sample_max)]
                                                     > E.WEAK_FIT_NRMSE)),
        "n_refused": int(sum(bool(r) for r in kr.refused)),
        "per_letter": per_letter,
        "weak_fits": _weak_fits(res, kind),
    }


def build_report(res: Results, timings: dict[str, float] | None = None) -> dict[str, Any]:
    cs = res.cs
    dur = [float(t[-1]) for t, _ in res.prepared]
    return {
        "experiment": "single-stroke characters classified by the correlation of their policy "
                      "weights, after the seed's ref. [8] (Ijspeert, Nakanishi & Schaal, NIPS "
                      "2002: graffiti characters)",
        "dataset": {
            "seed": cs.seed, "letters": "".join(cs.letters),
            "n_samples": len(cs.samples),
            "samples_per_letter": len(cs.samples) // max(len(cs.letters), 1),
            "rate_hz": D.RATE_HZ, "columns": list(D.COLUMNS),
            "stroke_duration_s": {"min": min(dur), "max": max(dur)},
            "parameters": {
                "height_mm": D.HEIGHT_MM, "size_spread": D.SIZE_SPREAD,
                "aspect_spread": D.ASPECT_SPREAD,
                "slant_deg": [D.SLANT_DEG_MEAN, D.SLANT_DEG_SD],
                "rotation_deg_sd": D.ROTATION_DEG_SD, "shape_jitter_em": D.SHAPE_JITTER_EM,
                "power_law_beta": list(D.BETA_RANGE), "speed_spread": D.SPEED_SPREAD,
                "piece_time_spread": D.PIECE_TIME_SPREAD, "corner_pause_s": D.CORNER_PAUSE_S,
                "onset_s": list(D.ONSET_S), "rest_end_s": list(D.REST_END_S),
                "noise_mm": D.NOISE_MM, "resolution_mm": D.RESOLUTION_MM,
            },
        },
        "preprocessing": {"lowpass_hz": E.FILTER_HZ, "lowpass": "2nd-order Butterworth, "
                          "forward-backward", "trim_speed_fraction": E.TRIM_SPEED_FRACTION,
                          "trim_margin_samples": E.TRIM_MARGIN},
        "policy": {"n_basis": E.N_BASIS, "method": E.METHOD, "dofs": list(D.COLUMNS)},
        "classification": {
            "method": "leave-one-out: a sample goes to the letter whose other samples have the "
                      "highest mean correlation w_a.w_b/(|w_a||w_b|) with it",
            "features": "forcing (headline): each weight times the mean input it multiplies "
                        "(Psi-weighted over the demo: dmp x (g - y0), cp2001 v); amplitude: "
                        "weights times g - y0; raw_weights: the weights as fitted",
            "chance": 1.0 / len(cs.letters),
            "refused_samples": "a sample the kind cannot fit counts as misclassified",
        },
        "fit_error": {
            "definition": "per sample and coordinate: RMS(rollout - demo) / (max - min of the "
                          "demo); the rollout of the fitted policy from its start to its goal "
                          "at 1 ms, compared at the 100 Hz samples; nrmse_*: against the "
                          "prepared (low-passed) demo the policy was fitted to, "
                          "nrmse_recording_*: against the unfiltered recording",
            "weak_fit_threshold": E.WEAK_FIT_NRMSE,
            "dmp_target": DMP_TARGET_NRMSE,
        },
        "kinds": {kind: _kind_block(res, kind) for kind in res.kinds},
        "confusion": {"rows": list(cs.letters), "columns": [*cs.letters, "refused"],
                      **{kind: kr.confusion.tolist() for kind, kr in res.kinds.items()}},
        "timings_s": {**res.timings, **(timings or {})},
    }


def write_report(res: Results, out: str | Path, figures: dict[str, Path],
                 timings: dict[str, float] | None = None) -> dict[str, Any]:
    out = Path(out)
    rep = build_report(res, timings)
    (out / "report.json").write_text(json.dumps(rep, indent=1))
    ds = rep["dataset"]
    L = ["# Single-stroke characters: fit and classification by weight correlation\n",
         f"Generated by `cpsim characters`; dataset seed {ds['seed']}, {len(ds['letters'])} "
         f"letters ({ds['letters']}) x {ds['samples_per_letter']} samples, {ds['rate_hz']:g} Hz "
         f"pen positions, strokes of {ds['stroke_duration_s']['min']:.2f}-"
         f"{ds['stroke_duration_s']['max']:.2f} s. Each sample is fitted with both policy kinds "
         f"({E.METHOD}, N = {E.N_BASIS} per coordinate) after a {E.FILTER_HZ:g} Hz low-pass "
         "and trimming of the rest. Numbers are in `report.json`; how the data are made is in "
         "docs/characters.md.\n",
         "| kind | LOO accuracy | (amplitude / raw weights) | fit error mean | worst | "
         "samples <= 0.5 % | samples > 5 % | refused |",
         "|---|---|---|---|---|---|---|---|"]
    for kind, k in rep["kinds"].items():
        w = k["nrmse_worst"]
        L.append(f"| {kind} | **{k['loo_accuracy']:.3f}** | "
                 f"{k['loo_accuracy_variants']['amplitude']:.3f} / "
                 f"{k['loo_accuracy_variants']['raw_weights']:.3f} | "
                 f"{100 * k['nrmse_mean']:.2f} % | {100 * k['nrmse_max']:.1f} % "
                 f"({w['letter']} #{w['index']}) | {k['fraction_samples_within_0p5pct']:.2f} | "
                 f"{k['fraction_samples_above_5pct']:.2f} | {k['n_refused']} |")
    L.append(f"\nChance: {rep['classification']['chance']:.3f}. Fit error: RMS / range per "
             "coordinate of the policy's own rollout against the demo it was fitted to "
             "(against the unfiltered recording: "
             + ", ".join(f"{kind} mean {100 * k['nrmse_recording_mean']:.2f} %"
                         for kind, k in rep["kinds"].items()) + ").\n")
    L.append("## Figures\n")
    for name, p in figures.items():
        L.append(f"![{name}]({Path(p).name})\n")
    L.append("## Per letter (headline features)\n")
    kinds = list(rep["kinds"])
    L.append("| letter | " + " | ".join(f"{k} LOO | {k} fit mean | {k} worst" for k in kinds)
             + " |")
    L.append("|---|" + "---|---|---|" * len(kinds))
    for letter in res.cs.letters:
        cells = []
        for k in kinds:
            pl = rep["kinds"][k]["per_letter"][letter]
            cells.append(f"{pl['loo_accuracy']:.2f} | {100 * (pl['nrmse_mean'] or np.nan):.2f} % "
                         f"| {100 * (pl['nrmse_max'] or np.nan):.1f} %")
        L.append(f"| {letter} | " + " | ".join(cells) + " |")
    for kind in kinds:
        weak = rep["kinds"][kind]["weak_fits"]
        L.append(f"\n## {kind}: samples fitted worse than {100 * E.WEAK_FIT_NRMSE:g} % "
                 f"({len(weak)} of {ds['n_samples']})\n")
        if kind == "cp2001":
            L.append("cp2001's p = w v cannot move a coordinate while v = 0 (the paper's footnote "
                     "1): a letter whose start and end are close in x or y (A, K, M, O, U, V, W "
                     "...) needs a direction reversal the policy cannot make. Column "
                     "`|g - y0| / range` shows how close. (`cpsim.fit` warns about such fits "
                     "with `cpsim.FitWarning` once issue [I] is merged; the numbers here are "
                     "computed independently from the rollouts.)\n")
        if not weak:
            L.append("None.\n")
            continue
        L.append("| sample | letter | RMS/range x | y | abs(g - y0) / range x | y | note |\n"
                 "|---|---|---|---|---|---|---|")
        for w in weak:
            e = ["-" if v is None else f"{100 * v:.1f} %" for v in w["nrmse"]]
            c = w["goal_minus_start_over_range"]
            note = "refused: start equals goal" if w["refused"] else ""
            L.append(f"| {w['sample']} | {w['letter']} #{w['index']} | {e[0]} | {e[1]} | "
                     f"{c[0]:.3f} | {c[1]:.3f} | {note} |")
    tm = rep["timings_s"]
    L.append("\n## Timings [s]\n")
    L.append(", ".join(f"{k} {v:.2f}" for k, v in tm.items()) + "\n")
    (out / "report.md").write_text("\n".join(L))
    return rep
