"""Sweeps: Dask gives the serial metrics, failures become rows, resume records each run once,
malformed sweep files give one line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cpsim.cli import main
from cpsim.errors import ScenarioError
from cpsim.scenario import scenario_from_dict
from cpsim.sweep import execute, expand, load_sweep, read_results, sweep_from_dict
from cpsim.sweep.execute import dask_client
from cpsim.sweep.results import METRIC_COLUMNS, RESULTS_CSV, ResultsTable, columns

#: 2 magnitudes x 2 onsets x coupling on/off = 8 short runs of the shipped push scenario.
SWEEP = {
    "sweep": {"name": "small", "scenario": "push", "coupling": [True, False]},
    "set": {"run": {"duration_s": 1.0}},
    "vary": [
        {"key": "perturbation.0.force_n", "name": "push_n", "values": [50.0, 150.0],
         "direction": [0.0, 1.0, 1.0]},
        {"key": "perturbation.0.start_s", "name": "onset_s", "values": [0.3, 0.5],
         "follow": {"perturbation.0.stop_s": 0.2}},
    ],
}

SWEEP_TOML = """\
[sweep]
name = "small"
scenario = "push"
coupling = [true, false]

[set]
run.duration_s = 1.0

[[vary]]
key = "perturbation.0.force_n"
name = "push_n"
values = [50.0, 150.0]
direction = [0.0, 1.0, 1.0]

