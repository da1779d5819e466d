"""Benchmark: the policy kinds on drawn characters (issue 17, the seed's ref. [8]).

Rows: time to fit the whole character set (26 letters x 10 samples) with each kind (rls,
N = 25); the dmp fit's reproduction error on it (RMS / range per coordinate: mean, worst, and
the share of samples whose worst coordinate is within the 0.5 % target), the same for cp2001
(which cannot follow strokes that return in a coordinate, the seed's footnote 1), and the
leave-one-out accuracy of each kind.
"""

from __future__ import annotations

import functools
import time
from typing import Any

import numpy as np

from cpsim.bench.report import make_row

SECTION = "characters"
#: The dmp target of issue 17: RMS / range within this where the shape allows.
DMP_TARGET_NRMSE = 0.005
#: Target of the leave-one-out accuracy for both kinds.
LOO_TARGET = 0.95

_row = functools.partial(make_row, SECTION)


def run(quick: bool = False) -> list[dict[str, Any]]:
    from cpsim.characters.dataset import make_dataset
    from cpsim.characters.experiment import (
        KINDS,
        correlations,
        fit_sample,
        loo,
        prepare,
        reproduction_error,
        shape_weights,
        try_fit,
    )

    cs = make_dataset(0, n_samples=4 if quick else 10)
    prepared = [prepare(s.t, s.y) for s in cs.samples]
    labels = cs.labels()
    fit_sample(*prepared[0], "dmp")  # warm the kernels
    rows = []
    for kind in KINDS:
        t0 = time.perf_counter()
        fits = [try_fit(t, y, kind)[0] for t, y in prepared]
        dt = time.perf_counter() - t0
        rows.append(_row(f"fit {len(prepared)} characters ({kind}, rls, N=25)", dt * 1e3, "ms"))
        ok = [k for k, p in enumerate(fits) if p is not None]
        err = np.array([reproduction_error(fits[k], *prepared[k]) for k in ok])
        worst = err.max(axis=1)
        target = DMP_TARGET_NRMSE if kind == "dmp" else None
        rows.append(_row(f"{kind} fit RMS/range mean", err.mean(), "1", target=target))
        k_worst = ok[int(worst.argmax())]
        rows.append(_row(f"{kind} fit RMS/range worst", worst.max(), "1", target=target,
                         note=f"letter {cs.samples[k_worst].letter} "
                              f"#{cs.samples[k_worst].index}"))
        per_letter = {L: float(worst[labels[ok] == i].max()) for i, L in enumerate(cs.letters)
                      if (labels[ok] == i).any()}
        over = "".join(L for L, v in per_letter.items() if v > DMP_TARGET_NRMSE)
        rows.append(_row(f"{kind} samples within 0.5 % RMS/range", float(np.mean(
            worst <= DMP_TARGET_NRMSE)), "1", target=1.0 if kind == "dmp" else None,
            better="higher", note=f"letters with a sample above: {over or 'none'}"))
        pred = np.full(len(fits), -1)
        pred[ok] = loo(correlations([shape_weights(fits[k]) for k in ok]), labels[ok])
        rows.append(_row(f"{kind} leave-one-out accuracy", float((pred == labels).mean()), "1",
                         target=LOO_TARGET, better="higher",
                         note=f"{len(fits) - len(ok)} refused"))
    return rows
