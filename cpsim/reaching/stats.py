"""The §4.2 findings over many dataset seeds: median, bootstrap interval, agreement with the paper.

Each dataset seed is one independent draw of the synthetic recording (75 reaches), so the seed
is the unit of replication. For each finding we report, over the n seeds:

- ``median`` of the per-seed values;
- ``ci95``: the 95 % percentile bootstrap interval of that median (resampling the seeds with
  replacement, :data:`N_BOOTSTRAP` resamples, fixed generator so the report is reproducible);
- ``fraction_agreeing``: the share of seeds on the paper's side of the reference (1 for the
  ratios, chance for the accuracies);
- ``sign_test_p``: one-sided exact binomial (sign) test of "the seeds fall on the paper's side
  no more often than on the other", i.e. P(X >= n_agreeing | n, 1/2).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb
from typing import Any

import numpy as np

#: Bootstrap resamples of the median over seeds.
N_BOOTSTRAP: int = 10_000
#: Seed of the bootstrap's generator.
BOOTSTRAP_SEED: int = 0
#: Name of the statistical method, written into report.json.
METHOD = (f"percentile bootstrap over dataset seeds ({N_BOOTSTRAP} resamples with replacement) "
          "of the median; agreement = share of seeds on the paper's side; one-sided exact sign "
          "test")


@dataclass(frozen=True)
class Finding:
    """A per-seed value and where the paper puts it: ``side`` "below" or "above" the reference,
    which is a number or the name of a per-seed column (a chance level)."""

    key: str
    side: str
    reference: float | str
    paper: str
    headline: bool = True


FINDINGS: tuple[Finding, ...] = (
    Finding("prediction_error_vertical_over_horizontal", "below", 1.0,
            "vertical neighbours are predicted better than horizontal ones (ratio < 1)"),
    Finding("correlation_vertical_over_horizontal", "above", 1.0,
            "vertical neighbours' weights correlate more than horizontal ones' (ratio > 1); "
            "the paper's formula, whole 100-weight vectors normalised"),
    Finding("correlation_per_joint_normalised_vertical_over_horizontal", "above", 1.0,
            "the same with each joint's 25 weights normalised separately (a named variant, "
            "not the paper's formula)", headline=False),
    Finding("classification_target", "above", "chance_target",
            "leave-one-out by highest weight correlation beats chance (target)"),
    Finding("classification_column", "above", "chance_column",
            "leave-one-out by highest weight correlation beats chance (column group)"),
)


def bootstrap_median_ci(values: np.ndarray, n_boot: int = N_BOOTSTRAP,
                        seed: int = BOOTSTRAP_SEED) -> tuple[float, float]:
    """95 % percentile bootstrap interval of the median of ``values`` (n,)."""
    v = np.asarray(values, float)
    if v.size == 1:
        return float(v[0]), float(v[0])
    idx = np.random.default_rng(seed).integers(0, v.size, size=(n_boot, v.size))
    med = np.median(v[idx], axis=1)
    lo, hi = np.percentile(med, [2.5, 97.5])
    return float(lo), float(hi)


def sign_test_p(k: int, n: int) -> float:
    """P(X >= k) for X ~ Binomial(n, 1/2)."""
    return float(sum(comb(n, i) for i in range(k, n + 1)) / 2**n)


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The ``over_seeds`` block of report.json from per-seed rows (see
    :func:`cpsim.reaching.experiment.seed_findings`)."""
    out: dict[str, Any] = {"n": len(rows), "seeds": [r["seed"] for r in rows],
                           "method": METHOD}
    for f in FINDINGS:
        pairs = [(r[f.key], r[f.reference] if isinstance(f.reference, str) else f.reference)
                 for r in rows if r.get(f.key) is not None]
        if not pairs:
            out[f.key] = None
            continue
        v = np.array([p[0] for p in pairs], float)
        ref = np.array([p[1] for p in pairs], float)
        agree = v < ref if f.side == "below" else v > ref
        k = int(agree.sum())
        out[f.key] = {
            "median": float(np.median(v)), "ci95": list(bootstrap_median_ci(v)),
            "fraction_agreeing": k / v.size, "n_agreeing": k,
            "sign_test_p": sign_test_p(k, int(v.size)),
            "min": float(v.min()), "max": float(v.max()),
            "paper_side": f"{f.side} {ref[0]:.3g}" if np.ptp(ref) == 0 else f"{f.side} chance",
            "reference": float(np.median(ref)),
            "paper": f.paper, "headline": f.headline,
        }
    out["per_seed"] = rows
    return out
