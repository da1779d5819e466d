"""Benchmark: the control policy (cpsim.policy) and two peers on the same demo.

Demo: a 4-DOF, 2 s minimum-jerk reach sampled at 100 Hz, 25 basis functions, dt = 1 ms.
Rows: reproduction error (RMS / range, worst DOF) per kind and method, in the smooth form
(default) and the paper's; planned over demo peak acceleration and the reproduction error on
the 75 reaches of cpsim.reaching, both forms; microseconds per
``step`` for 4, 14 and 30 DOF, both kinds, both integrators, with and without coupling; fit
time per method; first-call numba compile time (cold cache, in a subprocess) and the load
time with a warm cache; the first ``cpsim run hold`` with a cold cache; the pure-numpy twin;
movement_primitives and pydmps (error and step),
each as a ratio to our row of the same run. Timings are medians over repeats.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
import tempfile
import warnings

import numpy as np

from cpsim.bench.report import make_row, median_time_s
from cpsim.errors import FitWarning
from cpsim.policy import fit
from cpsim.policy.demo import bench_demo

SECTION = "policy"
#: Targets of issue [A] (RMS/range in %, microseconds, milliseconds).
ERR_TARGET = {"cp2001": 0.5, "dmp": 0.1}
STEP_TARGET = {4: 3.0, 30: 5.0}
FIT_TARGET_MS = 2.0
DT = 1e-3


_row = functools.partial(make_row, SECTION)


def repro_error(t: np.ndarray, y: np.ndarray, y_hat: np.ndarray) -> float:
    """Worst-DOF RMS error over the demo samples, divided by the DOF's range, in %."""
    e = y_hat - y
    return float(100 * (np.sqrt((e**2).mean(axis=0)) / (y.max(axis=0) - y.min(axis=0))).max())


def _on_demo_times(t: np.ndarray, ro_t: np.ndarray, ro_y: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(t, ro_t, ro_y[:, j]) for j in range(ro_y.shape[1])], axis=1)


def _step_us(pol, n_steps: int, repeats: int, coupled: bool) -> float:
    ya = pol.start.copy()

    def loop() -> None:
        pol.reset()
        step = pol.step
        if coupled:
            for _ in range(n_steps):
                step(DT, ya)
        else:
            for _ in range(n_steps):
                step(DT)

    return median_time_s(loop, repeats) / n_steps * 1e6


_COMPILE_SNIPPET = """
import time
t0 = time.perf_counter()
from cpsim.policy import fit
from cpsim.policy.demo import bench_demo
t, y = bench_demo(4)
for kind in ("cp2001", "dmp"):
    for integ in ("euler", "rk4"):
        p = fit(t, y, kind=kind, integrator=integ)
        p.rollout(duration=0.01)
        p.step(0.001); p.step(0.001, p.start)
print(time.perf_counter() - t0)
"""


