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
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from quadvmc.errors import ParameterError
from quadvmc.interface import (
    PACKED_STATE_SIZE,
    BodyState,
    Observation,
    rpy_from_matrix,
    split_readings,
    split_state,
)
from quadvmc.jit import index_names, kernel
from quadvmc.model.kinematics import LEG_PARAM_SIZE, LegKinematics, leg_pj
from quadvmc.model.params import LEG_NAMES, RobotParams

__all__ = [
    "ESTIMATE_CHANNELS",
    "STATE_SOURCES",
    "BodyState",
    "Estimator",
    "EstimatorParams",
    "GroundTruth",
    "LegOdometryEstimator",
    "Observation",
    "estimator_names",
    "make_estimator",
    "quat_to_matrix",
    "register_estimator",
    "rpy_from_matrix",
]

ESTIMATE_CHANNELS: tuple[str, ...] = ("est_vx", "est_vy", "est_vz", "est_z")
"""Log channels of an estimate: its velocity (3,) [m/s] in {w} and height [m]."""

STATE_SOURCES = ("estimator", "ground-truth")
"""Where the controllers' body state comes from (``ControllerConfig.state_source``)."""


@runtime_checkable
class Estimator(Protocol):
    """What the run loop needs of a state estimator: once a tick, before the controller,
    ``update(obs, stance_feet)`` gives the estimate the controller acts on.

    Attributes:
        log_channels: Names of the logged signals (``ctrl_<channel>`` columns, before
            the controller's), in the order of :meth:`log_values`.
    """

    log_channels: tuple[str, ...]

    def reset(self, p0: np.ndarray) -> None:
        """Start a new run with the CoM at p0 (3,) [m] in {w}, at rest."""
        ...

    def update(self, obs: Observation, stance_feet: np.ndarray) -> BodyState:
        """The body state at the observation's time, the feet ``stance_feet`` (4,) bool
        taken to be still on the ground (the controller's choice of the tick before)."""
        ...

    def log_values(self) -> list[float]:
        """The current values of :attr:`log_channels` (NaN before the first update)."""
        ...


def _estimate_log_values(state: BodyState | None) -> list[float]:
    if state is None:
        return [math.nan] * len(ESTIMATE_CHANNELS)
    vx, vy, vz = state.v.tolist()
    return [vx, vy, vz, float(state.p[2])]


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


ESTIMATOR_STATE_SIZE = 11
"""Length of the estimator's state vector: p (3) [m], v (3) [m/s], accelerometer bias
(3) [m/s^2], time of the last update [s], 1.0 once updated."""

EstParam = index_names(
    "EstParam",
    (
        "velocity_time_constant", "gravity", "rolling_feet", "foot_radius",
        "use_height_observer", "height_bandwidth", "use_bias", "bias_time_constant",
    ),
)  # fmt: skip
"""The settings array of :func:`estimator_update`: the velocity filter's time constant
[s], gravity [m/s^2], rolling feet (1/0), foot radius [m], the height observer on
(1/0) and its bandwidth [rad/s], the bias estimate on (1/0) and its time constant [s]."""


