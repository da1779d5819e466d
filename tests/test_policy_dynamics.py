"""Dynamics of both policy kinds against analytic facts of seed §2 (each test asserts numbers)."""

from __future__ import annotations

import numpy as np
import pytest

from cpsim.policy import fit, min_jerk
from cpsim.policy.cp2001 import critically_damped
from cpsim.policy.demo import bench_demo


@pytest.fixture(scope="module")
def demo():
    return bench_demo(4)


@pytest.fixture(scope="module")
def zero_start_demo():
    t = np.arange(201) / 100.0
    return t, min_jerk(t, [0.0, 0.0, 0.0], [0.7, -0.4, 1.1])


def test_critically_damped_with_zero_weights(demo):
    pol = fit(*demo)
    pol.weights = np.zeros_like(pol.weights)
    k = pol.time_scale
    ro = pol.rollout(dt=1e-3, duration=6.0)
    # alpha_v beta alpha_y = (alpha_v/2)^2 = 4: y'' + 2w y' + w^2 (y - g) = 0 with w = 2k
    y, yd, ydd = critically_damped(ro.t, pol.goal - pol.start, 2.0 * k)
    assert np.abs(ro.y - (pol.start + y)).max() < 1e-10
    assert np.abs(ro.yd - yd).max() < 1e-9
    assert np.abs(ro.ydd - ydd).max() < 1e-8
    # and by hand at one instant: t = 1/w, y = g (1 - 2/e)
    i = int(round(1.0 / (2.0 * k) / 1e-3))
    t1 = ro.t[i]
    g = pol.goal - pol.start
    w = 2.0 * k
    assert np.abs(ro.y[i] - pol.start - g * (1 - (1 + w * t1) * np.exp(-w * t1))).max() < 1e-10


