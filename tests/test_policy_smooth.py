"""Smooth plans (issue [I] item 6): the planned acceleration stays within 2x the demo's peak
acceleration for both kinds; the paper's form is kept, with the values it had."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from cpsim.errors import FitWarning
from cpsim.policy import fit, load_policy, min_jerk
from cpsim.policy.demo import bench_demo

#: The bound of the issue: plan / demo peak acceleration, per DOF.
RATIO = 2.0
#: Peak |y''| of a minimum-jerk movement of amplitude g over T: 10 sqrt(3) / 3 g / T^2.
MIN_JERK_PEAK = 10.0 * np.sqrt(3.0) / 3.0


def _acc(t, y):
    return np.gradient(np.gradient(y, t, axis=0, edge_order=2), t, axis=0, edge_order=2)


def plan_peak_acc(pol, t, start=None, goal=None):
    """Peak |planned acceleration| per DOF over the demo's duration, 1 ms steps."""
    ro = pol.rollout(dt=1e-3, duration=float(t[-1] - t[0]), start=start, goal=goal)
    return np.abs(ro.ydd).max(axis=0)


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
@pytest.mark.parametrize("duration", [0.3, 1.0, 2.0, 5.0])
def test_min_jerk_demos_plan_within_2x_their_peak_acceleration(kind, duration):
    t = np.arange(0.0, duration + 1e-9, 0.01)
    start = np.array([0.1, -0.2, 0.0, 1.0])
    goal = start + np.array([0.05, -1.0, 2.5, 0.3])  # amplitudes over 50x
    pol = fit(t, min_jerk(t, start, goal), kind=kind)
    ratio = plan_peak_acc(pol, t) / (MIN_JERK_PEAK * np.abs(goal - start) / duration**2)
    assert ratio.max() <= RATIO, ratio
    # not flattened either: the plan does accelerate like the demo
    assert ratio.min() >= 0.8, ratio
    # the paper's form is the one that spikes (cp2001: 4-9x at onset; dmp ~1.6x either way)
    paper = fit(t, min_jerk(t, start, goal), kind=kind, form="paper")
    r_paper = plan_peak_acc(paper, t) / (MIN_JERK_PEAK * np.abs(goal - start) / duration**2)
    if kind == "cp2001":
        assert r_paper.min() > 4.0, r_paper


@pytest.fixture(scope="module")
def reaches():
    from cpsim.reaching.dataset import make_dataset

    return make_dataset(0, fk_stride=0)


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
def test_all_75_reaches_plan_within_2x_the_demo_peak_acceleration(reaches, kind):
    # the reference is the movement recorded (y_true, before sensor noise and quantisation):
    # double differences of the 12-bit recording itself read 2-4x higher, a bound too easy
    assert len(reaches.trials) == 75
    worst = []
    for tr in reaches.trials:
        with warnings.catch_warnings():  # cp2001's out-and-back elbows warn (tested elsewhere)
            warnings.simplefilter("ignore", FitWarning)
            pol = fit(tr.t, tr.y, kind=kind)
        worst.append((plan_peak_acc(pol, tr.t) / np.abs(_acc(tr.t, tr.y_true)).max(axis=0)).max())
    assert max(worst) <= RATIO, (int(np.argmax(worst)), max(worst))


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
def test_reach_human_demo_plans_within_2x(kind):
    from cpsim.reaching.dataset import demo_for_target

    t, y, _ = demo_for_target((0.0, 0.0), seed=0)
    _, y_true, _ = demo_for_target((0.0, 0.0), seed=0, recorded=False)
    ratio = plan_peak_acc(fit(t, y, kind=kind), t) / np.abs(_acc(t, y_true)).max(axis=0)
    assert ratio.max() <= RATIO, ratio
    if kind == "cp2001":  # the elbow: 15.5 rad/s^2 in the paper's form (8.5 in the demo)
        paper = plan_peak_acc(fit(t, y, form="paper"), t) / np.abs(_acc(t, y_true)).max(axis=0)
        assert paper.max() > 3.0, paper


def test_paper_form_gives_the_values_of_before():
    # measured on the commit before the smooth form existed (1d89a48): fit and rollout of
    # the benchmark demo, every digit
    d = bench_demo(4)
    old = {"cp2001": (59.06379272023129, -0.010378432545650462, -1.0300441175947475,
                      12.042198243147485),
           "dmp": (16662.09422072342, -0.013481452884589393, -1.0304281824196606,
                   2.322497605890689)}
    for kind, ref in old.items():
        p = fit(*d, kind=kind, form="paper")
        ro = p.rollout(dt=1e-3, duration=2.0)
        got = (float(np.abs(p.weights).sum()), float(ro.y[500, 0]), float(ro.y[1500, 3]),
               float(np.abs(ro.ydd).max()))
        assert got == ref, kind
        assert fit(*d, kind=kind).form == "smooth"


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
def test_form_is_saved_and_a_file_without_it_is_the_paper_form(tmp_path, kind):
    d = bench_demo(3)
    for form in ("smooth", "paper"):
        p = fit(*d, kind=kind, form=form)
        p.save(tmp_path / "p.json")
        q = load_policy(tmp_path / "p.json")
        assert q.form == form
        np.testing.assert_array_equal(q.rollout().y, p.rollout().y)
    data = json.loads((tmp_path / "p.json").read_text())
    del data["form"]
    (tmp_path / "old.json").write_text(json.dumps(data))
    q = load_policy(tmp_path / "old.json")
    assert q.form == "paper"
    np.testing.assert_array_equal(q.rollout().y, p.rollout().y)
    data["form"] = "smoothest"
    (tmp_path / "bad.json").write_text(json.dumps(data))
    from cpsim.errors import PolicyFileError

    with pytest.raises(PolicyFileError, match="form must be one of"):
        load_policy(tmp_path / "bad.json")


def test_cp2001_smooth_phase_starts_on_its_decaying_branch():
    pol = fit(*bench_demo(2))
    _, s = pol.analytic_phase(np.linspace(0.0, 3.0, 301))
    assert s[0] == pol.s0 == 15.0 / 16.0
    assert np.all(np.diff(s) < 0)  # never rises: no sweep of the bases at onset
    pol.reset()
    assert np.all(pol.phase()[1] == pol.s0)
    paper = fit(*bench_demo(2), form="paper")
    _, sp = paper.analytic_phase(np.linspace(0.0, 3.0, 301))
    assert sp[0] == 0.0 and sp.max() > 0.9
