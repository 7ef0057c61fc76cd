"""The registry of robots: the paper's and the quadrupeds of example-robot-data.

Each entry names its file inside example-robot-data (the Pinocchio project's robot
collection, ``pip install 'quadvmc[robots]'``) and the defaults that the file does not
give: a standing configuration, the foot contact radius, joint damping and armature.
Numpy only; the files are read by :func:`quadvmc.load_robot` (``sim/robot_file.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from quadvmc.errors import ParameterError, SetupError

ROBOTS_PACKAGE = "example-robot-data"
"""The distribution that holds the robot files."""

ROBOTS_FOLDER = "cmeel.prefix/share/example-robot-data/robots"
"""Where that distribution puts them, relative to its site-packages."""


@dataclass(frozen=True)
class RobotEntry:
    """One registered robot.

    Attributes:
        name: Registry name.
        path: The file inside example-robot-data's robots folder ("" for the paper's).
        text: One line about the robot.
        stand_front, stand_hind: Standing joint angles (hip, thigh, knee) [rad] of the
            front and hind legs (the knees bent; the IK's preferred branch).
        foot_radius: Radius [m] of the foot contact sphere (where the file has none).
        joint_damping: Viscous joint damping [N m s/rad] (the files give none).
        joint_armature: Rotor inertia [kg m^2] added to each joint (the files give none).
    """

    name: str
    path: str
    text: str
    stand_front: tuple[float, float, float]
    stand_hind: tuple[float, float, float]
    foot_radius: float
    joint_damping: float
    joint_armature: float


_UNITREE = ((0.0, 0.8, -1.6), (0.0, 0.8, -1.6))

ROBOTS: dict[str, RobotEntry] = {
    e.name: e
    for e in (
        RobotEntry("paper", "", "the paper's robot (Table 1) with quadvmc's mass model",
                   (0.0, -0.65, 1.3), (0.0, -0.65, 1.3), 0.025, 0.0, 0.0),
        RobotEntry("hyq", "hyq_description/robots/hyq_no_sensors.urdf",
                   "IIT HyQ, hydraulic (the paper's class of robot)",
                   (0.0, 0.7, -1.4), (0.0, -0.7, 1.4), 0.021, 1.0, 0.05),
        RobotEntry("anymal_b", "anymal_b_simple_description/robots/anymal.urdf",
                   "ANYbotics ANYmal B", (0.0, 0.5, -1.0), (0.0, -0.5, 1.0), 0.031, 0.5, 0.02),
        RobotEntry("anymal_c", "anymal_c_simple_description/urdf/anymal.urdf",
                   "ANYbotics ANYmal C", (0.0, 0.5, -1.0), (0.0, -0.5, 1.0), 0.03, 0.5, 0.02),
        RobotEntry("go1", "go1_description/urdf/go1.urdf", "Unitree Go1", *_UNITREE,
                   0.02, 0.1, 0.01),
        RobotEntry("go2", "go2_description/urdf/go2.urdf", "Unitree Go2", *_UNITREE,
                   0.022, 0.1, 0.01),
        RobotEntry("a1", "a1_description/urdf/a1.urdf", "Unitree A1", *_UNITREE,
                   0.02, 0.1, 0.01),
        RobotEntry("b1", "b1_description/urdf/b1.urdf", "Unitree B1", *_UNITREE,
                   0.03, 0.5, 0.02),
        RobotEntry("solo12", "solo_description/robots/solo12.urdf",
                   "ODRI Solo12 (open hardware, 2.5 kg)", (0.0, 0.8, -1.6), (0.0, -0.8, 1.6),
                   0.016, 0.01, 0.0005),
    )
}  # fmt: skip
"""Registered robots by name; ``paper`` is the default."""

DEFAULT_ROBOT = "paper"
"""The robot :func:`quadvmc.load_robot` loads without a source."""


def robots_dir() -> Path:
    """The folder of example-robot-data's robots.

    Raises:
        SetupError: The package is not installed.
    """
    from importlib import metadata

    try:
        dist = metadata.distribution(ROBOTS_PACKAGE)
    except metadata.PackageNotFoundError:
        raise SetupError(
            f"{ROBOTS_PACKAGE} is not installed", "pip install 'quadvmc[robots]'"
        ) from None
    return Path(str(dist.locate_file(ROBOTS_FOLDER)))


def robot_entry(name: str) -> RobotEntry:
    """A registered robot by name.

    Raises:
        ParameterError: Not a registered name.
    """
    try:
        return ROBOTS[name]
    except KeyError:
        raise ParameterError("robot", name, f"expected one of {sorted(ROBOTS)} or a file") from None


def robot_file(name: str) -> Path:
    """The file of a registered robot (not the paper's, which has none)."""
    entry = robot_entry(name)
    if not entry.path:
        raise ParameterError("robot", name, "is defined by parameters, not a file")
    return robots_dir() / entry.path
