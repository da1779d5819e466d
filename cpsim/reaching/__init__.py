"""The reaching experiment of seed §4.2: human-like demonstrations and its reproduction.

:mod:`cpsim.reaching.dataset` makes the synthetic recording (:func:`make_dataset`,
:func:`demo_for_target`), :mod:`cpsim.reaching.experiment` computes the paper's numbers,
:mod:`cpsim.reaching.figures` draws Figs. 1-7 and :mod:`cpsim.reaching.report` writes
report.md and report.json.
"""

from __future__ import annotations

from typing import Any

#: Public names, loaded on first use (the dataset's inverse kinematics imports the engines;
#: the ``cpsim`` command builds its parsers without them).
_LAZY = ("Dataset", "demo_for_target", "load_dataset", "make_dataset", "save_dataset")


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        from cpsim.reaching import dataset

        return getattr(dataset, name)
    raise AttributeError(f"module 'cpsim.reaching' has no attribute {name!r}")


__all__ = list(_LAZY)
