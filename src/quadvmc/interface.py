"""Types shared by the simulator and the controllers.

The simulator (:mod:`quadvmc.sim`) produces an :class:`Observation` and consumes a
:class:`JointCommand`; a controller (:mod:`quadvmc.controllers`) maps one to the
other. Both import this module and neither imports the other.

A controller is any object with the :class:`Controller` protocol: ``reset``,
``step(observation, estimate) -> JointCommand``, the estimator it wants
(``estimator_name``) and the feet that estimator is to trust (``stance_feet``), and a
description of the internal signals it logs (``log_channels`` and ``log_values``) and
of its run statistics (``statistics``), which the logs, metrics and report take as
they are. The run loop runs the estimator (:mod:`quadvmc.estimation`) once a tick,
before the controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from quadvmc.jit import kernel

PACKED_STATE_SIZE = 18
"""Length of a packed body state (:meth:`BodyState.from_packed`): p (3), v (3),
omega (3), R (9, row by row)."""


class _View:
    """A field that is a view of a part of its owner's backing array (the attribute
    ``source``), made when first read and kept in the slot ``_<name>``; a field set is
    kept as given (:class:`BodyState`) or written into the array (:class:`Observation`:
    ``write``)."""

    def __init__(
        self, start: int, stop: int, shape: tuple[int, ...], source: str, write: bool = False
    ) -> None:
        self.start, self.stop, self.shape = start, stop, shape
        self.source, self.write = source, write
        self.name = self.slot = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name, self.slot = name, "_" + name

    def __get__(self, obj: Any, owner: type | None = None) -> np.ndarray:
        if obj is None:  # pragma: no cover - the class attribute itself
            return self  # type: ignore[return-value]
        v = getattr(obj, self.slot)
        if v is None:
            v = getattr(obj, self.source)[self.start : self.stop]
            if len(self.shape) > 1:
                v = v.reshape(self.shape)
            setattr(obj, self.slot, v)
        return v

    def __set__(self, obj: Any, value: Any) -> None:
        if self.write:
            getattr(obj, self.source)[self.start : self.stop] = _reading_values(self.name, value)
        else:
            setattr(obj, self.slot, value)


class BodyState:
    """Body (trunk CoM) state.

    Attributes:
        p: Position (3,) in {w} [m].
        v: Linear velocity (3,) in {w} [m/s].
        R: Orientation R_ws (3, 3).
        omega: Angular velocity (3,) in {s} [rad/s].
        rpy_of_R: :attr:`rpy` of R where its maker has worked it out already (the
            simulator's truth), else None; R is then not to be changed.

    The simulator's truth is made from one packed array (:meth:`from_packed`), its
    fields views of it (v, R and omega made when first read).
    """

    __slots__ = ("p", "_v", "_R", "_omega", "rpy_of_R", "_packed")

    v = _View(3, 6, (3,), "_packed")
    omega = _View(6, 9, (3,), "_packed")
    R = _View(9, 18, (3, 3), "_packed")

    def __init__(
        self,
        p: np.ndarray,
        v: np.ndarray,
        R: np.ndarray,
        omega: np.ndarray,
        rpy_of_R: tuple[float, float, float] | None = None,
    ) -> None:
        self.p = p
        self._v: np.ndarray | None = v
        self._R: np.ndarray | None = R
        self._omega: np.ndarray | None = omega
        self.rpy_of_R = rpy_of_R
        self._packed: np.ndarray | None = None

    @classmethod
    def from_packed(
        cls, packed: np.ndarray, rpy_of_R: tuple[float, float, float] | None = None
    ) -> BodyState:
        """A state whose fields are views of ``packed`` (float64 (:data:`PACKED_STATE_SIZE`,):
        p, v, omega, R row by row; kept, not copied, so not to be changed)."""
        state = cls.__new__(cls)
        state.p = packed[0:3]  # read every tick (the others when asked for)
        state._v = state._R = state._omega = None
        state.rpy_of_R, state._packed = rpy_of_R, packed
        return state

    @property
    def packed(self) -> np.ndarray:
        """The state as one float64 array (:data:`PACKED_STATE_SIZE`,): p, v, omega, R row
        by row (:func:`split_state`), for compiled ticks that take it in one argument;
        made once from the fields where the state was not made packed."""
        packed = self._packed
        if packed is None:
            packed = np.empty(PACKED_STATE_SIZE)
            packed[0:3], packed[3:6] = self.p, self.v
            packed[6:9], packed[9:18] = self.omega, np.asarray(self.R, dtype=float).reshape(9)
            self._packed = packed
        return packed

    @property
    def rpy(self) -> tuple[float, float, float]:
        """Roll, pitch, yaw [rad] (Z-Y-X Euler angles of R)."""
        r = self.rpy_of_R
        return rpy_from_matrix(self.R) if r is None else r

    def __repr__(self) -> str:
        return f"BodyState(p={self.p!r}, v={self.v!r}, R={self.R!r}, omega={self.omega!r})"


@kernel
def split_state(packed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The views (p (3,) [m], v (3,) [m/s], omega (3,) [rad/s], R (3, 3)) of a packed body
    state (:attr:`BodyState.packed`)."""
    return packed[0:3], packed[3:6], packed[6:9], packed[9:18].reshape(3, 3)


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


READINGS_SIZE = 38
"""Length of :attr:`Observation.readings`."""

READINGS_LAYOUT: tuple[tuple[str, int, int, tuple[int, ...]], ...] = (
    ("quat", 0, 4, (4,)),
    ("gyro", 4, 7, (3,)),
    ("acc", 7, 10, (3,)),
    ("q", 10, 22, (4, 3)),
    ("qd", 22, 34, (4, 3)),
    ("foot_force", 34, 38, (4,)),
)
"""Where each reading lies in :attr:`Observation.readings`: (field, start, stop, shape);
q and qd row by row (legs in LEG_NAMES order)."""

_AT = {name: (start, stop, shape) for name, start, stop, shape in READINGS_LAYOUT}
_READING_NAMES = tuple(_AT)


@kernel
def split_readings(
    readings: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The views (quat, gyro, acc, q (4, 3), qd (4, 3), foot_force) of an observation's
    readings (:data:`READINGS_LAYOUT`), for compiled ticks that take them in one array."""
    legs = readings[10:34].reshape(2, 4, 3)  # q, qd: one reshape
    return readings[0:4], readings[4:7], readings[7:10], legs[0], legs[1], readings[34:38]


def _reading_values(name: str, value: Any) -> np.ndarray:
    start, stop, shape = _AT[name]
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape[0] != stop - start:
        raise ValueError(f"observation {name}: {v.shape[0]} values, expected shape {shape}")
    return v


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
        readings: The six readings in one float64 array (:data:`READINGS_SIZE`,), laid
            out as :data:`READINGS_LAYOUT`, for compiled code that takes them in one
            argument (:func:`split_readings`).

    The fields are views of ``readings`` (made when first read; a compiled tick reads
    ``readings`` only): the readings given to the constructor are copied into it, and
    setting a field writes into it. The simulator makes its observation from the array
    it gathered (:meth:`from_readings`, not copied).
    """

    __slots__ = ("t", "truth", "readings", "_quat", "_gyro", "_acc", "_q", "_qd", "_foot_force")

    quat = _View(*_AT["quat"], "readings", write=True)
    gyro = _View(*_AT["gyro"], "readings", write=True)
    acc = _View(*_AT["acc"], "readings", write=True)
    q = _View(*_AT["q"], "readings", write=True)
    qd = _View(*_AT["qd"], "readings", write=True)
    foot_force = _View(*_AT["foot_force"], "readings", write=True)

    def __init__(
        self,
        t: float,
        quat: np.ndarray,
        gyro: np.ndarray,
        acc: np.ndarray,
        q: np.ndarray,
        qd: np.ndarray,
        foot_force: np.ndarray,
        truth: BodyState | None = None,
    ) -> None:
        r = np.empty(READINGS_SIZE)
        given = (quat, gyro, acc, q, qd, foot_force)
        for (name, start, stop, _), value in zip(READINGS_LAYOUT, given, strict=True):
            r[start:stop] = _reading_values(name, value)
        self._set(t, r, truth)

    def _set(self, t: float, readings: np.ndarray, truth: BodyState | None) -> None:
        self.t, self.truth, self.readings = t, truth, readings
        self._quat = self._gyro = self._acc = self._q = self._qd = self._foot_force = None

    @classmethod
    def from_readings(
        cls, t: float, readings: np.ndarray, truth: BodyState | None = None
    ) -> Observation:
        """An observation of ``readings`` (float64 (:data:`READINGS_SIZE`,), laid out as
        :data:`READINGS_LAYOUT`; kept, not copied)."""
        obs = cls.__new__(cls)
        obs._set(t, readings, truth)
        return obs

    def replace(self, **changes: Any) -> Observation:
        """A copy with some attributes changed (as :func:`dataclasses.replace`): it
        shares the readings unless a reading is changed (then they are copied)."""
        fields = {k: v for k, v in changes.items() if k in _AT}
        for name in changes:
            if name not in ("t", "truth") and name not in _AT:
                raise TypeError(f"Observation has no field {name!r}")
        new = Observation.from_readings(
            changes.get("t", self.t),
            self.readings.copy() if fields else self.readings,
            changes.get("truth", self.truth),
        )
        for name, value in fields.items():
            setattr(new, name, value)
        return new

    def __repr__(self) -> str:
        fields = ", ".join(f"{name}={getattr(self, name)!r}" for name in ("t", *_READING_NAMES))
        return f"Observation({fields}, truth={self.truth!r})"


@dataclass(slots=True)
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

    Each tick the loop calls ``estimate = estimator.update(obs, controller.stance_feet)``
    (no estimator where ``estimator_name`` is None: the estimate is None), then
    ``controller.step(obs, estimate)``.

    Attributes:
        name: The registered name.
        log_channels: Names of the internal signals logged each logged tick
            (written as ``ctrl_<channel>`` columns, after the estimator's), in the
            order of :meth:`log_values`.
        estimator_name: The registered estimator the controller acts on
            (:func:`quadvmc.estimation.make_estimator`), or None for none.
        stance_feet: (4,) bool, the feet the estimator is to take as still on the
            ground at the next tick (written by :meth:`step`; all before the first).
    """

    name: str
    log_channels: tuple[str, ...]
    estimator_name: str | None
    stance_feet: np.ndarray

    def reset(self, p0: np.ndarray) -> None:
        """Start a new run with the CoM at p0 (3,) [m] in {w}, at rest."""
        ...

    def step(self, obs: Observation, estimate: BodyState | None) -> JointCommand:
        """One control tick: the observation and the estimator's body state of it (None
        without an estimator)."""
        ...

    def log_values(self) -> list[float]:
        """The current values of :attr:`log_channels` (NaN where not defined)."""
        ...

    def statistics(self) -> dict[str, Any]:
        """Counters of the run so far (e.g. QP fallbacks), for the metrics."""
        ...