def test_equilibrium_and_lyapunov(demo):
    pol = fit(*demo)
    k = pol.time_scale
    ro = pol.rollout(dt=1e-3, duration=40.0 / k)
    assert np.abs(ro.y[-1] - pol.goal).max() < 1e-9
    assert np.abs(ro.yd[-1]).max() < 1e-9
    assert np.abs(ro.r[-1] - 1.0).max() < 1e-12
    assert np.abs(ro.s[-1]).max() < 1e-12
    v = pol.state()  # online state untouched by rollout: still at its start
    assert np.all(v[:3] == 0.0) and np.all(v[3] == pol.s0) and pol.s0 == 15.0 / 16.0
    b = pol._P[5]
    for j in range(pol.n_dof):
        g = pol.goal[j] - pol.start[j]
        rt = g * (ro.r[:, j] - 1.0)
        s = ro.s[:, j]
        V = pol.lyapunov(rt, s, g)
        assert np.diff(V).max() <= 1e-12 * V[0]
        assert V[-1] < 1e-20 * max(V[0], 1.0) + 1e-20
        # eq. (11) (the gains cancel, V being built with the scaled ones) is <= 0 and is V'
        Vdot = -(rt**2) - 4 * g**2 / b * rt**2 * s**2 - (rt**2 - 2 * g**2 / b * s) ** 2
        assert Vdot.max() <= 0.0
        fd = np.gradient(V, ro.t)
        # central differences at dt = 1 ms, second order: 1e-3 of the peak rate
        assert np.abs(fd[5:-5] - Vdot[5:-5]).max() < 1e-3 * np.abs(Vdot).max()


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
def test_spatial_invariance_exact(zero_start_demo, kind):
    t, y = zero_start_demo
    pol = fit(t, y, kind=kind, method="lsq")
    base = pol.rollout(dt=1e-3)
    for c in (2.0, -0.5, 4.0):  # powers of two: the homeomorphism is exact bit for bit
        ro = pol.rollout(dt=1e-3, goal=c * pol.goal)
        np.testing.assert_array_equal(ro.y, c * base.y)
        np.testing.assert_array_equal(ro.yd, c * base.yd)
        np.testing.assert_array_equal(ro.ydd, c * base.ydd)
        np.testing.assert_array_equal(ro.r, base.r)  # r / g: r maps to c r
        np.testing.assert_array_equal(ro.s, base.s)
    ro = pol.rollout(dt=1e-3, goal=1.7 * pol.goal)  # any c: exact to rounding
    np.testing.assert_allclose(ro.y, 1.7 * base.y, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(ro.yd, 1.7 * base.yd, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(ro.s, base.s, rtol=0, atol=1e-15)


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
def test_temporal_scaling(demo, kind):
    pol = fit(*demo, kind=kind)
    k = pol.time_scale
    base = pol.rollout(dt=2e-3, duration=2.0)
    pol.time_scale = 2.0 * k
    fast = pol.rollout(dt=1e-3, duration=1.0)  # (2k)(dt/2) = k dt: the same discrete map
    np.testing.assert_allclose(fast.y, base.y, rtol=0, atol=1e-14)
    np.testing.assert_allclose(fast.yd, 2.0 * base.yd, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(fast.s, base.s, rtol=0, atol=1e-15)
    pol.time_scale = 1.5 * k  # any factor: the same path, 1.5 times faster (to RK4 accuracy)
    ref = pol.rollout(dt=2e-3 / 15, duration=2.0 / 1.5)
    np.testing.assert_allclose(ref.y[::10], base.y, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ref.yd[::10], 1.5 * base.yd, rtol=0, atol=1e-5)
    assert pol.rollout().t[-1] == pytest.approx(2.0 / 1.5, abs=1e-3)


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
def test_holding_halts_phase_and_it_resumes(demo, kind):
    pol = fit(*demo, kind=kind)
    dt = 1e-3
    free = pol.rollout(dt=dt, duration=2.0)
    pol.reset()
    for _ in range(600):
        pol.step(dt)
    r0, s0 = pol.phase()
    for _ in range(400):  # as Fig. 2: the actual position is held at the start, 0.6 s to 1.0 s
        pol.step(dt, y_actual=pol.start)
    r1, s1 = pol.phase()
    dr_free = free.r[1000] - free.r[600]
    ds_free = np.abs(free.s[1000] - free.s[600])
    # gradually halted: alpha_py pulls the plan back to y~, which shrinks the error that
    # stops r, so r and s slow to 10-40 % of their free progress over the hold
    assert np.all(r1 - r0 < 0.4 * dr_free)
    assert np.all(r1 - r0 >= 0)
    assert np.all(np.abs(s1 - s0) < 0.45 * ds_free)
    # with the plan-pulling term off, the error persists and r stops almost completely
    pol.reset()
    pol.alpha_py = 0.0
    for _ in range(600):
        pol.step(dt)
    r0, _ = pol.phase()
    for _ in range(400):
        pol.step(dt, y_actual=pol.start)
    r1, _ = pol.phase()
    assert np.all(r1 - r0 < 0.1 * dr_free)
    pol.alpha_py = 10.0
    # release: the plan follows again (y_actual = plan) and converges to the goal
    for _ in range(int(8.0 / dt)):
        y, yd, _ = pol.step(dt, y_actual=pol._views[0].copy())
    r2, s2 = pol.phase()
    assert np.all(r2 > 0.999)
    assert np.all(s2 < 1e-3)
    assert np.abs(y - pol.goal).max() < 1e-3 * np.abs(pol.goal - pol.start).max()


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
def test_integrator_convergence_order(demo, kind):
    # smooth hand-set weights (as Fig. 1): a fitted cp2001 with narrow basis makes f(s(t))
    # vary on a 0.3 ms scale while s rises, which no step of 1 ms resolves
    pol = fit(*demo, kind=kind, method="lsq", width=1.5)
    pol.weights = 0.5 * np.cos(np.linspace(0, 3, pol.n_basis))[None, :] * np.array(
        [1.0, -1.0, 0.5, 2.0])[:, None]
    T = 1.6
    ref = pol.rollout(dt=1.25e-4, duration=T, integrator="rk4")

    def slope(dts, integ):
        e = []
        for dt in dts:
            ro = pol.rollout(dt=dt, duration=T, integrator=integ)
            e.append(np.abs(ro.y - ref.y[:: int(round(dt / 1.25e-4))]).max())
        return np.polyfit(np.log(dts), np.log(e), 1)[0]

    assert 0.9 < slope([4e-3, 2e-3, 1e-3, 5e-4], "euler") < 1.1
    # steps no longer than cp2001's sub-step limit (~5 ms here): a longer dt is split
    rk4_dts = [4e-3, 2e-3, 1e-3, 5e-4] if kind == "cp2001" else [1.6e-2, 8e-3, 4e-3, 2e-3]
    assert 3.6 < slope(rk4_dts, "rk4") < 5.0


def test_first_euler_step_uses_phase_at_t(demo):
    pol = fit(*demo, form="paper")  # s starts at 0
    pol.integrator = "euler"
    pol.reset()
    dt = 1e-3
    a_v, _, a_r, a_s, beta, b = pol._P[:6]
    g = pol.goal - pol.start
    y, yd, _ = pol.step(dt)
    st = pol.state()
    np.testing.assert_array_equal(st[0], dt * (a_v * (beta * g)))  # v from v' at t = 0
    np.testing.assert_array_equal(st[1], 0.0)  # y' = 0 at t = 0 since v = 0
    np.testing.assert_array_equal(st[2], dt * a_r)
    np.testing.assert_array_equal(st[3], dt * (a_s * b))  # s' at s = 0, r = 0, not at t + dt
    np.testing.assert_array_equal(y, pol.start)


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_numba_kernel_matches_numpy_twin(demo, kind, integrator):
    a = fit(*demo, kind=kind, integrator=integrator)
    b = fit(*demo, kind=kind, integrator=integrator, backend="numpy")
    np.testing.assert_allclose(a.weights, b.weights, rtol=1e-12, atol=1e-12)
    ra, rb = a.rollout(duration=1.0), b.rollout(duration=1.0)
    for name in ("y", "yd", "ydd", "r", "s"):
        x, z = getattr(ra, name), getattr(rb, name)
        assert np.abs(x - z).max() <= 1e-12 * max(1.0, np.abs(z).max()), name
    a.reset()
    b.reset()
    ya = a.start + 0.02
    for i in range(800):
        arg = ya if 200 <= i < 500 else None
        oa = a.step(1e-3, arg)
        ob = b.step(1e-3, arg)
    for x, z in zip(oa, ob, strict=True):
        assert np.abs(x - z).max() <= 1e-12 * max(1.0, np.abs(z).max())
    for x, z in zip(a.phase(), b.phase(), strict=True):
        assert np.abs(x - z).max() <= 1e-13


def test_step_matches_rollout_and_returns_views(demo):
    pol = fit(*demo)
    ro = pol.rollout(dt=1e-3, duration=0.5)
    pol.reset()
    for _ in range(500):
        y, yd, ydd = pol.step(1e-3)
    np.testing.assert_array_equal(y, ro.y[500])
    np.testing.assert_array_equal(yd, ro.yd[500])
    y2, _, _ = pol.step(1e-3)
    assert y2 is y  # views into the internal buffer: the caller copies


def test_goal_change_mid_movement(demo):
    pol = fit(*demo)
    pol.reset()
    for _ in range(500):
        pol.step(1e-3)
    r_before, _ = pol.phase()
    new = pol.goal + 0.3
    pol.set_goal(new)
    r_after, _ = pol.phase()
    np.testing.assert_array_equal(r_before, r_after)  # timing continues
    for _ in range(int(10.0 / 1e-3)):
        y, _, _ = pol.step(1e-3)
    assert np.abs(y - new).max() < 1e-6


def test_step_accepts_any_array_like_y_actual(demo):
    pol = fit(*demo)
    outs = []
    for ya in (pol.start + 0.1, list(pol.start + 0.1), np.repeat(pol.start + 0.1, 2)[::2]):
        pol.reset()
        for _ in range(50):
            y, yd, ydd = pol.step(1e-3, y_actual=ya)
        outs.append(np.concatenate([y, yd, ydd]))
    np.testing.assert_array_equal(outs[0], outs[1])
    np.testing.assert_array_equal(outs[0], outs[2])
