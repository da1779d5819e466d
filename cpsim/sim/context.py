"""The hook context: the few things a perturbation kind's hooks may read and change.

A kind never sees the whole :class:`~cpsim.sim.loop.Simulation` (dm_control's Task hooks get
``(physics, random_state)`` in the same spirit). It may read the model, the data, the random
generator, the control period, the driven joints and the history of measured states; it may
change the data (forces, equalities, mocap bodies), the actuators' strength, the servo's torque
limits, the policy's goal, and the sensor that filters the fed-back readings.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import mujoco

    from cpsim.kinds.sensor import SensorFault
    from cpsim.sim.loop import Simulation


class HookContext:
    """A narrow view of one simulation for its perturbation hooks."""

    def __init__(self, sim: Simulation):
        self._sim = sim

    # ------------------------------------------------------------------ read
    @property
    def model(self) -> mujoco.MjModel:
        return self._sim.model

    @property
    def data(self) -> mujoco.MjData:
        return self._sim.data

    @property
    def rng(self) -> np.random.Generator:
        """The run's one random generator (seeded from the scenario)."""
        return self._sim.rng

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return self._sim.dt

    @property
    def driven(self) -> list[str]:
        return self._sim.driven

    @property
    def driven_idx(self) -> np.ndarray:
        """Indices of the driven joints among the robot's joints."""
        return self._sim.driven_idx

    @property
    def history_q(self) -> np.ndarray:
        """Measured angles (n_ticks, n_joints), filled up to the current tick."""
        return self._sim.log_q

    @property
    def history_qd(self) -> np.ndarray:
        """Measured speeds (n_ticks, n_joints), filled up to the current tick."""
        return self._sim.log_qd

    @property
    def last_fed(self) -> np.ndarray | None:
        """The reading fed back to the policy at the previous tick."""
        return self._sim.last_fed

    def joint_index(self, name: str) -> int:
        return self._sim.robot.joint_index(name)

    # ------------------------------------------------------------------ change
    @property
    def strength(self) -> np.ndarray:
        """Fraction of the commanded torque each joint delivers (n_joints,)."""
        return self._sim.strength

    @strength.setter
    def strength(self, value: np.ndarray) -> None:
        self._sim.strength = np.asarray(value, float)

    @property
    def torque_limits(self) -> np.ndarray:
        """The servo's torque limits [N m] (n_joints,)."""
        return self._sim.controller.torque_limits

    @torque_limits.setter
    def torque_limits(self, value: np.ndarray) -> None:
        self._sim.controller.torque_limits = value

    @property
    def goal(self) -> np.ndarray:
        return self._sim.goal

    def set_goal(self, goal: np.ndarray) -> None:
        """Change the policy's goal on line (absolute, one angle per driven joint [rad])."""
        self._sim.set_goal(goal)

    def resolve_goal(self, table: dict[str, Any], key: str = "perturbation"
                     ) -> tuple[np.ndarray, np.ndarray | None]:
        """Goal angles (and the right-hand Cartesian target) of a ``goal`` / ``target`` /
        ``target_xyz`` table, by IK on the robot; ``key`` names the table in errors."""
        from cpsim.policy_setup import resolve_goal

        sim = self._sim
        return resolve_goal(table, sim.scenario, sim.robot, sim.goal, key=key)

    @property
    def sensor(self) -> SensorFault | None:
        """The fault that filters the fed-back readings, or None."""
        return self._sim.sensor

    @sensor.setter
    def sensor(self, fault: SensorFault | None) -> None:
        self._sim.sensor = fault
