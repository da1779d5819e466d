"""Benchmark: the closed loop of ``Simulation.run`` against the physics floor, and its memory.

A tick of the closed loop is everything the runner does each control period on the 30-DOF
humanoid: sensing, the perturbations' schedule, the policy step with coupling, the
computed-torque controller (Pinocchio RNEA), the actuator map, ``mj_step`` and the log.

The floor is measured on the same scene in the same run: a second ``Simulation`` of the same
scenario replays the closed loop's actuator commands, calling ``pin.rnea`` once and
``mj_step`` once per tick and switching the perturbations on the same ticks. It therefore
follows the *same trajectory* (bit for bit, checked: the ``floor replay max |dq|`` row), so the
physics pays for the same contacts and constraints and the ratio measures only the overhead of
the loop. The two are interleaved, repeat by repeat, so machine load affects them alike.

Rows, per scenario (``reach``: no perturbation; ``hold``: weld perturbation with coupling):
µs per tick of the loop and of the floor, their ratio (target <= 1.3), the real-time factor
(target >= 40 at 1 kHz), the same loop on the reference (pure-numpy glue) path, and the peak
resident memory of a fresh ``cpsim run hold`` of 10 s with its log and plot (target 300 MB),
and the wall time of a first ``cpsim run hold`` on an empty numba cache (target 8 s).
"""

from __future__ import annotations

import functools
import json
import os
import subprocess
import sys
import tempfile
import time
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin

from cpsim.bench.report import make_row

SECTION = "loop"
#: Targets of issue 8: loop / floor ratio, real-time factor at 1 kHz, peak RSS [MB].
RATIO_TARGET = 1.3
RTF_TARGET = 40.0
RSS_TARGET_MB = 300.0


_row = functools.partial(make_row, SECTION)


def _scenario(name: str, duration_s: float, robot: str = "db"):
    from cpsim.scenario import load_scenario

    return load_scenario(name, {"run.duration_s": duration_s, "robot.name": robot})


#: The closed loops measured: (scenario, robot). Another robot's rows carry its name.
LOOPS = (("reach", "db"), ("hold", "db"), ("hold", "g1"))


def closed_loop_us(scenario: Any, reference: bool = False) -> tuple[float, Any, Any]:
    """µs per tick of the control loop alone (``Simulation.loop_time_s``: the ticks, without
    set-up, the nominal plan and hand paths after them, or metrics), the result, the sim;
    ``sim.run_time_s`` is the whole ``Simulation.run``."""
    from cpsim.sim import Simulation

    sim = Simulation(scenario)
    sim.prepare()
    if reference:
        sim.use_kernels = False
    t0 = time.perf_counter()
    res = sim.run()
    sim.run_time_s = time.perf_counter() - t0
    return sim.loop_time_s / len(res.log["t"]) * 1e6, res, sim


def floor_us(scenario: Any, result: Any) -> tuple[float, float]:
    """µs per tick of ``pin.rnea`` + ``mj_step`` replaying ``result``'s commands on a fresh
    simulation of the same scenario, and the largest |q - logged q| seen (0 when exact)."""
    from cpsim.sim import Simulation

    sim = Simulation(scenario)
    m, d = sim.model, sim.data
    pm, pdata = sim.robot.pin_model, sim.robot.pin_model.createData()
    tau = result.log["tau"]
    n = tau.shape[0]
    ctrl = np.ascontiguousarray(tau[:, sim.act_joint] / sim.act_gear)
    q_log = result.log["q"]
    starts, stops, _ = sim._schedule(sim.n_ticks)  # the runner's own schedule
    events: dict[int, list] = {}
    for k in sorted(k for k in set(starts) | set(stops) if k < n):  # stops first, as the runner
        events[k] = [kd.stop for kd in stops.get(k, ())] + [kd.start for kd in starts.get(k, ())]
    qa, va = sim.robot.qpos_adr, sim.robot.dof_adr
    q = d.qpos[int(qa[0]):int(qa[0]) + len(qa)]  # views; the db joints are contiguous
    qd = d.qvel[int(va[0]):int(va[0]) + len(va)]
    a0 = np.zeros(len(va))
    dctrl = d.ctrl
    n_sub = sim.n_sub
    step, rnea = mujoco.mj_step, pin.rnea
    # Tight loops between the ticks with events (which run first, as in the runner); the
    # state is compared with the loop's log at each boundary and at the last tick.
    bounds = sorted({0, n - 1, *events})
    dev = 0.0
    t0 = time.perf_counter()
    for a, b in zip(bounds, bounds[1:] + [n], strict=True):
        for fn in events.get(a, ()):
            fn(sim.ctx)
        if a == n - 1 or a in events:
            dev = max(dev, float(np.abs(q - q_log[a]).max()))
        for k in range(a, b):
            rnea(pm, pdata, q, qd, a0)
            dctrl[:] = ctrl[k]
            for _ in range(n_sub):
                step(m, d)
    wall = time.perf_counter() - t0
    return wall / n * 1e6, dev