def _first_call_s(cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    out = subprocess.run([sys.executable, "-c", _COMPILE_SNIPPET], env=env, check=True,
                         capture_output=True, text=True, timeout=600)
    return float(out.stdout.strip().splitlines()[-1])


def _peer_movement_primitives(t, y, n_steps, repeats) -> tuple[float, float, str]:
    from movement_primitives.dmp import DMP

    dmp = DMP(n_dims=y.shape[1], execution_time=float(t[-1]), dt=DT, n_weights_per_dim=25,
              int_dt=DT)
    dmp.imitate(t, y)
    dmp.configure(start_y=y[0], goal_y=y[-1])
    T, Y = dmp.open_loop()
    err = repro_error(t, y, _on_demo_times(t, T, Y))

    def loop() -> None:
        dmp.reset()
        yy, yd = y[0].copy(), np.zeros(y.shape[1])
        for _ in range(n_steps):
            yy, yd = dmp.step(yy, yd)

    us = median_time_s(loop, repeats) / n_steps * 1e6
    return err, us, "DMP(int_dt=dt), open_loop default; step() default"


def _peer_pydmps(t, y, n_steps, repeats) -> tuple[float, float, str]:
    from pydmps.dmp_discrete import DMPs_discrete

    # pydmps runs canonical time 0..1; dt = DT / duration makes one step one physical ms
    dur = float(t[-1] - t[0])
    d = DMPs_discrete(n_dmps=y.shape[1], n_bfs=25, dt=DT / dur)
    d.imitate_path(y_des=y.T.copy())
    Y, _, _ = d.rollout()
    ro_t = np.arange(Y.shape[0]) * DT
    err = repro_error(t[t <= ro_t[-1]], y[t <= ro_t[-1]], _on_demo_times(t[t <= ro_t[-1]], ro_t, Y))

    def loop() -> None:
        d.reset_state()
        for _ in range(n_steps):
            d.step()

    us = median_time_s(loop, repeats) / n_steps * 1e6
    return err, us, "DMPs_discrete defaults, Euler"


def _peak_acc_ratio(pol, t: np.ndarray, y_ref: np.ndarray) -> float:
    """Worst-DOF peak |planned acceleration| over peak |acceleration| of y_ref (the demo)."""
    ro = pol.rollout(dt=DT, duration=float(t[-1] - t[0]))
    acc = np.gradient(np.gradient(y_ref, t, axis=0, edge_order=2), t, axis=0, edge_order=2)
    return float((np.abs(ro.ydd).max(axis=0) / np.abs(acc).max(axis=0)).max())


def _smoothness_rows(t: np.ndarray, y: np.ndarray) -> list[dict]:
    """Planned over demo peak acceleration (target <= 2) and the 75 reaches' reproduction
    error (RMS / range of the recording, worst DOF), both kinds, both forms."""
    from cpsim.reaching.dataset import make_dataset

    rows = []
    trials = make_dataset(0, fk_stride=0).trials
    for kind in ("cp2001", "dmp"):
        for form in ("smooth", "paper"):
            ratio = _peak_acc_ratio(fit(t, y, kind=kind, form=form), t, y)
            rows.append(_row(f"plan acc / demo peak {kind} {form} min-jerk", ratio, "x", 2.0,
                             note="worst DOF, the benchmark demo"))
            ratios, errs = [], []
            for tr in trials:
                with warnings.catch_warnings():  # cp2001's out-and-back elbows
                    warnings.simplefilter("ignore", FitWarning)
                    pol = fit(tr.t, tr.y, kind=kind, form=form)
                ratios.append(_peak_acc_ratio(pol, tr.t, tr.y_true))
                ro = pol.rollout(dt=DT, duration=float(tr.t[-1]))
                errs.append(repro_error(tr.t, tr.y, _on_demo_times(tr.t, ro.t, ro.y)))
            rows.append(_row(f"plan acc / demo peak {kind} {form} 75 reaches", max(ratios), "x",
                             2.0, note="worst trial and DOF; demo = the movement before the "
                             "recording's noise (cpsim.reaching, seed 0)"))
            rows.append(_row(f"repro 75 reaches {kind} {form} mean", float(np.mean(errs)), "%",
                             note="worst DOF per trial, mean over trials (RMS/range of the "
                             "recording)"))
            rows.append(_row(f"repro 75 reaches {kind} {form} max", float(np.max(errs)), "%",
                             note="worst trial and DOF"))
    return rows


def run(quick: bool) -> list[dict]:
    """Measure and return benchmark rows (see cpsim.bench)."""
    repeats = 3 if quick else 9
    n_steps = 500 if quick else 2000
    rows: list[dict] = []
    t, y = bench_demo(4)

    # --- reproduction and fit time
    for kind in ("cp2001", "dmp"):
        for method in ("rls", "lwr", "lsq"):
            pol = fit(t, y, kind=kind, method=method)
            for integ in ("rk4", "euler"):
                ro = pol.rollout(dt=DT, integrator=integ)
                err = repro_error(t, y, _on_demo_times(t, ro.t, ro.y))
                rows.append(_row(f"repro {kind} {method} {integ}", err, "%", ERR_TARGET[kind],
                                 note="RMS/range, worst DOF; 4-DOF 2 s min-jerk, 100 Hz, dt 1 ms"))
            ms = median_time_s(lambda kind=kind, method=method: fit(t, y, kind=kind, method=method),
                         repeats * 3) * 1e3
            rows.append(_row(f"fit {kind} {method}", ms, "ms", FIT_TARGET_MS,
                             note="201 samples, 4 DOF, 25 basis"))

    # --- the paper's form beside the smooth one (default), on the same demo
    for kind in ("cp2001", "dmp"):
        for method in ("rls", "lwr", "lsq"):
            ro = fit(t, y, kind=kind, method=method, form="paper").rollout(dt=DT)
            rows.append(_row(f"repro {kind} {method} rk4 paper", repro_error(
                t, y, _on_demo_times(t, ro.t, ro.y)), "%", ERR_TARGET[kind],
                ratio_to=f"repro {kind} {method} rk4",
                note="the seed's exact form (ratio: to the smooth form's row)"))
    rows.extend(_smoothness_rows(t, y))

    # --- step
    for n in (4, 14, 30):
        tn, yn = bench_demo(n)
        for kind in ("cp2001", "dmp"):
            pol = fit(tn, yn, kind=kind)
            for integ in ("euler", "rk4"):
                pol.integrator = integ
                for coupled in (False, True):
                    us = _step_us(pol, n_steps, repeats, coupled)
                    rows.append(_row(
                        f"step {n}dof {kind} {integ} {'coupled' if coupled else 'free'}", us, "us",
                        STEP_TARGET.get(n), note="Policy.step from Python, dt 1 ms"))
    pol = fit(t, y, backend="numpy")
    us = _step_us(pol, n_steps // 5, repeats, False)
    rows.append(_row("step 4dof cp2001 rk4 free numpy-twin", us, "us",
                     ratio_to="step 4dof cp2001 rk4 free", note="pure-numpy twin of the kernel"))
    ms = median_time_s(lambda: fit(t, y, method="rls", backend="numpy"), repeats) * 1e3
    rows.append(_row("fit cp2001 rls numpy-twin", ms, "ms", ratio_to="fit cp2001 rls"))

    # --- numba compile (cold cache) and warm-cache load, in fresh interpreters
    try:
        with tempfile.TemporaryDirectory() as d:
            cold = _first_call_s(d)
            warm = _first_call_s(d)
        rows.append(_row("numba first call, cold cache", cold, "s",
                         note="import + fit + first step/rollout, both kinds and integrators"))
        rows.append(_row("numba first call, warm cache", warm, "s",
                         note="same, cache=True files present"))
    except (subprocess.SubprocessError, OSError, ValueError) as exc:
        rows.append(_row("numba first call, cold cache", float("nan"), "s", note=f"failed: {exc}"))
    # (The whole first `cpsim run hold` is the loop section's row "first run, cold numba cache".)

    # --- peers
    for label, fn, ours_err, ours_step in (
        ("movement_primitives", _peer_movement_primitives, "repro dmp lsq rk4",
         "step 4dof dmp rk4 free"),
        ("pydmps", _peer_pydmps, "repro dmp lsq rk4", "step 4dof dmp euler free"),
    ):
        try:
            err, us, note = fn(t, y, n_steps, repeats)
            rows.append(_row(f"peer {label} repro", err, "%", ratio_to=ours_err, note=note))
            rows.append(_row(f"peer {label} step 4dof", us, "us", ratio_to=ours_step, note=note))
        except Exception as exc:  # a peer that cannot install or run is reported, not fatal
            rows.append(_row(f"peer {label}", float("nan"), "-",
                             note=f"not run: {type(exc).__name__}: {exc}"[:200]))
    return rows
