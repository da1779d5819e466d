"""Trustworthy measurement: the nominal plan, fair metrics, divergence, warnings, sensor faults
that reach the servo, and the physics of the hold anchor and of model variations."""

from __future__ import annotations

import json
import os

import mujoco
import numpy as np
import pytest

from cpsim.cli import main
from cpsim.robot import load_robot
from cpsim.robots import load_spec
from cpsim.scenario import load_scenario
from cpsim.sim import Simulation, load_log, run
from cpsim.sim.metrics import compute_metrics, path_deviation

DB = load_spec("db")


def _driven_q(res):
    return res.log["q"][:, [res.meta["joints"].index(j) for j in res.meta["driven"]]]


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
def test_nominal_plan_of_one_goal_is_the_uncoupled_plan_bit_for_bit(kind):
    # (the compiled rollout path of the nominal plan)
    res = run(load_scenario("reach", {"run.duration_s": 1.5, "policy.kind": kind}),
              coupling=False)
    assert np.array_equal(res.log["nominal_y"], res.log["plan_y"])
    assert np.array_equal(res.log["nominal_r"], res.log["phase_r"])


def test_nominal_plan_is_the_plan_of_an_unperturbed_uncoupled_run():
    # Bit for bit: the same policy, the same goal schedule (one switch), no coupling.
    res = run(load_scenario("goal_switch", {"run.duration_s": 2.0}), coupling=False)
    assert np.array_equal(res.log["nominal_y"], res.log["plan_y"])
    assert np.array_equal(res.log["nominal_r"], res.log["phase_r"])
    assert res.metrics["goal_changes"] == 1
    # Then deviation is the servo's error, and the hand follows the nominal path to 10 um.
    assert res.metrics["deviation_max_rad"] == pytest.approx(res.metrics["tracking_max_rad"])
    assert res.metrics["hand_path_deviation_m"] < 1e-5


def test_fair_metrics_are_not_lowered_by_the_coupling_they_judge():
    # weak_actuator: coupling lowers plan - arm tenfold (0.0089 vs 0.058 rad) by moving the
    # plan, but the arm is no closer to the nominal plan (0.074 vs 0.058 rad) and reaches the
    # goal later (4.60 vs 3.07 s).
    sc = load_scenario("weak_actuator")
    on, off = run(sc).metrics, run(sc, coupling=False).metrics
    assert on["tracking_rms_rad"] < 0.2 * off["tracking_rms_rad"]
    assert on["deviation_rms_rad"] > off["deviation_rms_rad"]
    assert on["time_to_goal_s"] > off["time_to_goal_s"] + 1.0
    # ...and where coupling does win, the physics says so: torque stays under the limit.
    assert on["peak_torque_nm"] < 0.1 * off["peak_torque_nm"]


def test_metrics_are_a_function_of_the_saved_log(tmp_path):
    out = tmp_path / "hold"
    assert main(["run", "hold", "--out", str(out), "--set", "run.duration_s=2.0"]) == 0
    saved = json.loads((out / "metrics.json").read_text())
    log = load_log(out / "log.npz")
    again = json.loads(json.dumps(compute_metrics(log.log, log.meta)))
    assert again == saved
    # ...and `cpsim metrics` writes the same file, byte for byte
    assert main(["metrics", str(out / "log.npz"), "--out", str(tmp_path / "again.json")]) == 0
    assert (tmp_path / "again.json").read_bytes() == (out / "metrics.json").read_bytes()
    # a log that is not one is the usual one-line refusal
    (tmp_path / "bad.npz").write_bytes(b"PK\x03\x04 truncated")
    assert main(["metrics", str(tmp_path / "bad.npz")]) == 2


