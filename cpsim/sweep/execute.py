"""Run a sweep's runs serially or on Dask, handing each row back as soon as its run finishes.

Dask: with no scheduler address a ``LocalCluster`` of N single-threaded worker *processes* is
started (simulation is Python-heavy and holds the GIL, so threads would not help); with an
address, runs go to that existing cluster (``Client(address)``); its workers need cpsim and
any policy files the scenarios name.

A run that raises, or whose worker dies, becomes a row with ``status = "error"`` and the
message; a diverged run is a row with ``status = "diverged"`` (and its cause), a run that says
it failed (``metrics["failure"]``) one with ``status = "failed"``. The sweep always goes on.
"""

from __future__ import annotations

import os
import signal
import socket
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from cpsim.errors import CpsimError
from cpsim.sweep.plan import RunSpec
from cpsim.sweep.results import METRIC_COLUMNS

#: Dask settings of the local cluster's workers (a remote cluster keeps its own).
WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    # Event-loop health check, memory and system monitors wake the worker's loop thread every
    # 20, 100 and 500 ms, each time taking the GIL from the run: less often is enough here.
    "distributed.admin.tick.interval": "200ms",
    "distributed.worker.memory.monitor-interval": "500ms",
    "distributed.admin.system-monitor.interval": "2s",
}

#: Folder of a sweep's kept runs (``[sweep] save``), one subfolder per run id.
RUNS_DIR = "runs"
#: Called with each finished row, in completion order.
OnRow = Callable[[dict[str, Any]], None]


def _base_row(run: RunSpec) -> dict[str, Any]:
    return {"run_id": run.run_id, "index": run.index, **run.values, "seed": run.seed,
            "coupling": run.coupling, **dict.fromkeys(METRIC_COLUMNS)}


def _one_line(e: BaseException) -> str:
    msg = " ".join(str(e).split())
    return f"{type(e).__name__}: {msg}" if msg else type(e).__name__


def run_one(run: RunSpec, save: Sequence[str] = (), out_dir: str | Path | None = None
            ) -> dict[str, Any]:
    """Run one sweep run and return its row; never raises (an exception becomes the row's error).

    This is the function the Dask workers execute; it imports the runner lazily so a worker
    pays the import once, on its first run. The set-up that runs share (scene, robot, policy,
    nominal plan) comes from the process's :data:`cpsim.sim.cache.PROCESS_CACHE`; the results
    are bit-identical to a fresh run. ``save`` ("log", "plot") keeps those files of the run in
    ``out_dir/runs/<run_id>/``; without it nothing is written and no scene XML is made.
    """
    row = _base_row(run)
    t0 = time.perf_counter()
    try:
        from cpsim.sim.cache import run_cached

        result = run_cached(run.scenario, seed=run.seed, coupling=run.coupling,
                            keep_scene_xml="log" in save)
        if save:
            _save_run(result, save, Path(out_dir or ".") / RUNS_DIR / run.run_id)
        m = result.metrics
        row["loop_s"] = result.meta["loop_time_s"]  # not a column: for the benchmark
        row.update({k: m.get(k) for k in METRIC_COLUMNS})
        if m.get("diverged"):
            row["status"] = "diverged"
            row["error"] = f"diverged at {m.get('diverged_at_s')} s: {m.get('diverged_cause')}"
        elif m.get("failure"):
            row["status"] = "failed"
            row["error"] = str(m["failure"])
        else:
            row["status"] = "ok"
            row["error"] = None
    except Exception as e:  # noqa: BLE001 - any failure of one run is recorded, not raised
        row["status"] = "error"
        row["error"] = _one_line(e)
        row["traceback"] = traceback.format_exc(limit=8)
    row["wall_s"] = time.perf_counter() - t0
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row


def _save_run(result: Any, save: Sequence[str], folder: Path) -> None:
    """Write the files ``save`` asks for into ``folder``, replacing it whole."""
    import json

    from cpsim.outputs import staged_dir

    with staged_dir(folder) as tmp:
        if "log" in save:
            from cpsim.sim import save_log

            (tmp / "metrics.json").write_text(
                json.dumps(result.metrics, indent=2, allow_nan=False) + "\n")
            save_log(result, tmp / "log.npz")
        if "plot" in save:
            from cpsim.plots import plot_run

            plot_run(result.log, result.meta, tmp / "plot.png")


