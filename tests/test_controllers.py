"""Controllers: the registry, the virtual spring-damper's wrench and torques, gains,
the position and paper-vmc controllers.

No MuJoCo here: the controller is driven with synthetic observations.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quadvmc.controllers import (
    ControllerConfig,
    control_tick,
    controller_estimator,
    controller_names,
    make_controller,
)
from quadvmc.controllers.paper_vmc import (
    PaperVmcController,
    PaperVmcParams,
    VirtualSpringDamper,
    VmcGains,
)
from quadvmc.controllers.position import PositionController, PositionParams
from quadvmc.errors import ParameterError
from quadvmc.estimation import GroundTruth
from quadvmc.gait import GaitParams
from quadvmc.interface import BodyState, Controller, Observation
from quadvmc.model.kinematics import LegKinematics
from quadvmc.model.params import LEG_NAMES, RobotParams
from quadvmc.model.quadruped import Quadruped

STANCE_HEIGHT = 0.62  # [m] the default gait's S0
TAU_TOL = 1e-9  # [N m] agreement of two computations of the same torques


def rot_zyx(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cz, sz = math.cos(yaw), math.sin(yaw)
    cy, sy = math.cos(pitch), math.sin(pitch)
    cx, sx = math.cos(roll), math.sin(roll)
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    return Rz @ Ry @ Rx


def nominal_q(robot: RobotParams) -> np.ndarray:
    quad = Quadruped(robot)
    return quad.ik(quad.nominal_feet(STANCE_HEIGHT))


def legs_of(robot: RobotParams) -> list[LegKinematics]:
    return [LegKinematics(robot, n) for n in LEG_NAMES]


# --------------------------------------------------------------- the wrench
@pytest.fixture
def vsd() -> VirtualSpringDamper:
    return VirtualSpringDamper(VmcGains(kd_x=400.0, kd_y=500.0, kp_z=5000.0, kd_z=1000.0))


def test_wrench_opposes_a_lateral_drift(vsd: VirtualSpringDamper) -> None:
    # moving left (+y) while the plan says 0: pushed to the right, -kd_y * v_y
    F = vsd.wrench(np.array([0.0, 0.2, 0.0]), 0.7, np.zeros(3), 0.7)
    assert F[4] == pytest.approx(-500.0 * 0.2)
    assert F[3] == 0.0 and F[5] == 0.0
    F = vsd.wrench(np.array([0.0, -0.2, 0.0]), 0.7, np.zeros(3), 0.7)
    assert F[4] > 0.0


def test_wrench_brakes_a_body_faster_than_planned(vsd: VirtualSpringDamper) -> None:
    F = vsd.wrench(np.array([0.8, 0.0, 0.0]), 0.7, np.array([0.5, 0.0, 0.0]), 0.7)
    assert F[3] == pytest.approx(-400.0 * 0.3)
    F = vsd.wrench(np.array([0.2, 0.0, 0.0]), 0.7, np.array([0.5, 0.0, 0.0]), 0.7)
    assert F[3] > 0.0


def test_wrench_lifts_a_body_that_is_too_low(vsd: VirtualSpringDamper) -> None:
    F = vsd.wrench(np.zeros(3), 0.68, np.zeros(3), 0.70)
    assert F[5] == pytest.approx(5000.0 * 0.02)
    # sinking: the damper adds to the spring
    F2 = vsd.wrench(np.array([0.0, 0.0, -0.1]), 0.68, np.zeros(3), 0.70)
    assert F2[5] == pytest.approx(5000.0 * 0.02 + 1000.0 * 0.1)
    # too high: pulled down
    assert vsd.wrench(np.zeros(3), 0.72, np.zeros(3), 0.70)[5] < 0.0


def test_wrench_saturates_each_component_at_max_force() -> None:
    v = VirtualSpringDamper(VmcGains(kd_x=1e4, kd_y=1e4, kp_z=1e5, kd_z=1e4, max_force=300.0))
    F = v.wrench(np.array([5.0, -5.0, 0.0]), 0.0, np.zeros(3), 0.7)
    assert F[3:] == pytest.approx([-300.0, 300.0, 300.0])
    F = v.wrench(np.array([-5.0, 5.0, 0.0]), 2.0, np.zeros(3), 0.7)
    assert F[3:] == pytest.approx([300.0, -300.0, -300.0])


def test_wrench_moment_is_r_cross_f_with_the_height_error(vsd: VirtualSpringDamper) -> None:
    z, z_des = 0.66, 0.70
    F = vsd.wrench(np.array([0.9, -0.3, 0.05]), z, np.array([0.5, 0.0, 0.0]), z_des)
    r = np.array([0.0, 0.0, z - z_des])
    assert F[:3] == pytest.approx(np.cross(r, F[3:]), abs=1e-12)
    # no height error, no moment
    F0 = vsd.wrench(np.array([0.9, -0.3, 0.0]), z_des, np.zeros(3), z_des)
    assert np.all(F0[:3] == 0.0)


# --------------------------------------------------------------- leg torques
def test_leg_torques_are_the_stance_legs_share_through_the_jacobians(
    robot: RobotParams, rng: np.random.Generator
) -> None:
    legs = legs_of(robot)
    q = nominal_q(robot) + rng.uniform(-0.1, 0.1, (4, 3))
    R = rot_zyx(0.4, -0.1, 0.15)
    F = np.array([12.0, -7.0, 3.0, 150.0, -80.0, 400.0])  # [m; f] in {w}
    stance = np.array([False, True, False, True])  # LF and RH on the ground
    tau = VirtualSpringDamper(VmcGains()).leg_torques(F, R, legs, q, stance)
    n = 2
    m_s, f_s = R.T @ F[:3], R.T @ F[3:]
    for i, leg in enumerate(legs):
        if not stance[i]:
            assert np.all(tau[i] == 0.0)
            continue
        # independent Jacobians: PoE space Jacobian's angular rows, closed-form J_v
        J_w = leg.jacobian_space(q[i])[:3]
        _, J_v = leg.foot_position_and_jacobian(q[i])
        expected = -J_v.T @ f_s / n - J_w.T @ m_s / n
        assert tau[i] == pytest.approx(expected, abs=TAU_TOL)


def test_leg_torques_push_the_ground_with_minus_f_over_n(robot: RobotParams) -> None:
    """Virtual work: the force the foot exerts, inv(J_v^T) tau, is -f/n (the ground
    then pushes the body with +f/n per leg)."""
    legs = legs_of(robot)
    q = nominal_q(robot)
    R = rot_zyx(0.3, 0.05, -0.08)
    f_w = np.array([100.0, -60.0, 500.0])
    F = np.concatenate([np.zeros(3), f_w])
    for stance in ([True, True, True, True], [True, False, True, False]):
        st = np.array(stance)
        n = int(st.sum())
        tau = VirtualSpringDamper(VmcGains()).leg_torques(F, R, legs, q, st)
        for i, leg in enumerate(legs):
            if not st[i]:
                continue
            _, J_v = leg.foot_position_and_jacobian(q[i])
            g_s = np.linalg.solve(J_v.T, tau[i])  # force of the foot on the ground, in {s}
            assert R @ g_s == pytest.approx(-f_w / n, abs=1e-9)


def test_leg_torques_without_stance_legs_are_zero(robot: RobotParams) -> None:
    tau = VirtualSpringDamper(VmcGains()).leg_torques(
        np.ones(6), np.eye(3), legs_of(robot), nominal_q(robot), np.zeros(4, dtype=bool)
    )
    assert np.all(tau == 0.0)


# --------------------------------------------------------------- gains
def test_from_paper_maps_eq_40_parameters() -> None:
    k_cph, k_cdh = 6000.0, 800.0
    theta_x, theta_z = math.pi / 4, math.pi / 3
    g = VmcGains.from_paper(k_cph, k_cdh, theta_x, theta_z, max_force=700.0)
    assert g.kd_x == pytest.approx(k_cdh / math.sqrt(2))
    assert g.kd_y == pytest.approx(k_cdh / math.sqrt(2))
    assert g.kp_z == pytest.approx(k_cph * 0.5)
    assert g.kd_z == pytest.approx(k_cdh * (1 / math.sqrt(2)) / math.sqrt(3))
    assert g.max_force == 700.0
    # an element along x damps only x
    g = VmcGains.from_paper(k_cph, k_cdh, 0.0, math.pi / 3)
    assert g.kd_y == pytest.approx(0.0) and g.kd_z == pytest.approx(0.0)


def test_from_paper_rejects_a_vertical_element_with_a_parameter_error() -> None:
    with pytest.raises(ParameterError):
        VmcGains.from_paper(6000.0, 800.0, math.pi / 4, 0.0)


@pytest.mark.parametrize("name", ["kd_x", "kd_y", "kp_z", "kd_z", "max_force"])
@pytest.mark.parametrize("value", [-1.0, math.nan, math.inf])
def test_gains_reject_bad_values_naming_the_field(name: str, value: float) -> None:
    with pytest.raises(ParameterError) as exc:
        VmcGains(**{name: value})
    assert exc.value.field == f"gains.{name}"
    assert f"gains.{name}" in str(exc.value)


def test_controller_params_validate_their_fields() -> None:
    with pytest.raises(ParameterError) as exc:
        PaperVmcParams(foot_frame="body")
    assert exc.value.field == "foot_frame" and exc.value.value == "body"
    with pytest.raises(ParameterError) as exc:
        ControllerConfig(state_source="oracle")
    assert exc.value.field == "controller.state_source" and "oracle" in str(exc.value)
    with pytest.raises(ParameterError) as exc:
        ControllerConfig(name="mpc")
    assert "mpc" in str(exc.value) and "balance" in str(exc.value)


def test_make_controller_rejects_an_unknown_name(robot: RobotParams) -> None:
    with pytest.raises(ParameterError) as exc:
        make_controller("pid", robot, GaitParams())
    assert exc.value.field == "controller.name"
    assert "pid" in str(exc.value)


def test_make_controller_overrides_the_name_only(robot: RobotParams) -> None:
    cfg = ControllerConfig(
        name="none", settings={"paper-vmc": PaperVmcParams(foot_frame="measured-attitude")}
    )
    c = make_controller("paper-vmc", robot, GaitParams(), cfg)
    assert isinstance(c, PaperVmcController) and c.name == "paper-vmc"
    assert c.params.foot_frame == "measured-attitude"


def test_every_registered_controller_has_the_interface(robot: RobotParams) -> None:
    assert {"none", "paper-vmc", "balance", "stand"} <= set(controller_names())
    for name in controller_names():
        c = make_controller(name, robot, GaitParams())
        assert isinstance(c, Controller)
        c.reset(np.zeros(3))
        assert len(c.log_values()) == len(c.log_channels)
        assert isinstance(c.statistics(), dict)
        # the estimator it names, and the feet that estimator is to trust (all at first)
        est = controller_estimator(c, robot)
        assert (est is None) == (c.estimator_name is None)
        assert c.stance_feet.dtype == np.bool_ and c.stance_feet.tolist() == [True] * 4
    truth = ControllerConfig(state_source="ground-truth")
    assert isinstance(
        controller_estimator(make_controller("balance", robot, GaitParams()), robot, truth),
        GroundTruth,
    )


# --------------------------------------------------------------- trot controller
def synthetic_obs(
    robot: RobotParams,
    t: float,
    truth: BodyState | None = None,
    foot_force: np.ndarray | None = None,
) -> Observation:
    """A level, still trunk with the legs at the nominal stance."""
    return Observation(
        t=t,
        quat=np.array([1.0, 0.0, 0.0, 0.0]),
        gyro=np.zeros(3),
        acc=np.array([0.0, 0.0, 9.81]),
        q=nominal_q(robot),
        qd=np.zeros((4, 3)),
        foot_force=np.full(4, 200.0) if foot_force is None else foot_force,
        truth=truth,
    )


def planned_q(ctrl: PositionController | PaperVmcController, t: float) -> np.ndarray:
    p_h = ctrl.gait.foot_targets(t)[0]
    return np.array([leg.ik(p_h[i], check_limits=False) for i, leg in enumerate(ctrl.trot.legs)])


def test_position_control_tracks_the_planned_feet(robot: RobotParams) -> None:
    gait = GaitParams()
    cfg = ControllerConfig(
        settings={
            "none": PositionParams(
                weight_feedforward=False, acceleration_feedforward=0.0, swing_to_ground=False
            )
        }
    )
    ctrl = make_controller("none", robot, gait, cfg)
    assert isinstance(ctrl, PositionController)
    t_walk = gait.stand_time + 0.25
    for t in (0.0, 0.5, t_walk, t_walk + 0.001):
        cmd = ctrl.step(synthetic_obs(robot, t), None)
        assert np.all(cmd.tau_ff == 0.0)
        assert cmd.kp is None and cmd.kd is None  # the model's servo gains
        assert cmd.q_des == pytest.approx(planned_q(ctrl, t), abs=1e-12)
    # standing: the planned feet are the nominal stance
    assert planned_q(ctrl, 0.0) == pytest.approx(nominal_q(robot), abs=1e-12)
    # the velocity set-point is the finite difference of the last two set-points
    q1, q2 = planned_q(ctrl, t_walk), planned_q(ctrl, t_walk + 0.001)
    assert cmd.qd_des == pytest.approx((q2 - q1) / 0.001, rel=1e-9, abs=1e-9)
    assert np.any(np.abs(cmd.qd_des) > 0.01)


def test_position_control_feeds_the_weight_forward_on_the_stance_legs(
    robot: RobotParams,
) -> None:
    gait = GaitParams()
    cfg = ControllerConfig(settings={"none": PositionParams(acceleration_feedforward=0.0)})
    ctrl = make_controller("none", robot, gait, cfg)
    t = gait.stand_time + 0.25
    stance = ctrl.gait.in_stance(t)  # type: ignore[attr-defined]
    cmd = ctrl.step(synthetic_obs(robot, t), None)
    assert np.all(cmd.tau_ff[~stance] == 0.0)
    q = nominal_q(robot)
    for i in np.nonzero(stance)[0]:
        _, J_v = LegKinematics(robot, LEG_NAMES[i]).foot_position_and_jacobian(q[i])
        # the foot pushes the ground down with the leg's share of the weight
        f_env = np.linalg.solve(J_v.T, cmd.tau_ff[i])
        assert f_env == pytest.approx([0.0, 0.0, -robot.total_mass * 9.81 / 2], abs=1e-9)


@pytest.mark.parametrize("weight", [True, False])
def test_position_control_feeds_the_planned_acceleration_forward(
    robot: RobotParams, weight: bool
) -> None:
    """The stance legs push the body along its planned fore-aft acceleration with the
    share s of the mass (the default 0.6), beside (or without) the weight."""
    gait = GaitParams()
    params = PositionParams(weight_feedforward=weight)
    cfg = ControllerConfig(settings={"none": params})
    ctrl = make_controller("none", robot, gait, cfg)
    t = gait.stand_time + 5.1  # steady trot, accelerating
    a_x = ctrl.gait.body_acceleration(t)  # type: ignore[attr-defined]
    assert a_x > 1.0
    stance = ctrl.gait.in_stance(t)  # type: ignore[attr-defined]
    cmd = ctrl.step(synthetic_obs(robot, t), None)
    assert np.all(cmd.tau_ff[~stance] == 0.0)
    q = nominal_q(robot)
    m = robot.total_mass
    for i in np.nonzero(stance)[0]:
        _, J_v = LegKinematics(robot, LEG_NAMES[i]).foot_position_and_jacobian(q[i])
        f_env = np.linalg.solve(J_v.T, cmd.tau_ff[i])
        f_z = -m * 9.81 / 2 if weight else 0.0
        assert f_env == pytest.approx([-0.6 * m * a_x / 2, 0.0, f_z], abs=1e-9)


def test_position_params_check_the_acceleration_share() -> None:
    for bad in (-0.1, math.inf, math.nan, True, "0.6"):
        with pytest.raises(ParameterError):
            PositionParams(acceleration_feedforward=bad)  # type: ignore[arg-type]


def test_paper_vmc_adds_nones_acceleration_feedforward_to_the_wrench(
    robot: RobotParams,
) -> None:
    """paper-vmc's torques are the wrench's (acceleration_feedforward 0) plus, on the
    planned stance legs, -J_v^T (0.6 m a_x / n, 0, 0): the position control it adds to
    is none's."""
    from quadvmc.controllers.paper_vmc import PaperVmcParams

    gait = GaitParams()
    t = gait.stand_time + 5.1  # steady trot, accelerating
    obs = synthetic_obs(robot, t)
    cmds = []
    for share in (0.6, 0.0):
        cfg = ControllerConfig(
            settings={"paper-vmc": PaperVmcParams(acceleration_feedforward=share)}
        )
        ctrl = make_controller("paper-vmc", robot, gait, cfg)
        est = controller_estimator(ctrl, robot, cfg)
        p0 = np.array([0.0, 0.0, gait.nominal_com_height(robot)])
        assert est is not None
        est.reset(p0)
        ctrl.reset(p0)
        cmds.append(control_tick(est, ctrl, obs))
    a_x = ctrl.gait.body_acceleration(t)  # type: ignore[attr-defined]
    assert a_x > 1.0
    stance = ctrl.gait.in_stance(t)  # type: ignore[attr-defined]
    extra = cmds[0].tau_ff - cmds[1].tau_ff
    assert np.all(extra[~stance] == 0.0)
    q = nominal_q(robot)
    m = robot.total_mass
    for i in np.nonzero(stance)[0]:
        _, J_v = LegKinematics(robot, LEG_NAMES[i]).foot_position_and_jacobian(q[i])
        f_env = np.linalg.solve(J_v.T, extra[i])
        assert f_env == pytest.approx([-0.6 * m * a_x / 2, 0.0, 0.0], abs=1e-9)
    with pytest.raises(ParameterError):
        PaperVmcParams(acceleration_feedforward=-1.0)


