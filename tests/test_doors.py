"""Hostile input at every door, and outputs that hold exactly one result (issue 13).

Each class of bad input is one line on stderr that names the file and what is allowed, exit
code 2, and nothing written; output folders never mix two runs; log.npz is byte-identical.
"""

from __future__ import annotations

import json
import os
import subprocess
import zipfile

import numpy as np
import pytest

from cpsim import limits
from cpsim.cli import main
from cpsim.errors import CpsimError, PolicyFileError, ScenarioError
from cpsim.policy import fit, load_policy, min_jerk
from cpsim.scenario import load_scenario, scenario_from_dict
from cpsim.sim import load_log, run
from cpsim.sweep import load_sweep
from cpsim.sweep.results import RESULTS_CSV, ResultsTable, columns, read_results

SHORT_RUN = '[run]\nduration_s = 0.2\n[policy]\nsource = "reach"\ntarget = [0, 0]\n'
TINY_SWEEP = ('[sweep]\nscenario = "short.toml"\nname = "tiny"\n[[vary]]\n'
              'key = "coupling.alpha_py"\nvalues = [5.0, 10.0]\n')


def refused(capsys, argv, *needles):
    """Run the CLI; assert exit 2 and a last stderr line holding every needle; return it."""
    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert "Traceback" not in err, err
    # Progress lines may come first; the error is the one last line.
    err = err.splitlines()[-1]
    assert err.startswith("cpsim: error: "), err
    for n in needles:
        assert str(n) in err, err
    return err


@pytest.fixture(scope="module")
def short_log(tmp_path_factory):
    """A saved log of a 0.2 s reach, and the result it came from."""
    d = tmp_path_factory.mktemp("log")
    result = run(load_scenario("reach", {"run.duration_s": 0.2}))
    from cpsim.sim import save_log

    save_log(result, d / "log.npz")
    return d / "log.npz", result


@pytest.fixture
def demo(tmp_path):
    t = np.linspace(0.0, 1.0, 101)
    y = min_jerk(t, np.zeros(2), np.array([0.5, -0.3]))
    np.savez(tmp_path / "demo.npz", t=t, y=y)
    lines = ["t,R_SFE,R_EB"] + [f"{a},{b},{c}" for a, b, c in zip(t, y[:, 0], y[:, 1],
                                                                           strict=True)]
    (tmp_path / "demo.csv").write_text("\n".join(lines) + "\n")
    return tmp_path / "demo.csv"


# -- undecodable bytes --------------------------------------------------------------------------

def test_a_scenario_that_is_not_utf8_is_one_line(tmp_path, capsys):
    f = tmp_path / "latin1.toml"
    f.write_bytes('[run]\ndescription = "caf\xe9"\n'.encode("latin-1"))
    assert refused(capsys, ["run", f, "--out", tmp_path / "o"], f, "byte 24 is not UTF-8 (0xe9)",
            "allowed: a UTF-8 TOML file")
    assert not (tmp_path / "o").exists()


def test_a_sweep_file_that_is_binary_is_one_line(tmp_path, capsys):
    f = tmp_path / "bin.toml"
    f.write_bytes(bytes(range(128, 256)))
    assert refused(capsys, ["sweep", f, "--plan"], f, "byte 0 is not UTF-8 (0x80)")


def test_a_policy_json_that_is_not_utf8_names_the_byte(tmp_path):
    f = tmp_path / "p.json"
    f.write_bytes(b'{"format_version": 1, "kind": "caf\xe9"}')
    with pytest.raises(PolicyFileError, match=r"p\.json: byte 34 is not UTF-8 \(0xe9\)"):
        load_policy(f)


def test_a_policy_json_with_a_key_twice_is_refused(tmp_path):
    t = np.linspace(0, 1, 50)
    pol = fit(t, min_jerk(t, np.zeros(1), np.ones(1)), n_basis=5)
    f = tmp_path / "p.json"
    pol.save(f)
    text = f.read_text()
    f.write_text(text.replace('"kind":', '"kind": "dmp", "kind":', 1))
    with pytest.raises(PolicyFileError, match="key 'kind' given twice"):
        load_policy(f)


