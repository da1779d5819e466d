"""What a sweep worker reuses between runs: the compiled scene, the robot, policies, IK, plans.

The runs of a sweep mostly differ in a perturbation's size or timing, a seed or the coupling:
the scene they compile, the policy they fit and the nominal plan they compare against are the
same. :class:`RunCache` keeps those, keyed by exactly what they are made from, and hands each
run its own copies, so a cached run is bit-identical to a fresh :func:`cpsim.sim.run` (tested
in tests/test_run_cache.py):

- the scene (MjSpec) and the robot (compiled MjModel, Pinocchio model), keyed by the
  perturbations and addons that add to the scene (a kind whose ``build`` adds nothing does
  not count), the model variations except ``torque_scale`` (applied per run) and any other
  scenario table that is not the run's, policy's, coupling's, control's or metrics'. Each run
  gets a *copy* of the MjModel (perturbations switch contacts and equalities on it, model
  variations and torque_scale write into it) and fresh MjData and Pinocchio data;
- IK solutions, per scene, by joints and targets;
- fitted policies, by scene and [policy] table (and the seed for a human demo), each run a
  new instance made from the fitted parameters (a policy carries online state);
- the nominal plan and its hand path, by policy, coupling gains, control period and goal
  schedule (not for scenarios with addons, which may read the policy after the run);
- the scene's XML, made only when a log is kept (``keep_scene_xml``), one per placement of
  the props a run moves (an obstacle on the robot's path moves with the run's goal).

The compiled numba kernels are per process already (and cached on disk by numba).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import os
import threading
from collections import OrderedDict
from typing import TYPE_CHECKING, Any

import numpy as np

from cpsim.kinds import Kind
from cpsim.policy_setup import build_policy
from cpsim.robots.build import scene_xml
from cpsim.sim.addons import Addon
from cpsim.sim.loop import Simulation, build_scene, run_simulation

if TYPE_CHECKING:
    import mujoco

    from cpsim.policy import Policy
    from cpsim.robot import Robot
    from cpsim.scenario.types import Scenario
    from cpsim.sim.log import RunResult

#: Scenario tables that do not change the compiled scene (the perturbations and addons are
#: keyed one by one; every other table, e.g. [model], is part of the scene's key).
NOT_SCENE = ("name", "source", "run", "policy", "coupling", "control", "metrics", "expect",
             "perturbations", "extra")
#: [model] keys applied by the Simulation on its own copy of the model (not compiled in).
PER_RUN_MODEL_KEYS = ("torque_scale",)
#: Most entries kept of each kind (least recently used dropped): a sweep varies a handful of
#: scenes at most; a compiled scene is ~1 MB, a policy or a plan a few kB.
MAX_SCENES = 8
MAX_POLICIES = 32
MAX_NOMINALS = 64


def _json(value: Any) -> str:
    return json.dumps(value, sort_keys=True, default=repr)


def _file_stamp(path: Any) -> list:
    """What identifies a file's version cheaply: path, size and modification time."""
    try:
        st = os.stat(path)
    except OSError:
        return [str(path), None]
    return [str(path), st.st_size, st.st_mtime_ns]


def scene_key(scenario: Scenario, kinds: list[Kind], addons: list[Addon]) -> str:
    """Everything the compiled scene and the robot are made from, as one string."""
    # The robot's scene files are part of its folder (scenario.robot, among the fields below;
    # a process does not see them change).
    parts: list[Any] = []
    for kind in kinds:
        if type(kind).build is not Kind.build:
            p = kind.p
            parts.append(["kind", p.kind, p.label, p.params])
    for addon in addons:
        if type(addon).build is not Addon.build:
            parts.append(["addon", type(addon).__qualname__, addon.table])
    for f in dataclasses.fields(scenario):
        if f.name not in NOT_SCENE:
            value = getattr(scenario, f.name)
            if f.name == "model":
                value = {k: v for k, v in value.items() if k not in PER_RUN_MODEL_KEYS}
            parts.append([f.name, value])
    return _json(parts)