def test_swing_to_ground_lowers_the_swing_by_the_measured_sag(robot: RobotParams) -> None:
    """The stance legs read 10 mm shorter than planned (the body sags): the swing
    feet's targets come 10 mm up, so the swing ends where the foot meets the ground."""
    gait = GaitParams()
    plain = make_controller(
        "none",
        robot,
        gait,
        ControllerConfig(settings={"none": PositionParams(swing_to_ground=False)}),
    )
    ground = make_controller("none", robot, gait)
    t = gait.stand_time + 0.25
    stance = plain.gait.in_stance(t)  # type: ignore[attr-defined]
    legs = legs_of(robot)
    feet = np.array([leg.foot_position(q) for leg, q in zip(legs, nominal_q(robot), strict=True)])
    feet[:, 2] += 0.010
    obs = synthetic_obs(robot, t)
    obs.q = np.array([leg.ik(p) for leg, p in zip(legs, feet, strict=True)])
    a, b = plain.step(obs, None), ground.step(obs, None)
    for i in range(4):
        pa, pb = legs[i].foot_position(a.q_des[i]), legs[i].foot_position(b.q_des[i])
        dz = 0.0 if stance[i] else 0.010
        assert pb - pa == pytest.approx([0.0, 0.0, dz], abs=1e-9)


