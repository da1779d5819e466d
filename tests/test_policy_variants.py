"""The compiled variants of the policy step: one per (kind, coupled), picked in Python.

Each variant compiles one kind and one coupling alone (a first run compiles only those it
uses), so a variant picked for the wrong kind or coupling, or one whose constants leak into
another, would still run: these check each against the pure-numpy twin, which takes kind and
coupled as plain arguments, on the paths a step has (shared and distinct phases, sub-steps, the
avoid term, both integrators).
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from cpsim import controller
from cpsim.policy import fit
from cpsim.policy import kernels as K
from cpsim.policy.demo import bench_demo
from cpsim.sim import tick_kernels


def _rel_error(a, b):
    """Largest |a - b| over max(1, |b|)."""
    return float(np.abs(a - b).max()) / max(1.0, float(np.abs(b).max()))


def _close(a, b, what):
    assert _rel_error(a, b) <= 1e-12, what


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
@pytest.mark.parametrize("coupled", [0, 1])
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("n_dof", [5, K.UNION_MIN_DOFS + 1])  # the narrow and the wide variant
def test_each_step_variant_is_its_kind_and_coupling(kind, coupled, integrator, n_dof):
    pol = fit(*bench_demo(n_dof), kind=kind, integrator=integrator)
    code, S, W, CH, Q, P = pol._args
    fn = K.step_kernel(code, coupled, n_dof)
    wide = n_dof >= K.UNION_MIN_DOFS
    assert fn is K._STEPS[code, coupled, int(wide)] and pol._coupled is K._STEPS[code, 1, wide]
    assert fn.py_func.__name__ == (f"step_{kind}_{'coupled' if coupled else 'free'}"
                                   f"{'' if wide else '_narrow'}")
    Sn, Qn = S.copy(), K.new_cache(pol.n_basis, pol.n_dof)
    rng = np.random.default_rng(3)
    for k in range(120):
        # the actual position off the plan (distinct phases once coupled), an avoid term on one
        # DOF for a while, and a coarse dt now and then (sub-steps)
        ya = S[K.R_OY] + 0.03 * rng.standard_normal(pol.n_dof)
        u = 0.2 if 30 <= k < 60 else 0.0
        S[K.R_U, 1] = Sn[K.R_U, 1] = u
        dt = 0.06 if k % 25 == 3 else 1e-3
        assert fn(S, W, CH, Q, P, dt, ya, pol._m) == 0
        K.step_numpy(code, Sn, W, CH, Qn, P, dt, ya, coupled, pol._m)
        for r in (K.R_V, K.R_Y, K.R_RHO, K.R_S, K.R_OY, K.R_OYD, K.R_OYDD):
            _close(S[r], Sn[r], (k, r))
    # the coupling moved the phases apart, or not at all when free
    assert (np.ptp(S[K.R_RHO]) > 0) == bool(coupled)


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
@pytest.mark.parametrize("n_dof", [3, K.UNION_MIN_DOFS + 1])  # the narrow and the wide stepper
def test_the_rollout_variant_is_its_kind(kind, n_dof):
    pol = fit(*bench_demo(n_dof), kind=kind)
    ref = fit(*bench_demo(n_dof), kind=kind, backend="numpy")
    ref.weights = pol.weights
    a, b = pol.rollout(dt=0.02), ref.rollout(dt=0.02)
    errors = {name: _rel_error(getattr(a, name), getattr(b, name))
              for name in ("y", "yd", "ydd", "r", "s")}
    assert max(errors.values()) <= 1e-12, errors
    # the plan moved (a rollout of the other kind, or one that never stepped, would differ)
    assert np.ptp(a.y[:, 0]) > 1e-3 and len(a.t) > 10


def test_every_tick_variant_is_tied_to_the_sources_it_compiles_in():
    # an edit of the policy kernels or the controller's rows must make every cached tick
    # kernel stale, not only one of them (numba keys a cache on the function's own file)
    stamp = tuple((os.stat(m.__file__).st_mtime, os.stat(m.__file__).st_size)
                  for m in (tick_kernels, K, controller))
    variants = list(tick_kernels._TICK_SENSE_PLAN.values())
    assert len(variants) == 4 and len({v.py_func.__name__ for v in variants}) == 4
    for disp in [*variants, tick_kernels.tick_act]:
        assert disp._cache._cache_file._source_stamp == stamp, disp.py_func.__name__


_COMPILES_SNIPPET = """
import json
from numba.core import event
names = []
class Names(event.Listener):
    def on_start(self, ev):
        names.append(ev.data["dispatcher"].py_func.__qualname__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Names())
from cpsim.policy import fit
from cpsim.policy.demo import bench_demo
pol = fit(*bench_demo(3), kind="dmp")
pol.rollout(duration=0.05)
pol.step(1e-3)
pol.step(1e-3, pol.start)
print(json.dumps(names))
"""


def test_a_warm_cache_compiles_no_variant_again(tmp_path):
    # each variant is a closure, whose cache entry numba keys on its variables' pickles: one
    # over a value whose pickle changes per process (a dispatcher) would compile every run
    import json
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    runs = [json.loads(subprocess.run([sys.executable, "-c", _COMPILES_SNIPPET], env=env,
                                      check=True, capture_output=True, text=True,
                                      timeout=600).stdout.splitlines()[-1]) for _ in range(2)]
    # (3 DOFs: the narrow variants, and the basis helpers they call, rebound under own names)
    assert {"rollout_dmp", "step_dmp_free_narrow", "step_dmp_coupled_narrow",
            "outputs_dmp_narrow", "_step_dmp_all_narrow", "_basis_dofs_narrow"} <= set(runs[0])
    assert "_basis_dofs_union" not in runs[0]  # narrow: the union path is not compiled
    assert not [n for n in runs[1] if not n.startswith(("ol_", "impl"))], runs[1]
