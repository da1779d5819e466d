"""The reaching experiment (seed §4.2) on a reduced dataset: the centre, its four neighbours and
two far corners (7 targets x 3 repetitions).

Regenerate the numbers quoted in the bounds with ``cpsim reproduce --out DIR`` (full grid) or
by running this file with ``-s``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from cpsim.cli import main
from cpsim.errors import InputError
from cpsim.reaching import dataset as D
from cpsim.reaching import experiment as E
from cpsim.reaching.report import build_report
from cpsim.robot import load_robot
from cpsim.robots import load_spec

DB = load_spec("db")

#: Reduced grid: (0,0), (0,-20), (0,20), (-20,0), (20,0), and the corners (-40,-40), (40,40).
TARGETS = [12, 7, 17, 11, 13, 0, 24]
CFG = E.Config(sources_cm=((0.0, 0.0),), physical=False)


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def ds(robot):
    return D.make_dataset(0, targets=TARGETS, robot=robot)


@pytest.fixture(scope="module")
def res(ds):
    return E.run_experiment(ds, CFG)


# ---------------------------------------------------------------- dataset
def test_dataset_bit_identical_for_a_seed(robot, ds):
    again = D.make_dataset(0, targets=TARGETS, robot=robot, fk_stride=0)
    for a, b in zip(ds.trials, again.trials, strict=True):
        assert a.t.tobytes() == b.t.tobytes()
        assert a.y.tobytes() == b.y.tobytes()
        assert a.hand.tobytes() == b.hand.tobytes()
    other = D.make_dataset(1, targets=TARGETS[:1], robot=robot, fk_stride=0)
    assert not np.array_equal(other.trials[0].y[-1], ds.trials[0].y[-1])


def test_demo_for_target_is_the_dataset_trial(ds):
    t, y, joints = D.demo_for_target((0, 0), rep=1, seed=0)
    tr = next(tr for tr in ds.trials if tr.label_cm == (0.0, 0.0) and tr.rep == 1)
    assert joints == list(DB.reach_joints("right"))
    assert np.array_equal(t, tr.t) and np.array_equal(y, tr.y)
    _, y_clean, _ = D.demo_for_target((0, 0), rep=1, seed=0, recorded=False)
    assert np.array_equal(y_clean, tr.y_true)
    assert np.array_equal(y_clean[0], D.arm_geometry(load_robot()).home)
    with pytest.raises(InputError, match=r"no target \(5, 0\)"):
        D.demo_for_target((5, 0))


def test_closed_form_ik_matches_pinocchio(robot, ds):
    geo = D.arm_geometry(robot)
    for tr in ds.trials[::4]:
        assert D.check_fk(robot, tr, stride=3) < 1e-9
        _, tip = D.forward(geo, tr.y_true)
        np.testing.assert_allclose(tip + geo.shoulder, tr.hand, atol=1e-9)


def test_trials_are_human_like_reaches(robot, ds):
    geo = D.arm_geometry(robot)
    lsb = (geo.upper - geo.lower) / (2**D.ADC_BITS - 1)
    for tr in ds.trials:
        # starts at home (within noise and one quantisation step), ends near the target
        assert np.all(np.abs(tr.y[0] - geo.home) <= lsb + 5 * D.NOISE_RAD)
        assert np.linalg.norm(tr.hand[-1] - tr.point) < 0.04
        assert 1.0 <= tr.movement_s <= 3.0
        # 12-bit codes
        code = (tr.y - geo.lower) / lsb
        np.testing.assert_allclose(code, np.round(code), atol=1e-6)
        # bell-shaped hand speed: one peak, near the middle of the movement, zero at the ends
        speed = np.linalg.norm(np.gradient(tr.hand, tr.t, axis=0), axis=1)
        k = int(np.argmax(speed))
        mid = tr.onset_s + 0.5 * tr.movement_s
        assert abs(tr.t[k] - mid) < 0.2 * tr.movement_s
        assert speed[0] < 1e-9 and speed[-1] < 1e-9
        # every DOF moves (cp2001 cannot fit a DOF that returns to its start)
        assert np.all(np.abs(tr.y[-1] - tr.y[0]) >= D.MIN_DISPLACEMENT_RAD)


def test_dataset_files_round_trip(tmp_path, ds):
    npz, csvp = D.save_dataset(ds, tmp_path / "reach.npz")
    back = D.load_dataset(npz)
    assert back.joints == ds.joints and back.seed == ds.seed
    for a, b in zip(ds.trials, back.trials, strict=True):
        assert np.array_equal(a.y, b.y) and a.label_cm == b.label_cm and a.rep == b.rep
    header = csvp.read_text().splitlines()[0].split(",")
    assert header == ["trial", "target_index", "target_h_cm", "target_v_cm", "target_x_m",
                      "target_y_m", "target_z_m", "rep", "t_s", *DB.reach_joints("right")]
    n_rows = len(csvp.read_text().splitlines()) - 1
    assert n_rows == sum(len(tr.t) for tr in ds.trials)
    with pytest.raises(InputError, match="no such dataset file"):
        D.load_dataset(tmp_path / "missing.npz")


# ---------------------------------------------------------------- experiment
def test_fit_error_bound(res):
    # measured on this reduced set: mean 0.016, max 0.15 (full grid, seed 0: 0.015, 0.23)
    assert res.fit_nrmse.shape == (len(TARGETS) * 3, 4)
    assert res.fit_nrmse.mean() < 0.03
    assert res.fit_nrmse.max() < 0.3


def test_matrix_shapes(res):
    assert res.prediction.shape == (1, 25)
    assert np.isfinite(res.prediction[0, TARGETS]).all()
    assert np.isnan(np.delete(res.prediction[0], TARGETS)).all()
    assert res.correlation.shape == (25, 25)
    assert res.prediction_per_trial.shape == (1, len(TARGETS) * 3)


def test_correlation_symmetric_with_the_papers_diagonal(ds, res):
    G = res.correlation[np.ix_(TARGETS, TARGETS)]
    np.testing.assert_allclose(G, G.T, atol=1e-15)
    Ct = E.trial_correlations(res.policies)
    np.testing.assert_allclose(np.diag(Ct), 1.0, atol=1e-12)
    for i in TARGETS:
        idx = [k for k, tr in enumerate(ds.trials) if tr.target_index == i]
        pairs = [Ct[a, b] for a in idx for b in idx if a < b]
        # 3 x 3 pairs: three of a trial with itself (1) and each distinct pair twice
        assert res.correlation[i, i] == pytest.approx((3 + 2 * sum(pairs)) / 9, abs=1e-12)
        assert res.correlation[i, i] <= 1.0 + 1e-12


def test_own_goal_predicts_own_repetitions_better_than_far_targets(res):
    own = res.prediction[0, 12]
    far = res.prediction[0, [0, 24]]
    # measured: own 0.026, far corners 0.44 and 0.44
    assert np.all(own < 0.25 * far)
    # the repetition the policy was fitted to is reproduced closely (what is left is mostly the
    # velocity noise of the 12-bit recording; measured 0.014)
    k = next(n for n, tr in enumerate(res.ds.trials) if tr.target_index == 12 and tr.rep == 0)
    assert res.prediction_per_trial[0, k] < 0.03


def test_velocity_error_is_zero_for_a_perfect_prediction_and_scale_free(ds):
    tr = ds.trials[0]
    assert E.velocity_error(tr.t, tr.y, tr.y) == 0.0
    y2 = tr.y + 0.01 * np.sin(tr.t)[:, None]
    e = E.velocity_error(tr.t, tr.y, y2)
    assert E.velocity_error(tr.t, 3 * tr.y, 3 * y2) == pytest.approx(e, rel=1e-12)


def test_neighbours_classification_and_report_keys(res):
    nb = res.neighbours
    assert nb["n_sources"] == 1
    assert nb["prediction_error_vertical_over_horizontal"] > 0
    cls = res.classification
    assert 0.0 <= cls["accuracy"]["target"] <= cls["accuracy"]["exact_column"] <= 1.0
    rep = json.loads(json.dumps(build_report(res), default=float))
    for key in ("nrmse_mean", "nrmse_max"):
        assert key in rep["fit"]
    assert len(rep["prediction_error"]["targets"]) == 25
    assert len(rep["correlation"]["matrix"]) == 1 and len(rep["correlation"]["matrix"][0]) == 25
    for key in ("prediction_error_vertical_over_horizontal",
                "correlation_vertical_over_horizontal"):
        assert key in rep["neighbours"]
    assert "accuracy" in rep["classification"]


def test_physical_replay_reaches_the_target(robot):
    ds1 = D.make_dataset(0, targets=[12], robot=robot, fk_stride=0)
    pols = E.fit_all(ds1)
    ph = E.physical_replay(ds1, pols, E.Config(physical_duration_s=4.0))
    (row,) = ph["per_target"]
    assert row["target_cm"] == [0.0, 0.0]
    assert row["hand_final_error_m"] < 0.01
    assert row["tracking_rms_rad"] < 1e-3
    assert not row["diverged"]


# ---------------------------------------------------------------- CLI
def test_cli_dataset_and_errors(tmp_path, capsys):
    assert main(["dataset", "--out", str(tmp_path / "d.npz"), "--seed", "3"]) == 0
    assert (tmp_path / "d.npz").is_file() and (tmp_path / "d.csv").is_file()
    assert D.load_dataset(tmp_path / "d.npz").seed == 3
    assert main(["dataset", "--out", str(tmp_path / "e.npz"), "--seed", "-1"]) == 2
    assert "cpsim: error: --seed must be >= 0" in capsys.readouterr().err
    assert main(["reproduce", "--out", str(tmp_path / "r"), "--dataset",
                 str(tmp_path / "nope.npz")]) == 2
    assert "no such file" in capsys.readouterr().err


# ---------------------------------------------------------------- over seeds (issue 17)
def test_bootstrap_interval_brackets_the_median_and_narrows_with_more_seeds():
    from cpsim.reaching.stats import bootstrap_median_ci

    rng = np.random.default_rng(5)
    few, many = rng.normal(1.2, 0.3, 8), rng.normal(1.2, 0.3, 200)
    lo, hi = bootstrap_median_ci(few)
    assert lo <= np.median(few) <= hi and lo < hi
    lo2, hi2 = bootstrap_median_ci(many)
    assert hi2 - lo2 < 0.6 * (hi - lo)
    assert lo2 < 1.2 < hi2
    assert bootstrap_median_ci(few) == (lo, hi)  # fixed generator: reproducible


def test_sign_test_is_the_exact_binomial_tail():
    from cpsim.reaching.stats import sign_test_p

    assert sign_test_p(20, 20) == pytest.approx(2.0**-20)
    assert sign_test_p(0, 20) == 1.0
    assert sign_test_p(13, 20) == pytest.approx(sum(__import__("math").comb(20, i)
                                                    for i in range(13, 21)) / 2**20)


def _row(seed, pr, cr, cj, ct, cc):
    return {"seed": seed, "fit_nrmse_mean": 0.01, "fit_nrmse_max": 0.2,
            "prediction_error_vertical_over_horizontal": pr,
            "correlation_vertical_over_horizontal": cr,
            "correlation_per_joint_normalised_vertical_over_horizontal": cj,
            "classification_target": ct, "classification_column": cc,
            "chance_target": 0.04, "chance_column": 0.36}


def test_summarise_counts_each_finding_on_the_papers_side():
    from cpsim.reaching.stats import summarise

    rows = [_row(0, 0.5, 0.9, 1.2, 0.5, 0.7), _row(1, 1.1, 1.3, 1.1, 0.03, 0.3),
            _row(2, 0.4, 1.5, 0.95, 0.6, 0.8), _row(3, 0.6, 0.8, 1.3, 0.5, 0.7)]
    s = summarise(rows)
    assert s["n"] == 4 and s["seeds"] == [0, 1, 2, 3]
    assert "bootstrap" in s["method"]
    p = s["prediction_error_vertical_over_horizontal"]
    assert p["fraction_agreeing"] == 0.75 and p["n_agreeing"] == 3  # < 1 is the paper's side
    assert p["median"] == pytest.approx(0.55)
    assert p["ci95"][0] <= p["median"] <= p["ci95"][1]
    assert s["correlation_vertical_over_horizontal"]["fraction_agreeing"] == 0.5  # > 1
    assert s["correlation_per_joint_normalised_vertical_over_horizontal"]["n_agreeing"] == 3
    assert s["classification_target"]["fraction_agreeing"] == 0.75  # against chance 0.04
    assert s["classification_column"]["n_agreeing"] == 3  # 0.3 < chance 0.36


def test_seed_findings_and_report_over_seeds(tmp_path, res):
    from cpsim.reaching.figures import seed_plots
    from cpsim.reaching.report import over_seeds

    row = E.seed_findings(res.ds, res.policies, res.fit_nrmse, res.prediction, res.correlation,
                          res.classification, CFG)
    assert row["seed"] == 0
    assert row["correlation_vertical_over_horizontal"] == \
        res.neighbours["correlation_vertical_over_horizontal"]
    # the per-joint variant is a different number from the paper's formula
    assert row["correlation_per_joint_normalised_vertical_over_horizontal"] != \
        pytest.approx(row["correlation_vertical_over_horizontal"])
    G = E.per_joint_correlation_grid(res.ds, res.policies)
    present = np.isfinite(G)
    assert np.allclose(G[present], G.T[present]) and np.nanmax(np.abs(G)) <= 1.0 + 1e-12
    res.seeds = [dict(row, seed=1, correlation_vertical_over_horizontal=1.4)]
    try:
        over = over_seeds(res)
        assert over["n"] == 2 and over["seeds"] == [0, 1]
        paths = seed_plots(over, tmp_path)
        assert set(paths) >= {"seeds_prediction_error_vertical_over_horizontal",
                              "seeds_correlation_vertical_over_horizontal"}
        assert all(p.stat().st_size > 1000 for p in paths.values())
        rep = build_report(res)
        assert rep["over_seeds"]["n"] == 2
        for key in ("median", "ci95", "fraction_agreeing"):
            assert key in rep["over_seeds"]["correlation_vertical_over_horizontal"]
    finally:
        res.seeds = []


def test_cli_reproduce_rejects_bad_seed_counts(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path / "r"), "--seeds", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--seeds must be >= 1" in err
    assert not (tmp_path / "r").exists()
