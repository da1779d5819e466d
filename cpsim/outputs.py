"""Writing a run's folder (metrics.json, log.npz, plot.png, video) with nothing half-written.

Files are made in a temporary folder beside the target and moved into place only when all of
them are complete, so an error or an interrupt leaves the previous contents (or nothing).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from cpsim.runner import RunResult, save_log


@contextlib.contextmanager
def staged_dir(out_dir: str | Path) -> Iterator[Path]:
    """Yield a temporary folder; on success move its files into ``out_dir``."""
    out = Path(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}-", dir=out.parent))
    try:
        yield tmp
        out.mkdir(parents=True, exist_ok=True)
        for f in tmp.iterdir():
            os.replace(f, out / f.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


@contextlib.contextmanager
def atomic_file(path: str | Path, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` on success only."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=suffix or path.suffix,
                               dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_json(path: str | Path, data: Any) -> None:
    with atomic_file(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=False, allow_nan=False) + "\n")


def write_run(result: RunResult, out_dir: str | Path,
              extra: Callable[[Path], None] | None = None) -> dict[str, Path]:
    """Write metrics.json, log.npz and plot.png (and what ``extra`` adds) into ``out_dir``."""
    from cpsim.plots import plot_run

    out = Path(out_dir)
    with staged_dir(out) as tmp:
        (tmp / "metrics.json").write_text(json.dumps(result.metrics, indent=2, allow_nan=False) + "\n")
        save_log(result, tmp / "log.npz")
        plot_run(result.log, result.meta, tmp / "plot.png")
        if extra is not None:
            extra(tmp)
        names = [f.name for f in tmp.iterdir()]
    return {Path(n).stem: out / n for n in sorted(names)}
