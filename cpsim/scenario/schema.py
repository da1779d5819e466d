"""The scenario file format: every key, its type, unit, default and allowed values.

This table is the single source of truth: the loader validates against it and
``scenarios/README.md`` is generated from it (``python scripts/gen_scenario_doc.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from cpsim.fields import REQUIRED, Field
from cpsim.kinds import KINDS
from cpsim.limits import MAX_BASIS, MAX_DURATION_S

__all__ = ["REQUIRED", "Field"]  # re-exported: the scenario format's building blocks


RUN = {
    "name": Field("str", None, doc="Scenario name (defaults to the file's stem)."),
    "description": Field("str", "", doc="One line shown by `cpsim list`."),
    "duration_s": Field("float", 3.0, "s", "Simulated time.", min=0.0, max=MAX_DURATION_S,
                        exclusive_min=True),
    "control_hz": Field("float", 1000.0, "Hz", "Control rate; its period must be a whole "
                        "multiple of the physics step (1 ms), and the servo must be stable "
                        "when sampled at it (>= 50 Hz at the default omega_n, zeta).",
                        min=1.0, max=1000.0),
    "seed": Field("int", 0, doc="Seeds the one random generator of the run.", min=0),
}

POLICY = {
    "source": Field("str", "reach", doc="Where the policy comes from: a built-in reach towards "
                    "a grid target, a saved policy file, or a demonstration to fit.",
                    choices=("reach", "file", "demo")),
    "file": Field("path", None, doc="Policy JSON (source = \"file\") or demonstration CSV/NPZ "
                  "(source = \"demo\"), relative to the scenario file."),
    "arms": Field("strs", ["right"], doc="Arms driven by the built-in reach.",
                  choices=("right", "left")),
    "joints": Field("strs", None, doc="Joints the policy drives, in the policy's DOF order "
                    "(default: SFE, SAA, HR, EB of each arm in `arms`)."),
    "target": Field("floats", None, "cm", "Reaching-grid target (h, v): h to the robot's "
                    "left, v up, each in {-40, -20, 0, 20, 40}; the built-in reach defaults to "
                    "the centre (0, 0). Its goal comes from IK.", length=2, min=-40, max=40),
    "target_xyz": Field("floats", None, "m", "Cartesian target of the right fingertip "
                        "(world frame); its goal comes from IK.", length=3),
    "goal": Field("floats", None, "rad", "Goal joint angles, one per driven joint (overrides "
                  "the target)."),
    "demo": Field("str", "min_jerk", doc="Built-in demonstration: minimum jerk in joint space "
                  "(demo_duration_s long), or a human-like reach of the synthetic reaching "
                  "dataset (cpsim.reaching; right arm, grid targets, seeded by run.seed).",
                  choices=("min_jerk", "human")),
    "demo_duration_s": Field("float", 2.0, "s", "Duration of the minimum-jerk demonstration.",
                             min=0.2, max=20.0),
    "kind": Field("str", "cp2001", doc="Policy kind.", choices=("cp2001", "dmp")),
    "n_basis": Field("int", 25, doc="Basis functions per DOF.", min=2, max=MAX_BASIS),
    "method": Field("str", "rls", doc="Fitting method.", choices=("rls", "lwr", "lsq")),
    "form": Field("str", "smooth", doc="Equations of a fitted policy: the smooth form (cp2001's "
                  "phase starts on its decaying branch; derivatives of the demo from local fits) "
                  "keeps the planned acceleration near the demo's; \"paper\" is the seed's "
                  "exact form. A policy file carries its own.", choices=("smooth", "paper")),
    "time_scale": Field("float", 1.0, doc="Speed factor applied to the fitted policy.",
                        min=0.05, max=20.0),
}

COUPLING = {
    "enabled": Field("bool", True, doc="Feed the actual position back into the policy "
                     "(eqs. 14-15)."),
    "alpha_py": Field("float", 10.0, "1/s", "Position coupling gain of eq. 14.", min=0.0),
    "alpha_pr": Field("float", 1000.0, "1/rad^2", "Phase-slowing gain of eq. 15.", min=0.0),
}

CONTROL = {
    "omega_n": Field("float", 50.0, "rad/s", "Natural frequency of the tracking error.",
                     min=0.0, max=500.0, exclusive_min=True),
    "zeta": Field("float", 1.0, doc="Damping ratio of the tracking error.", min=0.0, max=10.0,
                  exclusive_min=True),
}

MODEL = {
    "mass_scale": Field("float", 1.0, doc="Link masses and inertias in MuJoCo only (model "
                        "mismatch: the controller keeps the nominal model).", min=0.1, max=10.0),
    "armature": Field("float", 0.0, "kg m^2", "Rotor inertia added to every joint in MuJoCo "
                      "only.", min=0.0, max=10.0),
    "damping_scale": Field("float", 1.0, doc="Joint damping in MuJoCo relative to the "
                           "nominal damping the controller compensates.", min=0.0, max=100.0),
    "torque_scale": Field("float", 1.0, doc="Actuator torque limits relative to the model's.",
                          min=0.0, max=10.0, exclusive_min=True),
}

METRICS = {
    "goal_tol_rad": Field("float", 0.02, "rad", "A joint has reached its goal when it stays "
                          "this close to it.", min=0.0, exclusive_min=True),
}

ROBOT = {
    "name": Field("str", "db", doc="The robot: a shipped robot's name (`cpsim robot list`) or "
                  "a robot folder (docs/robots.md); `--robot` on the command line overrides "
                  "it. Joints, bodies and sites may be named by role (e.g. `right_arm[0:4]`, "
                  "`right_hand`) or by the robot's own names."),
}

# Perturbations: keys common to every kind, then each kind's own (from the registry of kinds,
# cpsim.kinds: a kind's module owns its fields).
PERTURBATION_COMMON = {
    "kind": Field("str", REQUIRED, doc="Kind of perturbation.", choices=tuple(KINDS)),
    "start_s": Field("float", 0.0, "s", "Onset.", min=0.0),
    "stop_s": Field("float", None, "s", "End (default: end of the run); must follow start_s."),
    "label": Field("str", None, doc="Name used in logs and plots (default: kind and index)."),
}

PERTURBATION_KINDS: dict[str, dict[str, Field]] = {name: k.fields for name, k in KINDS.items()}

TABLES: dict[str, dict[str, Field]] = {
    "run": RUN,
    "policy": POLICY,
    "coupling": COUPLING,
    "control": CONTROL,
    "model": MODEL,
    "metrics": METRICS,
}

#: Optional tables: present only when a scenario uses the part (runner addons, see
#: ``cpsim.sim.addons.Addon``). A module that adds one registers its fields here.
EXTRA_TABLES: dict[str, dict[str, Field]] = {}
#: Arrays of tables of optional parts (``[[subgoal]]``): name -> (the optional table the list
#: belongs to, the fields of one item). The loader puts the validated list into that table
#: under the same name (the table's defaults filled in when only the list is given).
EXTRA_LISTS: dict[str, tuple[str, dict[str, Field]]] = {}
#: Cross-checks of an optional table against the rest of the scenario, by table name:
#: ``check(checks, table, tables, perturbations)`` raises the loader's one-line error
#: (``checks`` as a kind's, see cpsim.kinds.base.Checks; ``tables`` the validated [run] ...).
EXTRA_CHECKS: dict[str, Callable[..., Any]] = {}
#: Roles of the robot an optional table needs (e.g. [vision] needs the eyes): a scenario on a
#: robot without them is refused with one line naming the role.
EXTRA_ROLES: dict[str, tuple[tuple[str, str], ...]] = {}  # table -> ((what, role), ...)

#: Metrics that [expect] may bound and golden files keep, with the direction in which they
#: get better ("equal": neither; "effect": a perturbation's intended effect, e.g. the delay of
#: a held plan, which is neither good nor bad). Golden checks are two-sided whatever the
#: direction: a metric that moved beyond its tolerance either way is a changed behaviour.
METRIC_DIRECTIONS: dict[str, str] = {
    "tracking_rms_rad": "lower",
    "tracking_max_rad": "lower",
    "goal_error_rad": "lower",
    "goal_reached": "equal",
    "time_to_goal_s": "lower",
    "deviation_rms_rad": "lower",
    "deviation_max_rad": "lower",
    "hand_path_deviation_m": "lower",
    "peak_torque_nm": "lower",
    "torque_rms_nm": "lower",
    "effort_nm2s": "lower",
    "saturation_fraction": "lower",
    "peak_plan_acc_rad_s2": "lower",
    "peak_acc_rad_s2": "lower",
    "phase_delay_s": "effect",
    "hand_final_error_m": "lower",
    "overshoot_rad": "lower",
    "post_release_tracking_max_rad": "lower",
    "post_release_peak_speed_rad_s": "lower",
    "post_release_peak_jerk_rad_s3": "lower",
    "goal_changes": "equal",
    "contact_time_s": "effect",
    "peak_contact_force_n": "effect",
    "diverged": "equal",
}
for _kind in KINDS.values():  # the kinds' own metrics
    METRIC_DIRECTIONS.update(_kind.metric_directions)