def test_a_policy_json_with_too_many_basis_functions_is_refused(tmp_path):
    t = np.linspace(0, 1, 50)
    pol = fit(t, min_jerk(t, np.zeros(1), np.ones(1)), n_basis=5)
    data = {"format_version": 1, **pol.to_dict(), "n_basis": 100_000}
    f = tmp_path / "p.json"
    f.write_text(json.dumps(data))
    allowed = f"allowed: at most {limits.MAX_DOF} DOF and {limits.MAX_BASIS}"
    with pytest.raises(PolicyFileError, match=allowed):
        load_policy(f)


def test_a_demo_csv_that_is_not_utf8_is_one_line(tmp_path, capsys):
    f = tmp_path / "d.csv"
    f.write_bytes(b"t,R_SFE\n0.0,0.1\n# caf\xe9\n")
    assert refused(capsys, ["fit", f, "--out", tmp_path / "p.json"], f, "is not UTF-8 (0xe9)")
    assert not (tmp_path / "p.json").exists()


def test_a_garbage_results_csv_is_refused_on_resume(tmp_path):
    (tmp_path / RESULTS_CSV).write_bytes(b"\xff\xfe" + os.urandom(64))
    with pytest.raises(CpsimError, match="results.csv: byte 0 is not UTF-8"):
        ResultsTable(tmp_path / RESULTS_CSV, columns(["a"]), resume=True)


# -- truncated archives -------------------------------------------------------------------------

def test_truncated_npz_is_one_line_for_render_fit_and_a_scenario(tmp_path, demo, capsys,
                                                                  short_log):
    cut = tmp_path / "cut.npz"
    cut.write_bytes(short_log[0].read_bytes()[:300])
    assert refused(capsys, ["render", cut, "--out", tmp_path / "v.mp4"], cut,
            "not a readable log.npz (BadZipFile")
    assert refused(capsys,
                   ["fit", cut, "--out", tmp_path / "p.json"], cut, "not a readable NPZ file")
    sc = tmp_path / "uses.toml"
    sc.write_text('[run]\nduration_s = 0.2\n[policy]\nsource = "demo"\nfile = "cut.npz"\n'
                  'joints = ["R_SFE", "R_EB"]\n')
    assert refused(capsys, ["run", sc, "--out", tmp_path / "o"], "cut.npz", "not a readable NPZ")
    assert not (tmp_path / "v.mp4").exists() and not (tmp_path / "o").exists()


def test_a_truncated_dataset_is_refused_before_reproduce_makes_its_folder(tmp_path, capsys):
    cut = tmp_path / "ds.npz"
    np.savez(cut, t=np.zeros(3))
    cut.write_bytes(cut.read_bytes()[:100])
    assert refused(capsys, ["reproduce", "--dataset", cut, "--out", tmp_path / "paper"], cut,
            "not a cpsim reaching dataset")
    assert not (tmp_path / "paper").exists()


# -- foreign content ----------------------------------------------------------------------------

@pytest.mark.parametrize("edit, needle", [
    (lambda z: z.update(q=z["q"][:, :3]), "q is float64 (4, 3), not float64 (4, 30)"),
    (lambda z: z.update(q=z["q"].astype(np.float32)), "q is float32 (4, 30), not float64"),
    # a healthy run's log holding NaN has been edited: its metrics would pass as healthy
    (lambda z: z["q"].__setitem__((2, 0), np.nan), "q holds NaN or inf while meta.diverged is "
     "false"),
    (lambda z: z.pop("tau"), "tau is missing"),
    (lambda z: z.update(saturated=z["saturated"].astype(float)), "saturated is float64"),
    (lambda z: z.update(t=z["t"] * 1e6), "t is not the times of 4 steps"),
    (lambda z: z.update(meta=np.array("[1, 2]")), "meta is not a JSON object"),
    (lambda z: z.update(meta=np.array(json.dumps({**json.loads(str(z["meta"])),
                                                  "dt": "fast"}))),
     "meta.dt is 'fast', not a number > 0"),
])
def test_a_log_with_foreign_content_is_refused(tmp_path, short_log, edit, needle):
    with np.load(short_log[0]) as z:
        arrays = {k: z[k][:4] if z[k].ndim else z[k] for k in z.files}
    edit(arrays)
    bad = tmp_path / "bad.npz"
    np.savez(bad, **arrays)
    with pytest.raises(CpsimError, match="bad.npz: ") as e:
        load_log(bad)
    assert needle in str(e.value) and "allowed: a log.npz written by cpsim run" in str(e.value)


