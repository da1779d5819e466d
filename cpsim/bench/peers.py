"""Benchmark: cpsim against movement_primitives and pydmps doing the same fit and rollout.

Same demo for all (the 4-DOF, 2 s minimum-jerk reach of :func:`cpsim.policy.demo.bench_demo`,
100 Hz, 25 basis functions per DOF), same job: learn the demo, then roll the learned
movement out for its 2 s at dt = 1 ms (2000 steps). cpsim runs its DMP kind (the formulation the
peers implement) with batch least squares; the peers run their defaults. Rows: ms per fit, per
rollout and per fit + rollout for each, and the peers' time over cpsim's as a speed-up (target
>= 5x); then fitting all 75 reaches of the reaching experiment (target <= 0.3 s) by cpsim and
by each peer. Timings are medians over repeats.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from cpsim.bench.report import make_row, median_time_s
from cpsim.errors import FitWarning
from cpsim.policy import fit
from cpsim.policy.demo import bench_demo, min_jerk

SECTION = "peers"
#: Targets of issue 8: peer time / cpsim time for the same work; all 75 reaches fitted [s].
SPEEDUP_TARGET = 5.0
FIT75_TARGET_S = 0.3
DT = 1e-3
N_BASIS = 25


_row = functools.partial(make_row, SECTION)


def _cpsim(t: np.ndarray, y: np.ndarray) -> tuple[Callable, Callable]:
    pol = fit(t, y, kind="dmp", method="lsq", n_basis=N_BASIS)
    return (lambda: fit(t, y, kind="dmp", method="lsq", n_basis=N_BASIS),
            lambda: pol.rollout(dt=DT))


def _movement_primitives(t: np.ndarray, y: np.ndarray) -> tuple[Callable, Callable]:
    from movement_primitives.dmp import DMP

    def make():
        dmp = DMP(n_dims=y.shape[1], execution_time=float(t[-1]), dt=DT,
                  n_weights_per_dim=N_BASIS, int_dt=DT)
        dmp.imitate(t, y)
        dmp.configure(start_y=y[0], goal_y=y[-1])
        return dmp

    dmp = make()
    return make, dmp.open_loop


def _pydmps(t: np.ndarray, y: np.ndarray) -> tuple[Callable, Callable]:
    from pydmps.dmp_discrete import DMPs_discrete

    dur = float(t[-1] - t[0])

    def make():
        d = DMPs_discrete(n_dmps=y.shape[1], n_bfs=N_BASIS, dt=DT / dur)
        d.imitate_path(y_des=y.T.copy())
        return d

    d = make()

    def rollout():
        d.reset_state()
        return d.rollout()

    return make, rollout


PEERS: dict[str, Callable] = {"movement_primitives": _movement_primitives, "pydmps": _pydmps}


def reaches_75() -> tuple[list[tuple[np.ndarray, np.ndarray]], str]:
    """The 75 reaches of the reaching experiment as (t, y) pairs, and where they came from
    (the reaching engineer's dataset, or 75 seeded 4-DOF min-jerk reaches of 1-3 s at 100 Hz)."""
    try:
        from cpsim.reaching.dataset import make_dataset

        ds = make_dataset(0)
        return [(tr.t, tr.y) for tr in ds.trials], "cpsim.reaching dataset, seed 0"
    except Exception as exc:  # the reaching package is someone else's and may be mid-change
        rng = np.random.default_rng(0)
        out = []
        for _ in range(75):
            dur = rng.uniform(1.0, 3.0)
            t = np.arange(int(round(dur * 100)) + 1) / 100.0
            start = rng.uniform(-0.5, 0.5, 4)
            out.append((t, min_jerk(t, start, start + rng.uniform(0.2, 1.0, 4)
                                    * rng.choice([-1, 1], 4))))
        return out, f"synthetic min-jerk (reaching dataset unavailable: {type(exc).__name__})"


def run(quick: bool) -> list[dict[str, Any]]:
    """Measure and return benchmark rows (see cpsim.bench)."""
    repeats = 3 if quick else 11
    t, y = bench_demo(4)
    rows: list[dict[str, Any]] = []
    ours_fit, ours_ro = _cpsim(t, y)
    f_ms = median_time_s(ours_fit, repeats * 3) * 1e3
    r_ms = median_time_s(ours_ro, repeats * 3) * 1e3
    rows += [_row("cpsim fit", f_ms, "ms", note="dmp kind, lsq, 4 DOF, 201 samples, 25 basis"),
             _row("cpsim rollout", r_ms, "ms", note="2000 steps of 1 ms, RK4"),
             _row("cpsim fit+rollout", f_ms + r_ms, "ms")]
    for label, make in PEERS.items():
        try:
            p_fit, p_ro = make(t, y)
            pf = median_time_s(p_fit, repeats) * 1e3
            pr = median_time_s(p_ro, repeats) * 1e3
        except Exception as exc:  # a peer that is not installed or fails is a note, not fatal
            rows.append(_row(f"{label}", None, "-",
                             note=f"not run: {type(exc).__name__}: {exc}"[:200]))
            continue
        rows += [
            _row(f"{label} fit", pf, "ms", ratio_to="cpsim fit"),
            _row(f"{label} rollout", pr, "ms", ratio_to="cpsim rollout",
                 note="2000 steps of 1 ms"),
            _row(f"{label} fit+rollout", pf + pr, "ms", ratio_to="cpsim fit+rollout"),
            _row(f"speed-up over {label}", (pf + pr) / (f_ms + r_ms), "x", SPEEDUP_TARGET,
                 "higher", note="peer fit+rollout time / cpsim's, same demo and steps"),
        ]

    demos, source = reaches_75()
    with warnings.catch_warnings():  # cp2001's out-and-back elbows warn (FitWarning)
        warnings.simplefilter("ignore", FitWarning)
        for tt, yy in demos[:2]:
            fit(tt, yy)  # warm the kernels
        s = median_time_s(lambda: [fit(tt, yy) for tt, yy in demos], 1 if quick else 5)
    rows.append(_row("cpsim fit all 75 reaches", s, "s", FIT75_TARGET_S,
                     note=f"cp2001, rls, 25 basis, 4 DOF; {source}"))
    for label in PEERS:
        try:
            if label == "movement_primitives":
                from movement_primitives.dmp import DMP

                def fit75():
                    for tt, yy in demos:
                        DMP(n_dims=4, execution_time=float(tt[-1]), dt=0.01,
                            n_weights_per_dim=N_BASIS).imitate(tt, yy)
            else:
                from pydmps.dmp_discrete import DMPs_discrete

                def fit75():
                    for tt, yy in demos:
                        DMPs_discrete(n_dmps=4, n_bfs=N_BASIS, dt=0.01 / float(tt[-1])
                                      ).imitate_path(y_des=yy.T.copy())
            ps = median_time_s(fit75, 1)
            rows.append(_row(f"{label} fit all 75 reaches", ps, "s",
                             ratio_to="cpsim fit all 75 reaches"))
        except Exception as exc:
            rows.append(_row(f"{label} fit all 75 reaches", None, "s",
                             note=f"not run: {type(exc).__name__}: {exc}"[:200]))
    return rows
