"""The simulator interface: what the run loop, the disturbances and the environments use.

A simulator is reset to a pose, stepped one control period at a time by a joint
command (each step returns the observation after it), pushed by an external wrench on
the trunk, and asked for the ground truth the metrics need. The read-only queries
below serve the logs, the metrics and the fall check; the two world edits serve the
disturbances (:mod:`quadvmc.sim.disturbance`). :class:`~quadvmc.sim.env.MujocoSim` is
the one implementation.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from quadvmc.interface import BodyState, JointCommand, Observation
from quadvmc.model.params import RobotParams

__all__ = ["Simulator"]


@runtime_checkable
class Simulator(Protocol):
    """A simulated robot behind reset, step, an external wrench, the truth and close."""

    robot: RobotParams
    external_force: np.ndarray
    """The force (3,) [N] on the trunk's CoM in {w} now (:meth:`set_external_wrench`)."""

    @property
    def time(self) -> float:
        """Simulation time [s]."""
        ...

    @property
    def flat_ground(self) -> bool:
        """Whether the ground is the flat floor at height 0."""
        ...

    def reset(self, q: np.ndarray, trunk_height: float) -> Observation:
        """Trunk level at (0, 0, trunk_height) [m], joints at q (4, 3) [rad], at rest, no
        external wrench; returns the observation there."""
        ...

    def step(self, command: JointCommand) -> Observation:
        """Write ``command``, simulate one control period, return the observation.

        Raises:
            SimulationError: The simulation diverged (with the failing step's time).
        """
        ...

    def set_external_wrench(
        self, force: np.ndarray, torque: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 0.0)
    ) -> None:
        """A force (3,) [N] at the trunk's CoM and a torque (3,) [N m], world axes,
        until changed."""
        ...

    def truth(self) -> BodyState:
        """The trunk's true state now."""
        ...

    def close(self) -> None:
        """Release what the simulator holds."""
        ...

    def contacts(self) -> np.ndarray:
        """(4,) bool: which feet touch the ground now."""
        ...

    def log_state(self) -> list[float]:
        """The simulator's part of a log row."""
        ...

    def ground_height(self, x: float, y: float) -> float:
        """Height [m] of the ground at (x, y) [m] in {w}."""
        ...

    def torque_limits(self) -> np.ndarray:
        """The actuators' torque limits (12,) [N m] in force now."""
        ...

    def set_torque_limits(self, limits: np.ndarray) -> None:
        """The actuators' torque limits (12,) or (4, 3) [N m]."""
        ...

    def trunk_inertia(self) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """The trunk's mass [kg], CoM (3,) [m], principal moments (3,) [kg m^2] and
        their axes (quaternion [w, x, y, z]), in the trunk frame."""
        ...

    def set_trunk_inertia(
        self, mass: float, com: np.ndarray, moments: np.ndarray, axes: np.ndarray
    ) -> None:
        """Set the trunk's mass properties (as :meth:`trunk_inertia` gives them)."""
        ...
