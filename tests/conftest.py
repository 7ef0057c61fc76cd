"""Shared fixtures: the robot, a seeded random generator, random configurations."""

from __future__ import annotations

import numpy as np
import pytest

from quadvmc.params import LEG_NAMES, RobotParams, paper_robot


@pytest.fixture
def robot() -> RobotParams:
    return paper_robot()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


def random_configs(
    robot: RobotParams, leg: str, rng: np.random.Generator, n: int, margin: float = 0.05
) -> np.ndarray:
    """n random joint vectors inside a leg's joint limits (shrunk by margin [rad])."""
    lim = robot.joint_limits(leg)
    return rng.uniform(lim[:, 0] + margin, lim[:, 1] - margin, size=(n, 3))


@pytest.fixture(params=LEG_NAMES)
def leg_name(request: pytest.FixtureRequest) -> str:
    return str(request.param)
