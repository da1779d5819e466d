"""``cpsim sweep SWEEP.toml [--out DIR] [--workers N] [--scheduler ADDRESS] [--resume]``."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

from cpsim.errors import CpsimError

#: Default folder of a sweep's outputs: out/sweeps/<sweep name>.
OUT_ROOT = Path("out") / "sweeps"
#: Every file a sweep's folder may hold.
SWEEP_PRODUCTS = ("results.csv", "sweep.json", "summary.txt", "summary.png", "errors.txt",
                  "runs")
#: How long to wait for a --scheduler to answer [s] (Dask's own default is 30 s).
CONNECT_TIMEOUT_S = 5.0


def add_parser(sub: Any, name: str, help_: str) -> None:
    """Add the ``sweep`` subcommand to the CLI's subparsers."""
    p = sub.add_parser(name, help=help_, description="Run every variation of a scenario that "
                       "a sweep file names (docs/sweeps.md); write results.csv as runs finish, "
                       "then summary.png and summary.txt.")
    p.add_argument("sweep", help="a sweep TOML file (e.g. scenarios/sweeps/push_robustness.toml)")
    p.add_argument("--out", help="output folder (default: out/sweeps/<sweep name>)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the local Dask cluster (default: the number of "
                   "CPUs; 0 runs serially in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="submit to this existing Dask scheduler (e.g. tcp://10.0.0.5:8786) "
                   "instead of starting a local cluster")
    p.add_argument("--connect-timeout", type=float, default=CONNECT_TIMEOUT_S,
                   metavar="SECONDS", help="give up on a --scheduler that does not answer "
                   f"within this many seconds (default {CONNECT_TIMEOUT_S:g})")
    p.add_argument("--serial", action="store_true", help="run in this process, no Dask")
    p.add_argument("--resume", action="store_true",
                   help="keep the rows in DIR/results.csv and run only the runs not recorded")
    p.add_argument("--metric", help="metric of the summary (default: [summary] metric)")
    p.add_argument("--plan", action="store_true", help="list the runs and exit")
    p.add_argument("--robot", metavar="NAME_OR_DIR", help="run every point on this robot "
                   "(a shipped robot or a robot folder); overrides the scenario's [robot] name")
    p.set_defaults(func=cmd_sweep)


def _fmt_metric(v: Any) -> str:
    return "-" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v)


