"""The scenario runner: determinism, the coupling's measurable effect, divergence, outputs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cpsim.cli import main
from cpsim.runner import load_log, run
from cpsim.scenario import load_scenario


@pytest.fixture(scope="module")
def holds():
    """The shipped hold with and without coupling (the same scenario otherwise)."""
    on = run(load_scenario("hold"))
    off = run(load_scenario("hold_open_loop"))
    assert on.meta["coupling"] and not off.meta["coupling"]
    return on, off


def test_same_scenario_and_seed_give_a_bit_identical_log():
    sc = load_scenario("sensor_noise", {"run.duration_s": 1.0})
    a, b = run(sc), run(sc)
    assert a.log.keys() == b.log.keys()
    for key in a.log:
        assert np.array_equal(a.log[key], b.log[key]), key
    c = run(sc, seed=1)
    assert not np.array_equal(a.log["fed_y"], c.log["fed_y"])


def test_coupling_lowers_torque_and_the_jump_on_release(holds):
    on, off = (h.metrics for h in holds)
    # Measured on mujoco 4.0.1 / pin 4.1.0: peak torque 62 vs 150 N m (saturated), the gap
    # between plan and arm just after release 0.037 vs 0.80 rad, the fastest joint just after
    # release 1.3 vs 14 rad/s.
    assert on["peak_torque_nm"] / off["peak_torque_nm"] < 0.5
    assert on["torque_rms_nm"] / off["torque_rms_nm"] < 0.5
    assert on["post_release_tracking_max_rad"] / off["post_release_tracking_max_rad"] < 0.05
    assert on["post_release_peak_speed_rad_s"] / off["post_release_peak_speed_rad_s"] < 0.15
    assert off["saturation_fraction"] > 0.05 and on["saturation_fraction"] == 0.0
    # The overshoot past the goal is the policy's own small overshoot in both (about 0.025 rad):
    # releasing the open-loop arm does not push it further past the goal.
    assert on["overshoot_rad"] < 0.05 and off["overshoot_rad"] < 0.05


def test_coupling_halts_the_plan_while_held_and_resumes_it(holds):
    on, off = holds
    t = on.log["t"]
    i0, i1 = np.searchsorted(t, [0.7, 1.4])
    r_on, r_off = on.log["phase_r"].mean(axis=1), off.log["phase_r"].mean(axis=1)
    # Progress during the hold: 0.11 with coupling, 0.24 (unperturbed pace) without.
    assert (r_on[i1] - r_on[i0]) < 0.55 * (r_off[i1] - r_off[i0])
    assert on.metrics["phase_delay_s"] > 0.3
    assert abs(off.metrics["phase_delay_s"]) < 0.01
    # ...and resumes: the coupled arm reaches its goal after the release.
    assert on.metrics["time_to_goal_s"] is not None and on.metrics["time_to_goal_s"] > 1.4
    assert on.metrics["goal_error_rad"] < 0.02


def test_plan_and_state_are_logged_at_the_same_tick():
    res = run(load_scenario("reach", {"run.duration_s": 1.0}))
    q = res.log["q"][:, [res.meta["joints"].index(j) for j in res.meta["driven"]]]
    # The plan logged at tick k is what the controller tracked with the state of tick k: the
    # error is the servo's, far below one tick of motion (peak speed x 1 ms).
    err = np.abs(res.log["plan_y"] - q).max()
    one_tick = np.abs(np.diff(q, axis=0)).max()
    assert err < 0.3 * one_tick


def test_divergence_stops_the_run_and_keeps_the_log(tmp_path):
    sc = load_scenario("push", {"run.duration_s": 2.0, "perturbation.0.force_n": [0, 0, 1e6],
                                "model.torque_scale": 10.0})
    res = run(sc)
    assert res.meta["diverged"] and res.metrics["diverged"]
    t_div = res.metrics["diverged_at_s"]
    assert 0.7 <= t_div < 2.0
    assert len(res.log["t"]) == round(t_div / res.meta["dt"]) + 1
    out = tmp_path / "div"
    rc = main(["run", "push", "--out", str(out), "--set", "perturbation.0.force_n=[0, 0, 1e6]",
               "--set", "model.torque_scale=10.0"])
    assert rc == 1
    m = json.loads((out / "metrics.json").read_text())
    assert m["diverged"] and (out / "log.npz").exists() and (out / "plot.png").exists()


def test_run_writes_metrics_log_and_plot(tmp_path, capsys):
    out = tmp_path / "reach"
    assert main(["run", "reach", "--out", str(out), "--set", "run.duration_s=1.5"]) == 0
    printed = capsys.readouterr().out
    assert str(out) in printed and "tracking rms" in printed
    assert sorted(p.name for p in out.iterdir()) == ["log.npz", "metrics.json", "plot.png",
                                                     "run.json"]
    m = json.loads((out / "metrics.json").read_text())
    for key in ("tracking_rms_rad", "tracking_max_rad", "goal_error_rad", "time_to_goal_s",
                "peak_torque_nm", "torque_rms_nm", "saturation_fraction", "phase_delay_s",
                "hand_final_error_m", "diverged", "coupling", "scenario", "per_joint"):
        assert key in m
    assert set(m["per_joint"]) == {"R_SFE", "R_SAA", "R_HR", "R_EB"}
    log = load_log(out / "log.npz")
    assert log.log["q"].shape == (1501, 30) and log.meta["name"] == "reach"
    for key in ("t", "q", "qd", "plan_y", "plan_yd", "plan_ydd", "phase_r", "phase_s", "tau",
                "active", "contact_force"):
        assert key in log.log


def test_no_coupling_flag_turns_coupling_off(tmp_path):
    out = tmp_path / "hold"
    assert main(["run", "hold", "--no-coupling", "--out", str(out),
                 "--set", "run.duration_s=3.0"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["coupling"] is False and m["phase_delay_s"] == pytest.approx(0.0, abs=1e-9)


def test_every_perturbation_kind_acts(holds):
    # Obstacle: contact while present, none after removal.
    res = run(load_scenario("obstacle", {"run.duration_s": 2.5}))
    t, f = res.log["t"], res.log["contact_force"]
    assert f[t < 1.5].max() > 20.0 and f[t > 1.55].max() == 0.0
    # Goal switch: the logged goal changes at 0.8 s and the hand ends at the new target.
    res = run(load_scenario("goal_switch"))
    g = res.log["goal"]
    k = np.searchsorted(res.log["t"], 0.8)
    assert np.array_equal(g[k - 1], g[0]) and not np.allclose(g[k], g[0])
    assert res.metrics["hand_final_error_m"] < 0.03
    # Actuator: the weak shoulder saturates at its lowered limit.
    res = run(load_scenario("weak_actuator"))
    sfe = res.meta["joints"].index("R_SFE")
    weak = res.log["t"] < 2.5
    assert np.abs(res.log["tau"][weak, sfe]).max() == pytest.approx(7.0)
    assert res.log["saturated"][weak, sfe].mean() > 0.4
    assert not res.log["saturated"][~weak, sfe].any()
    assert res.metrics["phase_delay_s"] > 0.1 and res.metrics["goal_error_rad"] < 0.02
    # Sensor delay: what is fed back lags the true position by 50 ms.
    res = run(load_scenario("sensor_delay", {"run.duration_s": 1.0}))
    q = res.log["q"][:, [res.meta["joints"].index(j) for j in res.meta["driven"]]]
    assert np.array_equal(res.log["fed_y"][100:], q[50:-50])
    # Joint hold: the locked joint stays at its onset angle.
    res = run(load_scenario("reach", {"run.duration_s": 1.5, "perturbation": [
        {"kind": "joint_hold", "joint": "R_EB", "start_s": 0.5, "stop_s": 1.0}]}))
    eb = res.meta["joints"].index("R_EB")
    t = res.log["t"]
    held = res.log["q"][(t >= 0.55) & (t < 1.0), eb]
    assert np.ptp(held) < 2e-3
