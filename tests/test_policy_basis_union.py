"""The distinct-phase basis across DOFs (_basis_dofs_union): bit for bit the DOF-by-DOF values,
and long coupled rollouts equal to main's before it (issue [O], the 30-DOF coupled step)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cpsim.policy import fit
from cpsim.policy import kernels as K
from cpsim.policy.demo import bench_demo

#: Plans of coupled_rollouts() on main at 37dc12d (before the union path), every 250th step:
#: ``{f"{n}_{kind}_{integrator}": (12, 3, n)}`` of (y, yd, ydd).
MAIN_PLANS = Path(__file__).parent / "fixtures" / "coupled_plans_main.npz"
N_STEPS, EVERY = 3000, 250


def coupled_rollouts(n, kind, integrator):
    """(N_STEPS, 3, n) plans of a coupled run: actual position held at the start for 0.4 s (each
    DOF's phase slowed differently), then lagging the plan by one step with a perturbation."""
    pol = fit(*bench_demo(n), kind=kind)
    pol.integrator = integrator
    pol.reset()
    j = np.arange(n)
    out = np.empty((N_STEPS, 3, n))
    prev = pol.start.copy()
    for k in range(N_STEPS):
        ya = pol.start.copy() if k < 400 else prev + 0.03 * np.sin(0.01 * k * (1 + 0.1 * j) + j)
        out[k] = pol.step(1e-3, ya)
        prev = out[k, 0].copy()
    return out


@pytest.mark.parametrize("n", [4, 14, 30])
@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_long_coupled_rollouts_equal_mains(n, kind, integrator):
    ref = np.load(MAIN_PLANS)[f"{n}_{kind}_{integrator}"]
    got = coupled_rollouts(n, kind, integrator)[EVERY - 1::EVERY]
    # relative to each output's and DOF's peak over the run (elementwise would divide by the
    # zero crossings of yd and ydd); bit for bit on this machine, 1e-15 is the bound
    scale = np.abs(ref).max(axis=0, keepdims=True)
    assert float((np.abs(got - ref) / scale).max()) <= 1e-15


def _coupled_phases(n, kind):
    """Phases of every DOF along a coupled run, and the policy."""
    pol = fit(*bench_demo(n), kind=kind)
    pol.reset()
    row = K.R_S if kind == "cp2001" else K.R_RHO
    ph = []
    for k in range(1500):
        pol.step(1e-3, pol.start)
        if k % 10 == 9:
            ph.append(pol._S[row].copy())
    return pol, np.array(ph)


def _each(ph, W, CH, with_df):
    """The DOF-by-DOF values, one DOF per call (below UNION_MIN_DOFS)."""
    N = CH.shape[1]
    F, DF = np.empty(len(ph)), np.empty(len(ph))
    for j in range(len(ph)):
        f1, df1 = np.empty(1), np.empty(1)
        K._basis_dofs(ph[j:j + 1], W[j:j + 1], CH, np.empty(N + 2), with_df, f1, df1)
        F[j], DF[j] = f1[0], df1[0]
    return F, DF


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
def test_the_union_path_runs_on_coupled_phases_and_equals_each_dof_alone(kind):
    pol, phases = _coupled_phases(30, kind)
    W, CH = pol.weights_, pol._CH
    N = CH.shape[1]
    for ph in phases:
        for with_df in (False, True):
            F, DF = np.full(30, np.nan), np.full(30, np.nan)
            assert K._basis_dofs_union(ph, W, CH, np.empty(30 * (N + 2)), with_df, F, DF)
            ref_f, ref_df = _each(ph, W, CH, with_df)
            np.testing.assert_array_equal(F, ref_f)
            if with_df:
                np.testing.assert_array_equal(DF, ref_df)


def test_close_phases_on_any_table_equal_each_dof_alone():
    # random tables (few and many centres, repeated centres, equal and very unequal widths,
    # widths like a fit's: about the spacing) and phases close together or far apart, in and
    # outside the centres: whichever path _basis_dofs takes, the values are the DOF-by-DOF
    # ones; on the tables like a fit's, the union path must take most
    rng = np.random.default_rng(2)
    took = tried = 0
    for trial in range(400):
        fitlike = trial % 5 < 3
        N = int(rng.integers(10, 40) if fitlike else rng.integers(3, 40))
        c = np.sort(rng.random(N) if trial % 2 else np.round(rng.random(N), 1))
        if fitlike:
            w = (0.5 + rng.random(N)) / N
        else:
            w = (rng.random(N) * 0.3 + 0.005) if trial % 3 else np.full(N, 0.05)
        CH = K.basis_table(c, w)
        n = int(rng.integers(8, 40))
        spread = [1e-6, 1e-3, 0.05, 0.5][trial % 4]
        ph = rng.random() * 1.4 - 0.2 + spread * rng.random(n)
        W = rng.normal(size=(n, N))
        for with_df in (False, True):
            F, DF = np.empty(n), np.empty(n)
            K._basis_dofs(ph, W, CH, np.empty(n * (N + 2)), with_df, F, DF)
            ref_f, ref_df = _each(ph, W, CH, with_df)
            np.testing.assert_array_equal(F, ref_f)
            if with_df:
                np.testing.assert_array_equal(DF, ref_df)
        if fitlike and spread < 0.5:
            tried += 1
            took += K._basis_dofs_union(ph, W, CH, np.empty(n * (N + 2)), True, F, DF)
    assert took > 0.8 * tried, (took, tried)


def test_the_union_path_gives_up_on_phases_it_cannot_bound():
    pol, phases = _coupled_phases(30, "cp2001")
    W, CH = pol.weights_, pol._CH
    N = CH.shape[1]
    for bad in (np.nan, np.inf, -np.inf, 1e200):
        ph = phases[-1].copy()
        ph[7] = bad
        F, DF = np.full(30, 7.0), np.full(30, 7.0)
        assert not K._basis_dofs_union(ph, W, CH, np.empty(30 * (N + 2)), True, F, DF)
        assert np.all(F == 7.0) and np.all(DF == 7.0)  # nothing written
        K._basis_dofs(ph, W, CH, np.empty(30 * (N + 2)), True, F, DF)
        ref_f, ref_df = _each(ph, W, CH, True)
        np.testing.assert_array_equal(F, ref_f)
        np.testing.assert_array_equal(DF, ref_df)
