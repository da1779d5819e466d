"""A sweep worker's cache (cpsim.sim.cache): cached runs are bit-identical to fresh ones.

Each cached run is compared with a fresh ``cpsim.sim.run`` of the same scenario and seed: every
log array, every metric and the metadata (but its wall-clock times). The runs of one cache are
ordered so that a reused piece carrying the previous run's state would show: a torque scale
written into the model, an obstacle left solid, a held hand, a seeded human demo, the coupling.
"""

from __future__ import annotations

import numpy as np
import pytest

from cpsim.errors import ScenarioError
from cpsim.scenario import load_scenario
from cpsim.sim import load_log, run
from cpsim.sim.cache import RunCache, policy_copy, robot_copy, run_cached
from cpsim.sim.metrics import path_deviation
from cpsim.sweep import sweep_from_dict
from cpsim.sweep.execute import run_one
from cpsim.sweep.plan import expand


def _assert_same(fresh, cached) -> None:
    assert fresh.log.keys() == cached.log.keys()
    for k in fresh.log:
        assert fresh.log[k].dtype == cached.log[k].dtype, k
        assert np.array_equal(fresh.log[k], cached.log[k]), k
    assert fresh.metrics == cached.metrics
    clock = ("wall_time_s", "loop_time_s")
    assert ({k: v for k, v in fresh.meta.items() if k not in clock}
            == {k: v for k, v in cached.meta.items() if k not in clock})


#: (scenario, overrides, seed, coupling), run in this order on one cache.
SEQUENCE = [
    ("push", {"run.duration_s": 1.2, "model.torque_scale": 0.3}, 0, True),
    ("push", {"run.duration_s": 1.2}, 0, True),  # same scene: the model must not keep 0.3
    ("push", {"run.duration_s": 1.2, "perturbation.0.force_n": [0.0, 150.0, 150.0]}, 0, False),
    # The obstacle lasts to the end (never switched off), then one that starts late.
    ("obstacle", {"run.duration_s": 1.5}, 0, True),
    ("obstacle", {"run.duration_s": 1.5, "perturbation.0.start_s": 0.8}, 0, True),
    # Same scene, another target: the box on the robot's path (on_path_s) moves with the plan,
    # and the log's scene must show it where this run's physics had it.
    ("obstacle", {"run.duration_s": 1.5, "policy.target": [20, 20]}, 0, True),
    ("hold", {"run.duration_s": 1.0, "perturbation.0.stop_s": 1.0}, 0, True),
    ("hold", {"run.duration_s": 1.6}, 0, True),
    ("mass_mismatch", {"run.duration_s": 1.0}, 0, True),  # another scene, own model
    ("reach", {"run.duration_s": 1.0, "robot.name": "g1"}, 0, True),  # another robot
    # The demo is seeded by run.seed (as a sweep's seeds set it).
    ("reach_human", {"run.duration_s": 1.0, "run.seed": 1}, None, True),
    ("reach_human", {"run.duration_s": 1.0, "run.seed": 2}, None, True),
    ("sensor_noise", {"run.duration_s": 1.0}, 3, True),
    # A sphere on the run's own path: the same scene, but another target puts it elsewhere
    # (in the physics and in the logged scene XML).
    ("avoid_sphere", {"run.duration_s": 1.2}, 0, True),
    ("avoid_sphere", {"run.duration_s": 1.2, "policy.target": [20, 0]}, 0, True),
]


def test_cached_runs_are_bit_identical_to_fresh_runs():
    cache = RunCache()
    for name, overrides, seed, coupling in SEQUENCE:
        sc = load_scenario(name, overrides)
        cached = run_cached(sc, seed=seed, coupling=coupling, cache=cache)
        _assert_same(run(sc, seed=seed, coupling=coupling), cached)
    # The pieces were reused (else the comparison above would test nothing).
    assert cache.hits["scene"] >= 6 and cache.hits["policy"] >= 4
    assert cache.hits["nominal"] >= 2
    # Scenes: the bare scene (push, reach_human and sensor_noise add nothing to it), the
    # obstacle's, the hold's (its anchor and weld), the heavier model of mass_mismatch, the G1,
    # the sphere's (one scene for both of its targets).
    assert cache.misses["scene"] == 6
    assert len(cache.policies) == cache.misses["policy"]


