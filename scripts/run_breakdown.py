"""Per-run breakdown of a scenario in a warm process: where a fresh run and a sweep worker's
cached run spend their time (set-up, scene XML, the loop, nominal plan and hand paths,
metrics), medians of N runs of each, interleaved.

Usage: python scripts/run_breakdown.py [SCENARIO (default push)] [N (default 15)]
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable

from cpsim.scenario import load_scenario
from cpsim.sim.cache import RunCache
from cpsim.sim.loop import Simulation
from cpsim.sim.metrics import compute_metrics


def one(make: Callable[[], Simulation]) -> dict[str, float]:
    """The parts of one run [s]."""
    t0 = time.perf_counter()
    sim = make()
    t1 = time.perf_counter()
    sim.prepare()
    t2 = time.perf_counter()
    res = sim.run()
    t3 = time.perf_counter()
    compute_metrics(res.log, res.meta)
    t4 = time.perf_counter()
    return {"Simulation(...)": t1 - t0, "prepare (scene XML)": t2 - t1,
            "loop": sim.loop_time_s, "nominal plan and hand paths": t3 - t2 - sim.loop_time_s,
            "metrics": t4 - t3, "total": t4 - t0}


def main() -> None:
    sc = load_scenario(sys.argv[1] if len(sys.argv) > 1 else "push")
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 15
    cache = RunCache()
    makers = {"fresh": lambda: Simulation(sc),
              "cached": lambda: cache.simulation(sc, keep_scene_xml=False)}
    for make in makers.values():
        one(make)  # warm: compiled kernels, the cache's scene, policy and nominal plan
    rows: dict[str, list[dict[str, float]]] = {k: [] for k in makers}
    for _ in range(n):
        for kind, make in makers.items():
            rows[kind].append(one(make))
    for kind, rs in rows.items():
        print(kind, "  ".join(f"{k} {statistics.median(r[k] for r in rs) * 1e3:.1f} ms"
                              for k in rs[0]))


if __name__ == "__main__":
    main()
