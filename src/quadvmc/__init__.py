"""quadvmc: quadruped locomotion with PoE kinematics, Newton-Euler dynamics and a
virtual spring-damping body controller, simulated in MuJoCo.

Quick start::

    import quadvmc as qv
    robot = qv.Quadruped()                 # the paper's robot (Table 1) with our mass model
    leg = robot.leg("RF")
    T_sb = leg.fk([0.0, -0.7, 1.3])        # foot pose in the body frame {s}
    theta = leg.ik(T_sb[:3, 3])            # back to joint angles
"""

from quadvmc.errors import (
    FootUnreachable,
    JointLimitError,
    ParameterError,
    QuadvmcError,
    RunInterrupted,
    ShapeError,
    SimulationError,
)
from quadvmc.model.description import RobotDescription
from quadvmc.model.dynamics import LegDynamics
from quadvmc.model.kinematics import LegKinematics
from quadvmc.model.params import LEG_NAMES, LinkInertia, RobotParams, paper_robot, small_robot
from quadvmc.model.quadruped import Quadruped
from quadvmc.sim.robot_file import load_robot

__version__ = "0.1.0"

__all__ = [
    "LEG_NAMES",
    "FootUnreachable",
    "JointLimitError",
    "LegDynamics",
    "LegKinematics",
    "LinkInertia",
    "ParameterError",
    "Quadruped",
    "QuadvmcError",
    "RobotDescription",
    "RobotParams",
    "RunInterrupted",
    "ShapeError",
    "SimulationError",
    "load_robot",
    "paper_robot",
    "small_robot",
]