# VmHWM, not ru_maxrss: on Linux a child's ru_maxrss starts from the RSS of the process it was
# forked from (the benchmark itself, a few hundred MB), whereas VmHWM belongs to its own image.
# The child is what a user runs: ``cpsim run SCENARIO --set run.duration_s=D`` (log and plot).
_HWM = """
def hwm_kb():
    with open("/proc/self/status") as f:
        return int(next(l for l in f if l.startswith("VmHWM")).split()[1])
"""
# The runner imported alone: the floor of a run's memory.
_BASE_SNIPPET = _HWM + """
import cpsim.sim, cpsim.scenario
print(hwm_kb())
"""
# ``cpsim run`` as the process's own command (main() reads sys.argv, as the console script).
_RSS_SNIPPET = _HWM + """
import json, os, sys, tempfile
from cpsim.cli import main
with tempfile.TemporaryDirectory() as d:
    sys.argv = ["cpsim", "run", sys.argv[1], "--set", f"run.duration_s={sys.argv[2]}", "--out", d]
    code = main()
    peak = hwm_kb()
    size = os.path.getsize(os.path.join(d, "log.npz"))
    plot = os.path.exists(os.path.join(d, "plot.png"))
    from cpsim.sim import load_log
    log = load_log(os.path.join(d, "log.npz")).log
print(json.dumps({"code": code, "peak_kb": peak, "npz_bytes": size, "plot": plot,
                  "log_bytes": sum(v.nbytes for v in log.values()), "ticks": len(log["t"])}))
"""


def peak_rss(scenario: str = "hold", duration_s: float = 10.0) -> dict[str, float]:
    """Peak RSS [kB] of ``cpsim run scenario --set run.duration_s=...`` as a process of its
    own (log and plot written), and the peak of a process that only imports the runner
    (Linux: /proc VmHWM; ``ru_maxrss`` is not used: a child inherits the high-water mark of
    the process it was forked from)."""
    def child(snippet: str, *args: str) -> str:
        return subprocess.run([sys.executable, "-c", snippet, *args], env=_child_env(),
                              check=True, capture_output=True, text=True, timeout=600
                              ).stdout.strip().splitlines()[-1]

    res = json.loads(child(_RSS_SNIPPET, scenario, str(duration_s)))
    if res.pop("code") != 0:
        raise ValueError(f"cpsim run {scenario} failed")
    return {"base_kb": int(child(_BASE_SNIPPET)), **res}


def _child_env(**extra: str) -> dict[str, str]:
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    return dict(os.environ, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""),
                **extra)


# ``cpsim run hold`` (the shipped 4.5 s scenario, log and plot) in a fresh interpreter; numba's
# compile events give the time each dispatcher took to compile (nested compiles included).
_FIRST_RUN_SNIPPET = """
import json, sys, tempfile, time
from numba.core import event
own = {}
class Timer(event.Listener):
    stack = []
    def on_start(self, ev):
        self.stack.append(time.perf_counter())
    def on_end(self, ev):
        f = ev.data["dispatcher"].py_func
        name = f.__module__.rsplit(".", 1)[-1] + "." + f.__qualname__
        own[name] = own.get(name, 0.0) + time.perf_counter() - self.stack.pop()
event.register("numba:compile", Timer())
from cpsim.cli import main
with tempfile.TemporaryDirectory() as d:
    main(["run", "hold", "--out", d])
print(json.dumps(own))
"""


def first_run_s(cache_dir: str) -> tuple[float, dict[str, float]]:
    """Wall time [s] of ``cpsim run hold`` in a fresh interpreter with NUMBA_CACHE_DIR
    (interpreter start, imports, compiles, the run, its log and plot), and the compile time of
    each numba dispatcher [s] (a callee's time is also in its caller's)."""
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", _FIRST_RUN_SNIPPET],
                         env=_child_env(NUMBA_CACHE_DIR=cache_dir), check=True,
                         capture_output=True, text=True, timeout=900)
    wall = time.perf_counter() - t0
    return wall, json.loads(out.stdout.strip().splitlines()[-1])


#: Target of the first ``cpsim run hold`` on an empty numba cache [s] (issue 18).
FIRST_RUN_TARGET_S = 8.0


