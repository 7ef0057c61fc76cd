"""Disturbances: what the world does to the robot during a run, behind one interface.

The run loop (:func:`quadvmc.experiments.run`) calls every disturbance's hooks and
knows nothing else about them:

* ``reset(sim)`` once, after the simulation has been reset to the start pose;
* ``apply(sim, t)`` at every control tick, before the controller and the step,
  ``t`` the simulation time [s] of the tick's observation;
* ``observe(obs)`` on every observation before the controller gets it;
* ``summary(t_end)`` once at the end: what was applied (for the metrics).

Disturbances that change the world's geometry (terrain, a friction patch) are model
options (:mod:`quadvmc.sim.ground`), set before the model is built, not hooks.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, Protocol, runtime_checkable

import numpy as np

from quadvmc.errors import ParameterError, check_finite, check_nonnegative, check_positive
from quadvmc.interface import Observation
from quadvmc.sim.base import Simulator

__all__ = [
    "Disturbance",
    "Payload",
    "Push",
    "SensorLatency",
    "WeakActuators",
    "composite_inertia",
    "push_force",
]


@runtime_checkable
class Disturbance(Protocol):
    """The hooks the run loop calls (see the module docstring)."""

    def reset(self, sim: Simulator) -> None:
        """Called once after the simulation is reset to the start pose."""

    def apply(self, sim: Simulator, t: float) -> None:
        """Called at every control tick [s] before the controller, before the step."""

    def observe(self, obs: Observation) -> Observation:
        """The observation the controller gets (identity unless sensors are disturbed)."""

    def summary(self, t_end: float) -> dict[str, Any]:
        """What was applied, up to the run's end ``t_end`` [s]."""


class Push:
    """A constant horizontal force on the trunk's CoM from ``start`` for ``duration``.

    Args:
        force: Magnitude [N].
        direction_deg: Direction [deg] in the horizontal plane from +x toward +y.
        start: Start time [s].
        duration: Duration [s].
    """

    def __init__(self, force: float, direction_deg: float, start: float, duration: float) -> None:
        self.magnitude = float(force)
        self.direction_deg = float(direction_deg)
        self.force = push_force(self.magnitude, self.direction_deg)
        self.duration = float(duration)
        self.t0 = float(start)
        self.t1 = self.t0 + self.duration
        self._on = False

    def reset(self, sim: Simulator) -> None:
        self._on = False

    def apply(self, sim: Simulator, t: float) -> None:
        want = self.t0 <= t < self.t1
        if want != self._on:
            sim.set_external_wrench(self.force if want else np.zeros(3))
            self._on = want

    def observe(self, obs: Observation) -> Observation:
        return obs

    def summary(self, t_end: float) -> dict[str, Any]:
        """The push as the metrics take it; ``t_end``: the time the run reached [s]
        (one control period past its last tick). A run that ends during the push
        applied only part of its impulse; one that ends before it, none."""
        impulse = self.magnitude * self.duration
        applied_s = min(max(min(self.t1, t_end) - self.t0, 0.0), self.t1 - self.t0)
        whole = applied_s >= (self.t1 - self.t0) - 1e-12
        return {
            "force_N": self.magnitude,
            "duration_s": self.duration,
            "impulse_Ns": impulse,
            "direction_deg": self.direction_deg,
            "start_s": self.t0,
            "applied": applied_s > 0.0,
            "applied_impulse_Ns": impulse if whole else self.magnitude * applied_s,
        }