@kernel
def estimator_update(
    state: np.ndarray,
    params: np.ndarray,
    legs: np.ndarray,
    R: np.ndarray,
    gyro: np.ndarray,
    acc: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    stance: np.ndarray,
    t: float,
) -> None:
    """One update of :class:`LegOdometryEstimator`, in place on ``state``.

    Leg odometry: each still stance foot gives the body velocity v = -R (omega x p +
    J theta_dot) (with the rolling foot's correction), blended with the integrated
    accelerometer by a complementary filter with a bias estimate; the height from the
    stance feet, through the height observer (module docstring).

    Args:
        state: (ESTIMATOR_STATE_SIZE,) state, updated.
        params: The settings (:data:`EstParam`).
        legs: The legs' kernel parameters (4, LEG_PARAM_SIZE).
        R: Body orientation R_ws (3, 3).
        gyro: Angular velocity (3,) in {s} [rad/s].
        acc: Specific force (3,) in {s} [m/s^2].
        q: Joint angles (4, 3) [rad].
        qd: Joint velocities (4, 3) [rad/s].
        stance: (4,) bool, the feet taken to be still on the ground.
        t: Time of the readings [s].
    """
    r00, r01, r02 = R[0, 0], R[0, 1], R[0, 2]
    r10, r11, r12 = R[1, 0], R[1, 1], R[1, 2]
    r20, r21, r22 = R[2, 0], R[2, 1], R[2, 2]
    wx, wy, wz = gyro[0], gyro[1], gyro[2]
    first = state[10] == 0.0
    dt = 0.0 if first else t - state[9]
    state[9] = t
    state[10] = 1.0
    radius = params[EstParam.foot_radius]
    vx = vy = vz = 0.0
    z_sum = 0.0
    n = 0
    for i in range(4):
        if not stance[i]:
            continue
        P = legs[i]
        px, py, pz, j00, j01, j02, j10, j11, j12, j20, j21, j22 = leg_pj(
            P, q[i, 0], q[i, 1], q[i, 2]
        )
        a, b, c = qd[i, 0], qd[i, 1], qd[i, 2]
        # foot velocity relative to the trunk, in {s}: omega x p + J qd
        ux = wy * pz - wz * py + j00 * a + j01 * b + j02 * c
        uy = wz * px - wx * pz + j10 * a + j11 * b + j12 * c
        uz = wx * py - wy * px + j20 * a + j21 * b + j22 * c
        # the foot is still in {w}: v_body = -R u
        vx -= r00 * ux + r01 * uy + r02 * uz
        vy -= r10 * ux + r11 * uy + r12 * uz
        vz -= r20 * ux + r21 * uy + r22 * uz
        if params[EstParam.rolling_feet] != 0.0:
            # ... or rather its contact point is: the centre moves with the
            # calf's angular velocity, omega_calf x (0, 0, r) in {w}
            t1 = q[i, 0]
            bc = b + c
            ox = wx - P[6] * a
            oy = wy - P[7] * math.cos(t1) * bc
            oz = wz + P[7] * P[6] * math.sin(t1) * bc
            owx = r00 * ox + r01 * oy + r02 * oz
            owy = r10 * ox + r11 * oy + r12 * oz
            vx += owy * radius
            vy -= owx * radius
        z_sum -= r20 * px + r21 * py + r22 * pz
        n += 1
    ax, ay, az = acc[0], acc[1], acc[2]
    aw0 = r00 * ax + r01 * ay + r02 * az
    aw1 = r10 * ax + r11 * ay + r12 * az
    aw2 = r20 * ax + r21 * ay + r22 * az - params[EstParam.gravity]
    v0, v1, v2 = state[3], state[4], state[5]
    vz_prev = v2
    b0, b1, b2 = state[6], state[7], state[8]
    # the accelerometer, less its estimated bias, predicts the velocity
    p0, p1, p2 = v0 + (aw0 - b0) * dt, v1 + (aw1 - b1) * dt, v2 + (aw2 - b2) * dt
    if n > 0:
        k = 1.0 / n
        if dt > 0:
            alpha = min(1.0, dt / params[EstParam.velocity_time_constant])
            e0, e1, e2 = vx * k - p0, vy * k - p1, vz * k - p2
            v0, v1, v2 = p0 + alpha * e0, p1 + alpha * e1, p2 + alpha * e2
            if params[EstParam.use_bias] != 0.0:
                g = alpha / params[EstParam.bias_time_constant]
                state[6], state[7], state[8] = b0 - g * e0, b1 - g * e1, b2 - g * e2
        else:
            v0, v1, v2 = vx * k, vy * k, vz * k
    elif dt > 0:
        v0, v1, v2 = p0, p1, p2
    x, y, z = state[0], state[1], state[2]
    if params[EstParam.use_height_observer] != 0.0 and not first:
        # height observer: z, vz from the accelerometer, corrected by kinematics
        w = params[EstParam.height_bandwidth]
        z_pred = z + vz_prev * dt + 0.5 * (aw2 - b2) * dt * dt
        vz_pred = vz_prev + (aw2 - b2) * dt
        if n > 0:
            e = z_sum / n + radius - z_pred
            z, v2 = z_pred + min(1.0, 2.0 * w * dt) * e, vz_pred + w * w * dt * e
        else:
            z, v2 = z_pred, vz_pred
    else:
        z = z + v2 * dt
        if n > 0:
            z = z_sum / n + radius
    state[3], state[4], state[5] = v0, v1, v2
    state[0], state[1], state[2] = x + v0 * dt, y + v1 * dt, z


