"""State estimation: quaternion and Euler conventions, leg odometry on synthetic motion."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quadvmc.errors import ParameterError
from quadvmc.estimation import (
    EstimatorParams,
    LegOdometryEstimator,
    Observation,
    quat_to_matrix,
    rpy_from_matrix,
)
from quadvmc.model.kinematics import LegKinematics
from quadvmc.model.params import LEG_NAMES, RobotParams
from quadvmc.model.quadruped import Quadruped

GRAVITY = 9.81  # [m/s^2]
FD_H = 1e-6  # [s] central-difference step for the synthetic joint velocities
V_TOL = 1e-6  # [m/s] velocity recovered from finite-difference joint rates


def test_quat_to_matrix_matches_scipy(rng: np.random.Generator) -> None:
    for _ in range(50):
        q_wxyz = rng.normal(size=4)
        q_wxyz /= np.linalg.norm(q_wxyz)
        R_ref = Rotation.from_quat(np.roll(q_wxyz, -1)).as_matrix()  # scipy is [x, y, z, w]
        assert quat_to_matrix(q_wxyz) == pytest.approx(R_ref, abs=1e-12)
        # q and -q are the same rotation; a non-unit quaternion is normalised
        assert quat_to_matrix(-3.0 * q_wxyz) == pytest.approx(R_ref, abs=1e-12)


def test_quat_to_matrix_rejects_zero_and_nan() -> None:
    for bad in ([0.0, 0.0, 0.0, 0.0], [math.nan, 0.0, 0.0, 1.0]):
        with pytest.raises(ParameterError) as exc:
            quat_to_matrix(np.array(bad))
        assert exc.value.field == "quat"


def test_rpy_from_matrix_inverts_rz_ry_rx(rng: np.random.Generator) -> None:
    for _ in range(50):
        roll, yaw = rng.uniform(-math.pi + 1e-3, math.pi - 1e-3, 2)
        pitch = rng.uniform(-math.pi / 2 + 1e-3, math.pi / 2 - 1e-3)
        R = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()  # Rz Ry Rx
        assert rpy_from_matrix(R) == pytest.approx((roll, pitch, yaw), abs=1e-9)
    # roll about x is positive when the left side (+y) goes up
    R = Rotation.from_euler("x", 0.2).as_matrix()
    assert rpy_from_matrix(R) == pytest.approx((0.2, 0.0, 0.0))
    assert (R @ [0.0, 1.0, 0.0])[2] > 0


# ------------------------------------------------------------- leg odometry
class RigidMotion:
    """A trunk moving with constant linear velocity (in {w}) and constant angular
    velocity omega (in {s}) over four feet fixed in the world on flat ground."""

    def __init__(
        self,
        robot: RobotParams,
        p0: np.ndarray,
        v: np.ndarray,
        R0: np.ndarray,
        omega_s: np.ndarray,
        stance_height: float = 0.62,
    ) -> None:
        self.robot = robot
        self.legs = [LegKinematics(robot, n) for n in LEG_NAMES]
        self.p0, self.v, self.R0, self.omega_s = p0, v, R0, omega_s
        feet_s = Quadruped(robot).nominal_feet(stance_height)
        # feet where the nominal stance puts them at t = 0 (the level trunk at p0)
        self.feet_w = p0 + feet_s
        self.feet_w[:, 2] = robot.foot_radius  # foot centres on the floor z = 0

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        R = self.R0 @ Rotation.from_rotvec(self.omega_s * t).as_matrix()
        return self.p0 + self.v * t, R

    def q(self, t: float) -> np.ndarray:
        p, R = self.pose(t)
        rel = (self.feet_w - p) @ R  # R^T (p_foot - p) per row
        return np.array([leg.ik(rel[i]) for i, leg in enumerate(self.legs)])

    def obs(self, t: float, acc_w: np.ndarray | None = None) -> Observation:
        _, R = self.pose(t)
        qd = (self.q(t + FD_H) - self.q(t - FD_H)) / (2 * FD_H)
        a = np.zeros(3) if acc_w is None else acc_w
        quat_xyzw = Rotation.from_matrix(R).as_quat()
        return Observation(
            t=t,
            quat=np.roll(quat_xyzw, 1),
            gyro=self.omega_s.copy(),
            acc=R.T @ (a + np.array([0.0, 0.0, GRAVITY])),
            q=self.q(t),
            qd=qd,
            foot_force=np.zeros(4),
        )


PLAIN = EstimatorParams(rolling_feet=False, height_bandwidth=None, bias_time_constant=None)
"""The plain estimator: foot centres still, leg-odometry vertical velocity, no bias
state; the synthetic motions below keep the foot centres still."""


def test_leg_odometry_recovers_a_constant_velocity(robot: RobotParams) -> None:
    v = np.array([0.5, -0.2, 0.05])
    R0 = Rotation.from_euler("ZYX", [0.3, 0.04, -0.06]).as_matrix()
    z0 = 0.1 + 0.62 + robot.foot_radius
    motion = RigidMotion(robot, np.array([0.0, 0.0, z0]), v, R0, np.zeros(3))
    est = LegOdometryEstimator(robot, PLAIN, p0=np.array([0.0, 0.0, z0]))
    stance = np.ones(4, dtype=bool)
    for k in range(5):
        t = 0.01 * k
        s = est.update(motion.obs(t), stance)
        p_true, R_true = motion.pose(t)
        assert s.v == pytest.approx(v, abs=V_TOL)
        # height of the CoM above the floor, from the stance feet
        assert s.p[2] == pytest.approx(p_true[2], abs=1e-9)
        assert s.R == pytest.approx(R_true, abs=1e-12)
    # the horizontal position integrates the velocity from p0
    assert s.p[:2] == pytest.approx(v[:2] * 0.04, abs=1e-6)


def test_leg_odometry_accounts_for_body_rotation(robot: RobotParams) -> None:
    """omega x p_foot: a trunk yawing and rolling over still feet, gyro in {s}."""
    v = np.array([0.3, 0.1, 0.0])
    omega_s = np.array([0.3, -0.2, 0.5])  # [rad/s] in {s}
    R0 = Rotation.from_euler("ZYX", [-0.5, 0.05, 0.08]).as_matrix()
    z0 = 0.1 + 0.62 + robot.foot_radius
    motion = RigidMotion(robot, np.array([0.0, 0.0, z0]), v, R0, omega_s)
    est = LegOdometryEstimator(robot, PLAIN)
    s = est.update(motion.obs(0.05), np.ones(4, dtype=bool))
    assert s.v == pytest.approx(v, abs=V_TOL)
    assert s.omega == pytest.approx(omega_s)
    # with the gyro read as a world-frame rate the estimate would be wrong
    wrong = motion.obs(0.05)
    wrong.gyro = motion.pose(0.05)[1] @ omega_s
    s_wrong = LegOdometryEstimator(robot, PLAIN).update(wrong, np.ones(4, dtype=bool))
    assert np.linalg.norm(s_wrong.v - v) > 0.01


def test_leg_odometry_ignores_swing_legs(robot: RobotParams) -> None:
    v = np.array([0.4, 0.0, 0.0])
    z0 = 0.1 + 0.62 + robot.foot_radius
    motion = RigidMotion(robot, np.array([0.0, 0.0, z0]), v, np.eye(3), np.zeros(3))
    obs = motion.obs(0.02)
    stance = np.array([False, True, False, True])
    obs.qd[~stance] += 5.0  # swinging legs move fast: they must not count
    obs.q[~stance, 1] += 0.3  # and they are not on the floor
    s = LegOdometryEstimator(robot, PLAIN).update(obs, stance)
    assert s.v == pytest.approx(v, abs=V_TOL)
    assert s.p[2] == pytest.approx(motion.pose(0.02)[0][2], abs=1e-9)


def test_without_stance_feet_velocity_integrates_the_accelerometer(robot: RobotParams) -> None:
    z0 = 0.1 + 0.62 + robot.foot_radius
    motion = RigidMotion(robot, np.array([0.0, 0.0, z0]), np.zeros(3), np.eye(3), np.zeros(3))
    est = LegOdometryEstimator(robot, PLAIN, p0=np.array([0.0, 0.0, z0]))
    est.update(motion.obs(0.0), np.ones(4, dtype=bool))  # v = 0
    a_w = np.array([1.0, -2.0, 0.5])  # [m/s^2]
    dt = 0.01
    flight = np.zeros(4, dtype=bool)
    for k in range(1, 11):
        s = est.update(motion.obs(k * dt, acc_w=a_w), flight)
    assert s.v == pytest.approx(a_w * 10 * dt, abs=1e-9)


def test_complementary_filter_converges_to_leg_odometry_with_its_time_constant(
    robot: RobotParams,
) -> None:
    """The estimate starts at rest; the body then moves at 0.5 m/s (a step in the
    kinematic velocity with no acceleration seen): the error decays as (1 - dt/tc)^k."""
    v = np.array([0.5, 0.0, 0.0])
    z0 = 0.1 + 0.62 + robot.foot_radius
    p0 = np.array([0.0, 0.0, z0])
    still = RigidMotion(robot, p0, np.zeros(3), np.eye(3), np.zeros(3))
    moving = RigidMotion(robot, p0, v, np.eye(3), np.zeros(3))
    tc = 0.3  # [s]
    est = LegOdometryEstimator(robot, dataclasses.replace(PLAIN, velocity_time_constant=tc))
    stance = np.ones(4, dtype=bool)
    assert est.update(still.obs(0.0), stance).v == pytest.approx(np.zeros(3), abs=V_TOL)
    dt = 0.001  # [s]
    for k in range(1, 301):  # one time constant
        s = est.update(moving.obs(k * dt), stance)
    err = v[0] - s.v[0]
    assert err == pytest.approx(0.5 * (1.0 - dt / tc) ** 300, rel=1e-3)  # about 0.5 / e
    assert 0.15 < err < 0.2


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"velocity_time_constant": 0.0}, "estimator.velocity_time_constant"),
        ({"gravity": -9.81}, "estimator.gravity"),
        ({"stance_window": (0.8, 0.2)}, "estimator.stance_window"),
        ({"height_bandwidth": -1.0}, "estimator.height_bandwidth"),
        ({"bias_time_constant": 0.0}, "estimator.bias_time_constant"),
        ({"rolling_feet": "yes"}, "estimator.rolling_feet"),
    ],
)
def test_estimator_params_validate(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError) as exc:
        EstimatorParams(**kwargs)
    assert exc.value.field == field


def test_the_bias_state_removes_a_constant_accelerometer_offset(robot: RobotParams) -> None:
    """Standing still with a 0.2 m/s^2 accelerometer offset: the plain filter settles
    at tau * 0.2 = 60 mm/s of false velocity; the bias state removes it."""
    z0 = 0.1 + 0.62 + robot.foot_radius
    p0 = np.array([0.0, 0.0, z0])
    motion = RigidMotion(robot, p0, np.zeros(3), np.eye(3), np.zeros(3))
    stance = np.ones(4, dtype=bool)
    plain = LegOdometryEstimator(robot, PLAIN, p0)
    biased = LegOdometryEstimator(robot, dataclasses.replace(PLAIN, bias_time_constant=1.0), p0)
    obs = motion.obs(0.0, acc_w=np.array([0.2, 0.0, 0.0]))
    for k in range(20000):  # 20 s
        obs.t = 0.001 * k
        a, b = plain.update(obs, stance), biased.update(obs, stance)
    assert a.v[0] == pytest.approx(0.3 * 0.2, rel=1e-2)
    assert abs(b.v[0]) < 1e-4
    assert biased.bias[0] == pytest.approx(0.2, rel=1e-3)


@pytest.fixture(scope="module")
def recorded_trot() -> tuple[list[Observation], list[np.ndarray]]:
    """Observations and still-foot flags of 4 s of the balance trot in MuJoCo."""
    from quadvmc.config import ExperimentConfig
    from quadvmc.controllers import ControllerConfig
    from quadvmc.experiments.runner import set_up_episode

    cc = ControllerConfig(name="balance", state_source="ground-truth")
    ep = set_up_episode(ExperimentConfig(controller=cc))
    sim, ctrl, obs = ep.sim, ep.ctrl, ep.obs
    obs_list: list[Observation] = []
    still: list[np.ndarray] = []
    for _ in range(4000):
        cmd = ep.control(obs)
        obs_list.append(obs)
        flags = [ph == 0 and c for ph, c in zip(ctrl.phase, ctrl.contacts.contact, strict=True)]  # type: ignore[attr-defined]
        still.append(np.array(flags))
        obs = sim.step(cmd)
    return obs_list, still


def _walking_errors(
    robot: RobotParams, params: EstimatorParams, rec: tuple[list[Observation], list[np.ndarray]]
) -> np.ndarray:
    obs_list, still = rec
    truth0 = obs_list[0].truth
    assert truth0 is not None
    est = LegOdometryEstimator(robot, params, truth0.p)
    err = []
    for o, s in zip(obs_list, still, strict=True):
        assert o.truth is not None
        err.append(est.update(o, s).v - o.truth.v)
    return np.array(err[2000:])  # walking


def test_rolling_feet_remove_the_forward_speed_bias(
    robot: RobotParams, recorded_trot: tuple[list[Observation], list[np.ndarray]]
) -> None:
    """Against MuJoCo's true state: the foot sphere rolls, so its centre moves forward
    in stance; taking the centre as still reads the forward speed low."""
    still_centre = _walking_errors(robot, PLAIN, recorded_trot)
    rolling = _walking_errors(robot, dataclasses.replace(PLAIN, rolling_feet=True), recorded_trot)
    assert still_centre[:, 0].mean() < -0.01  # [m/s]: biased low
    assert abs(rolling[:, 0].mean()) < abs(still_centre[:, 0].mean()) / 3


def test_the_height_observer_smooths_the_vertical_velocity(
    robot: RobotParams, recorded_trot: tuple[list[Observation], list[np.ndarray]]
) -> None:
    """Against MuJoCo's true state: the feet sink into the soft contact, so leg
    odometry's vertical velocity is noisy; the height observer's is not."""
    odometry = _walking_errors(robot, PLAIN, recorded_trot)
    observer = _walking_errors(
        robot, dataclasses.replace(PLAIN, height_bandwidth=20.0), recorded_trot
    )
    # measured: 13.5 against 18.9 mm/s RMS over this recording
    assert np.sqrt(np.mean(observer[:, 2] ** 2)) < 0.8 * np.sqrt(np.mean(odometry[:, 2] ** 2))


def test_the_estimators_behind_one_protocol(robot: RobotParams) -> None:
    """make_estimator: the registered leg odometry, or the simulator's truth for the
    state source "ground-truth" (which needs a truth); an unknown name is refused."""
    from quadvmc.estimation import Estimator, GroundTruth, estimator_names, make_estimator

    assert "leg-odometry" in estimator_names()
    est = make_estimator("leg-odometry", robot, PLAIN)
    assert isinstance(est, LegOdometryEstimator) and isinstance(est, Estimator)
    est.reset(np.array([0.0, 0.0, 0.7]))
    assert all(math.isnan(v) for v in est.log_values())
    truth = make_estimator("leg-odometry", robot, PLAIN, "ground-truth")
    assert isinstance(truth, GroundTruth)
    motion = RigidMotion(robot, np.array([0.0, 0.0, 0.7]), np.zeros(3), np.eye(3), np.zeros(3))
    obs = motion.obs(0.1)
    s = est.update(obs, np.ones(4, dtype=bool))
    assert est.log_values() == [*s.v.tolist(), float(s.p[2])]
    assert len(est.log_values()) == len(est.log_channels)
    with pytest.raises(ParameterError):
        truth.update(obs.replace(truth=None), np.ones(4, dtype=bool))
    with pytest.raises(ParameterError):
        make_estimator("kalman", robot, PLAIN)
    with pytest.raises(ParameterError):
        make_estimator("leg-odometry", robot, PLAIN, "oracle")