def warm_up(scenario: Any = None) -> int:
    """Import the runner (and run a scenario if given: it fills this process's cache and
    loads the compiled kernels) so later runs pay no start-up cost."""
    import cpsim.sim.cache  # noqa: F401

    if scenario is not None:
        run_one(RunSpec("warm-up", 0, {}, {}, scenario.run["seed"],
                        scenario.coupling["enabled"], scenario))
    return os.getpid()


def run_serial(runs: Iterable[RunSpec], on_row: OnRow, save: Sequence[str] = (),
               out_dir: str | Path | None = None) -> None:
    """Run in this process, one after the other."""
    for r in runs:
        on_row(run_one(r, save, out_dir))


@contextmanager
def dask_client(workers: int = 2, scheduler: str | None = None,
                timeout_s: float = 5.0) -> Iterator[Any]:
    """A Dask client: to ``scheduler`` if given, else to a new local cluster of worker processes.

    A scheduler that does not answer within ``timeout_s`` is an error (Dask waits 30 s). The
    local cluster (and the client) are closed on exit, also on an interrupt.
    """
    import logging

    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            with dask.config.set({"distributed.comm.timeouts.connect": f"{timeout_s}s"}):
                client = Client(scheduler, timeout=timeout_s)
        except Exception as e:  # noqa: BLE001 - any failure to connect (a non-Dask peer can
            # answer with garbage that Dask then fails to decode) means the sweep cannot start
            raise CpsimError(f"--scheduler {scheduler}: cannot connect within {timeout_s:g} s "
                             f"({_one_line(e)[:200]})") from None
        try:
            yield client
        finally:
            client.close()
        return
    # Worker processes start with SIGINT ignored (the disposition survives their exec), so a
    # Ctrl-C reaches only this process, which records what is done and closes the cluster;
    # otherwise every worker prints its own KeyboardInterrupt traceback.
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if in_main else None
    try:
        # The workers' statistical profiler samples every thread's stack every 10 ms, holding
        # the GIL that the (pure-Python) control loop needs: off, as in WORKER_CONFIG.
        with dask.config.set(WORKER_CONFIG):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR)
    finally:
        if in_main and previous is not None:
            signal.signal(signal.SIGINT, previous)
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def run_dask(runs: Iterable[RunSpec], on_row: OnRow, client: Any, save: Sequence[str] = (),
             out_dir: str | Path | None = None) -> None:
    """Submit every run to the client's cluster and hand rows back as they complete.

    On an interrupt (or an exception from ``on_row``) the runs still pending are cancelled and
    the exception propagates; rows already handed back are kept by the caller.
    """
    from distributed import as_completed

    runs = list(runs)
    if not runs:
        return
    futures = {}
    for r in runs:
        # pure=False: the key must not be reused across sweeps; run_id keeps it readable.
        fut = client.submit(run_one, r, tuple(save), None if out_dir is None else str(out_dir),
                            pure=False, key=f"cpsim-run-{r.run_id}-{time.time_ns()}")
        futures[fut.key] = (fut, r)
    try:
        # with_results: the results arrive on Dask's own thread, so this thread only waits
        # on a condition (an interrupt lands here, not inside one of Dask's sync calls).
        for fut, result in as_completed([f for f, _ in futures.values()], with_results=True,
                                        raise_errors=False):
            _, r = futures[fut.key]
            if fut.status == "error":  # a lost worker, a pickling failure
                exc = result[1] if isinstance(result, tuple) and len(result) == 3 else result
                row = _base_row(r)
                row.update({"status": "error", "error": _one_line(exc), "wall_s": None,
                            "worker": None})
            else:
                row = result
            fut.release()
            on_row(row)
    finally:
        pending = [f for f, _ in futures.values() if not f.done()]
        if pending:
            client.cancel(pending)


def execute(runs: Iterable[RunSpec], on_row: OnRow, *, workers: int = 2,
            scheduler: str | None = None, client: Any = None, save: Sequence[str] = (),
            out_dir: str | Path | None = None) -> None:
    """Run the runs: serially when ``workers == 0`` and no scheduler/client is given, else on Dask.

    ``client`` reuses an existing Dask client (tests, benchmarks); otherwise one is made from
    ``scheduler`` or a new local cluster of ``workers`` processes. ``save`` and ``out_dir``:
    see :func:`run_one` (a remote cluster's workers write to ``out_dir`` on their machines).
    """
    if client is not None:
        run_dask(runs, on_row, client, save, out_dir)
    elif scheduler is None and workers == 0:
        run_serial(runs, on_row, save, out_dir)
    else:
        with dask_client(workers, scheduler) as c:
            run_dask(runs, on_row, c, save, out_dir)
