"""Inverse kinematics: the 25 reaching targets with the four reach joints."""

from __future__ import annotations

import numpy as np
import pytest

from cpsim.errors import InputError, ModelError
from cpsim.ik import solve_ik
from cpsim.robot import load_robot
from cpsim.robots import load_spec

DB = load_spec("db")
REACH, TIP = DB.reach_joints("right"), DB.site("right_fingertip")


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def test_reach_targets_grid(robot):
    labels, points = robot.reach_targets()
    assert labels.shape == (25, 2) and points.shape == (25, 3)
    shoulder = robot.site_position_pin(DB.site("right_shoulder"), robot.home_q)
    np.testing.assert_allclose(points[:, 0], shoulder[0] + 0.65)
    np.testing.assert_allclose(labels[0], (-40, -40))
    np.testing.assert_allclose(labels[4], (40, -40))
    np.testing.assert_allclose(labels[24], (40, 40))
    np.testing.assert_allclose(points[12], shoulder + (0.65, 0, 0), atol=1e-12)
    np.testing.assert_allclose(points[:, 1:] - shoulder[1:], labels / 100.0, atol=1e-12)
    far = np.linalg.norm(points - shoulder, axis=1).max()
    assert 0.86 < far < 0.87


@pytest.mark.parametrize("posture_weight", [0.0, 1e-2])
def test_all_25_targets_within_1mm_with_four_joints(robot, posture_weight):
    idx = robot.joint_indices(REACH)
    others = np.setdiff1d(np.arange(30), idx)
    _, points = robot.reach_targets()
    for p in points:
        res = solve_ik(robot, TIP, p, REACH, posture_weight=posture_weight)
        assert res.converged and res.error_m <= 1e-3, (p, res.error_m)
        assert np.all(res.q >= robot.lower) and np.all(res.q <= robot.upper)
        np.testing.assert_array_equal(res.q[others], robot.home_q[others])
        # Independent check in MuJoCo.
        robot.set_state(res.q)
        assert np.linalg.norm(robot.mj_data.site(TIP).xpos - p) <= 1e-3


def test_limits_are_respected_for_an_unreachable_target(robot):
    shoulder = robot.site_position_pin(DB.site("right_shoulder"), robot.home_q)
    far = shoulder + np.array([2.0, 0.0, 0.0])
    res = solve_ik(robot, TIP, far, REACH)
    assert not res.converged
    assert np.all(res.q >= robot.lower) and np.all(res.q <= robot.upper)
    # Best effort: arm stretched towards it (elbow straight, on its limit).
    assert res.error_m == pytest.approx(2.0 - 0.899, abs=0.01)
    assert res.q[robot.joint_index("R_EB")] < 1e-3


def test_posture_weight_picks_the_solution_near_the_posture(robot):
    _, points = robot.reach_targets()
    idx = robot.joint_indices(REACH)
    pref = robot.home_q.copy()
    pref[robot.joint_index("R_HR")] = 0.5
    res = solve_ik(robot, TIP, points[0], REACH, posture=pref,
                   posture_weight=1e-2)
    plain = solve_ik(robot, TIP, points[0], REACH, posture_weight=1e-2)
    assert res.error_m <= 1e-4
    assert np.linalg.norm(res.q[idx] - pref[idx]) < np.linalg.norm(plain.q[idx] - pref[idx])


def test_errors_name_the_valid_choices(robot):
    with pytest.raises(ModelError, match=r"unknown site 'tip'.*r_fingertip_site"):
        solve_ik(robot, "tip", [0.5, 0, 1.5], REACH)
    with pytest.raises(ModelError, match=r"unknown joint 'R_ELB'"):
        solve_ik(robot, TIP, [0.5, 0, 1.5], ["R_ELB"])
    with pytest.raises(InputError, match="target_xyz"):
        solve_ik(robot, TIP, [0.5, np.nan, 1.5], REACH)


def test_trf_port_takes_scipys_steps(robot):
    """cpsim.trf is a port of scipy's bounded trust-region reflective least squares (scipy.
    optimize is not imported by a run); on the reach problems, from the home posture and from
    random starts, with and without the posture term, and for unreachable targets (bounds
    active: reflected steps), it gives scipy's solutions and evaluation counts. Measured bit-
    identical; the tolerance leaves room for another LAPACK build only."""
    import pinocchio as pin
    from scipy.optimize import least_squares

    from cpsim.trf import least_squares_trf

    model, data, fid = robot.pin_model, robot.pin_data, robot.frame_id(TIP)
    idx = robot.joint_indices(REACH)
    lo, hi = robot.lower[idx], robot.upper[idx]
    q = robot.home_q.copy()

    def position(x):
        q[idx] = x
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[fid].translation.copy()

    def jacobian(x):
        q[idx] = x
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        return pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3, idx]

    rng = np.random.default_rng(3)
    _, points = robot.reach_targets()
    shoulder = robot.site_position_pin(DB.site("right_shoulder"), robot.home_q)
    targets = [*points[::3], shoulder + [2.0, 0.0, 0.0], shoulder + [1.5, 0.2, 0.0],
               shoulder + [0.0, -1.2, -0.5], shoulder + [0.3, 0.9, 0.4]]
    worst, same_counts = 0.0, 0
    for i, target in enumerate(targets):
        x0 = robot.home_q[idx] if i % 2 else rng.uniform(lo, hi)
        w = np.sqrt(1e-2) if i % 3 == 0 else 0.0

        def fun(x, target=target, w=w, x0=x0):
            return np.concatenate([position(x) - target, w * (x - x0)])

        def jac(x, w=w):
            return np.vstack([jacobian(x), w * np.eye(len(idx))])

        ref = least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", xtol=1e-14,
                            ftol=1e-14, gtol=1e-14, max_nfev=200)
        got = least_squares_trf(fun, jac, x0, lo, hi, xtol=1e-14, ftol=1e-14, gtol=1e-14,
                                max_nfev=200)
        assert np.all(got.x >= lo) and np.all(got.x <= hi)
        worst = max(worst, float(np.abs(got.x - ref.x).max()))
        same_counts += (got.nfev, got.njev, got.status) == (ref.nfev, ref.njev, ref.status)
    assert worst <= 1e-9, worst
    assert same_counts == len(targets)
