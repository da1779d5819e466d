"""Position inverse kinematics of a site over a chosen set of joints (Pinocchio).

Bounded nonlinear least squares (the trust-region reflective method: :mod:`cpsim.trf`, a
numpy port of scipy's) on the site position error, with the analytic frame Jacobian of
Pinocchio. Joint limits are hard bounds; the joints not chosen stay at ``q0``. An optional
posture term picks one solution of a redundant chain (e.g. a human-like elbow for the 4-DOF
reach): the solver first minimises ``|p(q) - target|^2 + w |q - q_pref|^2`` and then removes
the bias that the posture term leaves by a second, unweighted pass started from that
solution.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from cpsim.errors import InputError
from cpsim.robot import Robot
from cpsim.trf import least_squares_trf

#: Damping [m] of the Gauss-Newton polishing steps (keeps steps bounded near singularities).
_DAMPING = 1e-6


@dataclass(frozen=True)
class IkResult:
    """Result of :func:`solve_ik`.

    q: joint angles (30,) [rad], the chosen joints solved, the others as in ``q0``.
    error_m: distance between the site and the target at ``q`` [m].
    converged: ``error_m <= tol``.
    iterations: Jacobian evaluations used (both passes).
    """

    q: np.ndarray
    error_m: float
    converged: bool
    iterations: int


def solve_ik(
    robot: Robot,
    site: str,
    target_xyz: Sequence[float] | np.ndarray,
    joints: Sequence[str],
    q0: np.ndarray | None = None,
    *,
    tol: float = 1e-4,
    max_iter: int = 200,
    posture: np.ndarray | None = None,
    posture_weight: float = 0.0,
) -> IkResult:
    """Joint angles that put ``site`` at ``target_xyz`` (world, [m]) using only ``joints``.

    q0: (30,) start and value of the joints not solved for [rad]; default ``robot.home_q``.
        Start values outside the limits are clipped into them.
    tol: position tolerance [m] for ``converged``.
    max_iter: Jacobian evaluations per pass.
    posture: (30,) preferred angles [rad] (default ``q0``), used when posture_weight > 0.
    posture_weight: weight [m^2/rad^2] of ``|q - posture|^2`` in the first pass.
    """
    model, data = robot.pin_model, robot.pin_data
    fid = robot.frame_id(site)
    idx = robot.joint_indices(joints)
    if len(set(idx.tolist())) != len(idx) or len(idx) == 0:
        raise InputError(f"joints must be distinct and non-empty, got {list(joints)}")
    target = np.asarray(target_xyz, dtype=float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise InputError(f"target_xyz must be 3 finite numbers, got {target_xyz!r}")
    q = np.array(robot.home_q if q0 is None else q0, dtype=float)
    if q.shape != (len(robot.joint_names),):
        raise InputError(f"q0 must have shape ({len(robot.joint_names)},), got {q.shape}")
    pref = q.copy() if posture is None else np.asarray(posture, dtype=float)
    lo, hi = robot.lower[idx], robot.upper[idx]
    # Strictly inside the bounds: the trust-region reflective method needs interior starts.
    span = 1e-9 * (hi - lo)
    x0 = np.clip(q[idx], lo + span, hi - span)

    def position(x: np.ndarray) -> np.ndarray:
        q[idx] = x
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[fid].translation

    def jacobian(x: np.ndarray) -> np.ndarray:
        q[idx] = x
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        return jac[:3, idx]

    iterations = 0
    x = x0
    if posture_weight > 0.0:
        sw = float(np.sqrt(posture_weight))
        eye = sw * np.eye(len(idx))
        xp = pref[idx]

        def fun_w(x: np.ndarray) -> np.ndarray:
            return np.concatenate([position(x) - target, sw * (x - xp)])

        def jac_w(x: np.ndarray) -> np.ndarray:
            return np.vstack([jacobian(x), eye])

        res = least_squares_trf(fun_w, jac_w, x, lo, hi, xtol=1e-12, ftol=1e-12,
                                gtol=1e-12, max_nfev=max_iter)
        x = np.clip(res.x, lo + span, hi - span)
        iterations += res.njev

    if posture_weight <= 0.0:
        res = least_squares_trf(lambda x: position(x) - target, jacobian, x, lo, hi,
                                xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=max_iter)
        iterations += res.njev
        x = np.clip(res.x, lo, hi)
    # Polish: damped Gauss-Newton (minimum-norm steps, so it stays near the posture
    # solution), joints at a limit that the step pushes outwards are frozen for the step.
    x = x.copy()
    for _ in range(max_iter):
        e = target - position(x)
        if float(np.linalg.norm(e)) <= 1e-3 * tol:
            break
        jac = jacobian(x).copy()
        free = np.ones(len(idx), dtype=bool)
        for _pass in range(len(idx)):
            jf = jac[:, free]
            dx = np.zeros(len(idx))
            dx[free] = jf.T @ np.linalg.solve(jf @ jf.T + _DAMPING**2 * np.eye(3), e)
            blocked = ((x <= lo) & (dx < 0)) | ((x >= hi) & (dx > 0))
            if not np.any(blocked & free):
                break
            free &= ~blocked
        iterations += 1
        # Accept only steps that reduce the error (an unreachable target must not diverge).
        err0 = float(np.linalg.norm(e))
        for _halving in range(20):
            x_new = np.clip(x + dx, lo, hi)
            if float(np.linalg.norm(target - position(x_new))) < err0:
                break
            dx *= 0.5
        else:
            break
        x = x_new
    err = float(np.linalg.norm(position(x) - target))
    q[idx] = x
    return IkResult(q=q.copy(), error_m=err, converged=err <= tol, iterations=iterations)
