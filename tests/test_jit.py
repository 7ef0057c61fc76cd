"""The kernels (quadvmc.jit): compiled and interpreted give the same numbers.

Each per-tick formula is written once, as a kernel that numba compiles; the tests run
the compiled kernel and its interpreted source (:func:`quadvmc.jit.python_version`) on
random inputs and require the same floats, bit for bit where only +, -, *, / and the
C library's functions are involved. What the formulas compute is checked against the
references elsewhere (PoE path, finite differences, MuJoCo, Pinocchio, modern_robotics).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadvmc import jit
from quadvmc.controllers.common import legs_ik_or_hold, swing_to_ground_into
from quadvmc.controllers.paper_vmc import vmc_leg_torques_into
from quadvmc.estimation import (
    ESTIMATOR_STATE_SIZE,
    LegOdometryEstimator,
    estimator_update,
    quat_to_matrix_into,
)
from quadvmc.gait import GaitParams, TrotGait, cycloid, cycloid_lift, trot_body, trot_targets
from quadvmc.model import screws
from quadvmc.model.dynamics import LegDynamics, rne_into
from quadvmc.model.kinematics import LegKinematics, leg_ik, leg_pj, leg_pose_jacobian
from quadvmc.model.params import LEG_NAMES, RobotParams
from quadvmc.sim.env import SimIndex, servo_ctrl_into
from quadvmc.sim.mjcf import servo_ctrl

ROBOT = RobotParams()
LEGS = [LegKinematics(ROBOT, n) for n in LEG_NAMES]
P4 = np.array([leg.kernel_params for leg in LEGS])


def both(fn, *args):  # type: ignore[no-untyped-def]
    """(compiled result, interpreted result) of a kernel."""
    return fn(*args), jit.python_version(fn)(*args)


def test_jit_hypot_is_cpythons_bit_for_bit(rng: np.random.Generator) -> None:
    xs = np.concatenate([rng.uniform(-1, 1, 20000), rng.normal(0, 1e3, 2000), [0.0, -0.0, 3.0]])
    ys = np.concatenate([rng.uniform(-1, 1, 20000), rng.normal(0, 1e-3, 2000), [0.0, 5.0, 4.0]])
    for x, y in zip(xs.tolist(), ys.tolist(), strict=True):
        assert jit.hypot(x, y) == math.hypot(x, y)
    for x, y in [(1e-310, 2e-310), (1e300, 1e300), (math.inf, math.nan), (math.nan, 1.0)]:
        a, b = jit.hypot(x, y), math.hypot(x, y)
        assert a == b or (math.isnan(a) and math.isnan(b))


def test_leg_kernels_compiled_equal_interpreted(rng: np.random.Generator) -> None:
    for leg in LEGS:
        P = leg.kernel_params
        for _ in range(50):
            t = rng.uniform(-1.0, 1.0, 3).tolist()
            a, b = both(leg_pj, P, *t)
            assert a == b
            x, y, z = rng.uniform(-0.8, 0.8, 3).tolist()
            for flip in (False, True):
                a, b = both(leg_ik, P, x, y, z, flip)
                assert a == b
            o1, o2 = np.empty(34), np.empty(34)
            leg_pose_jacobian(P, *t, o1)
            jit.python_version(leg_pose_jacobian)(P, *t, o2)
            assert np.array_equal(o1, o2)


def test_leg_pose_jacobian_equals_the_poe_path(rng: np.random.Generator) -> None:
    for leg in LEGS:
        for _ in range(20):
            th = rng.uniform(-1.0, 1.0, 3)
            T, J = leg.fk_and_jacobian(th)
            assert T == pytest.approx(leg.fk(th), abs=1e-12)
            assert J == pytest.approx(leg.jacobian_space(th), abs=1e-12)
            p, Jv = leg.foot_position_and_jacobian(th)
            assert p == pytest.approx(T[:3, 3], abs=1e-12)


def _random_screws(rng: np.random.Generator, n: int) -> np.ndarray:
    S = np.empty((6, n))
    for i in range(n):
        if i % 3 == 2:  # prismatic
            v = rng.normal(size=3)
            S[:, i] = np.concatenate([np.zeros(3), v / np.linalg.norm(v)])
        else:
            w = rng.normal(size=3)
            w /= np.linalg.norm(w)
            S[:, i] = screws.screw_axis(w, rng.normal(size=3))
    return S


def test_poe_kernels_against_the_matrix_exponentials(rng: np.random.Generator) -> None:
    for n in (1, 3, 6):
        S = _random_screws(rng, n)
        M = screws.exp6(rng.normal(size=6))
        th = rng.uniform(-2.0, 2.0, n)
        T_ref = np.eye(4)
        for i in range(n):
            T_ref = T_ref @ screws.exp6(S[:, i] * th[i])
        T_ref = T_ref @ M
        assert screws.poe_fk(S, M, th) == pytest.approx(T_ref, abs=1e-12)
        # the space Jacobian against finite differences: [V_s] = dT T^-1
        J = screws.poe_jacobian_space(S, th)
        h = 1e-6
        for i in range(n):
            d = np.zeros(n)
            d[i] = h
            dT = (screws.poe_fk(S, M, th + d) - screws.poe_fk(S, M, th - d)) / (2 * h)
            V = dT @ screws.trans_inv(T_ref)
            col = np.concatenate(
                [screws.unskew(V[:3, :3] - (V[:3, :3] + V[:3, :3].T) / 2), V[:3, 3]]
            )
            assert J[:, i] == pytest.approx(col, abs=1e-7)
        T1, T2 = np.empty((4, 4)), np.empty((4, 4))
        screws.poe_fk_into(S, M, th, T1)
        jit.python_version(screws.poe_fk_into)(S, M, th, T2)
        assert np.array_equal(T1, T2)


def test_rne_compiled_equal_interpreted(rng: np.random.Generator) -> None:
    leg = LegDynamics(ROBOT, "LH")
    args = (leg.A, leg.G, leg._M_rel_inv, *rng.normal(size=(3, 3)), np.array([0, 0, -9.81]))
    F = rng.normal(size=6) * 10
    t1, f1, t2, f2 = np.empty(3), np.empty(6), np.empty(3), np.empty(6)
    rne_into(*args, F, t1, f1)
    jit.python_version(rne_into)(*args, F, t2, f2)
    assert t1 == pytest.approx(t2, abs=1e-12) and f1 == pytest.approx(f2, abs=1e-12)


def test_gait_kernels_compiled_equal_interpreted() -> None:
    for profile in ("cycloid", "linear", "blend"):
        g = TrotGait(GaitParams(stance_profile=profile), ROBOT)
        for t in np.linspace(0.0, 9.0, 601).tolist():
            o1, o2 = np.empty((3, 4, 3)), np.empty((3, 4, 3))
            args = (g.kernel_params, g.kernel_table, g.kernel_hips, t)
            assert trot_targets(*args, o1) == jit.python_version(trot_targets)(*args, o2)
            assert np.array_equal(o1, o2)
            a, b = both(trot_body, g.kernel_params, g.kernel_table, t)
            assert a == b
    for u in np.linspace(0.0, 0.5, 51).tolist():
        assert both(cycloid, u, 0.5)[0] == both(cycloid, u, 0.5)[1]
        a, b = both(cycloid_lift, u, 0.5, 0.1)
        assert a == b


def test_controller_kernels_compiled_equal_interpreted(rng: np.random.Generator) -> None:
    for _ in range(30):
        q = rng.uniform(-0.5, 0.5, (4, 3)) + np.array([0.0, -0.4, 0.9])
        stance = rng.random(4) < 0.5
        F = rng.normal(size=6) * 100
        R = screws.exp3(rng.normal(size=3) * 0.1)
        o1, o2 = np.empty((4, 3)), np.empty((4, 3))
        vmc_leg_torques_into(F, R, P4, q, stance, o1)
        jit.python_version(vmc_leg_torques_into)(F, R, P4, q, stance, o2)
        assert np.array_equal(o1, o2)
        feet = np.array([leg.foot_position(q[i]) for i, leg in enumerate(LEGS)])
        targets = feet + rng.normal(size=(4, 3)) * 0.3  # some out of reach
        legs_ik_or_hold(P4, targets, q, o1)
        jit.python_version(legs_ik_or_hold)(P4, targets, q, o2)
        assert np.array_equal(o1, o2)
        p1, p2 = feet.copy(), feet.copy()
        swing_to_ground_into(p1, stance, P4, q, 0.05)
        jit.python_version(swing_to_ground_into)(p2, stance, P4, q, 0.05)
        assert np.array_equal(p1, p2)


def test_servo_ctrl_into_is_servo_ctrl(rng: np.random.Generator) -> None:
    q, qd, ff = rng.normal(size=(3, 4, 3))
    kp, kd = rng.uniform(0, 3000, (4, 3)), rng.uniform(0, 50, (4, 3))
    aid = np.arange(12)[::-1].copy()
    index = np.zeros(SimIndex.size, dtype=np.int64)
    index[SimIndex.actuators : SimIndex.actuators + 12] = aid
    ctrl = np.zeros(12)
    assert servo_ctrl_into(q, qd, ff, kp, kd, index, ctrl)
    assert np.array_equal(ctrl[aid], servo_ctrl(q, qd, ff, kp, kd).reshape(-1))
    q[1, 2] = math.nan
    ctrl2 = ctrl.copy()
    assert not servo_ctrl_into(q, qd, ff, kp, kd, index, ctrl2)
    assert np.array_equal(ctrl, ctrl2)  # nothing written


def test_estimator_kernel_compiled_equal_interpreted(rng: np.random.Generator) -> None:
    est = LegOdometryEstimator(ROBOT)
    s1, s2 = np.zeros(ESTIMATOR_STATE_SIZE), np.zeros(ESTIMATOR_STATE_SIZE)
    for k in range(40):
        quat = np.array([1.0, *(rng.normal(size=3) * 0.05)])
        R = np.empty((3, 3))
        assert quat_to_matrix_into(quat, R)
        args = (
            est.kernel_params, est.kernel_legs, R, rng.normal(size=3), rng.normal(size=3),
            rng.normal(size=(4, 3)) * 0.3, rng.normal(size=(4, 3)), rng.random(4) < 0.6,
            0.001 * k,
        )  # fmt: skip
        estimator_update(s1, *args)
        jit.python_version(estimator_update)(s2, *args)
        assert np.array_equal(s1, s2)


@pytest.mark.parametrize(
    ("name", "settings"),
    [
        ("none", {}),
        ("none", {"weight_feedforward": False, "swing_to_ground": False}),
        ("none", {"weight_feedforward": False}),
        ("none", {"foot_frame": "measured-attitude"}),
        ("paper-vmc", {}),
        ("paper-vmc", {"foot_frame": "measured-attitude"}),
        ("paper-vmc", {"force_feet": "planned", "desired_speed": "planned"}),
        ("paper-vmc", {"acceleration_feedforward": 0.0}),
        ("balance", {}),
        ("balance", {"use_qp": False, "use_compliant_stance": False, "use_foot_placement": False}),
        ("balance", {"use_contact_events": False, "use_drift_correction": False}),
        ("balance", {"use_position_placement": False}),
    ],
)
def test_a_reset_tick_replays_the_run_bit_for_bit(name: str, settings: dict[str, object]) -> None:
    """Each controller set-up with its estimator in the loop (control_tick), over a noisy
    trot with a push: after reset, the same observations give the same estimates and
    commands bit for bit (the tick keeps no state that reset leaves behind)."""
    import dataclasses

    from quadvmc.controllers import control_tick, controller_estimator, make_controller
    from quadvmc.controllers.registry import ControllerConfig, controller_spec
    from quadvmc.gait import GaitParams
    from quadvmc.model.quadruped import Quadruped
    from quadvmc.sim.env import MujocoSim, SensorNoise

    params = dataclasses.replace(controller_spec(name).params_type(), **settings)
    cfg = ControllerConfig(name=name, settings={name: params})
    gait = GaitParams(stand_time=0.2, ramp_time=0.5)
    ctrl = make_controller(None, ROBOT, gait, cfg)
    est = controller_estimator(ctrl, ROBOT, cfg)
    noise = SensorNoise(gyro=0.01, acc=0.05, joint_pos=0.001, joint_vel=0.01, foot_force=2.0)
    sim = MujocoSim(ROBOT, noise=noise, seed=1)
    quad = Quadruped(ROBOT)
    z0 = gait.nominal_com_height(ROBOT)
    p0 = np.array([0.0, 0.0, z0])

    def reset() -> None:
        if est is not None:
            est.reset(p0)
        ctrl.reset(p0)

    obs = sim.reset(quad.ik(quad.nominal_feet(gait.stance_height)), z0)
    reset()
    seen, commands, logs = [], [], []
    for k in range(1500):
        if k == 1000:
            sim.set_external_wrench(np.array([0.0, 100.0, 0.0]))
        cmd = control_tick(est, ctrl, obs)
        seen.append(obs.replace(quat=obs.quat.copy()))  # its own readings
        commands.append([None if x is None else x.copy() for x in dataclasses.astuple(cmd)])
        logs.append([*(est.log_values() if est is not None else []), *ctrl.log_values()])
        obs = sim.step(cmd)
    stats = ctrl.statistics()
    reset()
    for k, o in enumerate(seen):
        cmd = control_tick(est, ctrl, o)
        for x, y in zip(dataclasses.astuple(cmd), commands[k], strict=True):
            assert (x is None and y is None) or np.array_equal(x, y), k
        assert [*(est.log_values() if est is not None else []), *ctrl.log_values()] == logs[k]
    assert ctrl.statistics() == stats


def test_index_names_are_constants_in_compiled_code() -> None:
    """jit.index_names: named positions of a parameters array, read by compiled and
    interpreted code alike; from a dataclass, in the order of its fields."""
    import dataclasses

    @dataclasses.dataclass(frozen=True)
    class Params:
        a: float = 1.0
        b: float = 2.0

    Ix = jit.index_names("Ix", Params)
    assert [(m.name, int(m)) for m in Ix] == [("a", 0), ("b", 1)]

    @jit.kernel
    def weighted(x: np.ndarray) -> float:
        return x[Ix.a] + 10.0 * x[Ix.b]

    for fn in (weighted, jit.python_version(weighted)):
        assert fn(np.array([1.0, 2.0])) == 21.0


def test_matrix_rpy_compiled_equals_interpreted_and_the_python_formula(
    rng: np.random.Generator,
) -> None:
    from quadvmc.interface import matrix_rpy

    for _ in range(200):
        q = rng.normal(size=4)
        R = np.empty((3, 3))
        assert quat_to_matrix_into(q / np.linalg.norm(q), R)
        a, b = both(matrix_rpy, R)
        assert a == b
        r20, r21, r22 = R[2].tolist()
        ref = (
            math.atan2(r21, r22),
            math.asin(max(-1.0, min(1.0, -r20))),
            math.atan2(R[1, 0], R[0, 0]),
        )
        assert a == ref