def policy_key(scene: str, scenario: Scenario) -> str:
    """Everything :func:`cpsim.policy_setup.build_policy` reads, as one string."""
    pt = scenario.policy
    parts: list[Any] = [scene, pt]
    if pt.get("source") == "reach" and pt.get("demo") == "human":
        parts.append(["seed", scenario.run["seed"]])  # the human-like demo is seeded
    if pt.get("file"):
        parts.append(_file_stamp(pt["file"]))
    return _json(parts)


def robot_copy(robot: Robot) -> Robot:
    """The robot with its own MjModel (a copy), MjData, Pinocchio data and arrays; the
    Pinocchio model is shared (nothing writes to it: each controller has its own data)."""
    import mujoco

    model = copy.copy(robot.mj_model)
    changes: dict[str, Any] = {"mj_model": model, "mj_data": mujoco.MjData(model),
                               "pin_data": robot.pin_model.createData()}
    for f in dataclasses.fields(robot):
        value = getattr(robot, f.name)
        if f.init and f.name not in changes and isinstance(value, np.ndarray | dict):
            changes[f.name] = copy.copy(value)
    return dataclasses.replace(robot, **changes)


def policy_copy(policy: Policy) -> Policy:
    """A new policy from the fitted one's parameters, in its initial state."""
    return dataclasses.replace(policy, **{f.name: copy.deepcopy(getattr(policy, f.name))
                                          for f in dataclasses.fields(policy) if f.init})


class _Lru(OrderedDict):
    def __init__(self, size: int):
        super().__init__()
        self.size = size

    def get_or(self, key: str, make: Any) -> Any:
        if key in self:
            self.move_to_end(key)
            return self[key]
        value = self[key] = make()
        while len(self) > self.size:
            self.popitem(last=False)
        return value


@dataclasses.dataclass
class _Scene:
    spec: mujoco.MjSpec
    robot: Robot
    #: The scene's XML by where the run moved its props (one per placement: a prop on the
    #: robot's path, on_path_s, moves with the run's goal while the scene stays the same).
    xml: _Lru = dataclasses.field(default_factory=lambda: _Lru(MAX_POLICIES))
    ik: dict = dataclasses.field(default_factory=dict)
    #: Scratch MjData for the runs' hand paths (each run's model is a same-sized copy), one per
    #: thread: a Dask worker may run several runs at once on one process cache.
    fk_data: dict = dataclasses.field(default_factory=dict)


class RunCache:
    """The pieces a process reuses across runs (see the module doc); one per worker process.

    ``hits`` and ``misses`` count lookups by kind of piece ("scene", "policy", "nominal").
    """

    def __init__(self) -> None:
        self.scenes = _Lru(MAX_SCENES)
        self.policies = _Lru(MAX_POLICIES)
        self.nominals = _Lru(MAX_NOMINALS)
        self.hits = dict.fromkeys(("scene", "policy", "nominal"), 0)
        self.misses = dict.fromkeys(("scene", "policy", "nominal"), 0)

    def _count(self, what: str, table: _Lru, key: str) -> None:
        (self.hits if key in table else self.misses)[what] += 1

    def simulation(self, scenario: Scenario, seed: int | None = None,
                   coupling: bool | None = None, *, keep_scene_xml: bool = True
                   ) -> Simulation:
        """A :class:`Simulation` of the scenario built from (and adding to) this cache."""
        return CachedSimulation(scenario, seed, coupling, cache=self,
                                keep_scene_xml=keep_scene_xml)


class _Pieces:
    """The :class:`cpsim.sim.loop.Prebuilt` of one run: remembers its scene between calls."""

    def __init__(self, cache: RunCache):
        self.cache = cache
        self.scene_key = ""
        self.entry: _Scene | None = None

    def scene(self, scenario: Scenario, kinds: list[Kind], addons: list[Addon]
              ) -> tuple[mujoco.MjSpec, Robot]:
        c = self.cache
        self.scene_key = key = scene_key(scenario, kinds, addons)
        c._count("scene", c.scenes, key)
        self.entry = entry = c.scenes.get_or(
            key, lambda: _Scene(*build_scene(scenario, kinds, addons)))
        return entry.spec, robot_copy(entry.robot)

    def policy(self, scenario: Scenario, robot: Robot
               ) -> tuple[Policy, np.ndarray, np.ndarray | None]:
        c, entry = self.cache, self.entry
        key = policy_key(self.scene_key, scenario)
        c._count("policy", c.policies, key)
        # IK runs on the scene's own robot (the run's copy is the same robot).
        pol, goal, xyz = c.policies.get_or(
            key, lambda: build_policy(scenario, entry.robot, ik_memo=entry.ik))
        return (policy_copy(pol), goal.copy(), None if xyz is None else xyz.copy())


