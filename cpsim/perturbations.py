"""Perturbation kinds: what each adds to the scene, and what it does at onset, per tick and at stop.

A kind is a small class with up to four hooks, all optional:

- ``build(spec)``: add bodies, geoms or equalities to the scene's ``MjSpec`` before compiling;
- ``start(sim)`` / ``stop(sim)``: called once at the tick of onset / end;
- ``tick(sim)``: called every tick while active (only the kinds that need it define it).

Mechanisms (measured on mujoco 4.0.1, see DESIGN.md): a hold is a weld to a mocap body switched
with ``data.eq_active``; a joint hold is a joint equality; a push writes ``data.xfrc_applied``;
an obstacle is a static body whose contact is switched with ``geom_contype``/``conaffinity``.
Sensor and actuator faults act on the values the runner passes around (see ``cpsim.runner``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from cpsim.constants import PROP_CONAFFINITY, PROP_CONTYPE
from cpsim.scenario.types import Perturbation

if TYPE_CHECKING:
    from cpsim.runner import Simulation

#: solref of the hold constraints: time constant [s] and damping ratio. Stiffer than MuJoCo's
#: default (0.02 s) so a held body barely yields to the servo; 4 steps of 1 ms stay stable.
HOLD_SOLREF = (0.004, 1.0)


class Kind:
    """Base class; ``p`` is the validated perturbation."""

    def __init__(self, p: Perturbation):
        self.p = p
        self.name = f"cpsim_{p.label}"

    def build(self, spec: mujoco.MjSpec) -> None:
        """Add what this perturbation needs to the scene (before compile)."""

    def bind(self, model: mujoco.MjModel) -> None:
        """Resolve names to ids on the compiled model."""

    def start(self, sim: Simulation) -> None:
        """Called once at the onset tick."""

    def stop(self, sim: Simulation) -> None:
        """Called once at the end tick."""

    def info(self) -> dict[str, Any]:
        """What the renderer and plots need to draw it."""
        return self.p.as_dict()


class Hold(Kind):
    """Weld a hand site to where it is at onset (the held hand of seed Fig. 2).

    A site-to-site weld welds the two site frames (relpose is not used), so putting the mocap
    anchor's site on the hand site's current pose holds the hand exactly where it is.
    """

    def build(self, spec: mujoco.MjSpec) -> None:
        anchor = spec.worldbody.add_body(name=f"{self.name}_anchor", mocap=True)
        anchor.add_site(name=f"{self.name}_site", size=[0.01, 0.01, 0.01])
        eq = spec.add_equality(name=f"{self.name}_weld", type=mujoco.mjtEq.mjEQ_WELD,
                               objtype=mujoco.mjtObj.mjOBJ_SITE)
        eq.name1, eq.name2 = f"{self.name}_site", self.p.params["site"]
        eq.active = False
        eq.solref = HOLD_SOLREF

    def bind(self, model: mujoco.MjModel) -> None:
        self.site = model.site(self.p.params["site"]).id
        self.body_name = model.body(model.site_bodyid[self.site]).name
        self.mocap = int(model.body(f"{self.name}_anchor").mocapid[0])
        self.eq = model.equality(f"{self.name}_weld").id

    def start(self, sim: Simulation) -> None:
        d = sim.data
        # site_xpos is from the last step's forward pass (the state before it): bring the
        # kinematics to the current state first, or the anchor lags the hand by one step.
        mujoco.mj_kinematics(sim.model, d)
        d.mocap_pos[self.mocap] = d.site_xpos[self.site]
        mujoco.mju_mat2Quat(d.mocap_quat[self.mocap], d.site_xmat[self.site])
        d.eq_active[self.eq] = 1

    def stop(self, sim: Simulation) -> None:
        sim.data.eq_active[self.eq] = 0

    def info(self) -> dict[str, Any]:
        return {**self.p.as_dict(), "body": self.body_name}


class JointHold(Kind):
    """Lock a joint at its angle at onset (a joint equality with a constant polynomial)."""

    def build(self, spec: mujoco.MjSpec) -> None:
        eq = spec.add_equality(name=f"{self.name}_lock", type=mujoco.mjtEq.mjEQ_JOINT,
                               objtype=mujoco.mjtObj.mjOBJ_JOINT)
        eq.name1 = self.p.params["joint"]
        eq.active = False
        eq.solref = HOLD_SOLREF

    def bind(self, model: mujoco.MjModel) -> None:
        self.eq = model.equality(f"{self.name}_lock").id
        self.qadr = int(model.joint(self.p.params["joint"]).qposadr[0])
        self.model = model

    def start(self, sim: Simulation) -> None:
        # joint equality: q1 = polycoef[0] when joint2 is absent.
        self.model.eq_data[self.eq, :5] = [sim.data.qpos[self.qadr], 0, 0, 0, 0]
        sim.data.eq_active[self.eq] = 1

    def stop(self, sim: Simulation) -> None:
        sim.data.eq_active[self.eq] = 0


class Push(Kind):
    """A constant world-frame force and torque on a body's centre of mass."""

    def bind(self, model: mujoco.MjModel) -> None:
        self.body = model.body(self.p.params["body"]).id
        self.wrench = np.array([*self.p.params["force_n"], *self.p.params["torque_nm"]])

    def start(self, sim: Simulation) -> None:
        sim.data.xfrc_applied[self.body] = self.wrench

    def stop(self, sim: Simulation) -> None:
        sim.data.xfrc_applied[self.body] = 0.0


