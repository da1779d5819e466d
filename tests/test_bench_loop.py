"""The fused tick kernels of the runner against the reference loop, and the benchmark itself.

The kernels replace the numpy glue of ``Simulation.run`` for speed; they must give the same
log bit for bit (same operations in the same order), on every path: perturbation hooks,
sensor faults (delay, noise, dropout), actuator faults, contacts, goal switches, divergence.
The benchmark is run at its quick size only to check that it works and writes valid JSON:
speed is never asserted in tests.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cpsim.bench import SECTIONS
from cpsim.bench import cli as bench_cli
from cpsim.cli import main as cpsim_main
from cpsim.scenario import load_scenario
from cpsim.sim import Simulation


def _both(sc, goal=None):
    out = []
    for fast in (True, False):
        sim = Simulation(sc)
        if goal is not None:  # a goal no scenario may give (out of range): set directly
            sim.set_goal(np.asarray(goal, float))
        sim.use_kernels = fast
        assert sim._kernels_apply() is fast
        out.append((sim.run(), sim))
    return out


def _assert_same_log(a, b):
    assert list(a.log) == list(b.log)
    for k in a.log:
        assert a.log[k].shape == b.log[k].shape, k
        assert a.log[k].dtype == b.log[k].dtype, k
        assert a.log[k].flags.c_contiguous, k
        assert np.array_equal(a.log[k], b.log[k]), k
    assert a.meta == b.meta


@pytest.mark.parametrize("name, duration", [
    ("reach", 1.0), ("hold", 1.6), ("hold_open_loop", 1.6), ("sensor_delay", 1.5),
    ("sensor_noise", 1.5), ("weak_actuator", 2.7), ("goal_switch", 1.5), ("obstacle", 2.0),
    ("push", 1.5), ("two_arms", 1.0), ("push@500hz", 1.0), ("avoid_sphere", 1.0),
])
def test_fused_kernels_give_the_reference_log_bit_for_bit(name, duration):
    over = {"run.duration_s": duration}
    if name.endswith("@500hz"):  # two physics steps per tick: the hand path read after the first
        name, over["run.control_hz"] = name.split("@")[0], 500
    if name.startswith("sensor"):
        # A fault that reaches the servo takes the reference path; one that reaches only the
        # policy has the fused path to compare.
        over["perturbation.0.affects"] = "policy"
    sc = load_scenario(name, over)
    (fast, sim_f), (ref, sim_r) = _both(sc)
    _assert_same_log(fast, ref)
    np.testing.assert_array_equal(sim_f.last_fed, sim_r.last_fed)
    # The fused loop read the arm's hand path during the run (the reference computes it after)
    assert sim_f._live_hand is not None and sim_r._live_hand is None


#: A goal of 2000 rad on the shoulder (refused in a scenario), uncoupled: the plan runs past
#: 1000 rad.
FAR_GOAL = [2000.0, -0.2, 0.15, 1.5]


@pytest.mark.parametrize("name, over, cause", [
    # MuJoCo resets the state after a bad acceleration: its warning ends the run.
    ("push", {"perturbation.0.force_n": [0, 1e12, 0]}, "MuJoCo warning: Nan, Inf or huge value "
     "in QACC"),
    # A push the strong servo cannot stop: the arm flies off faster than 1000 rad/s.
    ("push", {"perturbation.0.force_n": [0, 0, 1e6], "model.torque_scale": 10.0},
     "joint angle or speed not finite or beyond 1000"),
    ("reach", {"coupling.enabled": False}, "plan not finite or beyond 1000 rad"),
])
def test_fused_kernels_stop_at_the_same_tick_on_divergence(name, over, cause):
    sc = load_scenario(name, {"run.duration_s": 2.0, **over})
    goal = FAR_GOAL if cause.startswith("plan") else None
    (fast, _), (ref, _) = _both(sc, goal)
    assert fast.meta["diverged"] and ref.meta["diverged"]
    assert fast.meta["diverged_cause"].startswith(cause)
    assert fast.meta["diverged_at_s"] <= 1.0
    _assert_same_log(fast, ref)
    # The run stops at the bad tick: nothing after it is logged as if it were healthy.
    assert fast.log["t"][-1] == pytest.approx(fast.meta["diverged_at_s"])


@pytest.mark.parametrize("coupling", [True, False])  # the tick kernel of each dmp variant
def test_dmp_policy_runs_on_the_fused_path_too(coupling):
    sc = load_scenario("hold", {"run.duration_s": 1.6, "policy.kind": "dmp",
                                "coupling.enabled": coupling})
    (fast, _), (ref, _) = _both(sc)
    _assert_same_log(fast, ref)


def test_bench_quick_writes_valid_json(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert bench_cli.main(["--quick", "--sections", "loop,peers", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["quick"] is True and doc["date"] and doc["machine"]["packages"]["mujoco"]
    names = {(r["section"], r["name"]) for r in doc["rows"]}
    for need in ("reach loop / floor", "hold loop / floor", "hold real-time factor",
                 "peak RSS, hold 10 s with its log"):
        assert ("loop", need) in names
    assert ("peers", "cpsim fit all 75 reaches") in names
    for r in doc["rows"]:
        assert {"section", "name", "value", "unit", "ok"} <= set(r)
        assert not any(isinstance(v, float) and math.isnan(v) for v in r.values())
    rows = {r["name"]: r for r in doc["rows"] if r["section"] == "loop"}
    # the floor replays the loop's commands and so follows its trajectory exactly
    assert rows["hold floor replay max |dq|"]["value"] == 0.0
    assert rows["hold loop / floor"]["value"] > 0
    assert "loop / floor" in capsys.readouterr().out


def test_bench_subcommand_refuses_an_unknown_section(capsys):
    assert cpsim_main(["bench", "--sections", "policy,nope"]) == 2
    err = capsys.readouterr().err
    assert "nope" in err and all(s in err for s in SECTIONS)