class CachedSimulation(Simulation):
    """A Simulation whose set-up, nominal plan and scene XML come from a :class:`RunCache`."""

    def __init__(self, scenario: Scenario, seed: int | None = None,
                 coupling: bool | None = None, *, cache: RunCache,
                 keep_scene_xml: bool = True):
        self._pieces = _Pieces(cache)
        self._cache = cache
        self.keep_scene_xml = keep_scene_xml
        super().__init__(scenario, seed, coupling, prebuilt=self._pieces)
        self._policy_key = policy_key(self._pieces.scene_key, scenario)

    def _nominal_key(self, goals: np.ndarray) -> str | None:
        if self.addons:
            return None
        c = self.scenario.coupling
        digest = hashlib.sha1(np.ascontiguousarray(goals).tobytes()).hexdigest()
        return _json([self._policy_key, c["alpha_py"], c["alpha_pr"], self.dt,
                      self.goal_restarts, goals.shape, digest])

    def _nominal(self, goals: np.ndarray) -> dict[str, np.ndarray]:
        key = self._nominal_key(goals)
        if key is None:
            return super()._nominal(goals)
        c = self._cache
        c._count("nominal", c.nominals, key)
        entry = c.nominals.get_or(key, lambda: {**super(CachedSimulation, self)._nominal(goals)})
        self._nominal_entry = entry
        return {k: entry[k].copy() for k in ("nominal_y", "nominal_r")}

    def _hand_paths(self, q: np.ndarray, nominal_y: np.ndarray) -> dict[str, np.ndarray]:
        entry = getattr(self, "_nominal_entry", None)
        if entry is None:
            return super()._hand_paths(q, nominal_y)
        ks = self._hand_ticks(q.shape[0])
        if "nominal_hand_xyz" not in entry:  # the plan's hand path, on this scene's kinematics
            entry["nominal_hand_xyz"] = self._fingertip(self._nominal_postures(nominal_y[ks]))
        return {"hand_k": ks, "hand_xyz": self._arm_hand_path(q, ks),
                "nominal_hand_xyz": entry["nominal_hand_xyz"].copy()}

    def _kinematics_data(self) -> mujoco.MjData:
        scratch = self._pieces.entry.fk_data
        thread = threading.get_ident()
        if thread not in scratch:
            scratch[thread] = super()._kinematics_data()
        return scratch[thread]

    def robot_xml(self) -> str | None:  # type: ignore[override]
        """The scene's XML, made once per scene, and only when a log is kept."""
        if not self.keep_scene_xml:
            return None
        entry, moved = self._pieces.entry, self.moved_bodies

        def make() -> str:
            for name, pos in moved.items():  # the spec is shared: put this run's props back
                self.spec.body(name).pos = pos
            return scene_xml(self.spec)  # quiet, as Simulation.robot_xml

        return entry.xml.get_or(_json(sorted(moved.items())), make)


#: This process's cache (a Dask worker keeps it from run to run).
PROCESS_CACHE = RunCache()


def run_cached(scenario: Scenario, *, seed: int | None = None, coupling: bool | None = None,
               cache: RunCache | None = None, keep_scene_xml: bool = True) -> RunResult:
    """:func:`cpsim.sim.run` with its set-up from ``cache`` (default: this process's)."""
    sim = (cache or PROCESS_CACHE).simulation(scenario, seed, coupling,
                                              keep_scene_xml=keep_scene_xml)
    return run_simulation(sim)
