"""quadvmc's kinematics and dynamics against Pinocchio.

The Pinocchio model is built in ``tests/pinocchio_model.py`` straight from
RobotParams (no MJCF, no quadvmc kinematics). Pinocchio's spatial vectors are
[v; w] and its forces [f; tau]; quadvmc's are [w; v] and [m; f].

* ``pin.LOCAL`` frame Jacobian = body Jacobian J_b (velocity of the foot centre, {b} axes);
  ``pin.WORLD`` = space Jacobian J_s (velocity of the point at the {s} origin);
  ``pin.LOCAL_WORLD_ALIGNED`` linear rows = d(foot position)/d(theta).
* ``pin.rnea`` with ``fext`` (forces on the joints' bodies, in the joint frames)
  gives tau = M a + b - J^T f_ext; the foot wrench is moved to the calf joint frame.
* ``pin.crba`` fills the upper triangle of M; ``pin.aba`` solves forward dynamics.
* Base wrench: after ``rnea``, ``data.f[hip]`` is the wrench the trunk exerts on
  the leg (hip joint frame); mapped to the world origin by ``data.oMi[hip]`` and
  negated it is what the leg exerts on the trunk. (Pinocchio 4.1's ``rnea`` does
  not update ``data.oMi``; ``forwardKinematics`` is called for it.) A free-flyer
  model gives the sum over the legs.
"""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

import pinocchio_model as pm  # noqa: E402
from conftest import random_gravity, random_theta, random_wrench  # noqa: E402

from quadvmc.model.params import LEG_NAMES, RobotParams  # noqa: E402

TOL = 1e-9
N_SAMPLES = 15


