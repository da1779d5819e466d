"""The reaching experiment of seed §4.2: human-like demonstrations and its reproduction.

:mod:`cpsim.reaching.dataset` makes the synthetic recording (:func:`make_dataset`,
:func:`demo_for_target`), :mod:`cpsim.reaching.experiment` computes the paper's numbers,
:mod:`cpsim.reaching.figures` draws Figs. 1-7 and :mod:`cpsim.reaching.report` writes
report.md and report.json.
"""

from __future__ import annotations

from cpsim.reaching.dataset import (
    Dataset,
    demo_for_target,
    load_dataset,
    make_dataset,
    save_dataset,
)

__all__ = ["Dataset", "demo_for_target", "load_dataset", "make_dataset", "save_dataset"]