ESTIMATOR_RECORD = np.dtype(
    [
        ("state", np.float64, (ESTIMATOR_STATE_SIZE,)),
        ("params", np.float64, (len(EstParam),)),
        ("legs", np.float64, (4, LEG_PARAM_SIZE)),
    ]
)
"""The estimator's arrays in one record (a structured array of shape (1,)), which
:func:`estimate_into` takes as one argument: its state (:data:`ESTIMATOR_STATE_SIZE`),
its settings (:data:`EstParam`) and the legs' kernel parameters."""


@kernel
def estimate_into(
    estimator: np.ndarray, readings: np.ndarray, t: float, stance: np.ndarray, out: np.ndarray
) -> bool:
    """One update of :class:`LegOdometryEstimator` (:func:`estimator_update` on the
    record ``estimator``, :data:`ESTIMATOR_RECORD`) of an observation's readings
    (:attr:`~quadvmc.interface.Observation.readings`) at time t [s], the feet ``stance``
    (4,) bool taken to be still; the estimate into ``out``, a packed body state
    (:attr:`~quadvmc.interface.BodyState.packed`). Returns False, changing nothing, for a
    zero or non-finite IMU quaternion."""
    e = estimator[0]
    state = e["state"]
    quat, gyro, acc, q, qd, _ = split_readings(readings)
    p, v, omega, R = split_state(out)
    if not quat_to_matrix_into(quat, R):
        return False
    estimator_update(state, e["params"], e["legs"], R, gyro, acc, q, qd, stance, t)
    for k in range(3):
        p[k], v[k], omega[k] = state[k], state[3 + k], gyro[k]
    return True