def run(quick: bool) -> list[dict[str, Any]]:
    """Measure and return benchmark rows (see cpsim.bench)."""
    duration, repeats = (1.5, 2) if quick else (10.0, 7)
    rows: list[dict[str, Any]] = []
    for scenario, robot in LOOPS:
        sc = _scenario(scenario, duration, robot)
        name = scenario if robot == "db" else f"{scenario} [{robot}]"
        closed_loop_us(sc)  # warm-up: numba caches, first-call costs
        res: dict[str, list[float]] = {"loop": [], "floor": [], "ref": [], "after": []}
        dev = 0.0
        result = sim = None
        for i in range(repeats):
            us, result, sim = closed_loop_us(sc)
            res["loop"].append(us)
            res["after"].append(sim.run_time_s / len(result.log["t"]) * 1e6 - us)
            f_us, f_dev = floor_us(sc, result)
            res["floor"].append(f_us)
            dev = max(dev, f_dev)
            if i < max(repeats // 2, 1):
                res["ref"].append(closed_loop_us(sc, reference=True)[0])
        loop, floor = float(np.median(res["loop"])), float(np.median(res["floor"]))
        ref = float(np.median(res["ref"]))
        after = float(np.median(res["after"]))
        dt = sim.dt
        extra = (f"{len(sim.kinds)} perturbation(s), coupling {'on' if sim.coupling else 'off'}, "
                 f"{sim.policy.kind} {sim.policy.integrator}, {len(sim.driven)} driven DOF")
        rows += [
            _row(f"{name} floor rnea+mj_step", floor, "us",
                 note="replay of the loop's commands on the same scene: same trajectory"),
            _row(f"{name} closed loop", loop, "us", note=f"the ticks of Simulation.run; {extra}"),
            _row(f"{name} nominal plan and hand paths", after, "us", ratio_to=f"{name} closed loop",
                 note="per tick, after the loop: the nominal plan (the compiled rollout when the "
                 "goal is constant) and the fingertip paths at 200 Hz, for the fair metrics"),
            _row(f"{name} loop / floor", loop / floor, "x", RATIO_TARGET,
                 note=f"median of {repeats} interleaved runs of {duration:g} s"),
            _row(f"{name} real-time factor", dt / (loop * 1e-6), "x", RTF_TARGET, "higher",
                 note=f"control at {1 / dt:.0f} Hz"),
            _row(f"{name} closed loop, reference path", ref, "us", ratio_to=f"{name} closed loop",
                 note="use_kernels=False: the numpy glue the fused kernels replace"),
            _row(f"{name} floor replay max |dq|", dev, "rad",
                 note="0: the floor followed the loop's trajectory exactly"),
        ]
    if quick:
        rows.append(_row("first run, cold numba cache", None, "s", FIRST_RUN_TARGET_S,
                         note="skipped in a quick run (compiling every kernel takes seconds)"))
    else:
        try:
            with tempfile.TemporaryDirectory() as cache:
                cold, compiles = first_run_s(cache)
                warm, _ = first_run_s(cache)
            top = sorted(compiles.items(), key=lambda kv: -kv[1])[:4]
            rows.append(_row("first run, cold numba cache", cold, "s", FIRST_RUN_TARGET_S,
                             note="`cpsim run hold` in a fresh process, empty NUMBA_CACHE_DIR, "
                                  "log and plot included; compiles: " + ", ".join(
                                      f"{k} {v:.1f} s" for k, v in top)
                                  + " (a callee's time is in its caller's too)"))
            rows.append(_row("first run, warm numba cache", warm, "s",
                             note="the same with the cache files present"))
        except (subprocess.SubprocessError, OSError, ValueError) as exc:
            rows.append(_row("first run, cold numba cache", None, "s", FIRST_RUN_TARGET_S,
                             note=f"failed: {exc}"[:200]))
    try:
        mem = peak_rss("hold", 10.0)
        rows.append(_row("peak RSS, hold 10 s with its log", mem["peak_kb"] / 1024, "MB",
                         RSS_TARGET_MB,
                         note=f"`cpsim run hold --set run.duration_s=10` as a process of its "
                              f"own, warm numba cache (as after make setup), "
                              f"log{' and plot' if mem['plot'] else ''} written; "
                              f"{mem['base_kb'] / 1024:.0f} MB for a process importing the "
                              f"runner alone (GL backend included), "
                              f"log {mem['log_bytes'] / 2**20:.1f} MB in memory, "
                              f"{mem['npz_bytes'] / 2**20:.1f} MB as npz, {mem['ticks']} ticks"))
    except (subprocess.SubprocessError, OSError, ValueError, KeyError) as exc:
        rows.append(_row("peak RSS, hold 10 s with its log", None, "MB", RSS_TARGET_MB,
                         note=f"failed: {exc}"[:200]))
    return rows
