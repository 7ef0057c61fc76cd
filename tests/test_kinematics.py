"""Leg kinematics: PoE against closed forms, finite differences, IK round trips."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_configs

from quadvmc.errors import FootUnreachable, JointLimitError, ShapeError
from quadvmc.model import screws
from quadvmc.model.kinematics import LegKinematics, jacobian_statics
from quadvmc.model.params import LEG_NAMES, LEGS, RobotParams, small_robot

FD_STEP = 1e-6  # [rad] central-difference step
FD_TOL = 1e-8  # absolute tolerance of a central difference with that step


def fd_twist_space(leg: LegKinematics, theta: np.ndarray, frame: str) -> np.ndarray:
    """Space Jacobian by central differences of FK: [V] = dT/dtheta_i T^-1."""
    T0_inv = screws.trans_inv(leg.fk(theta, frame))
    cols = []
    for e in np.eye(3):
        dT = (leg.fk(theta + FD_STEP * e, frame) - leg.fk(theta - FD_STEP * e, frame)) / (
            2 * FD_STEP
        )
        X = dT @ T0_inv
        cols.append(np.concatenate([[X[2, 1], X[0, 2], X[1, 0]], X[:3, 3]]))
    return np.column_stack(cols)


def test_home_pose_and_hip_frame(robot: RobotParams, leg_name: str) -> None:
    leg = LegKinematics(robot, leg_name)
    s = LEGS[leg_name]
    L = robot.l1 + robot.l2 + robot.l3
    # eq. (11): foot straight below the hip; right legs at y = -b, left at +b
    assert np.allclose(leg.M_sb[:3, 3], [s.iota * robot.a, s.m * robot.b, -(robot.h + L)])
    assert np.allclose(leg.fk(np.zeros(3)), leg.M_sb)
    # eq. (1): in {c} the foot is at (-(l1 + l2 + l3), 0, 0)
    assert np.allclose(leg.M_cb[:3, 3], [-L, 0, 0])
    assert np.allclose(leg.T_sc @ leg.M_cb, leg.M_sb)
    # eq. (19): x_c up, hip axis z_c along -m x_s (Table 3: m(-1, 0, 0))
    assert np.allclose(leg.T_sc[:3, 0], [0, 0, 1])
    assert np.allclose(leg.S_s[:3, 0], [-s.m, 0, 0])
    assert np.allclose(leg.S_c[:3, 0], [0, 0, 1])
    assert np.allclose(leg.S_s[:3, 1], [0, -s.iota, 0])


def test_positive_angles_follow_the_conventions(robot: RobotParams, leg_name: str) -> None:
    leg = LegKinematics(robot, leg_name)
    s = LEGS[leg_name]
    p0 = leg.foot_position(np.zeros(3))
    # positive hip: foot moves toward the body's midline (adduction)
    assert np.sign(leg.foot_position([0.1, 0, 0])[1] - p0[1]) == -s.m
    # positive thigh: front foot forward, hind foot backward
    assert np.sign(leg.foot_position([0, 0.1, 0])[0] - p0[0]) == s.iota


def test_poe_equals_closed_form_and_frames_compose(
    robot: RobotParams, leg_name: str, rng: np.random.Generator
) -> None:
    leg = LegKinematics(robot, leg_name)
    for th in random_configs(robot, leg_name, rng, 30):
        T_sb = leg.fk(th)
        T_fast, J_fast = leg.fk_and_jacobian(th)
        assert np.allclose(T_sb, T_fast, atol=1e-12)
        assert np.allclose(leg.T_sc @ leg.fk(th, "c"), T_sb, atol=1e-12)  # T_sc T_cb = T_sb
        assert np.allclose(leg.jacobian_space(th), J_fast, atol=1e-12)
        assert np.allclose(leg.foot_position(th), T_sb[:3, 3], atol=1e-12)


def test_jacobians_against_finite_differences(
    robot: RobotParams, leg_name: str, rng: np.random.Generator
) -> None:
    leg = LegKinematics(robot, leg_name)
    for th in random_configs(robot, leg_name, rng, 20):
        for frame in ("s", "c"):
            assert np.allclose(
                leg.jacobian_space(th, frame), fd_twist_space(leg, th, frame), atol=FD_TOL
            )
        # body Jacobian: [V_b] = T^-1 dT/dtheta
        T = leg.fk(th)
        Jb = leg.jacobian_body(th)
        for i, e in enumerate(np.eye(3)):
            dT = (leg.fk(th + FD_STEP * e) - leg.fk(th - FD_STEP * e)) / (2 * FD_STEP)
            X = screws.trans_inv(T) @ dT
            assert np.allclose(Jb[:, i], [X[2, 1], X[0, 2], X[1, 0], *X[:3, 3]], atol=FD_TOL)
        p, Jv = leg.foot_position_and_jacobian(th)
        Jfd = np.column_stack(
            [
                (leg.foot_position(th + FD_STEP * e) - leg.foot_position(th - FD_STEP * e))
                / (2 * FD_STEP)
                for e in np.eye(3)
            ]
        )
        assert np.allclose(Jv, Jfd, atol=FD_TOL)


def test_adjoint_maps_hip_frame_jacobian_to_body(
    robot: RobotParams, leg_name: str, rng: np.random.Generator
) -> None:
    """eq. (22): J_sb = [Ad_T_sc] J_cb."""
    leg = LegKinematics(robot, leg_name)
    th = random_configs(robot, leg_name, rng, 1)[0]
    Ad = screws.adjoint(leg.T_sc)
    assert np.allclose(Ad @ leg.jacobian_space(th, "c"), leg.jacobian_space(th, "s"), atol=1e-12)


def test_statics_by_virtual_work(robot: RobotParams, rng: np.random.Generator) -> None:
    """eq. (17)-(23): tau^T theta_dot = F^T V in any one frame."""
    leg = LegKinematics(robot, "LH")
    th = random_configs(robot, "LH", rng, 1)[0]
    thd = rng.normal(size=3)
    F_s = rng.normal(size=6)
    Js = leg.jacobian_space(th)
    tau = jacobian_statics(Js, F_s)
    assert np.isclose(tau @ thd, F_s @ (Js @ thd))
    # the same wrench expressed in {c} gives the same torques (eq. 18 vs 23)
    F_c = screws.adjoint(leg.T_sc).T @ F_s
    assert np.allclose(jacobian_statics(leg.jacobian_space(th, "c"), F_c), tau)
    # a foot force f at the foot point: J_s^T [p x f; f] = J_v^T f
    f = rng.normal(size=3)
    p, Jv = leg.foot_position_and_jacobian(th)
    assert np.allclose(jacobian_statics(Js, np.concatenate([np.cross(p, f), f])), Jv.T @ f)


def test_ik_inverts_fk_over_the_workspace(
    robot: RobotParams, leg_name: str, rng: np.random.Generator
) -> None:
    """IK(FK(theta)) = theta over the whole joint-limit box on the leg's knee side,
    including poses folded above the hip axis (the other hip branch)."""
    leg = LegKinematics(robot, leg_name)
    ths = random_configs(robot, leg_name, rng, 400, margin=0.01)
    folded = 0
    for th in ths:
        r = robot.l1 + robot.l2 * np.cos(th[1]) + robot.l3 * np.cos(th[1] + th[2])
        folded += r < 0
        assert np.allclose(leg.ik(leg.foot_position(th)), th, atol=1e-9)
    assert folded > 0  # the sample did cover the folded branch
    batch = leg.ik_batch(leg.foot_position_batch(ths))
    assert np.allclose(batch, ths, atol=1e-9)


def test_ik_batch_matches_scalar(robot: RobotParams, rng: np.random.Generator) -> None:
    leg = LegKinematics(robot, "RF")
    ths = random_configs(robot, "RF", rng, 200)
    P = leg.foot_position_batch(ths)
    sol = leg.ik_batch(P, on_error="nan", check_limits=False)
    for p, s in zip(P, sol, strict=True):
        assert np.allclose(s, leg.ik(p, check_limits=False), atol=1e-12)
    p_b, J_b = leg.foot_position_and_jacobian_batch(ths)
    for th, p, J in zip(ths, p_b, J_b, strict=True):
        p1, J1 = leg.foot_position_and_jacobian(th)
        assert np.allclose(p, p1) and np.allclose(J, J1)


def test_unreachable_target_names_leg_distance_and_reach(robot: RobotParams) -> None:
    leg = LegKinematics(robot, "LF")
    target = leg.p_hip + np.array([0.0, 0.0, -1.2])
    with pytest.raises(FootUnreachable) as info:
        leg.ik(target)
    err = info.value
    assert err.leg == "LF"
    assert err.distance == pytest.approx(1.2 - robot.l1)
    assert err.reach == pytest.approx((abs(robot.l2 - robot.l3), robot.l2 + robot.l3))
    assert "LF" in str(err) and "1.14" in str(err)
    with pytest.raises(FootUnreachable):
        leg.ik_batch(np.array([leg.p_hip + [0, 0, -0.6], target]))
    out = leg.ik_batch(np.array([leg.p_hip + [0, 0, -0.6], target]), on_error="nan")
    assert np.all(np.isfinite(out[0])) and np.all(np.isnan(out[1]))


def test_target_outside_joint_limits(robot: RobotParams) -> None:
    leg = LegKinematics(robot, "RH")
    # far outward to the side: needs a large negative hip angle (abduction)
    target = leg.p_hip + np.array([0.0, -0.5, -0.3])
    with pytest.raises(JointLimitError) as info:
        leg.ik(target)
    assert info.value.leg == "RH" and info.value.joint == "hip"
    assert leg.ik(target, check_limits=False)[0] < robot.hip_limits[0]


@pytest.mark.parametrize("bad", [[0.0, 0.0], [0.0, np.nan, 0.0], np.zeros((3, 1)), "abc"])
def test_bad_joint_vectors_raise_shape_errors(robot: RobotParams, bad: object) -> None:
    leg = LegKinematics(robot, "RF")
    for call in (leg.foot_position, leg.fk, leg.jacobian_space, leg.fk_and_jacobian, leg.ik):
        with pytest.raises(ShapeError) as info:
            call(bad)
        assert "expected" in str(info.value)


def test_unknown_leg_name(robot: RobotParams) -> None:
    with pytest.raises(ValueError, match="leg"):
        LegKinematics(robot, "XX")


def test_another_robot_by_parameters_alone(rng: np.random.Generator) -> None:
    robot = small_robot()
    for name in LEG_NAMES:
        leg = LegKinematics(robot, name)
        th = np.array([0.05, -0.7, 1.4])
        assert np.allclose(leg.ik(leg.foot_position(th)), th, atol=1e-9)