class LegOdometryEstimator:
    """IMU + leg-kinematics body state estimator (see the module docstring).

    The update is the kernel :func:`estimator_update` on a state vector.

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
        self.record = np.zeros(1, ESTIMATOR_RECORD)
        rec = self.record[0]
        self.kernel_legs = rec["legs"]
        self.kernel_legs[:] = [leg.kernel_params for leg in self.legs]
        pp = self.params
        hb, tb = pp.height_bandwidth, pp.bias_time_constant
        kp = self.kernel_params = rec["params"]
        kp[EstParam.velocity_time_constant] = pp.velocity_time_constant
        kp[EstParam.gravity] = pp.gravity
        kp[EstParam.rolling_feet] = 1.0 if pp.rolling_feet else 0.0
        kp[EstParam.foot_radius] = robot.foot_radius
        kp[EstParam.use_height_observer] = 0.0 if hb is None else 1.0
        kp[EstParam.height_bandwidth] = 0.0 if hb is None else hb
        kp[EstParam.use_bias] = 0.0 if tb is None else 1.0
        kp[EstParam.bias_time_constant] = 1.0 if tb is None else tb
        self.state = rec["state"]
        self.last: BodyState | None = None
        if p0 is not None:
            self.state[:3] = [float(v) for v in p0]

    log_channels: tuple[str, ...] = ESTIMATE_CHANNELS

    def reset(self, p0: np.ndarray) -> None:
        """Start again with the CoM at p0 (3,) [m] in {w}, at rest (no bias)."""
        self.state[:] = 0.0
        self.state[:3] = [float(v) for v in p0]
        self.last = None

    def log_values(self) -> list[float]:
        """Values of :data:`ESTIMATE_CHANNELS` of the last update (NaN before the first)."""
        return _estimate_log_values(self.last)

    def update(self, obs: Observation, stance: np.ndarray) -> BodyState:
        """Advance the estimate to the observation's time.

        Args:
            obs: Sensor readings.
            stance: (4,) bool, which feet are taken to be still on the ground.

        Raises:
            ParameterError: For a zero or non-finite IMU quaternion.
        """
        if not (type(stance) is np.ndarray and stance.dtype == np.bool_):
            stance = np.asarray(stance, dtype=bool)
        packed = np.empty(PACKED_STATE_SIZE)  # the estimate's own: kept by whoever reads it
        if not estimate_into(self.record, obs.readings, float(obs.t), stance, packed):
            quat_to_matrix(obs.quat)  # raises for the bad quaternion
        self.last = BodyState.from_packed(packed)
        return self.last

    @property
    def p_list(self) -> tuple[float, float, float]:
        """Estimated CoM position in {w} [m], as floats."""
        x, y, z = self.state[0:3].tolist()
        return x, y, z

    @property
    def v_list(self) -> tuple[float, float, float]:
        """Estimated CoM velocity in {w} [m/s], as floats."""
        x, y, z = self.state[3:6].tolist()
        return x, y, z

    @property
    def bias(self) -> tuple[float, float, float]:
        """Estimated accelerometer bias in {w} [m/s^2]."""
        x, y, z = self.state[6:9].tolist()
        return x, y, z

    @property
    def p(self) -> np.ndarray:
        """Estimated CoM position (3,) in {w} [m]."""
        return self.state[0:3].copy()

    @property
    def v(self) -> np.ndarray:
        """Estimated CoM velocity (3,) in {w} [m/s]."""
        return self.state[3:6].copy()


class GroundTruth:
    """The simulator's true body state as the estimate (``state_source = "ground-truth"``,
    for studies): the observation's ``truth``, whatever the stance feet."""

    log_channels: tuple[str, ...] = ESTIMATE_CHANNELS

    def __init__(self) -> None:
        self.last: BodyState | None = None

    def reset(self, p0: np.ndarray) -> None:
        self.last = None

    def update(self, obs: Observation, stance_feet: np.ndarray) -> BodyState:
        """The observation's truth.

        Raises:
            ParameterError: The observation has no ground truth.
        """
        if obs.truth is None:
            raise ParameterError(
                "observation.truth", None, "state_source 'ground-truth' needs a ground truth"
            )
        self.last = obs.truth
        return obs.truth

    def log_values(self) -> list[float]:
        """Values of :data:`ESTIMATE_CHANNELS` of the last update (NaN before the first)."""
        return _estimate_log_values(self.last)


EstimatorFactory = Callable[[RobotParams, EstimatorParams], Estimator]
"""``factory(robot, params) -> Estimator``."""

_ESTIMATORS: dict[str, EstimatorFactory] = {"leg-odometry": LegOdometryEstimator}


def register_estimator(name: str, factory: EstimatorFactory) -> None:
    """Register an estimator under ``name`` (a controller names it in ``estimator_name``)."""
    if name in _ESTIMATORS and _ESTIMATORS[name] is not factory:
        raise ParameterError("estimator", name, "an estimator of this name is registered")
    _ESTIMATORS[name] = factory


def estimator_names() -> tuple[str, ...]:
    """Names of the registered estimators."""
    return tuple(_ESTIMATORS)


def make_estimator(
    name: str, robot: RobotParams, params: EstimatorParams, state_source: str = "estimator"
) -> Estimator:
    """The registered estimator ``name`` (``state_source`` "estimator"), or the
    simulator's truth (:class:`GroundTruth`, "ground-truth").

    Raises:
        ParameterError: An unknown name or state source.
    """
    if state_source not in STATE_SOURCES:
        raise ParameterError(
            "controller.state_source", state_source, "expected 'estimator' or 'ground-truth'"
        )
    try:
        factory = _ESTIMATORS[name]
    except (KeyError, TypeError):
        raise ParameterError("estimator", name, f"expected one of {estimator_names()}") from None
    if state_source == "ground-truth":
        return GroundTruth()
    return factory(robot, params)