def test_mujoco_instability_is_a_diverged_run_with_its_cause(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "push"
    rc = main(["run", "push", "--out", str(out), "--set", "perturbation.0.force_n=[0,1e12,0]"])
    assert rc == 1
    assert "DIVERGED at 0.700 s: MuJoCo warning: Nan, Inf or huge value in QACC" in \
        capsys.readouterr().out
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()  # the warning went into the log's meta
    m = json.loads((out / "metrics.json").read_text(), parse_constant=_no_nan)
    assert m["diverged"] and m["diverged_at_s"] == pytest.approx(0.700)
    assert m["mujoco_warnings"] == {"mjWARN_BADQACC": 1}
    log = load_log(out / "log.npz")
    assert "QACC" in log.meta["mujoco_messages"][0]
    # The reset state (q = 0 after the warning) is not in the log as if it were the arm's.
    assert np.abs(np.diff(_driven_q(log), axis=0)).max() < 0.05


def _no_nan(name):
    raise AssertionError(f"metrics.json holds {name}: not strict JSON")


def test_a_plan_that_runs_away_is_a_diverged_run_with_strict_json(tmp_path):
    from cpsim.outputs import write_run
    from cpsim.sim.metrics import compute_metrics

    # A goal of 2000 rad is refused in a scenario (below); set directly, the uncoupled plan
    # runs past 1000 rad and the run stops there as diverged.
    sim = Simulation(load_scenario("reach", {"run.duration_s": 2.0}), coupling=False)
    sim.set_goal(np.array([2000.0, -0.2, 0.15, 1.5]))
    res = sim.run()
    res.metrics = compute_metrics(res.log, res.meta)
    write_run(res, tmp_path / "far")
    m = json.loads((tmp_path / "far" / "metrics.json").read_text(), parse_constant=_no_nan)
    assert m["diverged"] and 0.5 < m["diverged_at_s"] < 2.0
    assert m["diverged_cause"] == "plan not finite or beyond 1000 rad"


def test_a_goal_outside_the_joint_ranges_is_refused_before_the_run(tmp_path, capsys):
    (tmp_path / "far.toml").write_text('[run]\nduration_s = 2.0\n[policy]\nsource = "reach"\n'
                                       'goal = [2000.0, -0.2, 0.15, 1.5]\n')
    rc = main(["run", str(tmp_path / "far.toml"), "--out", str(tmp_path / "far")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert "far.toml: policy.goal: got [2000.0, -0.2, 0.15, 1.5]; allowed: angles within the " \
        "joints' ranges (R_SFE [-1, 3.1] rad)" in err[0]
    assert not (tmp_path / "far").exists()


def test_a_stiff_coupling_gain_is_integrated_stably_and_reported_as_failing(tmp_path):
    # alpha_py = 1e4 at 1 kHz (h alpha = 10) once gave NaN plans reported as healthy; the policy
    # now sub-steps it. The plan then locks to the arm, which never leaves home: the run is not
    # diverged, but it does not reach its goal, and says so.
    out = tmp_path / "stiff"
    rc = main(["run", "reach", "--out", str(out), "--set", "run.duration_s=1",
               "--set", "coupling.alpha_py=1e4"])
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text(), parse_constant=_no_nan)
    assert not m["diverged"] and m["goal_reached"] is False
    assert m["goal_error_rad"] > 1.0 and m["deviation_max_rad"] > 0.5


def test_a_healthy_run_draws_no_warning():
    res = run(load_scenario("hold", {"run.duration_s": 1.6}))
    assert not res.meta["diverged"] and res.meta["mujoco_warnings"] == {}


def test_the_warning_handler_is_captured_during_a_run_only():
    before = mujoco.get_mju_user_warning()  # None, or e.g. dm_control's
    seen: list[str] = []
    mujoco.set_mju_user_warning(seen.append)
    try:
        res = run(load_scenario("push", {"perturbation.0.force_n": [0, 1e12, 0]}))
        assert res.meta["mujoco_warnings"] and seen == []  # the run's warning went to its log
        model = mujoco.MjModel.from_xml_string(
            '<mujoco><worldbody><body><joint name="j"/><geom size=".1"/></body></worldbody>'
            '<actuator><motor joint="j"/></actuator></mujoco>')
        data = mujoco.MjData(model)
        data.ctrl[0] = np.nan
        mujoco.mj_step(model, data)  # after the run, the caller's handler is back
        assert len(seen) == 1 and "CTRL" in seen[0]
    finally:
        mujoco.set_mju_user_warning(before)


def test_sensor_faults_reach_the_servo_unless_told_otherwise():
    base = {"run.duration_s": 1.5}
    reach = run(load_scenario("reach", base), coupling=False)
    policy_only = run(load_scenario("sensor_noise", {**base, "perturbation.0.affects": "policy"}),
                      coupling=False)
    both = run(load_scenario("sensor_noise", base), coupling=False)
    servo = run(load_scenario("sensor_noise", {**base, "perturbation.0.affects": "controller"}),
                coupling=False)
    # Noise read by the policy only does nothing without coupling: exactly the nominal reach.
    assert np.array_equal(policy_only.log["q"], reach.log["q"])
    # Read by the servo it costs torque and moves the arm (Kp x 0.01 rad = 25 N m of noise).
    for res in (both, servo):
        assert res.metrics["deviation_rms_rad"] > 50 * reach.metrics["deviation_rms_rad"]
        assert res.metrics["effort_nm2s"] > 2 * reach.metrics["effort_nm2s"]
    # The same random stream whoever reads it: the servo sees the same faulty readings.
    assert np.array_equal(both.log["q"], servo.log["q"])


def test_hold_anchor_is_placed_at_the_current_hand_pose():
    sc = load_scenario("hold", {"run.duration_s": 0.7, "perturbation.0.stop_s": 0.7})
    sim = Simulation(sc)
    res = sim.run()
    k0 = int(round(0.6 / res.meta["dt"]))
    m, d = sim.model, mujoco.MjData(sim.model)
    d.qpos[sim.robot.qpos_adr] = res.log["q"][k0]
    mujoco.mj_kinematics(m, d)
    site = d.site_xpos[m.site("r_palm_site").id]
    anchor = res.log["mocap_pos"][k0, 0]
    # Before the fix the anchor was where the site was one step earlier: 0.62 mm off.
    assert np.linalg.norm(anchor - site) < 1e-12


def test_model_variations_change_the_robot_only_and_update_derived_constants():
    sc = load_scenario("obstacle", {"run.duration_s": 0.1, "perturbation.0.stop_s": 0.1,
                                    "model.mass_scale": 1.5,
                                    "model.armature": 0.02, "model.damping_scale": 2.0})
    sim = Simulation(sc)
    nominal = load_robot().mj_model
    m = sim.model
    robot = [b for b in range(m.nbody)
             if m.body_rootid[b] == m.body_rootid[m.body(DB.base).id]]
    box = m.body("cpsim_box_body").id  # the obstacle labelled "box"
    assert box not in robot and m.body_mass[box] > 0
    for b in robot:
        name = m.body(b).name
        assert m.body_mass[b] == pytest.approx(1.5 * nominal.body(name).mass[0])
    # the prop keeps its own mass; mj_setConst recomputed the subtree masses
    spec_mass = mujoco.MjSpec.from_string(sim.robot_xml()).compile().body_mass[box]
    assert m.body_mass[box] == pytest.approx(spec_mass)
    pelvis = m.body(DB.base).id
    assert m.body_subtreemass[pelvis] == pytest.approx(m.body_mass[robot].sum())
    dofs = sim.robot.dof_adr
    assert np.allclose(m.dof_armature[dofs], nominal.dof_armature[dofs] + 0.02)
    assert np.allclose(m.dof_damping[dofs], 2.0 * nominal.dof_damping[dofs])


def test_path_deviation_is_the_distance_to_the_polyline():
    ref = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0]])
    pts = np.array([[0.5, 0.2, 0], [1.3, 0.5, 0], [1, 1, 0.1], [0.0, 0, 0]])
    assert path_deviation(pts, ref) == pytest.approx(0.3)
    # independent of time: the same path walked at another pace deviates by nothing
    fine = np.column_stack([np.linspace(0, 1, 7) ** 2, np.zeros(7), np.zeros(7)])
    assert path_deviation(fine, ref) == 0.0
    assert path_deviation(pts[:0], ref) is None