def composite_inertia(
    mass: float,
    com: np.ndarray,
    inertia_diag: np.ndarray,
    quat: np.ndarray,
    payload_mass: float,
    payload_pos: np.ndarray,
    payload_inertia_diag: np.ndarray,
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """Mass properties of a body with a rigid payload attached (parallel-axis theorem).

    Args:
        mass: Body mass [kg].
        com: Body CoM (3,) [m] in the body frame.
        inertia_diag: Principal moments (3,) [kg m^2] about the CoM.
        quat: Orientation [w, x, y, z] of the principal axes in the body frame.
        payload_mass: Payload mass [kg].
        payload_pos: Payload CoM (3,) [m] in the body frame.
        payload_inertia_diag: Payload moments (3,) [kg m^2] about its CoM, axes
            parallel to the body frame.

    Returns:
        (mass [kg], CoM (3,) [m], principal moments (3,) [kg m^2], principal axes
        quaternion [w, x, y, z]), all in the body frame.
    """
    from quadvmc.estimation import quat_to_matrix

    m1, m2 = float(mass), float(payload_mass)
    c1, c2 = np.asarray(com, dtype=float), np.asarray(payload_pos, dtype=float)
    m = m1 + m2
    c = (m1 * c1 + m2 * c2) / m
    R = quat_to_matrix(np.asarray(quat, dtype=float))
    I1 = R @ np.diag(inertia_diag) @ R.T
    I2 = np.diag(np.asarray(payload_inertia_diag, dtype=float))

    def shift(d: np.ndarray) -> np.ndarray:
        return float(d @ d) * np.eye(3) - np.outer(d, d)

    I = I1 + m1 * shift(c1 - c) + I2 + m2 * shift(c2 - c)
    moments, axes = np.linalg.eigh(I)
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    return m, c, moments, _matrix_to_quat(axes)


def _matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """A rotation matrix as a unit quaternion [w, x, y, z] (Shepperd's method)."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).reshape(-1))
    return q


class Payload:
    """A rigid payload clamped onto the trunk at ``t_drop`` (it stays to the end).

    From ``t_drop`` on the trunk's mass, CoM and inertia are those of trunk and payload
    together (:func:`composite_inertia`, written to ``model.body_mass``,
    ``body_ipos``, ``body_inertia`` and ``body_iquat``, which MuJoCo's dynamics read
    at every step; ``body_sameframe`` is cleared so that the moved CoM is used). The
    payload arrives moving with the trunk (a load set down, not thrown: no impact), as
    a solid box of ``size`` at ``offset_in_body``. The constants MuJoCo derives at
    compile time (``dof_invweight0``, used only to scale constraint regularisation)
    keep their values.

    Args:
        mass: Payload mass [kg].
        offset_in_body: Payload CoM (3,) [m] in the trunk frame {s}.
        t_drop: When it is set down [s].
        size: Half sizes (3,) [m] of the payload box.
    """

    def __init__(
        self,
        mass: float,
        offset_in_body: np.ndarray,
        t_drop: float,
        size: tuple[float, float, float] = (0.15, 0.15, 0.05),
    ) -> None:
        self.mass = check_positive("payload.mass", mass)
        self.offset = np.asarray(offset_in_body, dtype=float)
        if self.offset.shape != (3,) or not np.all(np.isfinite(self.offset)):
            raise ParameterError("payload.offset", offset_in_body, "expected 3 finite numbers")
        self.t_drop = check_nonnegative("payload.t_drop", t_drop)
        self.size = np.asarray(size, dtype=float)
        self._dropped = False
        self._original: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None

    def reset(self, sim: Simulator) -> None:
        if self._original is None:
            self._original = sim.trunk_inertia()
        else:  # a reused simulation: the trunk as built
            sim.set_trunk_inertia(*self._original)
        self._dropped = False

    def apply(self, sim: Simulator, t: float) -> None:
        if self._dropped or t < self.t_drop:
            return
        assert self._original is not None, "reset() first"
        mass, ipos, inertia, iquat = self._original
        a, b, c = 2.0 * self.size
        box = self.mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
        m_new, c_new, moments, q_new = composite_inertia(
            mass, ipos, inertia, iquat, self.mass, self.offset, box
        )
        sim.set_trunk_inertia(m_new, c_new, moments, q_new)
        self._dropped = True

    def observe(self, obs: Observation) -> Observation:
        return obs

    def summary(self, t_end: float) -> dict[str, Any]:
        return {
            "payload_kg": self.mass,
            "payload_offset_m": self.offset.tolist(),
            "payload_t_s": self.t_drop,
            "payload_applied": self._dropped,
        }


class SensorLatency:
    """The controller gets the sensor readings of ``latency`` seconds ago.

    On top of MuJoCo's own one-physics-step latency (see
    :meth:`~quadvmc.sim.env.MujocoSim.step`). The observation's time stays the
    present (the controller's clock is not delayed) and so does the ground truth
    (the metrics and the fall check use it); a controller that reads the ground truth
    as its state is therefore not delayed.

    Args:
        latency: Delay [s], rounded to whole control periods.
        control_period: The control period [s].
    """

    def __init__(self, latency: float, control_period: float) -> None:
        check_nonnegative("sensors.latency_s", latency)
        check_positive("control_period", control_period)
        self.ticks = int(round(latency / control_period))
        self.latency = self.ticks * control_period
        self._buf: deque[Observation] = deque(maxlen=self.ticks + 1)

    def reset(self, sim: Simulator) -> None:
        self._buf.clear()

    def apply(self, sim: Simulator, t: float) -> None:
        pass

    def observe(self, obs: Observation) -> Observation:
        if self.ticks == 0:
            return obs
        self._buf.append(obs)
        old = self._buf[0]  # the oldest kept: `ticks` ticks ago once the buffer is full
        return old.replace(t=obs.t, truth=obs.truth)

    def summary(self, t_end: float) -> dict[str, Any]:
        return {"latency_s": self.latency}


class WeakActuators:
    """Every actuator's torque limit scaled by ``scale`` (0.7: 30 % weaker).

    The controller is not told: it still plans with the robot's nominal limits.

    Args:
        scale: Factor on the torque limits [-], in (0, 1].
    """

    def __init__(self, scale: float) -> None:
        s = check_finite("actuators.torque_scale", scale)
        if not 0.0 < s <= 1.0:
            raise ParameterError("actuators.torque_scale", scale, "expected 0 < scale <= 1")
        self.scale = s

    def reset(self, sim: Simulator) -> None:
        limits = np.tile(np.asarray(sim.robot.torque_limits, dtype=float), 4)
        sim.set_torque_limits(self.scale * limits)

    def apply(self, sim: Simulator, t: float) -> None:
        pass

    def observe(self, obs: Observation) -> Observation:
        return obs

    def summary(self, t_end: float) -> dict[str, Any]:
        return {"torque_scale": self.scale}


def push_force(force: float, direction_deg: float) -> np.ndarray:
    """A horizontal force (3,) [N] of ``force`` [N] toward ``direction_deg`` [deg] in {w}."""
    a = math.radians(direction_deg)
    return force * np.array([math.cos(a), math.sin(a), 0.0])
