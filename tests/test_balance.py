"""The balance controller: its force QP (checked against the constraints it states,
and against MuJoCo's dynamics for the sign of what it asks), its fallback, its
parameters, and its trot."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadvmc.config import ExperimentConfig, SimParams
from quadvmc.controllers import ControllerConfig, make_controller
from quadvmc.controllers.balance import (
    ABLATION_SWITCHES,
    STANCE,
    SWING,
    BalanceController,
    BalanceParams,
    BodyGains,
    composite_inertia,
    foot_offsets,
    leg_phases,
)
from quadvmc.controllers.force_qp import (
    FORCE_SCALE,
    ForceDistributionQP,
    ForceQpParams,
    accept_forces,
    fallback_forces,
    friction_pyramid,
    qp_terms,
    wrench_matrix,
)
from quadvmc.errors import ParameterError, ShapeError
from quadvmc.interface import JointCommand
from quadvmc.jit import python_version
from quadvmc.model.kinematics import LegKinematics
from quadvmc.model.params import LEG_NAMES, RobotParams
from quadvmc.model.quadruped import Quadruped

CONE_TOL = 1e-6  # [N] slack allowed on a friction or bound constraint


def nominal_feet(robot: RobotParams) -> np.ndarray:
    return Quadruped(robot).nominal_feet(0.62)


def check_inside(f: np.ndarray, stance: np.ndarray, p: ForceQpParams, tol: float) -> None:
    for i in range(4):
        if not stance[i]:
            assert np.all(f[i] == 0.0)
            continue
        fx, fy, fz = f[i]
        assert p.fz_min - tol <= fz <= p.fz_max + tol
        assert abs(fx) <= p.mu * fz + tol and abs(fy) <= p.mu * fz + tol


@settings(max_examples=60, deadline=None)
@given(
    stance=st.lists(st.booleans(), min_size=4, max_size=4).filter(any),
    wrench=st.lists(st.floats(-300.0, 300.0), min_size=5, max_size=5),
    weight=st.floats(0.0, 2000.0),
    jitter=st.lists(st.floats(-0.1, 0.1), min_size=12, max_size=12),
)
def test_qp_forces_stay_in_the_cones_and_bounds(
    stance: list[bool], wrench: list[float], weight: float, jitter: list[float]
) -> None:
    """Random stance sets, feet and wrenches (feasible or not for the wrench: the
    QP is a least-squares fit, so its constraints must hold either way)."""
    p = ForceQpParams()
    qp = ForceDistributionQP(p)
    r = nominal_feet(RobotParams()) + np.array(jitter).reshape(4, 3)
    w = np.array([*wrench[:3], wrench[3], wrench[4], weight])
    s = np.array(stance)
    for _ in range(3):  # also warm-started
        f = qp.solve(r, s, w)
        check_inside(f, s, p, CONE_TOL)
    assert qp.fallbacks == 0


@settings(max_examples=40, deadline=None)
@given(
    stance=st.lists(st.booleans(), min_size=4, max_size=4).filter(any),
    values=st.lists(st.floats(-2.0, 2.0), min_size=12 + 6 + 12 + 6, max_size=12 + 6 + 12 + 6),
)
def test_qp_terms_are_the_weighted_least_squares(stance: list[bool], values: list[float]) -> None:
    """H and g of the QP's kernel (compiled and interpreted) against the cost of the
    module docstring written with numpy: 0.5 x^T H x + g^T x equals
    ||A f - b||^2_S + alpha ||f||^2 + beta ||f - f_prev||^2 up to a constant and
    the scaling, for f = FORCE_SCALE x."""
    v = np.array(values)
    r, S = v[:12].reshape(4, 3), np.abs(v[12:18]) * 100.0 + 1.0
    f_prev, b = v[18:30].reshape(4, 3) * 100.0, v[30:] * 300.0
    mask = np.array(stance)
    n = int(mask.sum())
    alpha, beta = 1e-3, 2e-3
    A_ref = wrench_matrix(r[mask])
    H_ref = A_ref.T @ np.diag(S) @ A_ref + (alpha + beta) * np.eye(3 * n)
    g_ref = -(A_ref.T @ (S * b) + beta * f_prev[mask].reshape(-1))
    c = 1.0 / (FORCE_SCALE**2 * H_ref.diagonal().max())
    for fn in (qp_terms, python_version(qp_terms)):
        rs, A = np.zeros((n, 3)), np.zeros((6, 3 * n))
        H, g = np.zeros((3 * n, 3 * n)), np.zeros(3 * n)
        fn(r, mask, S, b, f_prev, alpha + beta, beta, FORCE_SCALE, rs, A, H, g)
        assert A == pytest.approx(A_ref)
        assert H == pytest.approx(H_ref * FORCE_SCALE**2 * c, rel=1e-12)
        assert g == pytest.approx(g_ref * FORCE_SCALE * c, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("fn", [accept_forces, python_version(accept_forces)], ids=["jit", "py"])
def test_accept_forces_checks_every_constraint(fn: object) -> None:
    """The solution check refuses a value past any pyramid face or normal bound and
    a NaN, and scatters an accepted solution to the stance feet."""
    mu, lo, hi = 0.25, 10.0, 800.0
    C = friction_pyramid(mu, 2)
    lower = np.tile([-1e20] * 4 + [lo / FORCE_SCALE], 2)
    upper = np.tile([0.0] * 4 + [hi / FORCE_SCALE], 2)
    mask = np.array([True, False, False, True])
    good = np.array([20.0, -20.0, 400.0, 0.0, 0.0, 300.0]) / FORCE_SCALE
    out = np.full((4, 3), 7.0)
    assert fn(good, C, lower, upper, mask, FORCE_SCALE, out)  # type: ignore[operator]
    assert out == pytest.approx(np.array([[20, -20, 400], [0, 0, 0], [0, 0, 0], [0, 0, 300]]))
    for k, bad in ((0, 101.0), (1, -101.0), (2, 810.0), (2, 5.0), (5, math.nan)):
        x = good.copy()
        x[k] = bad / FORCE_SCALE
        assert not fn(x, C, lower, upper, mask, FORCE_SCALE, out)  # type: ignore[operator]


def test_qp_delivers_a_feasible_wrench() -> None:
    """Weight plus a small moment on four feet: achievable inside the cones, so the
    feet give it (to the regularisation's small bias)."""
    r = nominal_feet(RobotParams())
    w = np.array([5.0, -8.0, 2.0, 10.0, -15.0, 880.0])
    f = ForceDistributionQP(ForceQpParams()).solve(r, np.ones(4, dtype=bool), w)
    achieved = wrench_matrix(r) @ f.reshape(-1)
    assert achieved == pytest.approx(w, abs=0.5)


def test_an_infeasible_problem_falls_back_and_is_counted() -> None:
    """A least normal force above the largest: no solution; the documented rule
    (equal split, projected into the cones) is used and counted."""
    p = ForceQpParams()
    qp = ForceDistributionQP(p)
    r = nominal_feet(RobotParams())
    stance = np.array([True, False, True, False])
    w = np.array([0.0, 0.0, 0.0, 50.0, 0.0, 880.0])
    f = qp.solve(r, stance, w, fz_min=500.0, fz_max=100.0)
    assert qp.fallbacks == 1 and qp.last_status == "fallback"
    assert f == pytest.approx(fallback_forces(w[3:], stance, p.mu, 500.0, 100.0))
    assert np.all(f[~stance] == 0.0)
    # the next, feasible, problem is solved again
    f2 = qp.solve(r, stance, w)
    assert qp.fallbacks == 1 and qp.last_status == "solved"
    check_inside(f2, stance, p, CONE_TOL)


def test_fallback_forces_respect_the_cones() -> None:
    stance = np.array([True, True, False, True])
    f = fallback_forces(np.array([900.0, -400.0, 600.0]), stance, 0.3, 10.0, 800.0)
    check_inside(f, stance, ForceQpParams(mu=0.3), 1e-9)
    assert f[0, 2] == pytest.approx(200.0)  # 600 N shared by three feet


@pytest.mark.parametrize(
    ("axis", "extra"),
    [
        (0, 60.0),  # roll moment [N m]
        (1, -60.0),  # pitch moment
        (2, 30.0),  # yaw moment
        (3, 80.0),  # forward force [N]
        (4, -80.0),  # lateral force
        (5, 150.0),  # vertical force beyond the weight
    ],
)
def test_a_commanded_wrench_moves_the_body_its_way(axis: int, extra: float) -> None:
    """The QP's foot forces, as tau = -J_v^T f on the four standing legs (pure torque,
    servo gains zero), accelerate the trunk in MuJoCo the way the wrench asks."""
    from quadvmc.sim.env import MujocoSim

    robot = RobotParams()
    cfg = ExperimentConfig()
    sim = MujocoSim(robot, cfg.sim.mjcf)
    quad = Quadruped(robot)
    q0 = quad.ik(quad.nominal_feet(0.62))
    sim.reset(q0, cfg.gait.nominal_com_height(robot))
    legs = [LegKinematics(robot, n) for n in LEG_NAMES]

    def base_acc(wrench: np.ndarray) -> np.ndarray:
        r = np.array([leg.foot_position(q) for leg, q in zip(legs, q0, strict=True)])
        f = ForceDistributionQP(ForceQpParams(mu=0.6)).solve(r, np.ones(4, dtype=bool), wrench)
        tau = np.array(
            [
                -leg.foot_position_and_jacobian(q)[1].T @ fi
                for leg, q, fi in zip(legs, q0, f, strict=True)
            ]
        )
        zero = np.zeros((4, 3))
        sim.reset(q0, cfg.gait.nominal_com_height(robot))
        sim.step(JointCommand(q0, zero, tau, kp=zero, kd=zero))
        # from rest: the velocity one step gives, over the step
        v = sim.index.root_dof_adr
        a = sim.data.qvel[v : v + 6] / sim.timestep
        return np.concatenate([a[3:], a[:3]])  # [angular; linear] like the wrench

    weight = np.array([0.0, 0.0, 0.0, 0.0, 0.0, robot.total_mass * 9.81])
    ref = base_acc(weight)
    push = weight.copy()
    push[axis] += extra
    delta = base_acc(push) - ref
    assert math.copysign(1.0, delta[axis]) == math.copysign(1.0, extra)
    # and by a good part of what a free rigid body would get (the legs and the
    # contact solver share the load differently from the QP's four point forces)
    inertia = composite_inertia(robot, 0.62)
    free = extra / (inertia[axis] if axis < 3 else robot.total_mass)
    assert abs(delta[axis]) > 0.2 * abs(free)


def test_balance_params_validate_and_name_the_field() -> None:
    with pytest.raises(ParameterError) as exc:
        BalanceParams(early_touchdown=1.5)
    assert exc.value.field == "early_touchdown"
    with pytest.raises(ParameterError) as exc:
        BodyGains(kp_rp=-1.0)
    assert exc.value.field == "gains.kp_rp"
    with pytest.raises(ParameterError) as exc:
        ForceQpParams(fz_min=900.0)
    assert exc.value.field == "qp.fz_min"


def test_the_ablation_switches_are_every_use_field() -> None:
    uses = {f.name for f in dataclasses.fields(BalanceParams) if f.name.startswith("use_")}
    assert set(ABLATION_SWITCHES) == uses and len(uses) == 7


@pytest.mark.parametrize("switch", ABLATION_SWITCHES)
@pytest.mark.slow
def test_each_part_switches_off_and_the_robot_still_stands_and_steps(switch: str) -> None:
    """The ablation runs: each part off, 2.5 s (stand and the first steps)."""
    cfg = ExperimentConfig(sim=SimParams(duration=2.5))
    cc = ControllerConfig(name="balance", settings={"balance": BalanceParams(**{switch: False})})
    ctrl = make_controller(None, cfg.robot, cfg.gait, cc)
    assert isinstance(ctrl, BalanceController) and getattr(ctrl.params, switch) is False
    from quadvmc.experiments import run

    m = run(cfg.replace(controller=cc), None, figures=False).metrics
    assert not m["fell"], m["fall_reason"]


def test_balance_sets_soft_stance_and_stiff_swing_gains() -> None:
    from quadvmc.experiments.runner import set_up_episode

    cc = ControllerConfig(name="balance", state_source="ground-truth")
    ep = set_up_episode(ExperimentConfig(controller=cc))
    sim, obs = ep.sim, ep.obs
    p = BalanceParams()
    for _ in range(1250):  # into the first half cycle: RF and LH swing
        cmd = ep.control(obs)
        obs = sim.step(cmd)
    assert cmd.kp is not None and cmd.kd is not None
    swing = np.array([True, False, True, False])
    assert np.all(cmd.kp[swing] == p.swing_kp) and np.all(cmd.kp[~swing] == p.stance_kp)
    kp, kd = sim.servo_gains()
    assert kp == pytest.approx(cmd.kp) and kd == pytest.approx(cmd.kd)


@pytest.mark.parametrize("compiled", [True, False])
def test_the_position_placement_terms(compiled: bool) -> None:
    """foot_offsets: k (v - v_cmd), plus with the position placement the saturated
    term on y and the softer speed capture, which fades back to k's for a push."""
    fn = foot_offsets if compiled else python_version(foot_offsets)
    T_st, k = 0.5, 0.28
    base = [T_st, k, 0.3, 0.4, 1.0, 0.02, 0.0]
    off = np.array([*base, 0.0, 0.05, 0.005, -0.04, 0.025, 0.0])
    on = off.copy()
    on[7] = 1.0
    p = np.array([1.0, 0.2, 0.5])
    for v_y, soft in ((0.2, -0.008), (0.625, -0.025), (0.9, -0.014), (1.3, 0.0)):
        speeds = np.array([0.5, 0.5, v_y, 0.0, 0.2, 0.0])  # 0.2 m left of the path
        x0, y0 = fn(off, p, 0.0, speeds)
        x1, y1 = fn(on, p, 0.0, speeds)
        assert x0 == x1 == pytest.approx(0.5 * T_st / 2)
        assert y0 == pytest.approx(k * v_y)
        assert y1 - y0 == pytest.approx(0.005 + soft)  # y term at its 5 mm clip
    # turning left at 1 rad/s: the centripetal offset -c v_cmd omega_cmd, to the right
    turning = off.copy()
    turning[12] = 0.064  # c = h / g [s^2]
    x2, y2 = fn(turning, p, 0.0, np.array([0.5, 0.5, 0.0, 0.0, 0.0, 1.0]))
    assert x2 == pytest.approx(0.5 * T_st / 2) and y2 == pytest.approx(-0.064 * 0.5)


def _land_then_read(
    fn: Callable[..., Any], contact_events: bool, lost_after: float
) -> tuple[int, float]:
    """A swinging foot (RF) touches at r = 0.9 and its sensor loses the ground
    ``lost_after`` seconds later; returns its phase and t_event just after."""
    T_sw, settle = 0.5, 0.05
    timing = (T_sw, 0.1, 0.8, settle)
    planned = np.array([False, True, False, True])
    fk = np.zeros((4, 12))
    phase = np.array([SWING, STANCE, SWING, STANCE], dtype=np.int64)
    planned_prev = planned.copy()
    lift_due = np.full(4, math.nan)
    t_event = np.array([2.0, 1.5, 2.0, 1.5])  # RF and LH lifted off at 2 s
    swing_time = np.full(4, T_sw)
    lift = np.zeros((4, 3))
    bounced = np.zeros(4, dtype=bool)
    out = [np.zeros(4, dtype=bool) for _ in range(3)]
    state = (phase, planned_prev, lift_due, t_event, swing_time, lift, bounced)
    t_td = 2.0 + 0.9 * T_sw
    for t, contact in ((t_td, 1.0), (t_td + lost_after, 0.0)):
        c = np.array([contact, 1.0, 0.0, 1.0])
        fn(t, planned, c, fk, *state, contact_events, timing, *out)
        if t == t_td and contact_events:
            assert phase[0] == STANCE and t_event[0] == t_td  # it landed (early)
    return int(phase[0]), float(t_event[0])


@pytest.mark.parametrize("compiled", [True, False])
def test_a_foot_that_bounces_as_it_lands_swings_again_late(compiled: bool) -> None:
    """leg_phases: a foot whose contact ends within odometry_settle_time of its
    touchdown is in swing again, at its end (r = 1: it reaches down); one that
    loses contact later stays in stance; without contact events nothing changes."""
    fn = leg_phases if compiled else python_version(leg_phases)
    t_lost = 2.45 + 0.02
    assert _land_then_read(fn, True, 0.02) == (SWING, pytest.approx(t_lost - 0.5))
    assert _land_then_read(fn, True, 0.06) == (STANCE, pytest.approx(2.45))
    assert _land_then_read(fn, False, 0.02) == (SWING, 2.0)  # the clock: swinging still


@pytest.mark.parametrize("compiled", [True, False])
def test_a_foot_bounces_once_a_step(compiled: bool) -> None:
    """A flickering sensor (a slip, noise) does not undo landing after landing: the
    second loss of contact after the re-landing keeps the foot in stance; the next
    step (after the clock's lift-off) may bounce again."""
    fn = leg_phases if compiled else python_version(leg_phases)
    T_sw, settle = 0.5, 0.05
    timing = (T_sw, 0.1, 0.8, settle)
    fk = np.zeros((4, 12))
    phase = np.array([SWING, STANCE, SWING, STANCE], dtype=np.int64)
    planned = np.array([False, True, False, True])
    planned_prev = planned.copy()
    lift_due = np.full(4, math.nan)
    t_event = np.array([2.0, 1.5, 2.0, 1.5])
    swing_time = np.full(4, T_sw)
    lift = np.zeros((4, 3))
    bounced = np.zeros(4, dtype=bool)
    out = [np.zeros(4, dtype=bool) for _ in range(3)]

    def tick(t: float, rf_contact: float, plan: np.ndarray) -> int:
        c = np.array([rf_contact, 1.0, 1.0, 1.0])
        fn(t, plan, c, fk, phase, planned_prev, lift_due, t_event, swing_time, lift,
           bounced, True, timing, *out)  # fmt: skip
        return int(phase[0])

    t0 = 2.0 + 0.9 * T_sw
    assert tick(t0, 1.0, planned) == STANCE  # lands
    assert tick(t0 + 0.01, 0.0, planned) == SWING  # bounced: swinging again
    assert bounced[0]
    assert tick(t0 + 0.02, 1.0, planned) == STANCE  # lands again
    assert tick(t0 + 0.03, 0.0, planned) == STANCE  # a second loss: kept
    assert tick(t0 + 0.04, 1.0, planned) == STANCE
    stance_all = np.ones(4, dtype=bool)
    tick(3.0, 1.0, stance_all)  # the clock: RF in its planned stance
    t1 = 3.5
    assert tick(t1, 1.0, ~stance_all | np.array([False, True, False, True])) == SWING
    assert not bounced[0]  # lifted off: the next landing may bounce again
    back = np.array([True, False, True, False])
    assert tick(t1 + 0.45, 1.0, back) == STANCE
    assert tick(t1 + 0.46, 0.0, back) == SWING


def test_the_fallback_rule_refuses_wrong_shapes() -> None:
    with pytest.raises(ShapeError, match="stance: expected shape"):
        fallback_forces(np.zeros(3), np.ones(3, dtype=bool), 0.3, 10.0, 800.0)
    with pytest.raises(ShapeError, match="F_des: expected shape"):
        fallback_forces(np.zeros(6), np.ones(4, dtype=bool), 0.3, 10.0, 800.0)


def test_the_qp_refuses_wrong_shapes_and_a_wrong_count() -> None:
    qp = ForceDistributionQP(ForceQpParams())
    r = nominal_feet(RobotParams())
    stance = np.array([True, False, True, False])
    w = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 880.0])
    with pytest.raises(ShapeError, match="r: expected shape"):
        qp.solve(r[:3], stance, w)
    with pytest.raises(ShapeError, match="wrench: expected shape"):
        qp.solve(r, stance, w[:5])
    with pytest.raises(ParameterError, match="n_stance"):
        qp.solve(r, stance, w, n_stance=3)
    assert qp.solves == 0