def test_metrics_json_is_strict_when_values_do_not_exist(tmp_path):
    out = tmp_path / "short"
    assert main(["run", "reach", "--out", str(out), "--set", "run.duration_s=0.3"]) == 0
    m = json.loads((out / "metrics.json").read_text(), parse_constant=_no_nan)
    assert m["time_to_goal_s"] is None and m["goal_reached"] is False
    assert m["post_release_peak_speed_rad_s"] is None
    assert os.path.getsize(out / "metrics.json") > 0


def test_a_delay_beyond_the_servos_margin_is_refused_at_load():
    from cpsim.errors import ScenarioError
    from cpsim.kinds.sensor import delay_margin_s

    # Phase margin over crossover of the PD loop; 12.9 ms for omega_n = 50 rad/s, zeta = 1,
    # between the measured 10 ms (stable) and 20 ms (a saturated limit cycle, goal error 0.5 rad).
    assert delay_margin_s(50.0, 1.0) == pytest.approx(0.01295, abs=1e-5)
    assert delay_margin_s(25.0, 1.0) == pytest.approx(2 * delay_margin_s(50.0, 1.0))
    over = {"perturbation.0.delay_s": 0.05, "perturbation.0.affects": "controller"}
    with pytest.raises(ScenarioError, match=r"perturbation\[0\]\.delay_s: got 0\.05; allowed: "
                       r"a delay the servo survives: at most 12\.9 ms for control\.omega_n = "
                       r"50 rad/s, zeta = 1 \(its delay margin\), or affects = \"policy\""):
        load_scenario("sensor_delay", over)
    # on the coupling only it is the shipped scenario; a softer servo bears it too
    assert load_scenario("sensor_delay").perturbations[0].params["delay_s"] == 0.05
    load_scenario("sensor_delay", {**over, "control.omega_n": 10.0})


def test_goals_out_of_range_are_refused_wherever_they_are_given(tmp_path, capsys):
    base = '[run]\nduration_s = 2.0\n[policy]\nsource = "reach"\ntarget = [0, 0]\n'
    cases = {
        "switch": (base + '[[perturbation]]\nkind = "goal_switch"\nstart_s = 0.5\n'
                   "goal = [0.5, -0.2, 0.15, 9.0]\n", "perturbation[0].goal", "R_EB"),
        "subgoal": (base + "[[subgoal]]\nat_s = 0.0\ngoal = [100.0, 0.0, 0.0, 0.0]\n",
                    "subgoal[0].goal", "R_SFE"),
    }
    for name, (text, key, joint) in cases.items():
        f = tmp_path / f"{name}.toml"
        f.write_text(text)
        assert main(["run", str(f), "--out", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"{key}: got" in err[0] and f"({joint} [" in err[0], err
        assert not (tmp_path / name).exists()
