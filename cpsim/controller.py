"""Computed-torque control on the Pinocchio model.

    tau = RNEA(q, qd, a_ref) + D qd,   a_ref = ydd_d + Kd (yd_d - qd) + Kp (y_d - q)

with Kp = omega_n^2 and Kd = 2 zeta omega_n per joint: on a perfect model every joint
error obeys e'' + 2 zeta omega_n e' + omega_n^2 e = 0. ``D qd`` is the joint damping that
RNEA leaves out (MuJoCo applies it). Joints without a plan hold ``posture`` (zero velocity
and acceleration). Torques are clipped to the actuator limits and saturation is reported.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from cpsim.errors import InputError
from cpsim.robot import Robot

try:  # Compiled loops: ~1 us for the arithmetic around RNEA instead of ~3.5 us of ufuncs.
    from numba import njit
except ImportError:  # pragma: no cover - numba is a dependency; keep a pure-numpy path
    njit = None


def _reference_acceleration(y, yd, ydd, q, qd, kp, kd, a):  # noqa: ANN001
    """a = ydd + kd (yd - qd) + kp (y - q), all (n,), written into ``a``."""
    for i in range(a.shape[0]):
        a[i] = ydd[i] + kd[i] * (yd[i] - qd[i]) + kp[i] * (y[i] - q[i])


def _damp_and_clip(tau_raw, damping, qd, limits, tau, saturated):  # noqa: ANN001
    """tau_raw += damping qd (in place); tau = clip(tau_raw, -limits, limits); saturated."""
    for i in range(tau.shape[0]):
        t = tau_raw[i] + damping[i] * qd[i]
        tau_raw[i] = t
        lim = limits[i]
        if t > lim:
            tau[i] = lim
            saturated[i] = True
        elif t < -lim:
            tau[i] = -lim
            saturated[i] = True
        else:
            tau[i] = t
            saturated[i] = False


if njit is not None:
    _reference_acceleration = njit(cache=True, nogil=True)(_reference_acceleration)
    _damp_and_clip = njit(cache=True, nogil=True)(_damp_and_clip)
    _USE_NUMBA = True
else:  # pragma: no cover
    _USE_NUMBA = False


#: Rows of the controller's packed buffer: desired angle, velocity, acceleration of all joints,
#: reference acceleration, gains, damping, torque limits, last clipped torque.
N_ROWS = 9
R_Y, R_YD, R_YDD, R_A, R_KP, R_KD, R_DAMP, R_LIM, R_TAU = range(N_ROWS)


def _gain(value: float | Sequence[float] | np.ndarray, n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InputError(f"{name} must be a non-negative scalar or ({n},) array, got {value!r}")
    return arr


class ComputedTorqueController:
    """Inverse-dynamics tracking of a joint plan; the other joints hold a posture.

    robot: the loaded robot (its nominal Pinocchio model is the controller's model).
    driven: names of the joints the plan drives, in the order of the plan vectors.
    omega_n: natural frequency [rad/s], scalar or (30,) (per joint, JOINTS order).
    zeta: damping ratio, scalar or (30,).
    posture: (30,) angles [rad] held by the joints not driven; default ``robot.home_q``.
    """

    def __init__(
        self,
        robot: Robot,
        driven: Sequence[str],
        *,
        omega_n: float | Sequence[float] | np.ndarray = 50.0,
        zeta: float | Sequence[float] | np.ndarray = 1.0,
        posture: np.ndarray | None = None,
    ) -> None:
        n = len(robot.joint_names)
        self.robot = robot
        self.driven: tuple[str, ...] = tuple(driven)
        self.driven_idx = robot.joint_indices(self.driven)
        if len(set(self.driven_idx.tolist())) != len(self.driven_idx):
            raise InputError(f"driven joints must be distinct, got {list(driven)}")
        wn = _gain(omega_n, n, "omega_n")
        zt = _gain(zeta, n, "zeta")
        # Every per-joint vector lives in one packed (N_ROWS, 30) buffer (rows named below) so
        # that a compiled tick (cpsim.sim.loop) takes one array instead of nine; the attributes
        # are row views, and setters write into the rows in place.
        self._buf = np.zeros((N_ROWS, n))
        self._buf[R_KP] = wn * wn
        self._buf[R_KD] = 2.0 * zt * wn
        self.posture = np.array(robot.home_q if posture is None else posture, dtype=float)
        if self.posture.shape != (n,):
            raise InputError(f"posture must have shape ({n},), got {self.posture.shape}")
        self._model = robot.pin_model
        self._data = robot.pin_model.createData()
        b = self._buf
        b[R_DAMP] = np.asarray(robot.damping, dtype=float)
        b[R_LIM] = np.asarray(robot.torque_limits, dtype=float)
        self._damping, self._limits, self._tau, self._a = b[R_DAMP], b[R_LIM], b[R_TAU], b[R_A]
        self._neg_limits = -self._limits
        # Desired position / velocity / acceleration of all 30 joints; the driven entries are
        # overwritten every call, the others keep the posture with zero velocity/acceleration.
        b[R_Y] = self.posture
        self._y, self._yd, self._ydd = b[R_Y], b[R_YD], b[R_YDD]
        self._tmp = np.zeros(n)
        self._sat = np.zeros(n, dtype=bool)
        # A slice when the driven joints are contiguous (e.g. the four reach joints): cheaper
        # to scatter into than an index array.
        lo = int(self.driven_idx[0]) if len(self.driven_idx) else 0
        contiguous = np.array_equal(self.driven_idx, np.arange(lo, lo + len(self.driven_idx)))
        self._didx: slice | np.ndarray = (
            slice(lo, lo + len(self.driven_idx)) if contiguous else self.driven_idx
        )

    @property
    def kp(self) -> np.ndarray:
        """(30,) position gains omega_n^2 [1/s^2] (a view; assign to change)."""
        return self._buf[R_KP]

    @kp.setter
    def kp(self, value: np.ndarray) -> None:
        self._buf[R_KP] = _gain(value, self._buf.shape[1], "kp")

    @property
    def kd(self) -> np.ndarray:
        """(30,) velocity gains 2 zeta omega_n [1/s] (a view; assign to change)."""
        return self._buf[R_KD]

    @kd.setter
    def kd(self, value: np.ndarray) -> None:
        self._buf[R_KD] = _gain(value, self._buf.shape[1], "kd")

    @property
    def torque_limits(self) -> np.ndarray:
        """(30,) symmetric torque limits [N m]; settable (e.g. an actuator fault)."""
        return self._limits

    @torque_limits.setter
    def torque_limits(self, value: np.ndarray) -> None:
        arr = np.asarray(value, dtype=float)
        if arr.shape != self._limits.shape or np.any(np.isnan(arr)) or np.any(arr < 0):
            raise InputError(f"torque_limits must be a non-negative {self._limits.shape} array")
        self._limits[:] = arr  # in place: the packed buffer stays the one source
        self._neg_limits = -self._limits

    @property
    def tau_unclipped(self) -> np.ndarray:
        """(30,) torque of the last call before clipping [N m] (a view; copy to keep)."""
        return self._data.tau

    def set_posture(self, posture: np.ndarray) -> None:
        """Change the posture (30,) held by the undriven joints."""
        p = np.asarray(posture, dtype=float)
        if p.shape != self.posture.shape:
            raise InputError(f"posture must have shape {self.posture.shape}, got {p.shape}")
        self.posture[:] = p
        self._y[:] = p
        self._yd[:] = 0.0
        self._ydd[:] = 0.0

    def compute(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        y_d: np.ndarray,
        yd_d: np.ndarray,
        ydd_d: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Torques (30,) [N m] clipped to the limits, and which joints saturated (30,) bool.

        q, qd: measured joint angles [rad] and velocities [rad/s], (30,).
        y_d, yd_d, ydd_d: plan of the driven joints (n_driven,): angle, velocity, acceleration.

        The returned arrays are buffers reused by the next call; copy them to keep them.
        """
        idx = self._didx
        y, yd, ydd, a, tmp = self._y, self._yd, self._ydd, self._a, self._tmp
        y[idx] = y_d
        yd[idx] = yd_d
        ydd[idx] = ydd_d
        if _USE_NUMBA:
            _reference_acceleration(y, yd, ydd, q, qd, self.kp, self.kd, a)
            # rnea returns a view of the Pinocchio data's tau: damping is added there.
            tau_raw = pin.rnea(self._model, self._data, q, qd, a)
            _damp_and_clip(tau_raw, self._damping, qd, self._limits, self._tau, self._sat)
            return self._tau, self._sat
        # Pure-numpy path (same result), in place: no allocation per call.
        np.subtract(yd, qd, out=a)
        a *= self.kd
        np.subtract(y, q, out=tmp)
        tmp *= self.kp
        a += tmp
        a += ydd
        tau_raw = pin.rnea(self._model, self._data, q, qd, a)
        np.multiply(self._damping, qd, out=tmp)
        tau_raw += tmp
        tau = self._tau
        np.minimum(tau_raw, self._limits, out=tau)
        np.maximum(tau, self._neg_limits, out=tau)
        np.not_equal(tau, tau_raw, out=self._sat)
        return self._tau, self._sat
