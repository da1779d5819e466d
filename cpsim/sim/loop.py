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

import contextlib
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Protocol

import mujoco
import numpy as np
import pinocchio as pin

from cpsim import controller as _ctl
from cpsim.controller import ComputedTorqueController
from cpsim.errors import FitWarning, InputError
from cpsim.kinds import Kind, SensorFault, make
from cpsim.policy.kernels import step_addresses
from cpsim.policy_setup import build_policy
from cpsim.robot import Robot, load_robot
from cpsim.robots import load_spec
from cpsim.robots.build import scene_spec, scene_xml
from cpsim.scenario.types import Scenario
from cpsim.sim.addons import Addon, addon_class
from cpsim.sim.context import HookContext
from cpsim.sim.log import LOG_KEYS, RunResult
from cpsim.sim.tick_kernels import (
    BAD_FED,
    BAD_PLAN,
    BAD_STATE,
    BAD_TORQUE,
    MJ_WARNING,
    N_I,
    RW_GEAR,
    RW_GOAL,
    RW_STRENGTH,
    SENSE_ONLY,
    tick_act,
    tick_sense_plan_kernel,
)

if TYPE_CHECKING:
    from cpsim.policy import Policy

#: A run diverges when a joint angle [rad] or speed [rad/s], or a planned angle [rad], exceeds
#: this in size or is not finite (as is any torque that is not finite, or a MuJoCo warning).
DIVERGED_LIMIT = 1e3
#: Kept for callers of the first versions: the speed bound of divergence [rad/s].
DIVERGED_SPEED = DIVERGED_LIMIT
#: The one-line cause of each way a run diverges, by tick-kernel return code.
CAUSES = {
    BAD_STATE: f"joint angle or speed not finite or beyond {DIVERGED_LIMIT:g}",
    BAD_PLAN: f"plan not finite or beyond {DIVERGED_LIMIT:g} rad",
    BAD_TORQUE: "inverse-dynamics torque not finite",
    MJ_WARNING: "MuJoCo warning",
}
#: Spacing of the hand-path samples [s] (hand_xyz, nominal_hand_xyz): 200 Hz is dense enough
#: that the path between samples is straight to well under a millimetre at reaching speeds.
HAND_SAMPLE_S = 0.005

def scenario_parts(scenario: Scenario) -> tuple[list[Kind], list[Addon]]:
    """New instances of the scenario's perturbation kinds and addons (they hold run state)."""
    kinds = [make(p) for p in scenario.perturbations]
    robot = load_spec(scenario.robot.get("folder") or scenario.robot["name"])
    for kind in kinds:
        kind.robot = robot
    addons = [addon_class(name)(table, scenario) for name, table in scenario.extra.items()]
    return kinds, addons


def build_scene(scenario: Scenario, kinds: list[Kind], addons: list[Addon]
                ) -> tuple[mujoco.MjSpec, Robot]:
    """The scene with what the kinds and addons add to it, compiled, and the robot on it."""
    robot_spec = load_spec(scenario.robot.get("folder") or scenario.robot["name"])
    spec = scene_spec(robot_spec)
    for kind in kinds:
        kind.build(spec)
    for addon in addons:
        addon.build(spec)
    mv = scenario.model
    # Model mismatch in MuJoCo only, on the robot's bodies and joints (not the props).
    robot = load_robot(spec, robot=robot_spec, mass_scale=mv["mass_scale"],
                       added_armature=mv["armature"], damping_scale=mv["damping_scale"])
    return spec, robot


class Prebuilt(Protocol):
    """Where a :class:`Simulation` takes its scene and policy from instead of building them
    (e.g. :class:`cpsim.sim.cache.RunCache`); the same signatures as the functions it replaces.
    What it returns must be the run's own: a model and a policy no other run will change."""

    def scene(self, scenario: Scenario, kinds: list[Kind], addons: list[Addon]
              ) -> tuple[mujoco.MjSpec, Robot]: ...

    def policy(self, scenario: Scenario, robot: Robot
               ) -> tuple[Policy, np.ndarray, np.ndarray | None]: ...


