"""The whole robot: four legs on one trunk (paper section 2.2)."""

from __future__ import annotations

import numpy as np

from quadvmc.errors import ParameterError, as_array, check_positive
from quadvmc.model.chain import ChainLeg
from quadvmc.model.description import RobotDescription
from quadvmc.model.dynamics import STANDARD_GRAVITY, LegDynamics
from quadvmc.model.params import LEG_NAMES, RobotParams, paper_robot

LegModel = LegDynamics | ChainLeg
"""One leg's model: the paper robot's closed forms, or a described leg's general path."""


class Quadruped:
    """Kinematic and dynamic model of the robot, one :class:`LegDynamics` per leg.

    Args:
        robot: Robot parameters (the paper's robot by default), or a robot description
            (:func:`quadvmc.load_robot`): its legs are :class:`ChainLeg` models.

    Attributes:
        robot: The parameters (the paper's for a description, which they do not describe).
        description: The robot description, or None for parameters.
        legs: Leg models by name, in the paper's order RF, LF, LH, RH.
    """

    def __init__(self, robot: RobotParams | RobotDescription | None = None) -> None:
        self.description: RobotDescription | None = None
        self.legs: dict[str, LegModel]
        if isinstance(robot, RobotDescription):
            self.description = robot
            self.robot = paper_robot()
            self.legs = {leg.name: ChainLeg(leg) for leg in robot.legs}
            return
        if robot is not None and not isinstance(robot, RobotParams):
            raise ParameterError(
                "robot", robot, "expected a RobotParams or RobotDescription (or None: the paper's)"
            )
        self.robot = robot if robot is not None else paper_robot()
        self.legs = {n: LegDynamics(self.robot, n) for n in LEG_NAMES}

    def leg(self, name: str) -> LegModel:
        """The model of one leg by name (RF, LF, LH, RH)."""
        from quadvmc.model.params import leg_signs

        return self.legs[leg_signs(name).name]

    @property
    def total_mass(self) -> float:
        """Mass [kg] of the trunk and the four legs."""
        if self.description is not None:
            return self.description.total_mass
        return self.robot.total_mass

    def nominal_feet(self, stance_height: float) -> np.ndarray:
        """Foot centres (4, 3) in {s} directly below the hips, stance_height [m] below them.

        Raises:
            ParameterError: ``stance_height`` is not a positive finite number.
        """
        stance_height = check_positive("stance_height", stance_height)
        if self.description is not None:
            # below the first joint's axis point, at the foot's home x and y
            return np.array(
                [
                    [leg.M[0, 3], leg.M[1, 3], leg.joint_points[0, 2] - stance_height]
                    for leg in self.description.legs
                ]
            )
        return np.array(
            [self.robot.hip_position(n) + np.array([0.0, 0.0, -stance_height]) for n in LEG_NAMES]
        )

    def ik(self, p_feet_in_body: object) -> np.ndarray:
        """Joint angles (4, 3) [rad] placing the four foot centres (4, 3) given in {s}."""
        P = as_array(p_feet_in_body, (4, 3), "p_feet_in_body")
        return np.array([self.legs[n].ik(P[i]) for i, n in enumerate(LEG_NAMES)])

    def foot_positions(self, theta: object) -> np.ndarray:
        """Foot centres (4, 3) in {s} for joint angles (4, 3)."""
        th = as_array(theta, (4, 3), "theta")
        return np.array([self.legs[n].foot_position(th[i]) for i, n in enumerate(LEG_NAMES)])

    def standing_torques(
        self, theta: object, gravity: float = STANDARD_GRAVITY, weight_share: object = None
    ) -> np.ndarray:
        """Joint torques (4, 3) [N m] that hold the robot still, standing on the given legs.

        The trunk's weight plus the legs' own weight is carried by vertical ground
        reactions shared as ``weight_share`` (default: a static distribution over
        four feet that balances the moments about the CoM, by least squares).
        Each leg's torque is its gravity load minus J_v^T f (statics, eq. 23).

        Args:
            theta: Joint angles (4, 3) [rad] with the trunk level.
            gravity: Gravitational acceleration [m/s^2].
            weight_share: Optional (4,) fractions of the total weight per foot.
        """
        th = as_array(theta, (4, 3), "theta")
        W = self.total_mass * gravity
        feet = self.foot_positions(th)
        if weight_share is None:
            # Vertical forces f_z,i with sum = W and zero moment about the CoM's
            # vertical axes: [1; y_i; x_i] f = [W; 0; 0], minimum norm.
            A = np.vstack([np.ones(4), feet[:, 1], feet[:, 0]])
            fz = np.linalg.lstsq(A, np.array([W, 0.0, 0.0]), rcond=None)[0]
        else:
            share = as_array(weight_share, (4,), "weight_share")
            fz = share * W
        g = np.array([0.0, 0.0, -gravity])
        tau = np.zeros((4, 3))
        for i, n in enumerate(LEG_NAMES):
            leg = self.legs[n]
            F_foot = np.array([0.0, 0.0, 0.0, 0.0, 0.0, fz[i]])  # {b} is parallel to {s} here
            R_sb = leg.fk(th[i])[:3, :3]
            F_b = np.concatenate([np.zeros(3), R_sb.T @ F_foot[3:]])
            tau[i] = leg.inverse_dynamics(th[i], np.zeros(3), np.zeros(3), g, F_b)
        return tau
