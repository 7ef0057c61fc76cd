"""Body state from the sensors a real robot has: an IMU and joint encoders.

The paper says the IMU gives the CoM's displacement and velocity. An IMU alone
cannot: integrating the accelerometer drifts without bound (a 0.01 m/s^2 bias
is 0.5 m after 10 s). :class:`LegOdometryEstimator` therefore fuses

* orientation and angular rate from the IMU (its attitude filter output, as
  on any AHRS; the simulated IMU's quaternion sensor stands for it),
* linear velocity from the stance legs' kinematics (each stance foot is assumed
  still on the ground: v = -R (omega x p_foot + J theta_dot)), blended with the
  integrated accelerometer by a complementary filter that removes the
  kinematic estimate's step-to-step noise,
* height from the stance feet (flat ground at z = 0),
* horizontal position by integrating the fused velocity (it drifts slowly,
  which the controllers here tolerate: they use horizontal velocity only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadvmc.errors import ParameterError
from quadvmc.interface import BodyState, Observation, rpy_from_matrix
from quadvmc.jit import kernel
from quadvmc.kinematics import LegKinematics
from quadvmc.params import LEG_NAMES, RobotParams

__all__ = [
    "BodyState",
    "EstimatorParams",
    "LegOdometryEstimator",
    "Observation",
    "quat_to_matrix",
    "rpy_from_matrix",
]


@kernel
def quat_to_matrix_into(q: np.ndarray, R: np.ndarray) -> bool:
    """Rotation matrix of a quaternion [w, x, y, z] (MuJoCo's order), into R (3, 3).

    The quaternion need not be of unit length (it is normalised by its squared norm
    n). Returns False, leaving R as it was, for a zero (n < 1e-12) or non-finite one.
    """
    w, x, y, z = q[0], q[1], q[2], q[3]
    n = w * w + x * x + y * y + z * z
    if not math.isfinite(n) or n < 1e-12:
        return False
    s = 2.0 / n
    R[0, 0] = 1 - s * (y * y + z * z)
    R[0, 1] = s * (x * y - w * z)
    R[0, 2] = s * (x * z + w * y)
    R[1, 0] = s * (x * y + w * z)
    R[1, 1] = 1 - s * (x * x + z * z)
    R[1, 2] = s * (y * z - w * x)
    R[2, 0] = s * (x * z - w * y)
    R[2, 1] = s * (y * z + w * x)
    R[2, 2] = 1 - s * (x * x + y * y)
    return True


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion [w, x, y, z] (MuJoCo's order).

    Raises:
        ParameterError: For a zero or non-finite quaternion.
    """
    R = np.empty((3, 3))
    arr = np.asarray(q, dtype=float)
    if arr.shape != (4,) or not quat_to_matrix_into(np.ascontiguousarray(arr), R):
        raise ParameterError("quat", q, "expected a non-zero finite quaternion [w, x, y, z]")
    return R


@dataclass(frozen=True)
class EstimatorParams:
    """Settings of :class:`LegOdometryEstimator`.

    Attributes:
        velocity_time_constant: Complementary filter time constant [s]: below
            it the accelerometer integral dominates, above it leg odometry.
        stance_window: Part (low, high) of each stance phase, as fractions of it,
            in which the feet are trusted to be still (touch-down and lift-off,
            where feet scuff and slip, are left out); the controller applies it.
        gravity: Gravitational acceleration [m/s^2].
        rolling_feet: The foot sphere rolls on the ground: its contact point, not
            its centre, is still, so the centre moves with the calf's rotation
            (omega_calf x r z_w). Without it the forward speed reads about 4 %
            low on the default robot (the calf turns ~0.7 rad/s in stance).
        height_bandwidth: Bandwidth omega [rad/s] of the height observer: height
            and vertical velocity predicted from the accelerometer and corrected by
            the stance legs' kinematic height (gains 2 omega, omega^2), in place of
            the leg-odometry vertical velocity, which the feet's sinking into the
            soft contact makes noisy (in a recorded balance trot, 19 mm/s RMS
            against the observer's 13.5). None uses leg odometry.
        bias_time_constant: Time constant [s] of the accelerometer bias estimate
            (the filter's integral term, which removes a constant offset between
            the integrated accelerometer and leg odometry); None switches it off.
    """

    velocity_time_constant: float = 0.3
    stance_window: tuple[float, float] = (0.15, 0.85)
    gravity: float = 9.81
    rolling_feet: bool = True
    height_bandwidth: float | None = 40.0
    bias_time_constant: float | None = 3.0

    def __post_init__(self) -> None:
        if not isinstance(self.rolling_feet, bool):
            raise ParameterError("estimator.rolling_feet", self.rolling_feet, "expected true/false")
        for name in ("height_bandwidth", "bias_time_constant"):
            b = getattr(self, name)
            if b is not None and (
                not isinstance(b, (int, float)) or not math.isfinite(b) or b <= 0
            ):
                raise ParameterError(f"estimator.{name}", b, "expected a positive number")
        for name in ("velocity_time_constant", "gravity"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ParameterError(f"estimator.{name}", v, "expected a positive number")
        w = self.stance_window
        if len(w) != 2 or not (0.0 <= w[0] < w[1] <= 1.0):
            raise ParameterError(
                "estimator.stance_window", w, "expected (low, high) with 0 <= low < high <= 1"
            )


class LegOdometryEstimator:
    """IMU + leg-kinematics body state estimator (see the module docstring).

    Args:
        robot: Robot parameters.
        params: Filter settings.
        p0: Initial CoM position (3,) in {w} [m].
    """

    def __init__(
        self,
        robot: RobotParams,
        params: EstimatorParams | None = None,
        p0: np.ndarray | None = None,
    ) -> None:
        self.robot = robot
        self.params = params if params is not None else EstimatorParams()
        self.legs = [LegKinematics(robot, n) for n in LEG_NAMES]
        p = (0.0, 0.0, 0.0) if p0 is None else tuple(float(v) for v in p0)
        self.p_list: tuple[float, float, float] = (p[0], p[1], p[2])
        self.v_list: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._t_prev: float | None = None

    def update(self, obs: Observation, stance: np.ndarray) -> BodyState:
        """Advance the estimate to the observation's time.

        Args:
            obs: Sensor readings.
            stance: (4,) bool, which feet are taken to be still on the ground.
        """
        R = quat_to_matrix(obs.quat)
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = R.ravel().tolist()
        wx, wy, wz = obs.gyro.tolist()
        first = self._t_prev is None
        dt = 0.0 if self._t_prev is None else obs.t - self._t_prev
        self._t_prev = obs.t
        q = obs.q.tolist()
        qd = obs.qd.tolist()
        vx = vy = vz = 0.0
        z_sum = 0.0
        n = 0
        flags = stance.tolist() if isinstance(stance, np.ndarray) else list(stance)
        rolling = self.params.rolling_feet
        radius = self.robot.foot_radius
        for i, leg in enumerate(self.legs):
            if not flags[i]:
                continue
            px, py, pz, j00, j01, j02, j10, j11, j12, j20, j21, j22 = leg.pj_scalar(*q[i])
            a, b, c = qd[i]
            # foot velocity relative to the trunk, in {s}: omega x p + J qd
            ux = wy * pz - wz * py + j00 * a + j01 * b + j02 * c
            uy = wz * px - wx * pz + j10 * a + j11 * b + j12 * c
            uz = wx * py - wy * px + j20 * a + j21 * b + j22 * c
            # the foot is still in {w}: v_body = -R u
            vx -= r00 * ux + r01 * uy + r02 * uz
            vy -= r10 * ux + r11 * uy + r12 * uz
            vz -= r20 * ux + r21 * uy + r22 * uz
            if rolling:
                # ... or rather its contact point is: the centre moves with the
                # calf's angular velocity, omega_calf x (0, 0, r) in {w}
                t1 = q[i][0]
                bc = b + c
                ox = wx - leg.m * a
                oy = wy - leg.iota * math.cos(t1) * bc
                oz = wz + leg.iota * leg.m * math.sin(t1) * bc
                owx = r00 * ox + r01 * oy + r02 * oz
                owy = r10 * ox + r11 * oy + r12 * oz
                vx += owy * radius
                vy -= owx * radius
            z_sum -= r20 * px + r21 * py + r22 * pz
            n += 1
        ax, ay, az = obs.acc.tolist()
        a_w = (
            r00 * ax + r01 * ay + r02 * az,
            r10 * ax + r11 * ay + r12 * az,
            r20 * ax + r21 * ay + r22 * az - self.params.gravity,
        )
        v0, v1, v2 = self.v_list
        b0, b1, b2 = self.bias
        # the accelerometer, less its estimated bias, predicts the velocity
        p0, p1, p2 = v0 + (a_w[0] - b0) * dt, v1 + (a_w[1] - b1) * dt, v2 + (a_w[2] - b2) * dt
        if n > 0:
            k = 1.0 / n
            if dt > 0:
                tau = self.params.velocity_time_constant
                alpha = min(1.0, dt / tau)
                e0, e1, e2 = vx * k - p0, vy * k - p1, vz * k - p2
                v0, v1, v2 = p0 + alpha * e0, p1 + alpha * e1, p2 + alpha * e2
                tb = self.params.bias_time_constant
                if tb is not None:
                    g = alpha / tb
                    self.bias = (b0 - g * e0, b1 - g * e1, b2 - g * e2)
            else:
                v0, v1, v2 = vx * k, vy * k, vz * k
        elif dt > 0:
            v0, v1, v2 = p0, p1, p2
        x, y, z = self.p_list
        w = self.params.height_bandwidth
        if w is not None and not first:
            # height observer: z, vz from the accelerometer, corrected by kinematics
            vz_prev = self.v_list[2]
            z_pred = z + vz_prev * dt + 0.5 * (a_w[2] - b2) * dt * dt
            vz_pred = vz_prev + (a_w[2] - b2) * dt
            if n > 0:
                e = z_sum / n + self.robot.foot_radius - z_pred
                z, v2 = z_pred + min(1.0, 2.0 * w * dt) * e, vz_pred + w * w * dt * e
            else:
                z, v2 = z_pred, vz_pred
        else:
            z = z + v2 * dt
            if n > 0:
                z = z_sum / n + self.robot.foot_radius
        self.v_list = (v0, v1, v2)
        x, y = x + v0 * dt, y + v1 * dt
        self.p_list = (x, y, z)
        return BodyState(np.array(self.p_list), np.array(self.v_list), R, obs.gyro)

    @property
    def p(self) -> np.ndarray:
        """Estimated CoM position (3,) in {w} [m]."""
        return np.array(self.p_list)

    @property
    def v(self) -> np.ndarray:
        """Estimated CoM velocity (3,) in {w} [m/s]."""
        return np.array(self.v_list)
