"""Benchmark: a 16-run sweep serially and on a 2-worker Dask ``LocalCluster``.

Sweep: the shipped ``push`` scenario (3.5 s; 1 s with --quick), push magnitude (4) x onset (2)
x coupling on/off. Both sides are timed warm: the serial side after one run in this process,
the Dask side after every worker has done one run (numba's kernels and the model are loaded
once per process; that start-up is reported on its own row, with the cluster's start).

A one-worker cluster runs the same sweep for the per-run overhead beside the control loop
(set-up, nominal plan, metrics, Dask's round trip: what :mod:`cpsim.sim.cache` keeps small).

Dask's per-run overhead is what the cluster adds beyond the runs' own compute:
(workers x sweep wall time - sum of the runs' wall times on the workers) / runs; a no-op
task's round trip (submit, run, result) is reported beside it.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

SECTION = "sweep"
#: Worker processes of the local cluster (this machine kind has 2 cores).
WORKERS = 2


def _noop(x: int) -> int:
    return x


def _run_chunk(chunk: list) -> float:
    """Run some sweep runs in this (pool) process; return their wall time [s]."""
    from cpsim.sweep.execute import run_one

    t0 = time.perf_counter()
    for r in chunk:
        run_one(r)
    return time.perf_counter() - t0


def _plain_processes(runs: list, warm: Any) -> float:
    """Wall time of the runs split over WORKERS plain processes (no Dask), warmed first.

    The machine's own ceiling for the speed-up: what two processes get from two cores under
    the load of the moment, against which Dask's speed-up is judged.
    """
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from cpsim.sweep.execute import warm_up

    with ProcessPoolExecutor(WORKERS, mp_context=mp.get_context("spawn"),
                             initializer=warm_up, initargs=(warm,)) as pool:
        list(pool.map(_run_chunk, [[] for _ in range(WORKERS)]))  # both processes up
        t0 = time.perf_counter()
        list(pool.map(_run_chunk, [runs[i::WORKERS] for i in range(WORKERS)]))
        return time.perf_counter() - t0


def _cache_hits() -> dict:
    from cpsim.sim.cache import PROCESS_CACHE

    return dict(PROCESS_CACHE.hits)


def _one_worker(runs: list, repeats: int) -> dict[str, Any]:
    """The sweep on a one-worker Dask cluster, warmed by one run: wall time per run, mean
    control-loop time of its runs (each run's own ``loop_s``), and the worker's cache hits."""
    from cpsim.sweep.execute import dask_client, run_dask, warm_up

    walls, loops, runs_s = [], [], []
    with dask_client(workers=1) as client:
        client.wait_for_workers(1)
        client.run(warm_up, runs[0].scenario)
        for _ in range(repeats):
            rows: list[dict] = []
            t0 = time.perf_counter()
            run_dask(runs, rows.append, client)
            walls.append(time.perf_counter() - t0)
            loops.append(float(np.mean([r["loop_s"] for r in rows])))
            runs_s.append(float(np.mean([r["wall_s"] for r in rows])))
        hits = next(iter(client.run(_cache_hits).values()))
    best = int(np.argmin(walls))
    return {"per_run": walls[best] / len(runs), "loop": loops[best], "run": runs_s[best],
            "walls": walls, "hits": hits}


def _spec(duration_s: float) -> Any:
    from cpsim.sweep.spec import sweep_from_dict

    return sweep_from_dict({
        "sweep": {"name": "bench16", "scenario": "push", "coupling": [True, False]},
        "set": {"run.duration_s": duration_s},
        "vary": [
            {"key": "perturbation.0.force_n", "name": "push_n",
             "values": [50.0, 100.0, 150.0, 200.0], "direction": [0.0, 1.0, 1.0]},
            {"key": "perturbation.0.start_s", "name": "onset_s", "values": [0.3, 0.6],
             "follow": {"perturbation.0.stop_s": 0.2}},
        ],
    }, source="bench16")


def run(quick: bool) -> list[dict]:
    """Measure and return benchmark rows (see cpsim.bench)."""
    from cpsim.sweep.execute import dask_client, run_dask, run_one, warm_up
    from cpsim.sweep.plan import expand
    from cpsim.sweep.results import METRIC_COLUMNS

    duration = 1.0 if quick else 3.5
    runs = expand(_spec(duration))
    n = len(runs)

    repeats = 1 if quick else 3
    serial_rows: dict[str, dict] = {}
    dask_rows: dict[str, dict] = {}

    def serial() -> float:
        t0 = time.perf_counter()
        for r in runs:
            serial_rows[r.run_id] = run_one(r)
        return time.perf_counter() - t0

    def on_dask(client: Any) -> tuple[float, float]:
        t0 = time.perf_counter()
        run_dask(runs, lambda row: dask_rows.__setitem__(row["run_id"], row), client)
        return time.perf_counter() - t0, sum(r["wall_s"] for r in dask_rows.values())

    run_one(runs[0])  # warm this process
    t0 = time.perf_counter()
    with dask_client(workers=WORKERS) as client:
        client.wait_for_workers(WORKERS)
        t_start = time.perf_counter() - t0
        t0 = time.perf_counter()
        client.run(warm_up, runs[0].scenario)
        t_warm = time.perf_counter() - t0
        # Serial and Dask alternate, so that drifting load from other processes on a shared
        # machine hits both alike; the best of each is kept.
        t_serials: list[float] = []
        t_dasks: list[float] = []
        computes: list[float] = []
        t_plains: list[float] = []
        for _ in range(repeats):
            t_serials.append(serial())
            td, tc = on_dask(client)
            t_dasks.append(td)
            computes.append(tc)
            t_plains.append(_plain_processes(runs, runs[0].scenario))
        # Round trip of a task that does nothing, one at a time.
        trips = []
        for i in range(5 if quick else 30):
            t1 = time.perf_counter()
            client.submit(_noop, i, pure=False).result()
            trips.append(time.perf_counter() - t1)
    one = _one_worker(runs, repeats)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    t_serial = min(t_serials)
    best = int(np.argmin(t_dasks))
    t_dask, compute = t_dasks[best], computes[best]
    overhead_ms = (WORKERS * t_dask - compute) / n * 1e3
    same = all({k: dask_rows[i][k] for k in METRIC_COLUMNS}
               == {k: serial_rows[i][k] for k in METRIC_COLUMNS} for i in serial_rows)
    ok = sum(r["status"] == "ok" for r in dask_rows.values())
    per_run_serial = t_serial / n
    return [
        {"section": SECTION, "name": f"{n}-run sweep, serial", "value": t_serial, "unit": "s",
         "note": f"push scenario {duration:g} s, {per_run_serial * 1e3:.0f} ms per run, "
                 f"warm process; best of {', '.join(f'{t:.2f}' for t in t_serials)} s"},
        {"section": SECTION, "name": f"{n}-run sweep, Dask {WORKERS} workers", "value": t_dask,
         "unit": "s", "note": f"LocalCluster processes, warm workers; best of "
                 f"{', '.join(f'{t:.2f}' for t in t_dasks)} s; {ok}/{n} ok; metrics "
                 f"{'identical to' if same else 'DIFFER from'} serial"},
        {"section": SECTION, "name": "speed-up (serial / Dask)", "value": t_serial / t_dask,
         "unit": "x", "target": 1.8, "better": "higher",
         "note": f"{WORKERS} worker processes, 1 thread each"},
        {"section": SECTION, "name": "ceiling: 2 plain processes", "value":
         t_serial / min(t_plains), "unit": "x", "note": "speed-up of the same runs split over "
         f"{WORKERS} spawned processes without Dask, measured alongside: what the cores give "
         f"under the load of the moment (best of {', '.join(f'{t:.2f}' for t in t_plains)} s)"},
        {"section": SECTION, "name": "Dask overhead per run", "value": overhead_ms,
         "unit": "ms", "note": f"({WORKERS} x wall - sum of run times) / runs; run times sum "
                 f"to {compute:.2f} s"},
        {"section": SECTION, "name": "worker run time / serial run time",
         "value": compute / t_serial, "unit": "x",
         "note": "1.0 on idle cores; above 1 the workers shared the CPUs with other load "
                 f"(1-min load average {load:.1f})"},
        {"section": SECTION, "name": "no-op task round trip", "value":
         float(np.median(trips)) * 1e3, "unit": "ms", "note": "submit + result, one at a time"},
        {"section": SECTION, "name": "sweep overhead per run / loop", "value":
         (one["per_run"] - one["loop"]) / one["loop"], "unit": "x", "target": 0.25,
         "better": "lower", "note": f"one-worker Dask sweep: {one['per_run'] * 1e3:.1f} ms per "
         f"run (best of {', '.join(f'{t:.2f}' for t in one['walls'])} s for {n} runs), of which "
         f"the control loop {one['loop'] * 1e3:.1f} ms (mean), the rest of the run (set-up, "
         f"nominal plan, metrics) {(one['run'] - one['loop']) * 1e3:.1f} ms, Dask "
         f"{(one['per_run'] - one['run']) * 1e3:.1f} ms; cache hits on the worker: "
         f"{one['hits']}"},
        {"section": SECTION, "name": "sweep runs per second per worker",
         "value": 1.0 / one["per_run"], "unit": "1/s", "better": "higher",
         "note": f"one-worker Dask sweep; loop-bound limit 1 / loop time = "
                 f"{1.0 / one['loop']:.1f} runs/s"},
        {"section": SECTION, "name": "cluster start", "value": t_start, "unit": "s",
         "note": f"LocalCluster({WORKERS} processes) up; worker warm-up (imports, numba cache, "
                 f"first run) another {t_warm:.2f} s"},
        {"section": SECTION, "name": "cold Dask sweep", "value": t_start + t_warm + t_dask,
         "unit": "s", "note": "cluster start + warm-up + sweep (what a one-off CLI call "
                 "pays); speed-up vs serial "
                 f"{t_serial / (t_start + t_warm + t_dask):.2f}x"},
    ]
