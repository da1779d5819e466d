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
              extra_seeds: int = 4) -> dict[str, Any]:
    """The whole reproduction into ``out``: dataset, figures, report.md, report.json.

    ``extra_seeds``: also compute the headline numbers (no replay) for that many further
    dataset seeds (seed + 1, ...), to show how much depends on the draw. Returns the report
    dict. ``progress``: callable(str) for messages (default: silent).
    """
    from cpsim.reaching.dataset import load_dataset, make_dataset, save_dataset
    from cpsim.reaching.experiment import Config, run_experiment, seed_robustness
    from cpsim.reaching.figures import all_figures
    from cpsim.reaching.report import build_report, write_report

    t0 = time.perf_counter()
    show = progress or (lambda _m: None)
    out = Path(out)
    tm: dict[str, float] = {}
    if dataset_path is not None:  # read (and refuse) it before the folder is made
        show(f"reading the dataset {dataset_path}")
        ds = load_dataset(dataset_path)
        out.mkdir(parents=True, exist_ok=True)
    else:
        out.mkdir(parents=True, exist_ok=True)
        show(f"making the reaching dataset (seed {seed})")
        ds = make_dataset(seed)
        save_dataset(ds, out / "dataset.npz")
    tm["dataset_s"] = time.perf_counter() - t0
    (out / "policies").mkdir(exist_ok=True)
    cfg = Config(physical=physical)
    res = run_experiment(ds, cfg, progress=show, workdir=out / "policies",
                         log_dir=out / "replay", log_targets=cfg.sources_cm)
    for k, tr in enumerate(ds.trials):
        if tr.rep == 0:
            h, v = tr.label_cm
            res.policies[k].save(out / "policies" / f"policy_{h:g}_{v:g}_rep0.json")
    if extra_seeds > 0:
        t1 = time.perf_counter()
        res.seeds = seed_robustness(range(seed + 1, seed + 1 + extra_seeds), res.cfg, show)
        tm["seed_robustness_s"] = time.perf_counter() - t1
    show("drawing the figures")
    t1 = time.perf_counter()
    figs = all_figures(res, out)
    tm["figures_s"] = time.perf_counter() - t1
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
    if args.extra_seeds < 0:
        raise InputError(f"--extra-seeds must be >= 0, got {args.extra_seeds}")
    rep = reproduce(out, seed=args.seed, physical=not args.no_physical,
                    dataset_path=args.dataset, progress=_progress(time.perf_counter()),
                    extra_seeds=args.extra_seeds)
    nb = rep["neighbours"]
    print(f"fit nrmse mean {rep['fit']['nrmse_mean']:.4f} max {rep['fit']['nrmse_max']:.4f}; "
          "vertical/horizontal: prediction error "
          f"{nb['prediction_error_vertical_over_horizontal']:.3f}, "
          f"correlation {nb['correlation_vertical_over_horizontal']:.3f}; "
          f"classification target {rep['classification']['accuracy']['target']:.3f} "
          f"column {rep['classification']['accuracy']['column']:.3f}")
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
        p.add_argument("--extra-seeds", type=int, default=4,
                       help="headline numbers for this many further dataset seeds (default 4)")
        p.set_defaults(func=cmd_reproduce)
    else:
        raise ValueError(f"cpsim.reaching.cli has no subcommand {name!r}")
    return p