def paper_vmc(robot: RobotParams, gait: GaitParams, **params: object) -> PaperVmcController:
    """paper-vmc on the ground truth, by default without none's acceleration
    feedforward, so that its torques are the wrench's alone (that feedforward has its
    own test)."""
    params.setdefault("acceleration_feedforward", 0.0)
    cfg = ControllerConfig(
        name="paper-vmc",
        state_source="ground-truth",
        settings={"paper-vmc": PaperVmcParams(**params)},  # type: ignore[arg-type]
    )
    c = make_controller(None, robot, gait, cfg)
    assert isinstance(c, PaperVmcController)
    return c


@pytest.mark.parametrize("force_feet", ["contact", "planned"])
def test_paper_vmc_pushes_back_with_the_stance_legs_only(
    robot: RobotParams, force_feet: str
) -> None:
    gait = GaitParams()
    ctrl = paper_vmc(robot, gait, force_feet=force_feet)
    t = gait.stand_time + 0.25  # middle of the first half cycle
    stance = ctrl.gait.in_stance(t)
    assert stance.tolist() == [False, True, False, True]  # RF + LH swing
    v_des = ctrl.gait.commanded_speed(t)
    truth = BodyState(
        p=np.array([0.0, 0.0, ctrl.z_des]),
        v=np.array([v_des, 0.3, 0.0]),  # drifting left
        R=np.eye(3),
        omega=np.zeros(3),
    )
    # the foot sensors agree with the plan
    cmd = ctrl.step(synthetic_obs(robot, t, truth, np.where(stance, 300.0, 0.0)), truth)
    assert np.all(cmd.tau_ff[~stance] == 0.0)
    assert np.all(np.abs(cmd.tau_ff[stance]).max(axis=1) > 1.0)
    # the wrench pushes the body right; the stance feet push the ground left (+y)
    assert ctrl.last_wrench[4] == pytest.approx(-ctrl.params.gains.kd_y * 0.3)
    q = nominal_q(robot)
    for i in np.nonzero(stance)[0]:
        _, J_v = ctrl.legs[i].foot_position_and_jacobian(q[i])
        g = np.linalg.solve(J_v.T, cmd.tau_ff[i])
        assert g[1] == pytest.approx(-ctrl.last_wrench[4] / 2, rel=1e-9)
    # the set-points are still the plan's
    assert cmd.q_des == pytest.approx(planned_q(ctrl, t), abs=1e-12)