[[vary]]
key = "perturbation.0.start_s"
name = "onset_s"
values = [0.3, 0.5]
follow = { "perturbation.0.stop_s" = 0.2 }
"""


@pytest.fixture(scope="module")
def client():
    """One 2-worker local cluster for the whole module (starting one costs seconds)."""
    with dask_client(workers=2) as c:
        yield c


@pytest.fixture(scope="module")
def runs():
    return expand(sweep_from_dict(SWEEP, source="small.toml"))


def _collect(runs, **kw) -> dict[str, dict]:
    rows: dict[str, dict] = {}
    execute(runs, lambda r: rows.__setitem__(r["run_id"], r), **kw)
    return rows


def _metrics(row: dict) -> dict:
    return {k: row[k] for k in METRIC_COLUMNS}


def test_plan_is_the_product_with_stable_ids(runs):
    assert len(runs) == 8
    assert len({r.run_id for r in runs}) == 8
    r0 = runs[0]
    assert r0.overrides["perturbation.0.stop_s"] == pytest.approx(0.5)
    force = r0.scenario.perturbations[0].params["force_n"]
    assert force[0] == 0.0 and force[1] == pytest.approx(50.0 / 2 ** 0.5)
    # Adding a value keeps the ids of the runs that were there (resume runs only the new).
    bigger = json.loads(json.dumps(SWEEP))
    bigger["vary"][0]["values"].append(250.0)
    ids = {r.run_id for r in expand(sweep_from_dict(bigger, source="small.toml"))}
    assert {r.run_id for r in runs} <= ids and len(ids) == 12


def test_random_samples_are_seeded():
    raw = {"sweep": {"scenario": "push", "seed": 7},
           "vary": [{"key": "coupling.alpha_pr", "random": {"low": 10, "high": 1000, "n": 4,
                                                            "log": True}}]}
    a = sweep_from_dict(raw).dimensions[0].values
    b = sweep_from_dict(raw).dimensions[0].values
    raw["sweep"]["seed"] = 8
    c = sweep_from_dict(raw).dimensions[0].values
    assert a == b and a != c and len(a) == 4 and all(10 <= v <= 1000 for v in a)


def test_dask_gives_the_serial_metrics_bit_for_bit(runs, client, tmp_path):
    on_dask = _collect(runs, client=client)
    serial = _collect(runs, workers=0)
    assert set(on_dask) == set(serial) == {r.run_id for r in runs}
    assert all(r["status"] == "ok" for r in serial.values())
    for rid in serial:
        assert _metrics(on_dask[rid]) == _metrics(serial[rid])
    # Two worker processes did the work.
    assert len({r["worker"] for r in on_dask.values()}) == 2
    # And the CSV gives back the same floats.
    table = ResultsTable(tmp_path / RESULTS_CSV, columns(["push_n", "onset_s"]))
    for row in on_dask.values():
        table.append(row)
    back = {r["run_id"]: r for r in read_results(tmp_path / RESULTS_CSV)}
    for rid in serial:
        assert _metrics(back[rid]) == _metrics(serial[rid])


def test_a_failing_run_is_a_row_with_its_error(runs, client, tmp_path):
    bad_file = tmp_path / "broken_policy.json"
    bad_file.write_text("{ not json")
    broken = scenario_from_dict(
        {"run": {"duration_s": 1.0},
         "policy": {"source": "file", "file": bad_file.name,
                    "joints": ["R_SFE", "R_SAA", "R_HR", "R_EB"]}},
        source="broken.toml", base_dir=tmp_path)
    from dataclasses import replace

    todo = list(runs)
    todo[3] = replace(todo[3], scenario=broken)
    rows = _collect(todo, client=client)
    assert len(rows) == 8
    bad = rows[todo[3].run_id]
    assert bad["status"] == "error"
    assert "broken_policy.json" in bad["error"] and "\n" not in bad["error"]
    assert all(bad[k] is None for k in ("tracking_rms_rad", "goal_error_rad"))
    others = [r for rid, r in rows.items() if rid != todo[3].run_id]
    assert all(r["status"] == "ok" and r["tracking_rms_rad"] > 0 for r in others)


def test_a_diverged_run_is_a_row_marked_diverged(runs):
    from dataclasses import replace

    from cpsim.scenario import load_scenario

    # A 1 MN push on the hand blows the arm up within a tick of its onset (0.7 s).
    blown = load_scenario("push", {"run.duration_s": 1.0, "perturbation.0.force_n": [0, 0, 1e6],
                                   "model.torque_scale": 10.0})
    todo = [replace(runs[0], scenario=blown), runs[1]]
    rows = _collect(todo, workers=0)
    bad = rows[todo[0].run_id]
    assert bad["status"] == "diverged" and bad["diverged"] in (True, "True")
    assert rows[todo[1].run_id]["status"] == "ok"


def test_a_run_that_says_it_failed_is_a_failed_row_with_its_reason(runs):
    from dataclasses import replace

    from cpsim.scenario import load_scenario

    # Fixed eyes and a ball above the head: the ball is never seen, the arm never moves.
    unseen = load_scenario("reach_ball", {"run.duration_s": 1.0, "vision.gaze": False,
                                          "vision.ball_xyz_m": [0.65, -0.201, 2.026]})
    todo = [replace(runs[0], scenario=unseen), replace(runs[1], scenario=load_scenario(
        "push", {"run.duration_s": 1.0, "perturbation.0.force_n": [0, 1e12, 0]}))]
    rows = _collect(todo, workers=0)
    failed, diverged = rows[todo[0].run_id], rows[todo[1].run_id]
    assert failed["status"] == "failed" and "never found" in failed["error"]
    assert diverged["status"] == "diverged"
    assert "MuJoCo warning: Nan, Inf or huge value in QACC" in diverged["error"]


def test_interrupted_then_resumed_sweep_records_each_run_once(runs, client, tmp_path,
                                                              capsys):
    sweep_file = tmp_path / "small.toml"
    sweep_file.write_text(SWEEP_TOML)
    out = tmp_path / "out"
    table = ResultsTable(out / RESULTS_CSV, columns(["push_n", "onset_s"]))
    seen = []

    def on_row(row):
        table.append(row)
        seen.append(row["run_id"])
        if len(seen) == 3:
            raise KeyboardInterrupt  # as if Ctrl-C arrived after the third row

    file_runs = expand(load_sweep(sweep_file))
    with pytest.raises(KeyboardInterrupt):
        execute(file_runs, on_row, client=client)
    assert len(read_results(out / RESULTS_CSV)) == 3
    # The interrupt tore a row in half while it was being written.
    with open(out / RESULTS_CSV, "a") as f:
        f.write(f"{file_runs[7].run_id},7,150.0,0.5,0,fal")

    # Without --resume the folder is not overwritten.
    assert main(["sweep", str(sweep_file), "--out", str(out), "--serial"]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["sweep", str(sweep_file), "--out", str(out), "--serial", "--resume"]) == 0
    err = capsys.readouterr().err
    assert "3 already recorded, 5 to run" in err
    rows = read_results(out / RESULTS_CSV)
    ids = [r["run_id"] for r in rows]
    assert sorted(ids) == sorted(r.run_id for r in file_runs)  # each exactly once
    assert all(r["status"] == "ok" for r in rows)
    assert (out / "summary.png").stat().st_size > 0
    assert "8 of 8 runs recorded: 8 ok" in (out / "summary.txt").read_text()
    # Resuming a finished sweep runs nothing and records nothing twice.
    assert main(["sweep", str(sweep_file), "--out", str(out), "--serial", "--resume"]) == 0
    assert len(read_results(out / RESULTS_CSV)) == 8


def test_cli_submits_to_a_scheduler_address(runs, client, tmp_path, capsys):
    sweep_file = tmp_path / "small.toml"
    sweep_file.write_text(SWEEP_TOML)
    out = tmp_path / "out"
    address = client.scheduler.address
    assert main(["sweep", str(sweep_file), "--out", str(out), "--scheduler", address]) == 0
    assert f"on scheduler {address}" in capsys.readouterr().err
    rows = {r["run_id"]: r for r in read_results(out / RESULTS_CSV)}
    serial = _collect(expand(load_sweep(sweep_file))[:2], workers=0)
    assert len(rows) == 8
    for rid, row in serial.items():
        assert _metrics(rows[rid]) == _metrics(row)


#: Malformed sweep file -> the message after "<file>: ".
BAD = {
    "[sweep]\nscenario = \"push\"\n[[vary]]\nkey = \"run.duration_s\"\ngrid = { start = 1, "
    "stop = 2, num = 1 }\n": "vary[0].grid.num: got 1; allowed: an integer >= 2",
    "[sweep]\nscenario = \"nope\"\n": "sweep.scenario: got 'nope'; allowed: an existing "
    "scenario file or a shipped scenario name (cpsim list)",
    "[sweep]\n": "sweep.scenario: missing; allowed: a scenario file",
    "[sweep]\nscenario = \"push\"\nseeds = -1\n": "sweep.seeds: got -1; allowed: a count n",
    "[sweep]\nscenario = \"push\"\ncolour = 1\n": "sweep.colour: unknown key; allowed: the keys "
    "name, description, scenario, seed, seeds, coupling",
    "[sweep]\nscenario = \"push\"\n[[vary]]\nkey = \"run.seed\"\nvalues = [1, 2]\n":
    "vary[0].key: got 'run.seed'; allowed: another key: set this one with sweep.seeds",
    "[sweep]\nscenario = \"push\"\n[[vary]]\nkey = \"run.duration_s\"\nvalues = [1.0]\n"
    "grid = { start = 1, stop = 2, num = 3 }\n":
    "vary[0]: values and grid; allowed: exactly one of values, grid, random",
    "[sweep]\nscenario = \"push\"\n[summary]\nmetric = \"speed\"\n":
    "summary.metric: got 'speed'; allowed: one of tracking_rms_rad",
    # A value that makes a bad scenario is caught at load, naming the run.
    "[sweep]\nscenario = \"push\"\n[[vary]]\nkey = \"run.duration_s\"\nvalues = [3.5, -1.0]\n":
    "run 1 (run.duration_s=-1): ",
}


@pytest.mark.parametrize("text,message", list(BAD.items()), ids=range(len(BAD)))
def test_malformed_sweep_is_one_line(tmp_path, capsys, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        expand(load_sweep(path))
    assert str(info.value).startswith(f"{path}: {message}")
    assert "\n" not in str(info.value)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"cpsim: error: {path}: {message}")
    assert not (tmp_path / "out").exists()


def test_shipped_sweep_plans():
    spec = load_sweep(Path(__file__).parents[1] / "scenarios" / "sweeps" /
                      "push_robustness.toml")
    runs = expand(spec)
    assert len(runs) == 5 * 5 * 2 * 3
    assert {r.coupling for r in runs} == {True, False} and {r.seed for r in runs} == {0, 1, 2}