def test_a_good_log_loads_back(short_log):
    path, result = short_log
    back = load_log(path)
    assert set(back.log) == set(result.log)
    for k, v in result.log.items():
        np.testing.assert_array_equal(back.log[k], v)


@pytest.mark.parametrize("text, needle", [
    ("\nt,R_SFE\n0,0\n0.1,1\n", "line 1 is blank"),
    ("t,R_SFE\n0,0\n\n0.1,1\n", "line 3 is blank"),
    ("t,R_SFE\n0,0\n# comment\n0.1,1\n", "line 3 is a comment"),
    ("t,R_SFE\n0,0\n0.1,1,2\n", "line 3 has 3 values for 2 columns"),
    ("t,R_SFE\n0,0\n0.1,one\n", "line 3: 'one' is not a number"),
    ("time_s\n0\n", "first column 'time_s'"),
])
def test_a_demo_csv_with_blank_comment_or_ragged_lines_is_refused(tmp_path, capsys, text,
                                                                  needle):
    f = tmp_path / "d.csv"
    f.write_text(text)
    assert refused(capsys, ["fit", f, "--out", tmp_path / "p.json"], f, needle)


def test_a_demo_npz_with_foreign_arrays_is_refused(tmp_path, capsys):
    f = tmp_path / "d.npz"
    np.savez(f, t=np.linspace(0, 1, 5), y=np.array(list("abcde")))
    assert refused(capsys, ["fit", f, "--out", tmp_path / "p.json"], "y has dtype <U1")
    np.savez(f, t=np.linspace(0, 1, 5), y=np.zeros((4, 2)))
    assert refused(capsys,
                   ["fit", f, "--out", tmp_path / "p.json"], "t has shape (5,) and y (4, 2)")
    np.savez(f, time=np.linspace(0, 1, 5))
    assert refused(capsys, ["fit", f, "--out", tmp_path / "p.json"], "arrays ['time']")


# -- sizes --------------------------------------------------------------------------------------

def test_fit_refuses_absurd_sizes_before_allocating(tmp_path, demo, capsys):
    out = tmp_path / "p.json"
    # (`fit --dt` is gone: the fit error is measured on the demo's own samples at fit time, so
    # no rollout step can ask for 10^9 samples any more.)
    coarse = tmp_path / "coarse.csv"
    coarse.write_text("t,R_SFE\n" + "".join(f"{k * 1e6},{0.1 * k}\n" for k in range(20)))
    assert refused(capsys,
                   ["fit", coarse, "--out", out], "the demo lasts 1.9e+07 s; allowed: at most "
            "600 s (the longest run)")
    assert refused(capsys, ["fit", demo, "--out", out, "--n-basis", "100000"],
            "--n-basis: 100000; allowed: at most 200 (the scenario maximum of policy.n_basis)")
    assert not out.exists()
    # The limit is the schema's: the scenario refuses the same number.
    with pytest.raises(ScenarioError,
                       match="policy.n_basis: got 201; allowed: a number >= 2 and <= 200"):
        scenario_from_dict({"policy": {"n_basis": 201}}, check_names=False)