def test_a_copy_owns_its_model_and_its_policy():
    cache = RunCache()
    sc = load_scenario("obstacle")
    sim = cache.simulation(sc)
    entry = next(iter(cache.scenes.values()))
    robot = robot_copy(entry.robot)
    robot.mj_model.geom_contype[:] = 7
    robot.mj_model.actuator_ctrlrange[:] *= 0.5
    assert not (entry.robot.mj_model.geom_contype == 7).any()
    assert robot.mj_data is not entry.robot.mj_data
    assert not np.shares_memory(robot.home_q, entry.robot.home_q)
    pol = policy_copy(sim.policy)
    assert not np.shares_memory(pol.weights_, sim.policy.weights_)
    before = sim.policy.output()[0].copy()
    pol.step(0.01)
    assert np.array_equal(sim.policy.output()[0], before)
    assert not np.array_equal(pol.output()[0], before)


def test_a_sweep_saves_logs_and_plots_only_when_asked(tmp_path):
    table = {"sweep": {"name": "s", "scenario": "push", "coupling": [True]},
             "set": {"run.duration_s": 0.5, "perturbation.0.start_s": 0.1,
                     "perturbation.0.stop_s": 0.3}}
    (bare,) = expand(sweep_from_dict(table))
    row = run_one(bare, (), tmp_path)
    assert row["status"] == "ok" and not (tmp_path / "runs").exists()
    spec = sweep_from_dict({**table, "sweep": {**table["sweep"], "save": ["log", "plot"]}})
    assert spec.save == ("log", "plot")
    (r,) = expand(spec)
    row = run_one(r, spec.save, tmp_path)
    folder = tmp_path / "runs" / r.run_id
    assert row["status"] == "ok", row.get("error")
    assert sorted(p.name for p in folder.iterdir()) == ["log.npz", "metrics.json", "plot.png",
                                                       "run.json"]
    assert (folder / "plot.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    saved = load_log(folder / "log.npz")
    fresh = run(r.scenario, seed=r.seed, coupling=r.coupling)
    for k in fresh.log:
        assert np.array_equal(saved.log[k], fresh.log[k]), k
    assert saved.meta["scene_xml"] == fresh.meta["scene_xml"]


@pytest.mark.parametrize("save", [["video"], "log", ["log", "log"], [1]])
def test_bad_save_is_one_line(save):
    with pytest.raises(ScenarioError, match=r"sweep\.save: got .*; allowed: a list of distinct "
                       r'names from "log", "plot"'):
        sweep_from_dict({"sweep": {"scenario": "push", "save": save}})


def _brute_force(path: np.ndarray, reference: np.ndarray) -> float:
    a, ab = reference[:-1], reference[1:] - reference[:-1]
    best = []
    for p in path:
        u = np.clip(((p - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-300), 0.0, 1.0)
        best.append(np.sqrt(((a + u[:, None] * ab - p) ** 2).sum(1)).min())
    return float(max(best))


def test_path_deviation_equals_the_brute_force_distance():
    rng = np.random.default_rng(0)
    for _ in range(40):
        p_n, r_n = rng.integers(2, 120, 2)
        ref = np.cumsum(rng.normal(size=(r_n, 3)), axis=0)
        # Paths near the reference (the bound prunes most points) and far from it.
        near = ref[rng.integers(0, r_n, p_n)] + rng.normal(scale=0.05, size=(p_n, 3))
        far = np.cumsum(rng.normal(size=(p_n, 3)), axis=0)
        for path in (near, far):
            assert path_deviation(path, ref) == pytest.approx(_brute_force(path, ref),
                                                              rel=1e-12, abs=1e-15)


def test_runs_in_threads_of_one_worker_keep_their_own_hand_paths():
    """A Dask worker may run several threads on one process cache (a remote ``dask worker``
    has one per core by default): the scratch MjData of the hand paths must not be shared
    between concurrent runs. sensor_noise takes the reference loop, so its hand path is
    computed from the logged q on that scratch after the run."""
    import sys
    import threading

    sc = load_scenario("sensor_noise", {"run.duration_s": 1.0})
    cache = RunCache()
    seeds = range(4)
    alone = {s: run_cached(sc, seed=s, cache=cache).log["hand_xyz"] for s in seeds}
    got: dict[int, np.ndarray] = {}

    def work(s: int) -> None:
        got[s] = run_cached(sc, seed=s, cache=cache).log["hand_xyz"]

    switch = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # interleave the threads often (the default is 5 ms)
    try:
        for _ in range(2):
            threads = [threading.Thread(target=work, args=(s,)) for s in seeds]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            for s in seeds:
                assert np.array_equal(got[s], alone[s]), s
    finally:
        sys.setswitchinterval(switch)