def test_paper_vmc_shares_the_wrench_over_the_feet_that_touch(robot: RobotParams) -> None:
    """force_feet = "contact": a planned-stance foot the sensor finds in the air
    gets nothing, and the other stance foot carries the whole force."""
    gait = GaitParams()
    ctrl = paper_vmc(robot, gait)
    t = gait.stand_time + 0.25
    truth = BodyState(np.array([0.0, 0.0, ctrl.z_des]), np.array([0.0, 0.3, 0.0]),
                      np.eye(3), np.zeros(3))  # fmt: skip
    # LF (1) and RH (3) are planned in stance; only RH touches
    cmd = ctrl.step(synthetic_obs(robot, t, truth, np.array([0.0, 0.0, 0.0, 300.0])), truth)
    assert np.all(cmd.tau_ff[:3] == 0.0)
    _, J_v = ctrl.legs[3].foot_position_and_jacobian(nominal_q(robot)[3])
    g = np.linalg.solve(J_v.T, cmd.tau_ff[3])
    assert g[1] == pytest.approx(-ctrl.last_wrench[4], rel=1e-9)


def test_paper_vmc_damps_toward_the_commanded_or_the_planned_speed(robot: RobotParams) -> None:
    gait = GaitParams()
    t = gait.stand_time + gait.ramp_time + 0.1  # ramped, early in a half cycle
    for option, speed in (("commanded", "commanded_speed"), ("planned", "body_velocity")):
        ctrl = paper_vmc(robot, gait, desired_speed=option)
        truth = BodyState(np.array([0.0, 0.0, ctrl.z_des]), np.zeros(3), np.eye(3), np.zeros(3))
        ctrl.step(synthetic_obs(robot, t, truth), truth)
        v_des = getattr(ctrl.gait, speed)(t)
        assert ctrl.last_wrench[3] == pytest.approx(ctrl.params.gains.kd_x * v_des)
    assert ctrl.gait.commanded_speed(t) == pytest.approx(gait.average_speed)
    assert ctrl.gait.body_velocity(t) != pytest.approx(gait.average_speed, rel=0.05)