def cmd_sweep(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from cpsim.outputs import check_out_dir
    from cpsim.sweep.execute import dask_client
    from cpsim.sweep.plan import expand
    from cpsim.sweep.results import METRIC_COLUMNS, RESULTS_CSV, ResultsTable, columns
    from cpsim.sweep.spec import load_sweep

    spec = load_sweep(args.sweep)
    if args.robot is not None:
        import copy

        base = copy.deepcopy(spec.base)
        base.setdefault("robot", {})["name"] = args.robot
        spec = replace(spec, base=base)
    summary = spec.summary
    if args.metric is not None:
        if args.metric not in METRIC_COLUMNS or args.metric in ("diverged", "diverged_at_s"):
            raise CpsimError(f"--metric {args.metric}: allowed: one of "
                             + ", ".join(METRIC_COLUMNS[:-2]))
        summary = replace(summary, metric=args.metric)
    if args.workers is not None and args.workers < 0:
        raise CpsimError(f"--workers {args.workers}: allowed: an integer >= 0")
    if not (math.isfinite(args.connect_timeout) and args.connect_timeout > 0):
        raise CpsimError(f"--connect-timeout {args.connect_timeout:g}: allowed: seconds > 0")
    if args.serial and args.scheduler:
        raise CpsimError("--serial and --scheduler: allowed: one of them")
    runs = expand(spec)  # validates every run before any runs
    if args.plan:
        for r in runs:
            print(f"{r.index:4d} {r.run_id}  {r.label()}")
        print(f"{len(runs)} runs")
        return 0

    out = Path(args.out) if args.out else OUT_ROOT / spec.name
    # Nothing is written until the sweep can start: the folder is checked, the table only read,
    # and the scheduler connected, before the first file is made.
    check_out_dir(out, SWEEP_PRODUCTS)
    table = ResultsTable(out / RESULTS_CSV, columns([d.name for d in spec.dimensions]),
                         resume=args.resume)
    todo = [r for r in runs if r.run_id not in table.recorded]
    skipped = len(runs) - len(todo)
    workers = 0 if args.serial else (args.workers if args.workers is not None
                                      else (os.cpu_count() or 1))
    with contextlib.ExitStack() as stack:
        client = None
        if todo and (args.scheduler or workers > 0):
            client = stack.enter_context(dask_client(workers, args.scheduler,
                                                     timeout_s=args.connect_timeout))
        return _sweep(args, spec, summary, out, table, runs, todo, skipped, workers, client)
    raise AssertionError("unreachable")


def _sweep(args: argparse.Namespace, spec: Any, summary: Any, out: Path, table: Any,
           runs: list[Any], todo: list[Any], skipped: int, workers: int, client: Any) -> int:
    from cpsim.sweep.execute import execute
    from cpsim.sweep.results import RESULTS_CSV
    from cpsim.sweep.summary import text_summary, write_figure

    if not args.resume:  # a fresh sweep: no stale product of an abandoned one stays
        for name in SWEEP_PRODUCTS:
            if (out / name).is_dir():  # runs/: the kept runs of [sweep] save
                shutil.rmtree(out / name)
            else:
                (out / name).unlink(missing_ok=True)
    table.start()
    _write_manifest(out / "sweep.json", spec, len(runs))
    for line in table.rerun:
        print(f"{out / RESULTS_CSV}: {line}: dropped; the run is done again", file=sys.stderr)
    where = (f"scheduler {args.scheduler}" if args.scheduler else
             "this process (serial)" if workers == 0 else f"a local Dask cluster of {workers} "
             f"worker process{'es' if workers > 1 else ''}")
    print(f"sweep {spec.name}: {len(runs)} runs"
          + (f", {skipped} already recorded, {len(todo)} to run" if skipped else "")
          + f" on {where}; results in {out / RESULTS_CSV}", file=sys.stderr)

    labels = {r.run_id: r.label() for r in todo}
    t0 = time.perf_counter()
    done = 0
    errors_path = out / "errors.txt"

    def on_row(row: dict[str, Any]) -> None:
        nonlocal done
        table.append(row)
        done += 1
        if row.get("traceback"):
            with open(errors_path, "a") as f:
                f.write(f"run {row['run_id']} (index {row['index']}):\n{row['traceback']}\n")
        el = time.perf_counter() - t0
        eta = el / done * (len(todo) - done)
        label = labels[row["run_id"]]
        print(f"[{done:{len(str(len(todo)))}d}/{len(todo)}] {row['status']:<8} {label}  "
              f"{summary.metric}={_fmt_metric(row.get(summary.metric))}"
              + (f"  ({row['error']})" if row.get("error") else "")
              + f"  eta {eta:.0f} s", file=sys.stderr, flush=True)

    try:
        if todo:
            execute(todo, on_row, workers=0, client=client, save=spec.save, out_dir=out)
    except KeyboardInterrupt:
        print(f"sweep {spec.name}: interrupted; {len(table.recorded)} rows are in "
              f"{out / RESULTS_CSV}; run again with --resume to finish", file=sys.stderr)
        raise
    wall = time.perf_counter() - t0

    ids = {r.run_id for r in runs}
    rows = [row for rid, row in table.recorded.items() if rid in ids]
    text = text_summary(rows, spec, summary)
    text += f"\nwall time {wall:.1f} s for {len(todo)} runs"
    (out / "summary.txt").write_text(text + "\n")
    fig = write_figure(rows, spec, out / "summary.png", summary)
    print(text)
    print(f"wrote {out / RESULTS_CSV}, {out / 'summary.txt'}"
          + (f", {fig}" if fig else ""))
    return 0


def _write_manifest(path: Path, spec: Any, n_runs: int) -> None:
    """What the sweep was (for a reader of the folder): source, base scenario, dimensions."""
    doc = {"name": spec.name, "description": spec.description, "sweep_file": spec.source,
           "scenario": str(spec.scenario_path), "set": spec.set, "n_runs": n_runs,
           "dimensions": [{"name": d.name, "key": d.key, "values": list(d.values),
                           "direction": d.direction, "follow": d.follow}
                          for d in spec.dimensions],
           "seeds": list(spec.seeds), "coupling": list(spec.coupling), "save": list(spec.save)}
    path.write_text(json.dumps(doc, indent=2) + "\n")
