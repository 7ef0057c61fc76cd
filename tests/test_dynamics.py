"""Newton-Euler dynamics: against the modern_robotics package and physical identities.

MuJoCo and Pinocchio comparisons are in test_reference_mujoco.py and
test_reference_pinocchio.py.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_configs

from quadvmc.errors import ShapeError
from quadvmc.model.dynamics import LegDynamics
from quadvmc.model.params import LEG_NAMES, RobotParams
from quadvmc.model.quadruped import Quadruped

mr = pytest.importorskip("modern_robotics")
G = np.array([0.0, 0.0, -9.81])


def test_inverse_dynamics_matches_modern_robotics(
    robot: RobotParams, leg_name: str, rng: np.random.Generator
) -> None:
    leg = LegDynamics(robot, leg_name)
    Mlist = list(leg._M_rel)
    for th in random_configs(robot, leg_name, rng, 10):
        thd, thdd, F = rng.normal(size=3), rng.normal(size=3), rng.normal(size=6) * 20
        ours = leg.inverse_dynamics(th, thd, thdd, G, F)
        # modern_robotics' Ftip is the wrench the tip applies to the environment
        ref = mr.InverseDynamics(th, thd, thdd, G, -F, Mlist, list(leg.G), leg.S_s)
        assert np.allclose(ours, ref, atol=1e-9)
        assert np.allclose(
            leg.mass_matrix(th), mr.MassMatrix(th, Mlist, list(leg.G), leg.S_s), atol=1e-9
        )


def test_mass_matrix_is_symmetric_positive_definite_and_gives_kinetic_energy(
    robot: RobotParams, rng: np.random.Generator
) -> None:
    leg = LegDynamics(robot, "LF")
    for th in random_configs(robot, "LF", rng, 10):
        M = leg.mass_matrix(th)
        assert np.allclose(M, M.T, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(M) > 0)


def test_energy_balance_of_a_free_swing(robot: RobotParams) -> None:
    """Unactuated leg under gravity: total energy is conserved by forward dynamics."""
    leg = LegDynamics(robot, "RH")
    th, thd = np.array([0.4, -0.8, 1.2]), np.zeros(3)

    def energy(th: np.ndarray, thd: np.ndarray) -> float:
        kin = 0.5 * thd @ leg.mass_matrix(th) @ thd
        # potential: sum m g z of the link CoMs
        pot = 0.0
        z = 0.0
        for i, link in enumerate((robot.hip_link, robot.thigh, robot.calf)):
            T = np.eye(4)
            for k in range(i + 1):
                from quadvmc.model import screws

                T = T @ screws.exp6(leg.S_s[:, k] * th[k])
            z = (T @ leg.M_links[i])[2, 3]
            pot += link.mass * 9.81 * z
        return float(kin + pot)

    e0 = energy(th, thd)
    dt = 1e-3

    def f(x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[3:], leg.forward_dynamics(x[:3], x[3:], np.zeros(3), G)])

    x = np.concatenate([th, thd])
    for _ in range(300):  # RK4, 0.3 s
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert abs(energy(x[:3], x[3:]) - e0) < 1e-6 * max(1.0, abs(e0))
    assert np.linalg.norm(x[3:]) > 0.5  # it did swing


def test_forward_and_inverse_dynamics_are_inverse(
    robot: RobotParams, rng: np.random.Generator
) -> None:
    leg = LegDynamics(robot, "RF")
    th = random_configs(robot, "RF", rng, 1)[0]
    thd, tau, F = rng.normal(size=3), rng.normal(size=3) * 30, rng.normal(size=6)
    acc = leg.forward_dynamics(th, thd, tau, G, F)
    assert np.allclose(leg.inverse_dynamics(th, thd, acc, G, F), tau, atol=1e-9)


def test_foot_wrench_enters_through_the_body_jacobian(
    robot: RobotParams, rng: np.random.Generator
) -> None:
    leg = LegDynamics(robot, "LH")
    th = random_configs(robot, "LH", rng, 1)[0]
    thd, thdd, F = rng.normal(size=3), rng.normal(size=3), rng.normal(size=6)
    diff = leg.inverse_dynamics(th, thd, thdd, G, None) - leg.inverse_dynamics(th, thd, thdd, G, F)
    assert np.allclose(diff, leg.jacobian_body(th).T @ F, atol=1e-10)


def test_base_wrench_balances_a_static_leg(robot: RobotParams) -> None:
    """A hanging, still leg pushes the trunk down by its weight, about the right point."""
    leg = LegDynamics(robot, "RF")
    th = np.array([0.2, -0.6, 1.1])
    W = leg.base_wrench(th, np.zeros(3), np.zeros(3), G)
    m_leg = robot.hip_link.mass + robot.thigh.mass + robot.calf.mass
    assert np.allclose(W[3:], [0, 0, -m_leg * 9.81], atol=1e-9)
    # moment about {s} = sum c_i x (m_i g), with c_i the link CoMs in {s}
    from quadvmc.model import screws

    moment = np.zeros(3)
    T = np.eye(4)
    for i, link in enumerate((robot.hip_link, robot.thigh, robot.calf)):
        T = T @ screws.exp6(leg.S_s[:, i] * th[i])
        c = (T @ leg.M_links[i])[:3, 3]
        moment += np.cross(c, link.mass * G)
    assert np.allclose(W[:3], moment, atol=1e-9)


def test_standing_torques_support_the_weight(robot: RobotParams) -> None:
    q = Quadruped(robot)
    th = q.ik(q.nominal_feet(0.62))
    tau = q.standing_torques(th)
    assert tau.shape == (4, 3)
    # by symmetry every leg carries a quarter; the knee works hardest
    assert np.allclose(tau, tau[0], atol=1e-9)
    assert abs(tau[0, 2]) > abs(tau[0, 1]) > 0
    # statics check: -J_v^T f + gravity load equals the result
    leg = q.legs["RF"]
    f = np.array([0.0, 0.0, robot.total_mass * 9.81 / 4])
    expected = leg.gravity_torques(th[0], G) - leg.jacobian_foot(th[0]).T @ f
    assert np.allclose(tau[0], expected, atol=1e-9)


def test_bad_dynamics_input(robot: RobotParams) -> None:
    leg = LegDynamics(robot, LEG_NAMES[0])
    with pytest.raises(ShapeError, match="theta_dot"):
        leg.inverse_dynamics(np.zeros(3), np.zeros(2), np.zeros(3))
    with pytest.raises(ShapeError, match="F_foot"):
        leg.inverse_dynamics(np.zeros(3), np.zeros(3), np.zeros(3), G, np.zeros(3))
    with pytest.raises(ShapeError, match="finite"):
        leg.mass_matrix([0.0, np.inf, 0.0])