_GEOM_TYPES = {"box": mujoco.mjtGeom.mjGEOM_BOX, "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
               "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE}


class Obstacle(Kind):
    """A static body in the arm's path; solid only inside its window."""

    def build(self, spec: mujoco.MjSpec) -> None:
        body = spec.worldbody.add_body(name=f"{self.name}_body", pos=self.p.params["pos_m"])
        size = list(self.p.params["size_m"]) + [0.0] * (3 - len(self.p.params["size_m"]))
        body.add_geom(name=f"{self.name}_geom", type=_GEOM_TYPES[self.p.params["shape"]],
                      size=size[:3], rgba=[0.8, 0.3, 0.2, 0.35], contype=0, conaffinity=0)

    def bind(self, model: mujoco.MjModel) -> None:
        self.geom = model.geom(f"{self.name}_geom").id
        self.body = model.body(f"{self.name}_body").id
        self.model = model

    def _solid(self, on: bool) -> None:
        # The broad phase filters on the body's bits (OR of its geoms', set at compile time),
        # so both the geom's and the body's bits must be switched.
        m = self.model
        m.geom_contype[self.geom] = m.body_contype[self.body] = PROP_CONTYPE if on else 0
        m.geom_conaffinity[self.geom] = m.body_conaffinity[self.body] = (
            PROP_CONAFFINITY if on else 0)
        m.geom_rgba[self.geom, 3] = 0.9 if on else 0.35

    def start(self, sim: Simulation) -> None:
        self._solid(True)

    def stop(self, sim: Simulation) -> None:
        self._solid(False)


class GoalSwitch(Kind):
    """A new goal at ``start_s``: the policy's g changes on line. The runner resolves it."""

    def start(self, sim: Simulation) -> None:
        sim.set_goal(sim.switch_goals[self.p.index])


class SensorFault(Kind):
    """Noise, delay or dropout on the measured positions of the driven joints.

    ``affects`` says who reads the faulty sensor: the policy's coupling (``policy``), the
    servo (``controller``), or both as on a robot (``both``, the default). The servo reads the
    faulty angles and, under a delay, the velocities of the same (delayed) instant.
    """

    def __init__(self, p: Perturbation):
        super().__init__(p)
        self.to_policy = p.params["affects"] in ("both", "policy")
        #: The fused loop cannot hand the servo another reading: the runner takes its
        #: reference path when this is true.
        self.reaches_controller = p.params["affects"] in ("both", "controller")

    def bind(self, model: mujoco.MjModel) -> None:
        self.delay_ticks = 0

    def start(self, sim: Simulation) -> None:
        prm = self.p.params
        sel = prm["joints"] or sim.driven
        self.mask = np.array([j in sel for j in sim.driven])
        self.delay_ticks = round(prm["delay_s"] / sim.dt)
        self.reading: np.ndarray | None = None  # the last faulty reading (dropout holds it)
        sim.sensor = self

    def stop(self, sim: Simulation) -> None:
        sim.sensor = None

    def read(self, sim: Simulation, k: int, y_true: np.ndarray) -> np.ndarray:
        """The value fed back to the policy at tick k: the faulty reading, or the true
        positions when the fault does not reach the policy (the reading is still drawn, so
        the random stream and the controller's reading do not depend on ``affects``)."""
        self.reading = self._reading(sim, k, y_true)
        return self.reading if self.to_policy else y_true

    def controller_reading(self, sim: Simulation, k: int, q: np.ndarray, qd: np.ndarray,
                           fed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The (30,) angles and speeds the servo reads at tick k."""
        if not self.reaches_controller:
            return q, qd
        q, qd = q.copy(), qd.copy()
        q[sim.driven_idx] = self.reading
        if self.delay_ticks:
            k_seen = max(k - self.delay_ticks, 0)
            qd[sim.driven_idx] = np.where(self.mask, sim.log_qd[k_seen, sim.driven_idx],
                                          qd[sim.driven_idx])
        return q, qd

    def _reading(self, sim: Simulation, k: int, y_true: np.ndarray) -> np.ndarray:
        """The faulty reading at tick k from the logged history of true positions."""
        prm = self.p.params
        y = y_true
        if self.delay_ticks:
            # The true driven positions are logged before this call, so the history is there.
            y = sim.log_q[max(k - self.delay_ticks, 0), sim.driven_idx]
        if prm["noise_rad"] > 0:
            y = y + sim.rng.normal(0.0, prm["noise_rad"], y.shape)
        held = self.reading if self.reading is not None else sim.last_fed
        if prm["dropout"] > 0 and held is not None:
            lost = sim.rng.random(y.shape) < prm["dropout"]
            y = np.where(lost, held, y)
        return np.where(self.mask, y, y_true)


class ActuatorFault(Kind):
    """Weakness (a fraction of the commanded torque) or a lower torque limit on some joints."""

    def start(self, sim: Simulation) -> None:
        prm = self.p.params
        idx = [sim.robot.joint_index(j) for j in prm["joints"]]
        self.saved = sim.controller.torque_limits.copy()
        limits = self.saved.copy()
        if prm["torque_limit_nm"] is not None:
            limits[idx] = np.minimum(limits[idx], prm["torque_limit_nm"])
        sim.controller.torque_limits = limits
        strength = sim.strength.copy()
        strength[idx] *= prm["strength"]
        sim.strength = strength

    def stop(self, sim: Simulation) -> None:
        prm = self.p.params
        sim.controller.torque_limits = self.saved
        idx = [sim.robot.joint_index(j) for j in prm["joints"]]
        strength = sim.strength.copy()
        strength[idx] /= prm["strength"] if prm["strength"] > 0 else 1.0
        if prm["strength"] == 0:
            strength[idx] = 1.0
        sim.strength = strength


#: Registry of perturbation kinds by the name used in scenario files.
KINDS: dict[str, type[Kind]] = {
    "hold": Hold,
    "joint_hold": JointHold,
    "push": Push,
    "obstacle": Obstacle,
    "goal_switch": GoalSwitch,
    "sensor": SensorFault,
    "actuator": ActuatorFault,
}


def make(p: Perturbation) -> Kind:
    """The perturbation object for a validated perturbation."""
    return KINDS[p.kind](p)