@pytest.mark.parametrize("vary, needle", [
    ('[[vary]]\nkey = "coupling.alpha_py"\nrandom = { low = 1.0, high = 2.0, n = 1000 }\n'
     '[[vary]]\nkey = "coupling.alpha_pr"\nrandom = { low = 1.0, high = 2.0, n = 1000 }\n',
     "vary: 1000 x 1000 x 1 x 1 = 1000000 runs; allowed: at most 100000"),
    ('seeds = 1000000000\n', "sweep.seeds: got 1000000000"),
    ('[[vary]]\nkey = "coupling.alpha_py"\ngrid = { start = 1, stop = 2, num = 1000000000 }\n',
     "vary[0].grid.num: got 1000000000; allowed: an integer from 2 to 100000"),
])
def test_a_huge_sweep_is_refused_before_it_is_expanded(tmp_path, capsys, vary, needle):
    f = tmp_path / "big.toml"
    head, _, rest = vary.partition("[[vary]]")
    f.write_text(f'[sweep]\nscenario = "hold"\n{head}' + (f"[[vary]]{rest}" if rest else ""))
    assert refused(capsys, ["sweep", f, "--plan"], f, needle)


# -- outputs ------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["..", ".", "/abs/path", "../../x", "a/b", ".hidden", "a\\b",
                                  "tab\tname", ""])
def test_a_name_cannot_leave_the_output_root(name):
    with pytest.raises(ScenarioError, match="run.name: got .*; allowed: a name of one path"):
        scenario_from_dict({"run": {"name": name or "x" * 101}}, check_names=False)


