"""Learning from a demonstration: agreement of RLS / LWR / LSQ and reproduction bounds."""

from __future__ import annotations

import numpy as np
import pytest

from cpsim.policy import basis, fit, min_jerk
from cpsim.policy.demo import bench_demo
from cpsim.policy.validate import reach_time

#: Reproduction bounds of the issue (RMS / range, worst DOF).
BOUND = {"cp2001": 0.005, "dmp": 0.001}


def repro_error(pol, t, y, dt=1e-3):
    ro = pol.rollout(dt=dt, duration=t[-1] - t[0])
    idx = np.round((t - t[0]) / dt).astype(int)
    e = ro.y[idx] - y
    return float((np.sqrt((e**2).mean(axis=0)) / (y.max(axis=0) - y.min(axis=0))).max())


@pytest.fixture(scope="module")
def demo():
    return bench_demo(4)


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
def test_rls_lambda_one_equals_batch_lwr(demo, kind):
    a = fit(*demo, kind=kind, method="rls", lam=1.0)
    b = fit(*demo, kind=kind, method="lwr")
    scale = np.abs(b.weights).max()
    assert np.abs(a.weights - b.weights).max() <= 1e-8 * scale
    a = fit(*demo, kind=kind, method="rls", lam=1.0, backend="numpy")
    assert np.abs(a.weights - b.weights).max() <= 1e-8 * scale


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
@pytest.mark.parametrize("method", ["rls", "lwr", "lsq"])
def test_min_jerk_reproduction_within_bounds(demo, kind, method):
    err = repro_error(fit(*demo, kind=kind, method=method), *demo)
    assert err <= BOUND[kind], f"{kind}/{method}: {100 * err:.3f} % > {100 * BOUND[kind]} %"


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
@pytest.mark.parametrize("rate", [50.0, 100.0, 500.0])
def test_any_sampling_rate(kind, rate):
    t = np.arange(int(2.0 * rate) + 1) / rate
    y = min_jerk(t, [0.1, -0.3], [0.9, 0.5])
    pol = fit(t, y, kind=kind, method="lsq")
    assert repro_error(pol, t, y) <= BOUND[kind]
    ref = fit(*bench_demo(4), kind=kind, method="lsq")
    assert pol.time_scale == pytest.approx(ref.time_scale, rel=0.03)


def test_forgetting_factor_still_fits(demo):
    pol = fit(*demo, method="rls", lam=0.995)
    assert repro_error(pol, *demo) < 0.02
    assert not np.allclose(pol.weights, fit(*demo, method="lwr").weights)


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
def test_new_goals_are_reached(demo, kind):
    pol = fit(*demo, kind=kind)
    rng = np.random.default_rng(3)
    for _ in range(3):
        goal = pol.goal + rng.uniform(-0.5, 0.5, pol.n_dof)
        start = pol.start + rng.uniform(-0.2, 0.2, pol.n_dof)
        ro = pol.rollout(dt=1e-3, duration=3 * pol.duration, goal=goal, start=start)
        np.testing.assert_array_equal(ro.y[0], start)
        assert np.abs(ro.y[-1] - goal).max() < 1e-3 * np.abs(goal - start).max()
        assert np.abs(ro.yd[-1]).max() < 1e-2


def test_w1_held_at_zero_and_alpha_inf(demo):
    for method in ("rls", "lwr", "lsq"):
        pol = fit(*demo, method=method)
        assert np.all(pol.weights[:, 0] == 0.0)
        assert np.abs(pol.weights[:, 1:]).max() > 0.0


def test_time_scale_puts_phase_at_last_centre_at_reach(demo):
    t, y = demo
    pol = fit(t, y)
    t_reach = reach_time(t, y, 0.01)
    _, s = pol.analytic_phase(np.array([t_reach]))
    assert s[0] == pytest.approx(0.2, abs=1e-9)
    ro = pol.rollout(dt=1e-4, duration=t_reach)
    assert ro.s[-1, 0] == pytest.approx(0.2, abs=1e-6)  # the integrated phase agrees


def test_centres_equally_spaced_in_time():
    c, sig = basis.cp2001_basis(25, 1.6, 5.0, 15.0)
    assert c[0] == 0.2 and c[-1] == pytest.approx(0.92, abs=1e-12)
    times = np.array([basis.cp2001_decay_time(x, 1.6, 5.0, 15.0) for x in c])
    gaps = np.diff(times)
    assert np.all(gaps < 0)  # larger s earlier on the decay
    assert np.ptp(gaps) < 1e-6 * np.abs(gaps).mean()
    assert np.all(sig > 0)
    _, s, _ = basis.cp2001_phase_table(1.6, 5.0, 15.0)
    assert 0.92 < s.max() < 15.0 / 16.0  # the peak of s lies above c_N, below b / (1 + b)


def test_dmp_represents_a_dof_returning_to_start():
    t = np.arange(201) / 100.0
    u = t / t[-1]
    y = np.stack([0.3 + 0.8 * (10 * u**3 - 15 * u**4 + 6 * u**5),
                  -0.2 + 0.6 * np.sin(np.pi * u) ** 2], axis=1)  # DOF 1 goes out and back
    pol = fit(t, y, kind="dmp", method="lsq")
    assert pol.amplitude_fixed.tolist() == [False, True]
    assert repro_error(pol, t, y) < 0.005
    ro = pol.rollout(duration=8.0)
    assert abs(ro.y[-1, 1] - y[0, 1]) < 1e-3
