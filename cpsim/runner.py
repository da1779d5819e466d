"""The scenario runner: a pure function of the scenario and the seed.

Each control tick k (time t_k = k / control_hz):

1. sensors: read q, q̇ from MuJoCo; the fed-back positions ỹ may be faulty (sensor perturbation);
2. the policy steps from t_(k-1) to t_k with coupling to ỹ (eqs. 14-15), giving the plan at t_k;
3. the controller computes τ from the plan and the state, both at t_k (no one-tick lag);
4. the perturbations act (their onsets and ends are scheduled on ticks);
5. the physics steps to t_(k+1).

The log is the product: metrics, plots and videos are made from it afterwards.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from cpsim import constants, perturbations
from cpsim.controller import ComputedTorqueController
from cpsim.robot import Robot, load_robot
from cpsim.scenario.load import PHYSICS_DT_S
from cpsim.scenario.types import Scenario
from cpsim.policy_setup import build_policy, resolve_goal

#: A run is marked diverged when a joint speed exceeds this [rad/s] or a value is not finite.
DIVERGED_SPEED = 1e3


class Addon:
    """A part of a run beside the policy and the perturbations (e.g. vision that sets goals).

    Addons are registered in ``ADDONS`` under the name of their scenario table; one is made for
    each such table present in the scenario (``scenario.extra[name]``). Hooks, all optional:
    ``build(spec)`` before compile, ``bind(sim)`` after the policy exists, ``tick(sim, k)``
    every control tick after sensing and before the policy steps, ``log(sim, n)`` -> extra log
    arrays, ``metrics(sim, result)`` -> extra top-level metrics, ``info()`` -> extra meta.
    """

    def __init__(self, table: dict[str, Any], scenario: Scenario):
        self.table, self.scenario = table, scenario

    def build(self, spec: mujoco.MjSpec) -> None: ...

    def bind(self, sim: Simulation) -> None: ...

    def tick(self, sim: Simulation, k: int) -> None: ...

    def log(self, sim: Simulation, n: int) -> dict[str, np.ndarray]:
        return {}

    def metrics(self, sim: Simulation, result: RunResult) -> dict[str, Any]:
        return {}

    def info(self) -> dict[str, Any]:
        return {}


#: Addon classes by scenario table name; modules register themselves on import.
ADDONS: dict[str, type[Addon]] = {}


@dataclass
class RunResult:
    """What a run produces: the log (arrays), its metadata (JSON-able) and the metrics."""

    log: dict[str, np.ndarray]
    meta: dict[str, Any]
    metrics: dict[str, Any] = field(default_factory=dict)

    @property
    def diverged(self) -> bool:
        return bool(self.meta["diverged"])


class Simulation:
    """One scenario set up on the robot: the scene, the policy, the controller, the faults."""

    def __init__(self, scenario: Scenario, seed: int | None = None,
                 coupling: bool | None = None):
        self.scenario = scenario
        self.seed = scenario.run["seed"] if seed is None else seed
        self.coupling = scenario.coupling["enabled"] if coupling is None else coupling
        self.rng = np.random.default_rng(self.seed)

        spec = mujoco.MjSpec.from_file(str(constants.SCENE_XML))
        self.kinds = [perturbations.make(p) for p in scenario.perturbations]
        for kind in self.kinds:
            kind.build(spec)
        self.addons = [ADDONS[name](table, scenario) for name, table in scenario.extra.items()
                       if name in ADDONS]
        for addon in self.addons:
            addon.build(spec)
        self.robot: Robot = load_robot(spec)
        self.spec = spec
        self.model, self.data = self.robot.mj_model, self.robot.mj_data
        self._apply_model_variations(scenario.model)
        for kind in self.kinds:
            kind.bind(self.model)

        self.dt = 1.0 / scenario.run["control_hz"]
        self.n_sub = round(self.dt / PHYSICS_DT_S)
        self.n_ticks = int(round(scenario.run["duration_s"] / self.dt)) + 1

        self.driven = list(scenario.policy["joints"])
        self.driven_idx = np.array([self.robot.joint_index(j) for j in self.driven])
        self.posture = self.robot.home_q.copy()
        self.policy, self.goal, self.target_xyz = build_policy(scenario, self.robot)
        self.policy.alpha_py = scenario.coupling["alpha_py"]
        self.policy.alpha_pr = scenario.coupling["alpha_pr"]
        self.switch_goals: dict[int, np.ndarray] = {}
        self.switch_targets: dict[int, np.ndarray | None] = {}
        for p in scenario.perturbations:
            if p.kind == "goal_switch":
                g, xyz = resolve_goal(p.params, scenario, self.robot, self.goal)
                self.switch_goals[p.index], self.switch_targets[p.index] = g, xyz

        self.controller = ComputedTorqueController(
            self.robot, self.driven, omega_n=scenario.control["omega_n"],
            zeta=scenario.control["zeta"], posture=self.posture)
        self.controller.torque_limits = self.robot.torque_limits * scenario.model["torque_scale"]
        self.model.actuator_ctrlrange[:] *= scenario.model["torque_scale"]
        self.strength = np.ones(len(constants.JOINTS))
        self.sensor: perturbations.SensorFault | None = None
        self.last_fed: np.ndarray | None = None

        # Actuator i drives joint act_joint[i] with gear act_gear[i].
        jnt_to_idx = {self.model.joint(n).id: i for i, n in enumerate(constants.JOINTS)}
        self.act_joint = np.array([jnt_to_idx[j] for j in self.model.actuator_trnid[:, 0]])
        self.act_gear = self.model.actuator_gear[:, 0].copy()

        key = self.model.key(constants.HOME_KEY).id
        mujoco.mj_resetDataKeyframe(self.model, self.data, key)
        self.data.qpos[self.robot.qpos_adr] = self.posture
        mujoco.mj_forward(self.model, self.data)
        self.policy.reset(start=self.posture[self.driven_idx], goal=self.goal)
        for addon in self.addons:
            addon.bind(self)

    def _apply_model_variations(self, m: dict[str, Any]) -> None:
        """Change the simulated model only; the controller keeps the nominal one."""
        model = self.model
        model.body_mass[1:] *= m["mass_scale"]
        model.body_inertia[1:] *= m["mass_scale"]
        model.dof_armature[:] += m["armature"]
        model.dof_damping[:] *= m["damping_scale"]

    def set_goal(self, goal: np.ndarray) -> None:
        """Change the policy's goal on line (goal switch)."""
        self.goal = np.asarray(goal, dtype=float)
        self.policy.set_goal(self.goal)

    def run(self, progress: Callable[[float], None] | None = None) -> RunResult:
        """Simulate the whole scenario and return the log."""
        n, nj, nd = self.n_ticks, len(constants.JOINTS), len(self.driven)
        m, d = self.model, self.data
        qadr, dadr, didx = self.robot.qpos_adr, self.robot.dof_adr, self.driven_idx
        log_q = self.log_q = np.zeros((n, nj))
        log_qd = np.zeros((n, nj))
        log_y, log_yd, log_ydd = np.zeros((n, nd)), np.zeros((n, nd)), np.zeros((n, nd))
        log_r, log_s = np.zeros((n, nd)), np.zeros((n, nd))
        log_fed, log_goal = np.zeros((n, nd)), np.zeros((n, nd))
        log_tau, log_sat = np.zeros((n, nj)), np.zeros((n, nj), dtype=bool)
        log_active = np.zeros((n, len(self.kinds)), dtype=bool)
        log_contact = np.zeros(n)
        # Mocap bodies (hold anchors, moving props) so that a replay puts them where they were.
        log_mocap = np.zeros((n, self.model.nmocap, 3))
        addons = self.addons
        starts: dict[int, list[perturbations.Kind]] = {}
        stops: dict[int, list[perturbations.Kind]] = {}
        windows = []
        for i, kind in enumerate(self.kinds):
            k0 = int(round(kind.p.start_s / self.dt))
            k1 = int(round(kind.p.stop_s / self.dt))
            if k1 >= n - 1:
                k1 = n  # lasts to the end of the run: never stopped
            starts.setdefault(k0, []).append(kind)
            if k1 > k0:
                stops.setdefault(k1, []).append(kind)
                windows.append((i, k0, k1))
            else:
                windows.append((i, k0, k0 + 1))
        for i, k0, k1 in windows:
            log_active[k0:k1, i] = True

        pol, ctrl = self.policy, self.controller
        y, yd, ydd = (np.array(a, dtype=float) for a in pol.output())
        diverged_at = None
        report_every = max(n // 20, 1)
        n_sub = self.n_sub
        coupling = self.coupling
        for k in range(n):
            q = d.qpos[qadr]
            qd = d.qvel[dadr]
            log_q[k] = q
            log_qd[k] = qd
            if not (np.isfinite(qd).all() and np.abs(qd).max() < DIVERGED_SPEED):
                diverged_at = k
                break
            for kind in stops.get(k, ()):
                kind.stop(self)
            for kind in starts.get(k, ()):
                kind.start(self)
            for addon in addons:
                addon.tick(self, k)
            fed = q[didx]
            if self.sensor is not None:
                fed = self.sensor.read(self, k, fed)
            self.last_fed = fed
            if k > 0:
                y, yd, ydd = pol.step(self.dt, y_actual=fed if coupling else None)
            log_y[k], log_yd[k], log_ydd[k] = y, yd, ydd
            log_fed[k] = fed
            log_goal[k] = self.goal
            log_r[k], log_s[k] = pol.phase()
            tau, sat = ctrl.compute(q, qd, y, yd, ydd)
            tau = tau * self.strength
            log_tau[k], log_sat[k] = tau, sat
            log_mocap[k] = d.mocap_pos
            d.ctrl[:] = tau[self.act_joint] / self.act_gear
            for _ in range(n_sub):
                mujoco.mj_step(m, d)
            if d.ncon:
                log_contact[k] = _contact_normal_force(m, d)
            if progress is not None and k % report_every == 0:
                progress(k / n)
        if progress is not None:
            progress(1.0)

        end = n if diverged_at is None else diverged_at + 1
        log = {
            "t": np.arange(end) * self.dt, "q": log_q[:end], "qd": log_qd[:end],
            "plan_y": log_y[:end], "plan_yd": log_yd[:end], "plan_ydd": log_ydd[:end],
            "phase_r": log_r[:end], "phase_s": log_s[:end], "fed_y": log_fed[:end],
            "goal": log_goal[:end], "tau": log_tau[:end], "saturated": log_sat[:end],
            "active": log_active[:end], "contact_force": log_contact[:end],
            "mocap_pos": log_mocap[:end],
        }
        for addon in addons:
            log.update({k: v[:end] for k, v in addon.log(self, n).items()})
        meta = {
            "scenario": self.scenario.as_dict(), "name": self.scenario.name,
            "seed": self.seed, "coupling": self.coupling, "joints": list(constants.JOINTS),
            "driven": self.driven, "dt": self.dt,
            "perturbations": [k.info() for k in self.kinds],
            "target_xyz": None if self.target_xyz is None else list(self.target_xyz),
            "switch_targets": {str(i): (None if v is None else list(v))
                               for i, v in self.switch_targets.items()},
            "hand_site": constants.R_FINGERTIP,
            "diverged": diverged_at is not None,
            "diverged_at_s": None if diverged_at is None else diverged_at * self.dt,
            "scene_xml": self.robot_xml(),
        }
        for addon in addons:
            meta.update(addon.info())
        return RunResult(log=log, meta=meta)

    def robot_xml(self) -> str:
        """The scene with its props as one self-contained MJCF string, so a log can be replayed.

        It is the nominal scene: model variations (masses, damping) do not change how it looks.
        """
        return self.spec.to_xml()


_FORCE = np.zeros(6)


def _contact_normal_force(m: mujoco.MjModel, d: mujoco.MjData) -> float:
    """Sum of the normal forces of all active contacts [N]."""
    total = 0.0
    for i in range(d.ncon):
        mujoco.mj_contactForce(m, d, i, _FORCE)
        total += abs(_FORCE[0])
    return total


def run(scenario: Scenario, *, seed: int | None = None, coupling: bool | None = None,
        progress: bool | Callable[[float], None] = False) -> RunResult:
    """Run a scenario; the result holds the log, its metadata and the metrics.

    A pure function of (scenario, seed, coupling): the same inputs give a bit-identical log.
    """
    from cpsim.metrics import compute_metrics

    sim = Simulation(scenario, seed=seed, coupling=coupling)
    cb = _progress_bar(scenario.name) if progress is True else (progress or None)
    t0 = time.perf_counter()
    result = sim.run(progress=cb)
    result.meta["wall_time_s"] = time.perf_counter() - t0
    result.metrics = compute_metrics(result, sim)
    for addon in sim.addons:
        result.metrics.update(addon.metrics(sim, result))
    return result


def _progress_bar(name: str) -> Callable[[float], None]:
    def show(frac: float) -> None:
        bar = "#" * int(frac * 30)
        end = "\n" if frac >= 1.0 else ""
        sys.stderr.write(f"\r  {name}: [{bar:<30}] {frac * 100:5.1f} %{end}")
        sys.stderr.flush()
    return show


def save_log(result: RunResult, path: Any) -> None:
    """Write log.npz: the arrays plus the metadata as a JSON string under ``meta``."""
    np.savez_compressed(path, meta=np.array(json.dumps(result.meta)), **result.log)


def load_log(path: Any) -> RunResult:
    """Read a log.npz written by :func:`save_log`."""
    from cpsim.errors import CpsimError

    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            log = {k: z[k] for k in z.files if k != "meta"}
    except (OSError, KeyError, ValueError) as e:
        raise CpsimError(f"{path}: not a cpsim log.npz ({e})") from None
    return RunResult(log=log, meta=meta)
