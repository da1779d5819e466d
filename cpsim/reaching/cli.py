"""The ``cpsim dataset`` and ``cpsim reproduce`` subcommands (registered by cpsim/cli.py)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from cpsim.errors import InputError


def _progress(t0: float):
    def show(msg: str) -> None:
        sys.stderr.write(f"[{time.perf_counter() - t0:6.1f} s] {msg}\n")
        sys.stderr.flush()
    return show


def cmd_dataset(args: argparse.Namespace) -> int:
    from cpsim.reaching.dataset import make_dataset, save_dataset

    if args.seed < 0:
        raise InputError(f"--seed must be >= 0, got {args.seed}")
    from cpsim.outputs import check_writable

    # An existing folder gets DIR/dataset.npz and .csv inside it, never DIR.npz beside it.
    out = Path(args.out)
    target = out / "dataset" if out.is_dir() else out
    check_writable(target)
    show = _progress(time.perf_counter())
    show(f"making the reaching dataset (seed {args.seed})")
    ds = make_dataset(args.seed)
    npz, csv = save_dataset(ds, target)
    show(f"wrote {npz} and {csv} ({len(ds.trials)} movements)")
    print(npz)
    print(csv)
    return 0


def reproduce(out: str | Path, seed: int = 0, physical: bool = True,
              dataset_path: str | Path | None = None, progress: Any = None,
              n_seeds: int = 20, workers: int | None = None) -> dict[str, Any]:
    """The whole reproduction into ``out``: dataset, figures, report.md, report.json.

    ``n_seeds``: compute the findings (no physical replay, no figures) on that many dataset
    seeds, ``seed`` first, then seed + 1, ...; the others run in a pool of ``workers``
    processes (default: one per core) beside the main run. Returns the report dict.
    ``progress``: callable(str) for messages (default: silent).
    """
    from cpsim.reaching.dataset import load_dataset, make_dataset, save_dataset
    from cpsim.reaching.experiment import Config, collect_seeds, run_experiment, start_seeds
    from cpsim.reaching.figures import all_figures, seed_plots
    from cpsim.reaching.report import build_report, over_seeds, write_report

    t0 = time.perf_counter()
    show = progress or (lambda _m: None)
    out = Path(out)
    tm: dict[str, float] = {}
    ds = None
    if dataset_path is not None:  # read (and refuse) it before the folder is made
        show(f"reading the dataset {dataset_path}")
        ds = load_dataset(dataset_path)
    out.mkdir(parents=True, exist_ok=True)
    cfg = Config(physical=physical)
    others = list(range(seed + 1, seed + n_seeds))
    if others:
        show(f"over seeds: starting dataset seeds {others[0]}-{others[-1]} in worker processes")
    pool, futures = start_seeds(others, cfg, workers)
    try:
        if ds is None:
            show(f"making the reaching dataset (seed {seed})")
            ds = make_dataset(seed)
            save_dataset(ds, out / "dataset.npz")
        tm["dataset_s"] = time.perf_counter() - t0
        (out / "policies").mkdir(exist_ok=True)
        res = run_experiment(ds, cfg, progress=show, workdir=out / "policies",
                             log_dir=out / "replay", log_targets=cfg.sources_cm)
        for k, tr in enumerate(ds.trials):
            if tr.rep == 0:
                h, v = tr.label_cm
                res.policies[k].save(out / "policies" / f"policy_{h:g}_{v:g}_rep0.json")
        show("drawing the figures")
        t1 = time.perf_counter()
        figs = all_figures(res, out)
        tm["figures_s"] = time.perf_counter() - t1
    except BaseException:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
        raise
    t1 = time.perf_counter()
    res.seeds = collect_seeds(pool, futures, show)
    tm["over_seeds_wait_s"] = time.perf_counter() - t1
    if n_seeds > 1:
        figs.update(seed_plots(over_seeds(res), out))
    tm["reproduce_s"] = time.perf_counter() - t0
    write_report(res, out, figs, tm)
    show(f"wrote {out / 'report.md'} and {out / 'report.json'} "
         f"({time.perf_counter() - t0:.1f} s in all)")
    return build_report(res, tm)


def cmd_reproduce(args: argparse.Namespace) -> int:
    if args.seed < 0:
        raise InputError(f"--seed must be >= 0, got {args.seed}")
    if args.dataset is not None and not Path(args.dataset).is_file():
        raise InputError(f"--dataset {args.dataset}: no such file")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a directory")
    if args.seeds < 1:
        raise InputError(f"--seeds must be >= 1, got {args.seeds}")
    rep = reproduce(out, seed=args.seed, physical=not args.no_physical,
                    dataset_path=args.dataset, progress=_progress(time.perf_counter()),
                    n_seeds=args.seeds)
    nb = rep["neighbours"]
    print(f"fit nrmse mean {rep['fit']['nrmse_mean']:.4f} max {rep['fit']['nrmse_max']:.4f}; "
          "vertical/horizontal: prediction error "
          f"{nb['prediction_error_vertical_over_horizontal']:.3f}, "
          f"correlation {nb['correlation_vertical_over_horizontal']:.3f}; "
          f"classification target {rep['classification']['accuracy']['target']:.3f} "
          f"column {rep['classification']['accuracy']['column']:.3f}")
    sr = rep["over_seeds"]
    if sr["n"] > 1:
        for key in ("prediction_error_vertical_over_horizontal",
                    "correlation_vertical_over_horizontal",
                    "correlation_per_joint_normalised_vertical_over_horizontal",
                    "classification_target", "classification_column"):
            v = sr[key]
            print(f"over {sr['n']} seeds: {key} median {v['median']:.3f} "
                  f"(95 % CI {v['ci95'][0]:.3f}-{v['ci95'][1]:.3f}), "
                  f"{v['n_agreeing']}/{sr['n']} on the paper's side ({v['paper_side']})")
    print(out / "report.md")
    return 0


def add_parser(sub: Any, name: str, help: str) -> argparse.ArgumentParser:
    """Add subcommand ``name`` ("dataset" or "reproduce") to the argparse subparsers ``sub``."""
    p = sub.add_parser(name, help=help, description=help)
    p.add_argument("--seed", type=int, default=0, help="dataset seed (default 0)")
    if name == "dataset":
        p.add_argument("--out", required=True,
                       help="output file; writes <stem>.npz and <stem>.csv (into a folder "
                       "that exists: DIR/dataset.npz and DIR/dataset.csv)")
        p.set_defaults(func=cmd_dataset)
    elif name == "reproduce":
        p.add_argument("--out", required=True, help="output directory")
        p.add_argument("--dataset", help="use this dataset NPZ instead of generating one")
        p.add_argument("--no-physical", action="store_true",
                       help="skip the replay on the simulated humanoid")
        p.add_argument("--seeds", type=int, default=20,
                       help="compute the findings on this many dataset seeds, --seed first "
                       "(default 20; the physical replay and figures use --seed only)")
        p.set_defaults(func=cmd_reproduce)
    else:
        raise ValueError(f"cpsim.reaching.cli has no subcommand {name!r}")
    return p