class PinReference:
    """A Pinocchio model of one robot with per-leg index helpers."""

    def __init__(self, robot: RobotParams, floating: bool = False) -> None:
        self.robot = robot
        self.model = pm.build_model(robot, floating=floating)
        self.data = self.model.createData()
        self.floating = floating

    def random_state(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = pin.neutral(self.model)
        v = np.zeros(self.model.nv)
        a = np.zeros(self.model.nv)
        for leg in LEG_NAMES:
            q[pm.leg_q_indices(self.model, leg)] = random_theta(self.robot, leg, rng)
            v[pm.leg_v_indices(self.model, leg)] = rng.normal(scale=2.0, size=3)
            a[pm.leg_v_indices(self.model, leg)] = rng.normal(scale=10.0, size=3)
        return q, v, a

    def foot_frame(self, leg: str) -> int:
        return int(self.model.getFrameId(f"{leg}_foot"))

    def calf_joint(self, leg: str) -> int:
        return int(self.model.getJointId(f"{leg}_calf"))

    def fext(self, wrenches: dict[str, np.ndarray]) -> list:
        """External forces per joint from foot wrenches [m; f] in {b} at the foot centre."""
        fext = [pin.Force.Zero() for _ in range(self.model.njoints)]
        for leg, F_b in wrenches.items():
            placement = self.model.frames[self.foot_frame(leg)].placement  # foot in calf joint
            fext[self.calf_joint(leg)] = placement.act(pin.Force(F_b[3:], F_b[:3]))
        return fext


# ----------------------------------------------------------------------------- kinematics
def test_kinematics(
    any_robot: RobotParams, leg_name: str, rng: np.random.Generator, leg_dynamics_cls: type
) -> None:
    ref = PinReference(any_robot)
    leg = leg_dynamics_cls(any_robot, leg_name)
    fid = ref.foot_frame(leg_name)
    idx = pm.leg_v_indices(ref.model, leg_name)
    for _ in range(N_SAMPLES):
        q, _, _ = ref.random_state(rng)
        theta = random_theta(any_robot, leg_name, rng)
        q[pm.leg_q_indices(ref.model, leg_name)] = theta
        pin.framesForwardKinematics(ref.model, ref.data, q)
        T_sb = ref.data.oMf[fid].homogeneous
        np.testing.assert_allclose(leg.fk(theta), T_sb, atol=TOL)
        np.testing.assert_allclose(leg.T_sc @ leg.fk(theta, frame="c"), T_sb, atol=TOL)
        np.testing.assert_allclose(leg.foot_position(theta), T_sb[:3, 3], atol=TOL)
        J_local = pin.computeFrameJacobian(ref.model, ref.data, q, fid, pin.LOCAL)[:, idx]
        J_world = pin.computeFrameJacobian(ref.model, ref.data, q, fid, pin.WORLD)[:, idx]
        J_lwa = pin.computeFrameJacobian(ref.model, ref.data, q, fid, pin.LOCAL_WORLD_ALIGNED)[
            :, idx
        ]
        np.testing.assert_allclose(leg.jacobian_body(theta), pm.motion_to_w_v(J_local), atol=TOL)
        np.testing.assert_allclose(leg.jacobian_space(theta), pm.motion_to_w_v(J_world), atol=TOL)
        np.testing.assert_allclose(leg.jacobian_foot(theta), J_lwa[:3], atol=TOL)
        np.testing.assert_allclose(J_lwa[3:], J_world[3:], atol=TOL)  # same angular rows


# ----------------------------------------------------------------------------- dynamics
def test_inverse_dynamics_mass_matrix_bias(
    any_robot: RobotParams, leg_name: str, rng: np.random.Generator, leg_dynamics_cls: type
) -> None:
    ref = PinReference(any_robot)
    leg = leg_dynamics_cls(any_robot, leg_name)
    idx = pm.leg_v_indices(ref.model, leg_name)
    for k in range(N_SAMPLES):
        g = np.array([0.0, 0.0, -9.81]) if k == 0 else random_gravity(rng)
        pm.set_gravity(ref.model, g)
        q, v, a = ref.random_state(rng)
        theta, theta_dot, theta_ddot = q[idx], v[idx], a[idx]
        tau = pin.rnea(ref.model, ref.data, q, v, a)[idx]
        np.testing.assert_allclose(
            leg.inverse_dynamics(theta, theta_dot, theta_ddot, gravity=g), tau, rtol=TOL, atol=TOL
        )
        F_b = random_wrench(rng)
        tau_F = pin.rnea(ref.model, ref.data, q, v, a, ref.fext({leg_name: F_b}))[idx]
        np.testing.assert_allclose(
            leg.inverse_dynamics(theta, theta_dot, theta_ddot, gravity=g, F_foot=F_b),
            tau_F,
            rtol=TOL,
            atol=TOL,
        )
        M = pin.crba(ref.model, ref.data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(leg.mass_matrix(theta), M[np.ix_(idx, idx)], rtol=TOL, atol=TOL)
        b = pin.nonLinearEffects(ref.model, ref.data, q, v)[idx]
        np.testing.assert_allclose(
            leg.bias_forces(theta, theta_dot, gravity=g), b, rtol=TOL, atol=TOL
        )


def test_forward_dynamics(
    any_robot: RobotParams, leg_name: str, rng: np.random.Generator, leg_dynamics_cls: type
) -> None:
    ref = PinReference(any_robot)
    leg = leg_dynamics_cls(any_robot, leg_name)
    idx = pm.leg_v_indices(ref.model, leg_name)
    for k in range(N_SAMPLES):
        g = np.array([0.0, 0.0, -9.81]) if k == 0 else random_gravity(rng)
        pm.set_gravity(ref.model, g)
        q, v, _ = ref.random_state(rng)
        tau = rng.normal(scale=30.0, size=ref.model.nv)
        F_b = random_wrench(rng) if k % 2 else None
        if F_b is None:
            ddq = pin.aba(ref.model, ref.data, q, v, tau)[idx]
        else:
            ddq = pin.aba(ref.model, ref.data, q, v, tau, ref.fext({leg_name: F_b}))[idx]
        theta_ddot = leg.forward_dynamics(q[idx], v[idx], tau[idx], gravity=g, F_foot=F_b)
        scale = max(1.0, float(np.max(np.abs(ddq))))
        np.testing.assert_allclose(theta_ddot, ddq, rtol=TOL, atol=TOL * scale)


def test_base_wrench_per_leg(
    any_robot: RobotParams, leg_name: str, rng: np.random.Generator, leg_dynamics_cls: type
) -> None:
    ref = PinReference(any_robot)
    leg = leg_dynamics_cls(any_robot, leg_name)
    idx = pm.leg_v_indices(ref.model, leg_name)
    hip = ref.model.getJointId(f"{leg_name}_hip")
    for k in range(N_SAMPLES):
        g = np.array([0.0, 0.0, -9.81]) if k == 0 else random_gravity(rng)
        pm.set_gravity(ref.model, g)
        q, v, a = ref.random_state(rng)
        F_b = random_wrench(rng) if k % 2 else None
        if F_b is None:
            pin.rnea(ref.model, ref.data, q, v, a)
        else:
            pin.rnea(ref.model, ref.data, q, v, a, ref.fext({leg_name: F_b}))
        f_hip = pin.Force(ref.data.f[hip])  # in the hip joint frame
        # Pinocchio 4's rnea leaves data.oMi alone: place the joints explicitly.
        pin.forwardKinematics(ref.model, ref.data, q)
        on_leg = pm.force_to_m_f(ref.data.oMi[hip].act(f_hip))  # at the world origin
        W = leg.base_wrench(q[idx], v[idx], a[idx], gravity=g, F_foot=F_b)
        np.testing.assert_allclose(W, -on_leg, rtol=TOL, atol=TOL * 10)


def test_base_wrench_sum_on_free_trunk(
    any_robot: RobotParams, rng: np.random.Generator, leg_dynamics_cls: type
) -> None:
    """Free-flyer trunk at rest at the origin with zero acceleration: the root's rnea
    torque is the wrench an external agent applies to the trunk; it balances the
    legs' wrenches and the trunk's weight (eq. 34)."""
    ref = PinReference(any_robot, floating=True)
    legs = {name: leg_dynamics_cls(any_robot, name) for name in LEG_NAMES}
    mass = any_robot.trunk.mass
    com = np.asarray(any_robot.trunk.com, dtype=float)
    for k in range(N_SAMPLES):
        g = np.array([0.0, 0.0, -9.81]) if k == 0 else random_gravity(rng)
        pm.set_gravity(ref.model, g)
        q, v, a = ref.random_state(rng)  # root: neutral pose, zero v and a
        np.testing.assert_array_equal(q[:7], [0, 0, 0, 0, 0, 0, 1])
        wrenches = {name: random_wrench(rng) for name in LEG_NAMES}
        tau = pin.rnea(ref.model, ref.data, q, v, a, ref.fext(wrenches))
        applied = np.concatenate([tau[3:6], tau[:3]])  # [m; f] at the trunk origin
        total = np.zeros(6)
        for name, leg in legs.items():
            idx = pm.leg_v_indices(ref.model, name)
            total += leg.base_wrench(
                q[pm.leg_q_indices(ref.model, name)],
                v[idx],
                a[idx],
                gravity=g,
                F_foot=wrenches[name],
            )
        weight = np.concatenate([np.cross(com, mass * g), mass * g])
        np.testing.assert_allclose(total, -applied - weight, rtol=TOL, atol=TOL * 10)
