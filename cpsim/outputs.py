"""Writing a run's folder (metrics.json, log.npz, run.json, plot.png, video) as one whole result.

Policy: **stage, then replace as one step.** The files are made in a hidden staging folder
beside the target; only when all of them are complete does the staging folder take the
target's place (an atomic exchange of the two folders where the OS has one, renameat2 on
Linux; else two renames), and the old folder is deleted. So a run's folder holds the products
of exactly one run: nothing of an earlier run (a video, a filmstrip) survives beside a new one,
and an error or an interrupt leaves the previous folder untouched.

Only a folder that is empty or holds nothing but run products is replaced; a folder with any
other file is refused before the run starts (:func:`check_out_dir`), so ``--out ~`` cannot
delete a home folder.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cpsim.errors import CpsimError

if TYPE_CHECKING:
    from cpsim.sim import RunResult

#: Every file a run's folder may hold (cpsim run, with or without --video / --gif).
RUN_PRODUCTS = ("metrics.json", "log.npz", "run.json", "plot.png", "video.mp4", "video.gif",
                "filmstrip.png")


def _nearest_existing(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_writable(path: str | Path, what: str = "--out") -> None:
    """Refuse a place we cannot create ``path`` in, before any work is done."""
    path = Path(path)
    anc = _nearest_existing(path.parent)
    if not anc.is_dir():
        raise CpsimError(f"{what} {path}: {anc} is a file; allowed: a path in a writable "
                         "folder")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise CpsimError(f"{what} {path}: {anc} is not writable; allowed: a path in a "
                         "writable folder")


def check_out_file(path: str | Path, what: str = "--out") -> None:
    """Refuse an output file path that is a folder or cannot be written, before any work."""
    path = Path(path)
    if path.is_dir():
        raise CpsimError(f"{what} {path}: is a folder; allowed: a file path")
    check_writable(path, what)


def check_out_dir(out: str | Path, products: Iterable[str] = RUN_PRODUCTS,
                  what: str = "--out") -> None:
    """Refuse an output folder that is a file, unwritable, or holds files no run writes."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise CpsimError(f"{what} {out}: is a file; allowed: a folder (new, empty, or holding "
                         "an earlier result)")
    check_writable(out, what)
    if out.is_dir():
        products = tuple(products)
        foreign = sorted(f.name for f in out.iterdir() if f.name not in products)
        if foreign:
            shown = ", ".join(foreign[:3]) + (" ..." if len(foreign) > 3 else "")
            raise CpsimError(f"{what} {out}: holds {shown}, which cpsim does not write; "
                             "allowed: a new or empty folder, or one holding only "
                             f"{', '.join(products)}")


def _exchange(a: Path, b: Path) -> bool:
    """Swap two folders in one step (Linux renameat2 RENAME_EXCHANGE); False if unsupported."""
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                   ctypes.c_uint]
    at_fdcwd, rename_exchange = -100, 2
    return fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0


def replace_dir(src: Path, dst: Path) -> None:
    """Put the folder ``src`` where ``dst`` is, as one step where possible; delete the old."""
    if not dst.exists():
        os.rename(src, dst)
        return
    if _exchange(src, dst):
        shutil.rmtree(src)  # now the old contents
        return
    old = Path(tempfile.mkdtemp(prefix=f".{dst.name}-old-", dir=dst.parent))
    os.rename(dst, old / dst.name)
    os.rename(src, dst)
    shutil.rmtree(old)


@contextlib.contextmanager
def staged_dir(out_dir: str | Path, products: Iterable[str] = RUN_PRODUCTS) -> Iterator[Path]:
    """Yield a staging folder; on success it replaces ``out_dir`` whole (see the module doc)."""
    out = Path(out_dir)
    check_out_dir(out, products)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}-", dir=out.parent))
    try:
        yield tmp
        check_out_dir(out, products)  # again: something may have appeared meanwhile
        os.chmod(tmp, 0o777 & ~_umask())
        replace_dir(tmp, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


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
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_json(path: str | Path, data: Any) -> None:
    with atomic_file(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=False, allow_nan=False) + "\n")


def write_run(result: RunResult, out_dir: str | Path,
              extra: Callable[[Path], None] | None = None) -> dict[str, Path]:
    """Write metrics.json, log.npz, run.json and plot.png (and what ``extra`` adds) into
    ``out_dir``, replacing whatever an earlier run left there."""
    from cpsim.plots import plot_run
    from cpsim.sim import save_log

    out = Path(out_dir)
    with staged_dir(out) as tmp:
        (tmp / "metrics.json").write_text(
            json.dumps(result.metrics, indent=2, allow_nan=False) + "\n")
        save_log(result, tmp / "log.npz")
        plot_run(result.log, result.meta, tmp / "plot.png")
        if extra is not None:
            extra(tmp)
        names = [f.name for f in tmp.iterdir()]
    return {Path(n).stem: out / n for n in sorted(names)}
