"""Benchmark: the reaching experiment (issue 6, seed §4.2).

Rows: wall time of the full ``cpsim reproduce`` (dataset, fits, prediction and correlation
grids, classification, physical replay on the humanoid, figures, report; target <= 120 s);
time to fit all 75 movements; time to make the dataset; and the headline numbers of the run
(fit NRMSE, neighbour ratios, classification accuracy, physical hand error). ``quick`` skips the
physical replay and the figures' share is still measured.
"""

from __future__ import annotations

import functools
import statistics
import tempfile
import time
from typing import Any

from cpsim.bench.report import make_row
from cpsim.reaching.dataset import make_dataset
from cpsim.reaching.experiment import Config, fit_all

SECTION = "reaching"
#: Target of issue 6 for the whole reproduction [s].
REPRODUCE_TARGET_S = 120.0


_row = functools.partial(make_row, SECTION)


def run(quick: bool = False) -> list[dict[str, Any]]:
    from cpsim.reaching.cli import reproduce

    rows = []
    t0 = time.perf_counter()
    ds = make_dataset(0)
    rows.append(_row("make dataset (75 movements)", time.perf_counter() - t0, "s"))
    fit_all(ds, Config())  # warm the numba kernels
    times = []
    for _ in range(1 if quick else 5):
        t1 = time.perf_counter()
        fit_all(ds, Config())
        times.append(time.perf_counter() - t1)
    rows.append(_row("fit all 75 movements (cp2001, rls, N=25)", statistics.median(times) * 1e3,
                     "ms", note=f"median of {len(times)}"))
    with tempfile.TemporaryDirectory() as out:
        t2 = time.perf_counter()
        rep = reproduce(out, seed=0, physical=not quick, n_seeds=4 if quick else 20)
        wall = time.perf_counter() - t2
    rows.append(_row("cpsim reproduce" + (" (no physical replay)" if quick else ""), wall, "s",
                     target=REPRODUCE_TARGET_S))
    nb = rep["neighbours"]
    rows.append(_row("fit nrmse mean", rep["fit"]["nrmse_mean"], "1"))
    rows.append(_row("fit nrmse max", rep["fit"]["nrmse_max"], "1"))
    rows.append(_row("prediction error vertical/horizontal",
                     nb["prediction_error_vertical_over_horizontal"], "1", target=1.0,
                     note="paper: < 1"))
    rows.append(_row("correlation vertical/horizontal", nb["correlation_vertical_over_horizontal"],
                     "1", target=1.0, better="higher", note="paper: > 1"))
    sr = rep["over_seeds"]
    if sr["n"] > 1:
        for key, better in (("prediction_error_vertical_over_horizontal", "lower"),
                            ("correlation_vertical_over_horizontal", "higher")):
            v = sr[key]
            rows.append(_row(f"{key.replace('_', ' ')}, median of {sr['n']} seeds", v["median"],
                             "1", target=1.0, better=better,
                             note=f"95 % CI {v['ci95'][0]:.2f}-{v['ci95'][1]:.2f}, "
                                  f"{v['n_agreeing']}/{sr['n']} seeds agree"))
    rows.append(_row("classification accuracy (target)",
                     rep["classification"]["accuracy"]["target"], "1", better="higher"))
    rows.append(_row("classification accuracy (column group)",
                     rep["classification"]["accuracy"]["column"], "1", better="higher"))
    if rep["physical"]:
        rows.append(_row("physical replay max final hand error",
                         rep["physical"]["hand_final_error_m"]["max"] * 1e3, "mm"))
    return rows
