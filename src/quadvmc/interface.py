"""Types shared by the simulator and the controllers.

The simulator (:mod:`quadvmc.sim`) produces an :class:`Observation` and consumes a
:class:`JointCommand`; a controller (:mod:`quadvmc.controllers`) maps one to the
other. Both import this module and neither imports the other.

A controller is any object with the :class:`Controller` protocol: ``reset``,
``step(observation) -> JointCommand``, and a description of the internal signals it
logs (``log_channels`` and ``log_values``) and of its run statistics
(``statistics``), which the logs, metrics and report take as they are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from quadvmc.jit import kernel


@dataclass
class BodyState:
    """Body (trunk CoM) state.

    Attributes:
        p: Position (3,) in {w} [m].
        v: Linear velocity (3,) in {w} [m/s].
        R: Orientation R_ws (3, 3).
        omega: Angular velocity (3,) in {s} [rad/s].
        rpy_of_R: :attr:`rpy` of R where its maker has worked it out already (the
            simulator's truth), else None; R is then not to be changed.
    """

    p: np.ndarray
    v: np.ndarray
    R: np.ndarray
    omega: np.ndarray
    rpy_of_R: tuple[float, float, float] | None = field(default=None, repr=False, compare=False)

    @property
    def rpy(self) -> tuple[float, float, float]:
        """Roll, pitch, yaw [rad] (Z-Y-X Euler angles of R)."""
        r = self.rpy_of_R
        return rpy_from_matrix(self.R) if r is None else r


@kernel
def heading(R: np.ndarray) -> float:
    """Yaw [rad] of a body orientation: the heading of its x axis on the ground."""
    return math.atan2(float(R[1, 0]), float(R[0, 0]))


@kernel
def matrix_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw [rad] with R = Rz(yaw) Ry(pitch) Rx(roll), R (3, 3) float64
    (the kernel of :func:`rpy_from_matrix`)."""
    roll = math.atan2(float(R[2, 1]), float(R[2, 2]))
    pitch = math.asin(max(-1.0, min(1.0, -float(R[2, 0]))))
    return roll, pitch, heading(R)


def rpy_from_matrix(R: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw [rad] with R = Rz(yaw) Ry(pitch) Rx(roll)."""
    if not (isinstance(R, np.ndarray) and R.dtype == np.float64 and R.shape == (3, 3)):
        R = np.asarray(R, dtype=float).reshape(3, 3)
    return matrix_rpy(R)


@dataclass
class Observation:
    """What the controller sees at one control tick: the robot's own sensors.

    Attributes:
        t: Time [s].
        quat: IMU orientation quaternion [w, x, y, z] of the trunk in {w}.
        gyro: Angular velocity (3,) of the trunk in {s} [rad/s].
        acc: Specific force (3,) in {s} [m/s^2] (accelerometer: a - g).
        q: Joint angles (4, 3) [rad], legs in LEG_NAMES order.
        qd: Joint velocities (4, 3) [rad/s].
        foot_force: Normal force (4,) [N] of each foot's contact sensor (0 in the air).
        truth: Optional ground-truth body state (simulation only).
    """

    t: float
    quat: np.ndarray
    gyro: np.ndarray
    acc: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    foot_force: np.ndarray
    truth: BodyState | None = None


@dataclass
class JointCommand:
    """Joint servo set-points, feedforward torques and (optionally) servo gains.

    Every array is (4, 3), legs in LEG_NAMES order. The joint servo applies
    ``kp (q_des - q) + kd (qd_des - qd) + tau_ff``, clipped at the torque limit;
    ``kp`` and ``kd`` of None keep the model's default gains, and ``kp = kd = 0``
    makes that joint a pure torque source.

    Attributes:
        q_des: Desired joint angles [rad].
        qd_des: Desired joint velocities [rad/s].
        tau_ff: Feedforward torques [N m] added to the servo's PD output.
        kp: Servo stiffness per joint [N m/rad], or None.
        kd: Servo damping per joint [N m s/rad], or None.
    """

    q_des: np.ndarray
    qd_des: np.ndarray
    tau_ff: np.ndarray
    kp: np.ndarray | None = None
    kd: np.ndarray | None = None

    def gains(self, kp: float, kd: float) -> tuple[np.ndarray | float, np.ndarray | float]:
        """The servo gains this command asks for, given the model's defaults."""
        return (self.kp if self.kp is not None else kp, self.kd if self.kd is not None else kd)

    def joint_torques(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        kp: float,
        kd: float,
        torque_limits: tuple[float, float, float],
    ) -> np.ndarray:
        """The joint torques (4, 3) [N m] the servos apply for this command.

        tau = clip(kp (q_des - q) + kd (qd_des - qd) + tau_ff, -limit, limit): the
        hydraulic joint servo in position mode (the simulator runs the same law).

        Args:
            q: Joint angles (4, 3) [rad].
            qd: Joint velocities (4, 3) [rad/s].
            kp: The model's default servo stiffness [N m/rad] (used if ``self.kp`` is None).
            kd: The model's default servo damping [N m s/rad] (used if ``self.kd`` is None).
            torque_limits: Limits [N m] of hip, thigh, calf.
        """
        lim = np.asarray(torque_limits, dtype=float)
        kp_, kd_ = self.gains(kp, kd)
        tau = kp_ * (self.q_des - q) + kd_ * (self.qd_des - qd) + self.tau_ff
        return np.clip(tau, -lim, lim)


@runtime_checkable
class Controller(Protocol):
    """What the run loop needs of a controller.

    Attributes:
        name: The registered name.
        log_channels: Names of the internal signals logged each logged tick
            (written as ``ctrl_<channel>`` columns), in the order of
            :meth:`log_values`.
    """

    name: str
    log_channels: tuple[str, ...]

    def reset(self, p0: np.ndarray) -> None:
        """Start a new run with the CoM at p0 (3,) [m] in {w}, at rest."""
        ...

    def step(self, obs: Observation) -> JointCommand:
        """One control tick."""
        ...

    def log_values(self) -> list[float]:
        """The current values of :attr:`log_channels` (NaN where not defined)."""
        ...

    def statistics(self) -> dict[str, Any]:
        """Counters of the run so far (e.g. QP fallbacks), for the metrics."""
        ...
