"""The ``cpsim characters`` and ``cpsim classify`` subcommands (registered by cpsim/cli.py)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from cpsim.errors import InputError

#: File types a library folder or a sample may hold.
DEMO_SUFFIXES = (".csv", ".npz")


def _progress(t0: float):
    def show(msg: str) -> None:
        sys.stderr.write(f"[{time.perf_counter() - t0:6.1f} s] {msg}\n")
        sys.stderr.flush()
    return show


def characters(out: str | Path, seed: int = 0, n_samples: int = 10, letters: str | None = None,
               progress: Any = None) -> dict[str, Any]:
    """The whole character experiment into ``out``; returns the report dict."""
    from cpsim.characters.dataset import make_dataset, save_dataset
    from cpsim.characters.experiment import run_experiment
    from cpsim.characters.figures import all_figures
    from cpsim.characters.report import write_report

    t0 = time.perf_counter()
    show = progress or (lambda _m: None)
    out = Path(out)
    show(f"making the character dataset (seed {seed}, {n_samples} samples per letter)")
    cs = make_dataset(seed, letters, n_samples)
    tm = {"dataset_s": time.perf_counter() - t0}
    res = run_experiment(cs, progress=show)
    show("drawing the figures")
    t1 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    save_dataset(cs, out / "dataset")
    figs = all_figures(res, out)
    tm["figures_s"] = time.perf_counter() - t1
    tm["characters_s"] = time.perf_counter() - t0
    rep = write_report(res, out, figs, tm)
    show(f"wrote {out / 'report.md'} and {out / 'report.json'}")
    return rep


def cmd_characters(args: argparse.Namespace) -> int:
    from cpsim.characters.glyphs import GLYPHS

    if args.seed < 0:
        raise InputError(f"--seed must be >= 0, got {args.seed}")
    if args.samples < 2:
        raise InputError(f"--samples must be >= 2 (leave-one-out needs two per letter), "
                         f"got {args.samples}")
    letters = args.letters.upper() if args.letters else None
    if letters is not None:
        bad = sorted(set(letters) - set(GLYPHS))
        if bad or len(set(letters)) != len(letters) or len(letters) < 2:
            raise InputError(f"--letters {args.letters!r}: allowed: two or more distinct letters "
                             f"of {''.join(GLYPHS)}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a directory")
    rep = characters(out, args.seed, args.samples, letters, _progress(time.perf_counter()))
    for kind, k in rep["kinds"].items():
        print(f"{kind}: leave-one-out accuracy {k['loo_accuracy']:.3f}; fit error mean "
              f"{100 * k['nrmse_mean']:.2f} %, worst {100 * k['nrmse_max']:.1f} %; "
              f"{k['n_refused']} refused")
    print(out / "report.md")
    return 0


def read_library(root: str | Path) -> dict[str, list[Path]]:
    """Class name -> demo files, from ``root/<class>/*.csv|*.npz``; InputError on a bad layout."""
    root = Path(root)
    allowed = ("allowed: a folder with one subfolder per class, each holding demo files "
               f"({', '.join(DEMO_SUFFIXES)})")
    if not root.is_dir():
        raise InputError(f"{root}: not a directory; {allowed}")
    lib: dict[str, list[Path]] = {}
    for d in sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")):
        files = sorted(f for f in d.iterdir() if f.suffix.lower() in DEMO_SUFFIXES)
        if not files:
            raise InputError(f"{d}: class folder without demo files; {allowed}")
        lib[d.name] = files
    if not lib:
        raise InputError(f"{root}: no class folders; {allowed}")
    return lib


def _read(path: Path, n_dof: int | None) -> tuple[Any, Any]:
    from cpsim.demo_io import read_demo

    t, y, _ = read_demo(path)
    if n_dof is not None and y.shape[1] != n_dof:
        raise InputError(f"{path}: {y.shape[1]} coordinate columns; allowed: {n_dof}, as in "
                         "the library")
    return t, y


def _features(path: Path, kind: str, n_dof: int | None) -> tuple[Any, int]:
    """The compared vector of one demo file; InputError naming the file when it is bad or the
    kind cannot fit it."""
    from cpsim.characters.experiment import fit_sample, prepare, shape_weights

    t, y = _read(path, n_dof)
    try:
        return shape_weights(fit_sample(*prepare(t, y), kind)), y.shape[1]
    except InputError as e:
        raise InputError(f"{path}: {e}") from None


def classify_samples(library: str | Path, samples: list[str | Path], kind: str = "dmp",
                     warn: Any = None) -> list[tuple[str, str, float]]:
    """(sample, best class, its mean correlation) per sample, by the rule of the character
    experiment (:mod:`cpsim.characters.experiment`). A library demo the kind cannot fit
    (cp2001 and a coordinate that returns to its start) is left out with a message to
    ``warn`` (callable(str)); a class left empty, or a sample that cannot be fitted, is an
    InputError."""
    import numpy as np

    from cpsim.characters.experiment import correlations

    warn = warn or (lambda _m: None)
    lib = read_library(library)
    n_dof = None
    feats: list[Any] = []
    owner: list[str] = []
    for name, files in lib.items():
        kept = 0
        for f in files:
            _read(f, n_dof)  # bad files are errors whatever the kind
            try:
                w, n_dof = _features(f, kind, n_dof)
            except InputError as e:
                warn(f"left out of the library: {e}")
                continue
            feats.append(w)
            owner.append(name)
            kept += 1
        if not kept:
            raise InputError(f"{Path(library) / name}: no demo of this class can be fitted "
                             f"with kind {kind!r}; try --kind dmp")
    query = []
    for s in samples:
        p = Path(s)
        if p.suffix.lower() not in DEMO_SUFFIXES:
            raise InputError(f"{p}: unknown demonstration format {p.suffix!r}; allowed: "
                             f"{', '.join(DEMO_SUFFIXES)}")
        query.append(_features(p, kind, n_dof)[0])
    C = correlations([*feats, *query])[len(feats):, : len(feats)]
    owner_a = np.array(owner)
    out = []
    for s, row in zip(samples, C, strict=True):
        scores = {name: float(row[owner_a == name].mean()) for name in lib}
        best = max(scores, key=scores.__getitem__)
        out.append((str(s), best, scores[best]))
    return out


def cmd_classify(args: argparse.Namespace) -> int:
    notes: list[str] = []  # printed only on success: an error stays one line
    rows = classify_samples(args.library, args.samples, args.kind, notes.append)
    for msg in notes:
        sys.stderr.write(f"cpsim: note: {msg}\n")
    for s, best, c in rows:
        if not c > 0:  # a sample with no motion (or none like any class) matches nothing
            print(f"{s}: no match (best correlation {c:.3f}, with {best})")
        else:
            print(f"{s}: {best} (correlation {c:.3f})")
    return 0


def add_parser(sub: Any, name: str, help: str) -> argparse.ArgumentParser:  # noqa: A002
    """Add subcommand ``name`` ("characters" or "classify") to the argparse subparsers ``sub``."""
    p = sub.add_parser(name, help=help, description=help)
    if name == "characters":
        p.add_argument("--out", required=True, help="output directory")
        p.add_argument("--seed", type=int, default=0, help="dataset seed (default 0)")
        p.add_argument("--samples", type=int, default=10, help="samples per letter (default 10)")
        p.add_argument("--letters", help="letters to use (default: all 26)")
        p.set_defaults(func=cmd_characters)
    elif name == "classify":
        p.add_argument("library", help="folder with one subfolder of demo files per class")
        p.add_argument("samples", nargs="+", help="demo files (CSV or NPZ) to classify")
        p.add_argument("--kind", choices=("dmp", "cp2001"), default="dmp",
                       help="policy kind to fit (default dmp)")
        p.set_defaults(func=cmd_classify)
    else:
        raise ValueError(f"cpsim.characters.cli has no subcommand {name!r}")
    return p
