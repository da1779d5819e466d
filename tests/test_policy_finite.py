"""Finite policies everywhere: the compiled basis equals its numpy twin for every phase, and
coarse steps integrate the same plan (issue [I] item 3)."""

from __future__ import annotations

import numpy as np
import pytest

from cpsim.errors import ScenarioError
from cpsim.policy import fit
from cpsim.policy import kernels as K
from cpsim.policy.demo import bench_demo
from cpsim.scenario import load_scenario


@pytest.fixture(scope="module")
def demo():
    return bench_demo(4)


def _compiled_basis(pol, s):
    """f, df of DOF 0 at each phase in s, through both compiled paths: one DOF per call (the
    shared-phase slot of _fill_slot) and all phases at once as distinct DOFs (_basis_dofs)."""
    W1 = np.ascontiguousarray(pol.weights_[:1])
    P = pol._P
    code = pol._kind_code
    row = K.R_S if code == 0 else K.R_RHO
    f1, df1 = np.empty(len(s)), np.empty(len(s))
    Q = K.new_cache(pol.n_basis)
    for i, si in enumerate(s):
        S = np.zeros((K.N_ROWS, 1))
        S[row] = si
        K.outputs_numba(code, S, W1, pol._CH, Q, P, np.zeros(1), 0)
        f1[i], df1[i] = S[K.R_F, 0], S[K.R_DF, 0]
    S = np.zeros((K.N_ROWS, len(s)))
    S[row] = s
    Wn = np.ascontiguousarray(np.repeat(W1, len(s), axis=0))
    K.outputs_numba(code, S, Wn, pol._CH, K.new_cache(pol.n_basis), P, np.zeros(len(s)), 0)
    return (f1, df1), (S[K.R_F].copy(), S[K.R_DF].copy())


def _policies(demo):
    pols = {f"{kind} {form}": fit(*demo, kind=kind, form=form)
            for kind in ("cp2001", "dmp") for form in ("smooth", "paper")}
    # strongly unequal widths (a factor 30 between neighbours) and weights of both signs
    rough = fit(*demo)
    rough.widths = rough.widths * np.where(np.arange(rough.n_basis) % 2, 0.1, 3.0)
    rough.__post_init__()
    pols["cp2001, alternating widths"] = rough
    return pols


def test_compiled_basis_equals_numpy_twin_and_is_finite_for_s_in_0_2(demo):
    s = np.linspace(0.0, 2.0, 2001)
    for name, pol in _policies(demo).items():
        w = pol.weights_[:1]
        f_np, df_np = K.basis_numpy(s, np.repeat(w, len(s), axis=0), pol._CH)
        scale = max(1.0, np.abs(w).max())
        for f, df in _compiled_basis(pol, s):
            assert np.all(np.isfinite(f)) and np.all(np.isfinite(df)), name
            assert np.abs(f - f_np).max() <= 1e-14 * scale, name
            assert np.abs(df - df_np).max() <= 1e-12 * scale * max(1.0, np.abs(df_np).max()), name


def test_the_basis_past_the_last_centre_was_nan_and_is_now_the_numpy_value(demo):
    # the value of issue [I]: at s = 1.22 the local search of the smallest exponent skipped
    # the whole range (NaN); numpy gives 0.25 for this demo's DOF 0 (the basis of then)
    pol = fit(*demo, form="paper")
    (f, _), (fd, _) = _compiled_basis(pol, np.array([1.22]))
    f_np, _ = K.basis_numpy(np.array([1.22]), pol.weights_[:1], pol._CH)
    assert abs(f_np[0] - 0.2499) < 1e-3
    assert abs(f[0] - f_np[0]) < 1e-14 and abs(fd[0] - f_np[0]) < 1e-14


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
@pytest.mark.parametrize("time_scale", [1.0, 3.0])
def test_coarse_steps_are_finite_agree_across_backends_and_follow_the_fine_plan(
        demo, kind, time_scale):
    a = fit(*demo, kind=kind)
    b = fit(*demo, kind=kind, backend="numpy")
    for p in (a, b):
        p.time_scale = p.time_scale * time_scale
    T = 2.4 if time_scale == 1.0 else 1.6
    fine = a.rollout(dt=5e-4, duration=T)
    span = np.abs(a.goal - a.start).max()
    for dt in (1e-3, 1e-2, 2e-2, 4e-2):
        ra, rb = a.rollout(dt=dt, duration=T), b.rollout(dt=dt, duration=T)
        for name in ("y", "yd", "ydd", "r", "s"):
            x, z = getattr(ra, name), getattr(rb, name)
            assert np.all(np.isfinite(x)) and np.all(np.isfinite(z)), (dt, name)
            assert np.abs(x - z).max() <= 1e-12 * max(1.0, np.abs(z).max()), (dt, name)
        # the same plan, sampled coarsely (dmp's narrow bases cost it about 0.2 % at 40 ms)
        err = np.abs(ra.y - fine.y[:: int(round(dt / 5e-4))]).max()
        assert err < 1e-2 * span, (dt, err)
        # online and coupled, with the arm held off the plan
        a.reset()
        b.reset()
        for i in range(int(T / dt)):
            ya = a.start + 0.05 * np.sin(i * dt * 3.0)
            oa, ob = a.step(dt, ya), b.step(dt, ya)
        for x, z in zip(oa, ob, strict=True):
            assert np.all(np.isfinite(x))
            assert np.abs(x - z).max() <= 1e-12 * max(1.0, np.abs(z).max()), dt


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
def test_a_long_step_is_exactly_its_equal_sub_steps(demo, kind):
    a, b = fit(*demo, kind=kind), fit(*demo, kind=kind)
    dt = 0.04
    n = K.n_substeps(a._kind_code, a._P, dt, 0)
    assert n > 1 if kind == "cp2001" else n >= 1
    for _ in range(30):
        oa = a.step(dt)
        for _ in range(n):
            ob = b.step(dt / n)
        for x, z in zip(oa, ob, strict=True):
            np.testing.assert_array_equal(x, z)
    # at 1 ms every shipped policy takes one step: the 1 kHz runs are unchanged
    assert K.n_substeps(a._kind_code, a._P, 1e-3, 1) == 1


def test_a_control_rate_the_servo_cannot_follow_is_refused_at_load():
    with pytest.raises(ScenarioError) as e:
        load_scenario("reach", {"run.control_hz": 25})
    msg = str(e.value)
    assert "\n" not in msg
    assert "run.control_hz: got 25" in msg and ">= 50 Hz" in msg and "omega_n = 50" in msg
    load_scenario("reach", {"run.control_hz": 50, "policy.time_scale": 2})
    load_scenario("reach", {"run.control_hz": 25, "control.omega_n": 25})
