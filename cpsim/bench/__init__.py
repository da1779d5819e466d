"""Benchmark sections. Each module here exposes ``run(quick: bool) -> list[dict]``.

A row is a dict with at least ``section``, ``name``, ``value``, ``unit``; optional ``target``
(a number in the same unit, with ``better`` = "lower" or "higher"), ``ratio_to`` (the name of
the row measured in the same run that this one is compared against) and ``note``.
``scripts/bench.py`` runs every section listed in ``SECTIONS``, prints a table, writes JSON.
"""

from __future__ import annotations

#: Module names under cpsim.bench, run in this order.
SECTIONS: tuple[str, ...] = ("policy", "control", "loop", "peers", "render", "reaching",
                             "characters", "sweep")
