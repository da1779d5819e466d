"""`cpsim check` against expectations and golden metrics; `cpsim fit` round trip; `cpsim list`."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cpsim.check import GOLDEN_REL, check_golden, golden_dir, golden_record
from cpsim.cli import main
from cpsim.demo_io import write_demo_csv
from cpsim.policy import load_policy, min_jerk
from cpsim.scenario import load_scenario, scenario_from_dict, scenarios_dir
from cpsim.sim import run


def test_every_shipped_scenario_passes_check(capsys):
    assert main(["check"]) == 0
    out = capsys.readouterr().out
    n = len(list(scenarios_dir().glob("*.toml")))
    assert f"{n}/{n} scenarios pass" in out


def test_golden_files_state_their_tolerance_and_how_to_regenerate():
    for sc in scenarios_dir().glob("*.toml"):
        g = json.loads((golden_dir() / f"{sc.stem}.json").read_text())
        assert g["regenerate_with"] == "cpsim check --update"
        assert g["tolerance"]["rel"] == GOLDEN_REL
        assert set(g["tolerance"]["abs"]) <= set(g["metrics"])
        assert g["metrics"]["diverged"] is False


def test_a_worse_metric_is_a_regression_and_a_small_change_is_not():
    metrics = run(load_scenario("reach", {"run.duration_s": 1.0})).metrics
    golden = golden_record(metrics)
    assert all(f.ok for f in check_golden(metrics, golden))
    worse = dict(metrics, tracking_rms_rad=metrics["tracking_rms_rad"] * 1.02 + 1e-5)
    assert all(f.ok for f in check_golden(worse, golden))
    worse["tracking_rms_rad"] = metrics["tracking_rms_rad"] * 2 + 1e-3
    bad = [f.metric for f in check_golden(worse, golden) if not f.ok]
    assert bad == ["tracking_rms_rad"]
    assert not all(f.ok for f in check_golden(dict(metrics, diverged=True), golden))


def test_check_exits_1_on_a_regression(tmp_path, capsys, monkeypatch):
    sc = tmp_path / "tight.toml"
    sc.write_text('[run]\nduration_s = 1.0\n[expect]\ntracking_rms_rad = { max = 1e-9 }\n')
    import cpsim.check as check

    monkeypatch.setattr(check, "golden_dir", lambda robot="db": tmp_path)
    assert main(["check", str(sc), "--update"]) == 1  # the expectation still fails
    assert main(["check", str(sc)]) == 1
    out = capsys.readouterr().out
    assert "expect: tracking_rms_rad" in out and "0/1 scenarios pass" in out


def test_fit_round_trip_reproduces_the_demo(tmp_path, capsys):
    t = np.arange(0.0, 2.0 + 1e-9, 0.01)
    joints = ["R_SFE", "R_SAA", "R_HR", "R_EB"]
    y = min_jerk(t, np.array([0.0, 0.1, 0.0, 0.25]), np.array([0.6, -0.2, 0.15, 1.5]))
    demo = tmp_path / "demo.csv"
    write_demo_csv(demo, t, y, joints)
    pol_path = tmp_path / "policy.json"
    assert main(["fit", str(demo), "--out", str(pol_path)]) == 0
    assert "fit error (reproduction, RMS / range)" in capsys.readouterr().out
    pol = load_policy(pol_path)
    ro = pol.rollout(dt=0.001, duration=2.0)
    yi = np.column_stack([np.interp(t, ro.t, ro.y[:, i]) for i in range(4)])
    nrmse = np.sqrt(np.mean((yi - y) ** 2, axis=0)) / np.ptp(y, axis=0)
    assert nrmse.max() < 0.005
    np.testing.assert_allclose(pol.goal, y[-1], atol=1e-12)
    # The saved policy drives the robot from a scenario file.
    sc = scenario_from_dict({"run": {"duration_s": 3.5}, "policy": {
        "source": "file", "file": str(pol_path), "joints": joints}}, source="<test>")
    m = run(sc).metrics
    assert m["goal_error_rad"] < 0.02 and m["tracking_rms_rad"] < 1e-3


def test_fit_reports_bad_demos_in_one_line(tmp_path, capsys):
    demo = tmp_path / "nan.csv"
    rows = "".join(f"{i * 0.01:.2f},{'nan' if i == 3 else i * 0.01}\n" for i in range(20))
    demo.write_text("t,R_SFE\n" + rows)
    assert main(["fit", str(demo), "--out", str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"cpsim: error: {demo}: ")
    assert "NaN" in err
    assert not (tmp_path / "p.json").exists()
    assert main(["fit", str(tmp_path / "missing.csv"), "--out", str(tmp_path / "p.json")]) == 2
    assert "no such demonstration file" in capsys.readouterr().err


def test_list_shows_every_shipped_scenario(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for sc in scenarios_dir().glob("*.toml"):
        assert sc.stem in out


def test_version_and_help(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.startswith("cpsim ")
    assert main([]) == 0
    assert "run" in capsys.readouterr().out