def test_a_sweep_name_cannot_leave_the_output_root(tmp_path):
    (tmp_path / "short.toml").write_text(SHORT_RUN)
    f = tmp_path / "s.toml"
    f.write_text(TINY_SWEEP.replace('name = "tiny"', 'name = "../../x"'))
    with pytest.raises(ScenarioError, match="sweep.name: got '../../x'"):
        load_sweep(f)


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail loudly if the command simulates: its refusal must come first."""
    def boom(*a, **k):
        raise AssertionError("simulated before refusing --out")
    monkeypatch.setattr("cpsim.sim.run", boom)


def test_an_unusable_out_is_refused_before_any_simulation(tmp_path, capsys, no_simulation):
    sc = tmp_path / "short.toml"
    sc.write_text(SHORT_RUN)
    (tmp_path / "afile").write_text("x")
    assert refused(capsys, ["run", sc, "--out", tmp_path / "afile"], "afile: is a file")
    keep = tmp_path / "mine"
    keep.mkdir()
    (keep / "thesis.tex").write_text("precious")
    assert refused(capsys,
                   ["run", sc, "--out", keep], "holds thesis.tex, which cpsim does not write")
    assert (keep / "thesis.tex").read_text() == "precious"
    assert refused(capsys, ["run", sc, "--out", tmp_path / "afile" / "sub"], "afile is a file")
    assert refused(capsys, ["fit", sc, "--out", tmp_path], "is a folder; allowed: a file path")


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_an_unwritable_out_is_refused(tmp_path, capsys, no_simulation):
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o500)
    assert refused(capsys, ["run", "hold", "--out", ro / "x"], "is not writable")


def test_a_rerun_replaces_the_whole_folder(tmp_path, capsys):
    sc = tmp_path / "short.toml"
    sc.write_text(SHORT_RUN)
    out = tmp_path / "o"
    out.mkdir()
    for stale in ("video.mp4", "filmstrip.png", "metrics.json"):
        (out / stale).write_text("an older run")
    assert main(["run", str(sc), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["log.npz", "metrics.json", "plot.png",
                                                     "run.json"]
    assert json.loads((out / "metrics.json").read_text())["scenario"] == "short"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no staging


def test_dataset_into_a_folder_writes_inside_it(tmp_path, capsys):
    d = tmp_path / "ds"
    d.mkdir()
    assert main(["dataset", "--out", str(d)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]
    assert sorted(p.name for p in d.iterdir()) == ["dataset.csv", "dataset.npz"]


# -- sweeps -------------------------------------------------------------------------------------

@pytest.fixture
def tiny_sweep(tmp_path):
    (tmp_path / "short.toml").write_text(SHORT_RUN)
    f = tmp_path / "tiny.toml"
    f.write_text(TINY_SWEEP)
    return f


def test_resume_reruns_torn_and_invalid_rows_and_says_so(tiny_sweep, tmp_path, capsys):
    out = tmp_path / "sw"
    assert main(["sweep", str(tiny_sweep), "--out", str(out), "--serial"]) == 0
    capsys.readouterr()
    lines = (out / RESULTS_CSV).read_text().splitlines(keepends=True)
    rows = read_results(out / RESULTS_CSV)
    good = {r["run_id"]: r for r in rows}
    # Row 1 torn but ending in a newline; row 2 an ok row whose metric was blanked.
    torn = ",".join(lines[1].split(",")[:7]) + "\n"
    cols = lines[0].strip().split(",")
    fields = lines[2].rstrip("\n").split(",")
    fields[cols.index("tracking_max_rad")] = ""
    (out / RESULTS_CSV).write_text(lines[0] + torn + ",".join(fields) + "\n")
    assert main(["sweep", str(tiny_sweep), "--out", str(out), "--serial", "--resume"]) == 0
    err = capsys.readouterr().err
    assert "line 2 (run " in err and \
        f"7 fields for {len(cols)} columns: dropped; the run is done again" in err
    assert "line 3 (run " in err and "an ok row without tracking_max_rad" in err
    back = read_results(out / RESULTS_CSV)
    assert sorted(r["run_id"] for r in back) == sorted(good)  # each run once, again complete
    for r in back:
        assert r["status"] == "ok" and r["tracking_max_rad"] == good[r["run_id"]][
            "tracking_max_rad"]
    assert "2 of 2 runs recorded: 2 ok" in (out / "summary.txt").read_text()


@pytest.mark.parametrize("edit, why", [
    (lambda f, c: f.__setitem__(c.index("status"), "great"), "status 'great' is not one of"),
    (lambda f, c: f.__setitem__(c.index("run_id"), "zz"), "run_id 'zz' is not 12 hex"),
    (lambda f, c: f.__setitem__(c.index("peak_torque_nm"), "lots"), "peak_torque_nm is not a "),
    (lambda f, c: f.__setitem__(c.index("seed"), "-1"), "seed is not an integer >= 0"),
])
def test_resume_validates_every_column(tmp_path, edit, why):
    cols = columns(["a"])
    table = ResultsTable(tmp_path / RESULTS_CSV, cols)
    row = {c: None for c in cols}
    row.update(run_id="0123456789ab", index=0, a=1.0, seed=0, coupling=True, status="ok",
               diverged=False, **{k: 1.0 for k in ("tracking_rms_rad", "tracking_max_rad",
                                                   "goal_error_rad", "peak_torque_nm",
                                                   "torque_rms_nm", "saturation_fraction",
                                                   "overshoot_rad")})
    table.append(row)
    assert ResultsTable(tmp_path / RESULTS_CSV, cols, resume=True).rerun == []
    text = (tmp_path / RESULTS_CSV).read_text().splitlines()
    fields = text[1].split(",")
    edit(fields, cols)
    (tmp_path / RESULTS_CSV).write_text(text[0] + "\n" + ",".join(fields) + "\n")
    again = ResultsTable(tmp_path / RESULTS_CSV, cols, resume=True)
    assert again.recorded == {} and len(again.rerun) == 1 and why in again.rerun[0]


@pytest.mark.parametrize("address, needle", [
    ("nonsense://x", "unknown address scheme"),
    ("tcp://127.0.0.1:1", "cannot connect within 0.5 s"),
])
def test_a_sweep_that_cannot_start_leaves_nothing(tiny_sweep, tmp_path, capsys, address,
                                                  needle):
    out = tmp_path / "sw"
    assert refused(capsys, ["sweep", tiny_sweep, "--out", out, "--scheduler", address,
                     "--connect-timeout", "0.5"], f"--scheduler {address}", needle)
    assert not out.exists()
    assert refused(capsys, ["sweep", tiny_sweep, "--out", out, "--connect-timeout", "nan"],
            "--connect-timeout nan: allowed: seconds > 0")


def test_the_connect_timeout_is_5_s_by_default():
    from cpsim.cli import build_parser

    args = build_parser().parse_args(["sweep", "x.toml"])
    assert args.connect_timeout == 5.0


# -- byte-identical logs ------------------------------------------------------------------------

def test_the_same_scenario_and_seed_give_a_byte_identical_log(tmp_path, capsys):
    sc = tmp_path / "short.toml"
    sc.write_text(SHORT_RUN)
    for d in ("a", "b"):
        assert main(["run", str(sc), "--out", str(tmp_path / d), "--seed", "3"]) == 0
    a, b = tmp_path / "a" / "log.npz", tmp_path / "b" / "log.npz"
    assert subprocess.run(["cmp", str(a), str(b)]).returncode == 0
    # Not identical by accident (two saves within one 2 s zip tick): every member carries the
    # fixed timestamp, and the wall time and host are in run.json, not in the log.
    with zipfile.ZipFile(a) as z:
        assert {i.date_time for i in z.infolist()} == {(1980, 1, 1, 0, 0, 0)}
    assert "wall_time_s" not in load_log(a).meta
    info = json.loads((tmp_path / "a" / "run.json").read_text())
    assert info["wall_time_s"] > 0 and info["host"]
    # And the file is the run: a different seed of a noisy scenario differs.
    sc.write_text(SHORT_RUN + '[[perturbation]]\nkind = "sensor"\nnoise_rad = 0.01\n')
    assert main(["run", str(sc), "--out", str(tmp_path / "c"), "--seed", "3"]) == 0
    assert main(["run", str(sc), "--out", str(tmp_path / "d"), "--seed", "4"]) == 0
    assert subprocess.run(["cmp", "-s", str(tmp_path / "c" / "log.npz"),
                           str(tmp_path / "d" / "log.npz")]).returncode == 1


# -- what the fuzzer found (tests/test_fuzz.py), kept as regressions ------------------------------

@pytest.mark.parametrize("edit, needle", [
    ({"kind": ["cp2001"]}, "unknown kind ['cp2001']"),  # was TypeError: unhashable type
    ({"n_dof": True}, "n_dof and n_basis must be positive integers"),
    ({"format_version": True}, "unknown format_version True"),
])
def test_policy_fields_of_the_wrong_type_are_refused(tmp_path, edit, needle):
    t = np.linspace(0, 1, 50)
    data = {"format_version": 1, **fit(t, min_jerk(t, np.zeros(1), np.ones(1)),
                                       n_basis=5).to_dict(), **edit}
    (tmp_path / "p.json").write_text(json.dumps(data))
    with pytest.raises(PolicyFileError, match="p.json: ") as e:
        load_policy(tmp_path / "p.json")
    assert needle in str(e.value)


def test_a_policy_with_a_zero_width_is_refused(tmp_path):
    t = np.linspace(0, 1, 50)
    data = {"format_version": 1, **fit(t, min_jerk(t, np.zeros(1), np.ones(1)),
                                       n_basis=5).to_dict()}
    data["widths"][2] = 0.0  # was accepted, then divided by zero in every step
    (tmp_path / "p.json").write_text(json.dumps(data))
    with pytest.raises(PolicyFileError, match="widths has a value <= 0; allowed: widths > 0"):
        load_policy(tmp_path / "p.json")


@pytest.mark.parametrize("value", ["[{}, false]", "[[1], [2]]"])
def test_sweep_lists_of_tables_are_refused_not_hashed(tmp_path, capsys, value):
    f = tmp_path / "s.toml"
    for key in ("coupling", "seeds"):
        f.write_text(f'[sweep]\nscenario = "hold"\n{key} = {value}\n')
        assert refused(capsys, ["sweep", f, "--plan"], f"sweep.{key}: got")


def test_a_demo_with_an_absurd_angle_is_refused(tmp_path, demo, capsys):
    lines = demo.read_text().splitlines()
    lines[1] = "0.0,1e308,0.0"  # was a traceback: the fit overflowed to NaN, JSON refused it
    demo.write_text("\n".join(lines) + "\n")
    assert refused(capsys, ["fit", demo, "--out", tmp_path / "p.json"],
            "a joint angle of 1e+308 rad; allowed: at most 1000 rad in magnitude")
    assert not (tmp_path / "p.json").exists()
