"""What a ``cpsim run`` process loads: no heavy module it does not need (peak RSS, issue 18).

The bench row ``peak RSS, hold 10 s with its log`` measures the memory; this test pins the
imports that would silently bring ~10-40 MB back (a run's IK is cpsim.trf, its plot is drawn
on a matplotlib Figure without pyplot).
"""

from __future__ import annotations

import json
import subprocess
import sys

_SNIPPET = """
import json, sys, tempfile
from cpsim.cli import main
with tempfile.TemporaryDirectory() as d:
    code = main(["run", "hold", "--set", "run.duration_s=2.0", "--out", d])
print(json.dumps({"code": code, "modules": sorted(sys.modules)}))
"""

#: Modules a `cpsim run hold` must not import (scipy.linalg comes with numba, which asks it
#: for BLAS; scipy.spatial is the metrics' k-d tree).
FORBIDDEN = ("scipy.optimize", "matplotlib.pyplot")


def test_a_hold_run_imports_neither_scipy_optimize_nor_pyplot():
    out = subprocess.run([sys.executable, "-c", _SNIPPET], check=True, capture_output=True,
                         text=True, timeout=300)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["code"] == 0
    mods = set(res["modules"])
    assert {"cpsim.ik", "cpsim.trf", "matplotlib.figure"} <= mods  # the IK and plot ran
    assert not [m for m in FORBIDDEN if m in mods]
