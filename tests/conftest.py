"""Shared fixtures: the robot, a seeded random generator, random configurations.

Running the tests (from the repository root, quadvmc installed or ``PYTHONPATH=src``)::

    python -m pytest                  # everything, what `make test` runs (< 4 min on 2 cores)
    python -m pytest -m "not slow"    # the fast subset (< 1 min on 2 cores)
    python -m pytest -m slow          # only the slow ones

A test that takes more than about 3 s (a fresh process, a multi-second simulation, a
video, a bench with workers) carries ``@pytest.mark.slow``; the marker is registered in
``pyproject.toml``. ``tests/test_jit_agreement.py`` (every controller's closed loop
interpreted against compiled) is slow and belongs to the full run.
"""

from __future__ import annotations

import signal

import numpy as np
import pytest

from quadvmc.model.params import LEG_NAMES, LinkInertia, RobotParams, paper_robot, small_robot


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


def offset_robot() -> RobotParams:
    """A robot with off-axis centres of mass everywhere (catches com/axis mix-ups)."""
    return paper_robot().replace(
        trunk=LinkInertia(55.0, (0.03, -0.02, 0.01), (1.2, 5.9, 6.4)),
        hip_link=LinkInertia(2.2, (0.012, -0.007, -0.025), (0.003, 0.0026, 0.004)),
        thigh=LinkInertia(3.7, (-0.01, 0.015, -0.16), (0.045, 0.041, 0.0042)),
        calf=LinkInertia(1.3, (0.006, -0.004, -0.2), (0.019, 0.0186, 0.0006)),
        knee_sign=(1, -1, 1, -1),
    )


ROBOTS = {"paper": paper_robot, "small": small_robot, "offset": offset_robot}
"""The robots the reference tests (MuJoCo, Pinocchio) run on."""


@pytest.fixture(params=sorted(ROBOTS))
def any_robot(request: pytest.FixtureRequest) -> RobotParams:
    return ROBOTS[str(request.param)]()


@pytest.fixture
def leg_dynamics_cls() -> type:
    from quadvmc.model.dynamics import LegDynamics

    return LegDynamics


def random_theta(robot: RobotParams, leg: str, rng: np.random.Generator) -> np.ndarray:
    """Joint angles inside a leg's limits (2e-2 rad margin)."""
    lim = robot.joint_limits(leg)
    return rng.uniform(lim[:, 0] + 0.02, lim[:, 1] - 0.02)


def random_gravity(rng: np.random.Generator) -> np.ndarray:
    """Gravity of 9.81 m/s^2 in a random direction."""
    g = rng.normal(size=3)
    return 9.81 * g / np.linalg.norm(g)


def random_wrench(rng: np.random.Generator) -> np.ndarray:
    """A random foot wrench [m; f] of realistic size."""
    return np.concatenate([rng.normal(scale=5.0, size=3), rng.normal(scale=80.0, size=3)])


@pytest.fixture(scope="session")
def gl_backend() -> str:
    """The headless OpenGL backend; skips, saying why, where none works."""
    from quadvmc.viz.render import RenderBackendError, select_gl_backend

    try:
        return select_gl_backend()
    except RenderBackendError as exc:
        pytest.skip(f"no headless OpenGL backend (install libegl1 libgl1-mesa-dri): {exc}")


def default_signals() -> None:
    """``preexec_fn`` of a child process that is sent SIGINT or SIGTERM: both at their
    default action, as in a terminal's job. A shell's background job (``make test &``,
    nohup) starts with SIGINT ignored, and a child inherits that, so a Ctrl-C test
    would otherwise test nothing but the ignoring."""
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_DFL)
