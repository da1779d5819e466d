"""Light loading and the layer contract: validating scenarios needs no physics engine."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
HEAVY = ("mujoco", "pinocchio", "numba", "matplotlib", "dm_control")


def _modules_after(code: str) -> list[str]:
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys, json\nprint(json.dumps("
                          f"[m for m in {HEAVY!r} if m in sys.modules]))"],
                         capture_output=True, text=True, check=True, cwd=REPO)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_loading_every_shipped_scenario_imports_no_engine():
    # Vision scenarios included: their table registers through cpsim.vision.schema alone.
    code = ("import cpsim.scenario\nfrom cpsim.scenario import load_scenario, scenarios_dir\n"
            "names = sorted(p.stem for p in scenarios_dir().glob('*.toml'))\n"
            "assert any('ball' in n for n in names)\n"
            "for n in names: load_scenario(n)")
    assert _modules_after(code) == []


def test_cpsim_list_imports_no_engine():
    assert _modules_after("from cpsim.cli import main\nmain(['list'])") == []


def test_the_check_sees_the_engines_when_they_are_used():
    # The probe itself must be able to fail: running a scenario does import them.
    code = ("from cpsim.sim import run\nfrom cpsim.scenario import load_scenario\n"
            "run(load_scenario('reach', {'run.duration_s': 0.01}))")
    assert {"mujoco", "pinocchio", "numba"} <= set(_modules_after(code))


def test_the_layer_contract_is_kept():
    lint = Path(sys.executable).with_name("lint-imports")
    res = subprocess.run([str(lint), "--no-cache"], capture_output=True, text=True, cwd=REPO)
    assert res.returncode == 0, res.stdout[-3000:]
    assert "Contracts: 2 kept, 0 broken." in res.stdout