class Simulation:
    """One scenario set up on the robot: the scene, the policy, the controller, the faults."""

    def __init__(self, scenario: Scenario, seed: int | None = None,
                 coupling: bool | None = None, *, prebuilt: Prebuilt | None = None):
        self.scenario = scenario
        self.seed = scenario.run["seed"] if seed is None else seed
        self.coupling = scenario.coupling["enabled"] if coupling is None else coupling
        self.rng = np.random.default_rng(self.seed)

        self.kinds, self.addons = scenario_parts(scenario)
        # A sweep worker's cache (cpsim.sim.cache) hands out the same pieces, already built.
        scene = build_scene if prebuilt is None else prebuilt.scene
        spec, self.robot = scene(scenario, self.kinds, self.addons)
        self.spec = spec
        self.model, self.data = self.robot.mj_model, self.robot.mj_data
        for kind in self.kinds:
            kind.bind(self.model)

        self.dt = 1.0 / scenario.run["control_hz"]
        self.n_sub = round(self.dt / self.model.opt.timestep)
        self.n_ticks = int(round(scenario.run["duration_s"] / self.dt)) + 1

        self.driven = list(scenario.policy["joints"])
        self.driven_idx = np.array([self.robot.joint_index(j) for j in self.driven])
        self.posture = self.robot.home_q.copy()
        policy = build_policy if prebuilt is None else prebuilt.policy
        with warnings.catch_warnings():  # a FitWarning goes into the metrics, with names
            warnings.simplefilter("ignore", FitWarning)
            self.policy, self.goal, self.target_xyz = policy(scenario, self.robot)
        #: How well the policy reproduces its demonstration (cpsim.Policy.fit_report).
        self.fit_report = self.policy.fit_report(self.driven)
        self.policy.alpha_py = scenario.coupling["alpha_py"]
        self.policy.alpha_pr = scenario.coupling["alpha_pr"]

        self.controller = ComputedTorqueController(
            self.robot, self.driven, omega_n=scenario.control["omega_n"],
            zeta=scenario.control["zeta"], posture=self.posture)
        self.controller.torque_limits = self.robot.torque_limits * scenario.model["torque_scale"]
        self.model.actuator_ctrlrange[:] *= scenario.model["torque_scale"]
        self.joints = self.robot.joint_names
        self.strength = np.ones(len(self.joints))
        self.sensor: SensorFault | None = None
        self.last_fed: np.ndarray | None = None
        #: What the perturbations' hooks see of this simulation.
        self.ctx = HookContext(self)
        #: Active perturbations with a per-tick hook.
        self._ticking: list[Kind] = []
        self.log_q = self.log_qd = np.zeros((0, len(self.joints)))

        # Actuator i drives joint act_joint[i] with gear act_gear[i].
        jnt_to_idx = {self.model.joint(n).id: i for i, n in enumerate(self.joints)}
        self.act_joint = np.array([jnt_to_idx[j] for j in self.model.actuator_trnid[:, 0]])
        self.act_gear = self.model.actuator_gear[:, 0].copy()

        self.robot.reset_home()
        self.data.qpos[self.robot.qpos_adr] = self.posture
        mujoco.mj_forward(self.model, self.data)
        self.policy.reset(start=self.posture[self.driven_idx], goal=self.goal)
        #: Props moved in prepare (HookContext.move_static_body): body name -> world position.
        self.moved_bodies: dict[str, list[float]] = {}
        for kind in self.kinds:
            kind.prepare(self.ctx)
        for addon in self.addons:
            addon.bind(self)
        # The scene is fixed once built. MjSpec.to_xml takes 15-60 ms: set-up work, which
        # was a third of the wall time of a 2 s run when done after the loop.
        self._scene_xml: str | None = None

    def set_goal(self, goal: np.ndarray) -> None:
        """Change the policy's goal on line (goal switch)."""
        self.goal = np.asarray(goal, dtype=float)
        self.policy.set_goal(self.goal)

    #: Wall time [s] of the last run's control loop (the ticks; not the nominal plan after).
    loop_time_s: float | None = None

    #: How a goal change starts: False, g changes and the phase goes on (set_goal); True, a new
    #: movement from where the plan is (Policy.restart: the subgoal sequence's default). The
    #: nominal plan replays the logged goal schedule the same way.
    goal_restarts: bool = False

    #: Run the loop through the fused compiled tick kernels; False runs the reference path
    #: (numpy glue, one call per operation). Both give bit-identical logs.
    use_kernels: bool = True

    def _schedule(self, n: int) -> tuple[dict, dict, np.ndarray]:
        """Onset and end ticks of the perturbations, and the (n, n_perturbations) active mask."""
        log_active = np.zeros((n, len(self.kinds)), dtype=bool)
        starts: dict[int, list[Kind]] = {}
        stops: dict[int, list[Kind]] = {}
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
        return starts, stops, log_active

    def _kernels_apply(self) -> bool:
        """The fused path needs the numba policy backend, a known policy kind and joints whose
        qpos / dof addresses are contiguous (true of the db model: views, no copies)."""
        nj = len(self.joints)
        qa, da = self.robot.qpos_adr, self.robot.dof_adr
        return (self.use_kernels and self.policy.backend == "numba"
                and self.policy.kind in ("cp2001", "dmp")
                and len(qa) == nj and len(da) == nj
                and np.array_equal(qa, np.arange(qa[0], qa[0] + nj))
                and np.array_equal(da, np.arange(da[0], da[0] + nj))
                and self.model.nu == len(self.act_joint)
                and not any(getattr(k, "reaches_controller", False) for k in self.kinds))

    def run(self, progress: Callable[[float], None] | None = None) -> RunResult:
        """Simulate the whole scenario and return the log.

        The run stops at the first tick whose state, plan or torque is not finite (or out of
        :data:`DIVERGED_LIMIT`), or after a physics step in which MuJoCo raised a warning (it
        resets the state after a bad acceleration, so a run would silently go on from the
        keyframe): ``meta["diverged"]`` with ``diverged_at_s`` and ``diverged_cause``.
        """
        n = self.n_ticks
        starts, stops, log_active = self._schedule(n)
        counters = self.data.warning.number  # a view: MuJoCo's per-kind warning counts
        counters[:] = 0
        self._live_hand = None
        t0 = time.perf_counter()
        with _captured_mujoco_warnings() as texts:
            if self._kernels_apply():
                log, diverged_at, code = self._loop_kernels(n, starts, stops, progress)
            else:
                log, diverged_at, code = self._loop_reference(n, starts, stops, progress)
        self.loop_time_s = time.perf_counter() - t0
        if diverged_at is None and counters.any():  # the last physics step warned
            diverged_at, code = n - 1, MJ_WARNING
            self._live_hand = None  # (MuJoCo reset the state within that step)
        if progress is not None:
            progress(1.0)
        end = n if diverged_at is None else diverged_at + 1
        log = {k: np.ascontiguousarray(v[:end]) for k, v in log.items()}
        log["active"] = log_active[:end]
        log = {"t": np.arange(end) * self.dt, **{k: log[k] for k in LOG_KEYS}}
        log.update(self._nominal(log["goal"]))
        log.update(self._hand_paths(log["q"], log["nominal_y"]))
        addons = self.addons
        for addon in addons:
            log.update({k: v[:end] for k, v in addon.log(self, n).items()})
        warnings = {mujoco.mjtWarning(i).name: int(c) for i, c in enumerate(counters) if c}
        infos = [k.info() for k in self.kinds]
        meta = {
            "scenario": self.scenario.as_dict(), "name": self.scenario.name,
            "seed": self.seed, "coupling": self.coupling, "joints": list(self.joints),
            "driven": self.driven, "dt": self.dt,
            "perturbations": infos,
            "target_xyz": None if self.target_xyz is None else list(self.target_xyz),
            "switch_targets": {str(i): info["resolved_target_xyz"]
                               for i, info in enumerate(infos) if "resolved_target_xyz" in info},
            "hand_site": self.robot.spec.site("right_fingertip"),
            "robot": self.robot.spec.name,
            "fit": self.fit_report,
            "diverged": diverged_at is not None,
            "diverged_at_s": None if diverged_at is None else round(diverged_at * self.dt, 9),
            "diverged_cause": None if diverged_at is None else self._cause(code, texts),
            "mujoco_warnings": warnings,
            "mujoco_messages": texts,
            "scene_xml": self.robot_xml(),
        }
        for addon in addons:
            meta.update(addon.info())
        return RunResult(log=log, meta=meta)

    def _cause(self, code: int, texts: list[str]) -> str:
        """The one-line reason a run diverged (MuJoCo's own text for its warnings)."""
        if code == MJ_WARNING and texts:
            return f"MuJoCo warning: {texts[0]}"
        return CAUSES[code]

    def _nominal(self, goals: np.ndarray) -> dict[str, np.ndarray]:
        """The nominal plan: the same policy and goal schedule (the logged goal), no coupling
        and no perturbation. Deviation from it measures what coupling cannot move.

        Returns nominal_y (n, n_driven) [rad] and nominal_r (n, n_driven), progress in [0, 1].
        """
        n, nd = goals.shape
        pol = self.policy
        y_out, r_out = np.empty((n, nd)), np.empty((n, nd))
        if n == 0:
            return {"nominal_y": y_out, "nominal_r": r_out}
        start = self.posture[self.driven_idx]
        changes = np.flatnonzero((goals[1:] != goals[:-1]).any(axis=1)) + 1
        if not changes.size:  # one goal: the compiled rollout (the same steps, bit for bit)
            ro = pol.rollout(dt=self.dt, duration=(n - 1) * self.dt, goal=goals[0], start=start)
            return {"nominal_y": ro.y[:n], "nominal_r": ro.r[:n]}
        pol.reset(start=start, goal=goals[0])
        y_out[0] = pol.output()[0]
        r_out[0] = pol.phase()[0]
        k0 = 1
        for k1 in [*changes.tolist(), n]:
            for k in range(k0, k1):
                y_out[k] = pol.step(self.dt)[0]
                r_out[k] = pol.phase()[0]
            if k1 < n:
                (pol.restart if self.goal_restarts else pol.set_goal)(goals[k1])
                y_out[k1] = pol.step(self.dt)[0]
                r_out[k1] = pol.phase()[0]
            k0 = k1 + 1
        return {"nominal_y": y_out, "nominal_r": r_out}

    def _hand_paths(self, q: np.ndarray, nominal_y: np.ndarray) -> dict[str, np.ndarray]:
        """The right fingertip [m] at HAND_SAMPLE_S spacing (and the last tick), for the arm
        (hand_xyz) and for the nominal plan on the nominal posture (nominal_hand_xyz); hand_k
        holds the tick of each sample."""
        ks = self._hand_ticks(q.shape[0])
        return {"hand_k": ks, "hand_xyz": self._arm_hand_path(q, ks),
                "nominal_hand_xyz": self._fingertip(self._nominal_postures(nominal_y[ks]))}

    #: The fingertip at the hand-path ticks as the fused loop read it (None when not read).
    _live_hand: tuple[np.ndarray, np.ndarray] | None = None

    def _arm_hand_path(self, q: np.ndarray, ks: np.ndarray) -> np.ndarray:
        """The arm's fingertip at ticks ks: as the loop read it, else from the logged q."""
        live = self._live_hand
        if live is not None and np.array_equal(live[0], ks):
            return live[1]
        return self._fingertip(q[ks])

    def _hand_ticks(self, n: int) -> np.ndarray:
        """Ticks of the hand-path samples: every HAND_SAMPLE_S and the last, (S,) int64."""
        stride = max(1, int(round(HAND_SAMPLE_S / self.dt)))
        ks = np.unique(np.r_[np.arange(0, n, stride), n - 1]) if n else np.zeros(0, int)
        return ks.astype(np.int64)

    def _nominal_postures(self, driven_rows: np.ndarray) -> np.ndarray:
        """(S, 30) postures: the nominal posture with the driven joints at ``driven_rows``."""
        qs = np.tile(self.posture, (driven_rows.shape[0], 1))
        qs[:, self.driven_idx] = driven_rows
        return qs

    def hand_site_id(self) -> int:
        """MuJoCo id of the right fingertip site (the hand paths' and the subgoals' point)."""
        return self.model.site(self.robot.spec.site("right_fingertip")).id

    def _kinematics_data(self) -> mujoco.MjData:
        """Scratch MjData for kinematics after the run (the run's own data keeps its state).
        Made once: a new MjData costs about 0.5 ms, as much as a hundred samples."""
        if getattr(self, "_fk_data", None) is None:
            self._fk_data = mujoco.MjData(self.model)
        return self._fk_data

    def _fingertip(self, qs: np.ndarray) -> np.ndarray:
        """Right fingertip positions (S, 3) [m] at joint angles ``qs`` (S, 30), by MuJoCo."""
        m, d = self.model, self._kinematics_data()
        site = self.hand_site_id()
        qadr = self.robot.qpos_adr
        # views written and read per sample (a fancy index costs more than the copy)
        q0 = int(qadr[0]) if len(qadr) else 0
        contiguous = np.array_equal(qadr, np.arange(q0, q0 + len(qadr)))
        qv = d.qpos[q0:q0 + len(qadr)] if contiguous else None
        tip = d.site_xpos[site]
        out = np.empty((qs.shape[0], 3))
        for i, q in enumerate(qs):
            if qv is not None:
                qv[:] = q
            else:
                d.qpos[qadr] = q
            mujoco.mj_kinematics(m, d)
            out[i] = tip
        return out

    def _hooks(self, k: int, starts: dict, stops: dict) -> None:
        """The Python work of tick k, in order: perturbations that end, that begin, that act
        every tick while active, then the addons."""
        ctx = self.ctx
        for kind in stops.get(k, ()):
            kind.stop(ctx)
            if kind.ticks:
                self._ticking.remove(kind)
        for kind in starts.get(k, ()):
            kind.start(ctx)
            if kind.ticks:
                self._ticking.append(kind)
        for kind in self._ticking:
            kind.tick(ctx, k)
        for addon in self.addons:
            addon.tick(self, k)

    def _loop_reference(self, n: int, starts: dict, stops: dict,
                        progress: Callable[[float], None] | None
                        ) -> tuple[dict, int | None, int]:
        """The loop in plain numpy: the specification the fused path is tested against."""
        nj, nd = len(self.joints), len(self.driven)
        m, d = self.model, self.data
        qadr, dadr, didx = self.robot.qpos_adr, self.robot.dof_adr, self.driven_idx
        log_q = self.log_q = np.zeros((n, nj))
        log_qd = self.log_qd = np.zeros((n, nj))
        log_y, log_yd, log_ydd = np.zeros((n, nd)), np.zeros((n, nd)), np.zeros((n, nd))
        log_r, log_s = np.zeros((n, nd)), np.zeros((n, nd))
        log_fed, log_goal = np.zeros((n, nd)), np.zeros((n, nd))
        log_tau, log_sat = np.zeros((n, nj)), np.zeros((n, nj), dtype=bool)
        log_contact = np.zeros(n)
        # Mocap bodies (hold anchors, moving props) so that a replay puts them where they were.
        log_mocap = np.zeros((n, self.model.nmocap, 3))
        pol, ctrl = self.policy, self.controller
        y, yd, ydd = (np.array(a, dtype=float) for a in pol.output())
        diverged_at, code = None, 0
        report_every = max(n // 20, 1)
        n_sub = self.n_sub
        coupling = self.coupling
        limit = DIVERGED_LIMIT
        counters = d.warning.number
        for k in range(n):
            if counters.any():  # the last physics step raised a MuJoCo warning
                diverged_at, code = k - 1, MJ_WARNING  # the tick whose step failed
                break
            q = d.qpos[qadr]
            qd = d.qvel[dadr]
            log_q[k] = q
            log_qd[k] = qd
            if not (np.abs(qd).max() < limit and np.abs(q).max() < limit):  # NaN fails too
                diverged_at, code = k, BAD_STATE
                break
            self._hooks(k, starts, stops)
            fed = q[didx]
            q_ctrl, qd_ctrl = q, qd
            if self.sensor is not None:
                fed = self.sensor.read(self.ctx, k, fed)
                q_ctrl, qd_ctrl = self.sensor.controller_reading(self.ctx, k, q, qd)
            self.last_fed = fed
            if k > 0:
                y, yd, ydd = pol.step(self.dt, y_actual=fed if coupling else None)
            log_y[k], log_yd[k], log_ydd[k] = y, yd, ydd
            log_fed[k] = fed
            log_goal[k] = self.goal
            log_r[k], log_s[k] = pol.phase()
            if not (np.abs(y).max() < limit and np.isfinite(yd).all()
                    and np.isfinite(ydd).all()):
                diverged_at, code = k, BAD_PLAN
                break
            tau, sat = ctrl.compute(q_ctrl, qd_ctrl, y, yd, ydd)
            if not np.isfinite(tau).all():
                diverged_at, code = k, BAD_TORQUE
                break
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
        log = {"q": log_q, "qd": log_qd, "plan_y": log_y, "plan_yd": log_yd,
               "plan_ydd": log_ydd, "phase_r": log_r, "phase_s": log_s, "fed_y": log_fed,
               "goal": log_goal, "tau": log_tau, "saturated": log_sat,
               "contact_force": log_contact, "mocap_pos": log_mocap}
        return log, diverged_at, code

    def _loop_kernels(self, n: int, starts: dict, stops: dict,
                      progress: Callable[[float], None] | None
                      ) -> tuple[dict, int | None, int]:
        """The same loop with its glue in three compiled calls per tick (see _tick_*).

        Ticks with Python hooks (a perturbation's onset or end, an addon, a sensor fault) split
        sensing from the policy step so the hooks run in between, in the documented order.
        """
        nj, nd = len(self.joints), len(self.driven)
        m, d = self.model, self.data
        nmoc, nu = m.nmocap, m.nu
        # saturation has no block in L (width 0): it is logged as bools in sat_log
        widths = (nj, nj, nd, nd, nd, nd, nd, nd, nd, nj, 0, 1, 3 * nmoc)
        offs = n * np.concatenate([[0], np.cumsum(widths)]).astype(np.int64)  # I_Q ... I_END
        idx = np.concatenate([offs, [N_I + nd], self.driven_idx, self.act_joint]).astype(np.int64)
        L = np.zeros(int(offs[-1]))
        col = {name: L[offs[i]:offs[i + 1]].reshape(n, widths[i]) for i, name in enumerate(
            ("q", "qd", "plan_y", "plan_yd", "plan_ydd", "phase_r", "phase_s", "fed_y", "goal",
             "tau", "saturated", "contact_force", "mocap_pos"))}
        col["saturated"] = sat_log = np.zeros((n, nj), dtype=bool)
        self.log_q, self.log_qd = col["q"], col["qd"]
        fed_log, con_log = col["fed_y"], col["contact_force"]
        RW = np.zeros((3, max(nj, nu, nd)))
        RW[RW_GEAR, :nu] = self.act_gear
        qa0, da0 = int(self.robot.qpos_adr[0]), int(self.robot.dof_adr[0])
        qpos, qvel = d.qpos[qa0:qa0 + nj], d.qvel[da0:da0 + nj]  # views into MjData
        dctrl, mocap = d.ctrl, d.mocap_pos
        counters = d.warning.number  # a view: checked by the sensing kernel every tick
        pol, ctrl = self.policy, self.controller
        CB, sat, a = ctrl._buf, ctrl._sat, ctrl._buf[_ctl.R_A]
        pm, pdata = ctrl._model, ctrl._data
        kind, S, W, CH, Q, P = pol._args
        method, coupled = pol._m, int(bool(self.coupling))
        dt, limit = float(self.dt), DIVERGED_LIMIT
        hook_ticks = set(starts) | set(stops)
        addons = self.addons
        report_every = max(n // 20, 1)
        n_sub = self.n_sub
        rnea, step = pin.rnea, mujoco.mj_step
        sense_plan, act = tick_sense_plan_kernel(kind, coupled), tick_act
        fs, fo = step_addresses(kind, coupled, S, W, CH, Q, P, L[:0])
        RW[RW_STRENGTH, :nj] = self.strength
        RW[RW_GOAL, :nd] = self.goal
        diverged_at, code = None, 0
        # The fingertip at the hand-path ticks, read after the tick's (first) physics step:
        # mj_step's forward pass computed it from the q logged at that tick, with the same
        # kinematics as _fingertip (tests/test_bench_loop.py compares with the reference path,
        # which computes it afterwards). Not with RK4, whose last pass is at a later state.
        hand_ks = self._hand_ticks(n) if m.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4 \
            else np.zeros(0, np.int64)
        hand_xyz = np.empty((len(hand_ks), 3))
        tip = d.site_xpos[self.hand_site_id()]
        hi, next_hand = 0, int(hand_ks[0]) if len(hand_ks) else -1
        # Sensing and the policy are split only on ticks with Python work between them; a
        # sensor fault is switched on and off at hook ticks, so ``split`` changes only there.
        split = bool(addons) or self.sensor is not None or bool(self._ticking)
        for k in range(n):
            if split or k in hook_ticks:
                code = sense_plan(S, W, CH, Q, P, fs, fo, dt, method, L, k, idx, nd, CB, RW,
                                  qpos, qvel, limit, counters, SENSE_ONLY)
                if code:
                    diverged_at = k - 1 if code == MJ_WARNING else k
                    break
                self.last_fed = fed_log[k - 1] if k > 0 else self.last_fed
                self._hooks(k, starts, stops)
                fed = fed_log[k]
                if self.sensor is not None:
                    fed[:] = self.sensor.read(self.ctx, k, fed.copy())
                self.last_fed = fed
                RW[RW_STRENGTH, :nj] = self.strength
                RW[RW_GOAL, :nd] = self.goal
                split = bool(addons) or self.sensor is not None or bool(self._ticking)
                code = sense_plan(S, W, CH, Q, P, fs, fo, dt, method, L, k, idx, nd, CB, RW,
                                  qpos, qvel, limit, counters, 0)  # the policy part only
            else:
                code = sense_plan(S, W, CH, Q, P, fs, fo, dt, method, L, k, idx, nd, CB, RW,
                                  qpos, qvel, limit, counters, 1)
            if code:
                if code == BAD_FED:
                    raise InputError(f"y_actual must be finite; got {fed_log[k]} (the state "
                                     "was not advanced)")
                # After a warning the state is MuJoCo's reset: the tick whose step failed is
                # the last one logged.
                diverged_at = k - 1 if code == MJ_WARNING else k
                break
            code = act(L, k, idx, CB, sat, sat_log, rnea(pm, pdata, qpos, qvel, a), RW, dctrl,
                       mocap)
            if code:
                diverged_at = k
                break
            step(m, d)
            if k == next_hand:
                hand_xyz[hi] = tip
                hi += 1
                next_hand = int(hand_ks[hi]) if hi < len(hand_ks) else -1
            if n_sub > 1:
                for _ in range(n_sub - 1):
                    step(m, d)
            if d.ncon:
                con_log[k, 0] = _contact_normal_force(m, d)
            if progress is not None and k % report_every == 0:
                progress(k / n)
        last = n - 1 if diverged_at is None else diverged_at - 1
        if last >= 0:
            self.last_fed = fed_log[last]
        col["contact_force"] = col["contact_force"][:, 0]
        col["mocap_pos"] = col["mocap_pos"].reshape(n, nmoc, 3)
        # Only a run that ended normally has every sample (and none from a step that warned:
        # run() checks the counters after the last step).
        self._live_hand = (hand_ks, hand_xyz) if diverged_at is None and hi == len(hand_ks) \
            and len(hand_ks) else None
        return col, diverged_at, code

    def robot_xml(self) -> str:
        """The scene with its props as one self-contained MJCF string, so a log can be replayed.

        It is the nominal scene: model variations (masses, damping) do not change how it looks.
        Made once per simulation (see :meth:`prepare`).
        """
        if self._scene_xml is None:
            self._scene_xml = scene_xml(self.spec)
        return self._scene_xml

    def prepare(self) -> None:
        """Do the set-up work that ``run`` would otherwise do first (the scene's XML for the
        log), so that a timed ``run`` measures the loop. ``cpsim.sim.run`` calls it."""
        self.robot_xml()


_FORCE = np.zeros(6)


@contextlib.contextmanager
def _captured_mujoco_warnings() -> Iterator[list[str]]:
    """Collect MuJoCo's warning texts in a list instead of MUJOCO_LOG.TXT in the working
    directory (its default handler); the previous handler comes back afterwards."""
    texts: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda msg: texts.append(str(msg).strip()))
    try:
        yield texts
    finally:
        mujoco.set_mju_user_warning(previous)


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
    sim = Simulation(scenario, seed=seed, coupling=coupling)
    return run_simulation(sim, progress)


def run_simulation(sim: Simulation, progress: bool | Callable[[float], None] = False
                   ) -> RunResult:
    """Run a set-up simulation (see :func:`run`); meta holds the wall time of ``sim.run``
    (``wall_time_s``) and of its control loop alone (``loop_time_s``), both for run.json."""
    from cpsim.sim.metrics import compute_metrics

    sim.prepare()
    cb = _progress_bar(sim.scenario.name) if progress is True else (progress or None)
    t0 = time.perf_counter()
    result = sim.run(progress=cb)
    wall = time.perf_counter() - t0
    result.meta["wall_time_s"] = wall
    result.meta["loop_time_s"] = sim.loop_time_s
    result.metrics = compute_metrics(result.log, result.meta)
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