def test_paper_vmc_with_ground_truth_needs_the_truth(robot: RobotParams) -> None:
    ctrl = paper_vmc(robot, GaitParams())
    est = controller_estimator(ctrl, robot, ControllerConfig(state_source="ground-truth"))
    with pytest.raises(ParameterError) as exc:
        control_tick(est, ctrl, synthetic_obs(robot, 0.1, truth=None))
    assert exc.value.field == "observation.truth"


def test_paper_vmc_at_the_desired_state_adds_no_torque(robot: RobotParams) -> None:
    gait = GaitParams()
    ctrl = paper_vmc(robot, gait)
    t = gait.stand_time + 0.1
    truth = BodyState(
        np.array([0.0, 0.0, ctrl.z_des]),
        np.array([ctrl.gait.commanded_speed(t), 0.0, 0.0]),
        np.eye(3),
        np.zeros(3),
    )
    cmd = ctrl.step(synthetic_obs(robot, t, truth), truth)
    assert cmd.tau_ff == pytest.approx(np.zeros((4, 3)), abs=1e-9)


CUSTOM_CONTROLLER = Path(__file__).resolve().parents[1] / "examples" / "custom_controller.py"


@pytest.mark.slow
def test_custom_controller_example_registers_and_runs_its_controller() -> None:
    res = subprocess.run(
        [sys.executable, str(CUSTOM_CONTROLLER), "--duration", "2.0", "--crouch", "0.06"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    line = next(ln for ln in res.stdout.splitlines() if ln.startswith("crouch "))
    assert "fell False" in line, line
    start, final = (float(v.split()[0]) for v in line.split("height ", 1)[1].split("->"))
    assert start - final == pytest.approx(0.06, abs=0.01), line
