"""quadvmc's kinematics and dynamics against MuJoCo on the generated model.

MuJoCo is an independent implementation: the model comes from ``build_mjcf`` (the
same RobotParams), and nothing below uses quadvmc's screw code. Every quantity is
compared at seeded random configurations inside the joint limits, to 1e-9.

Conversions at this boundary (derived here, not taken from quadvmc):

* ``mj_jacSite`` gives jacp (velocity of the site point, world axes) and jacr
  (angular velocity, world axes). With the trunk fixed at the origin, world = {s}.
  The space twist's linear part is the velocity of the body point at the {s}
  origin: v_o = v_p + w x (o - p) = jacp + [p] jacr. The body twist is
  [R^T w; R^T v_p], R = R_sb the site orientation.
* Inverse dynamics: ``mj_inverse`` with constraints and actuation disabled and no
  armature or damping gives qfrc_inverse = M qacc + c(q, qdot) (gravity included).
* A foot wrench: ``mj_applyFT`` maps a world force and torque at the foot centre
  to generalized forces J^T F; the torque the joints must supply drops by that much.
  Forward dynamics applies the same wrench through ``xfrc_applied`` (at the calf's
  CoM) instead, a second MuJoCo path.
* Base wrench, two checks: (a) per leg, MuJoCo's ``cfrc_int`` of the hip body is
  the wrench the trunk exerts on the leg (at ``subtree_com`` of the root, world
  axes, [torque; force]); the leg exerts its negative on the trunk. (b) Summed:
  on a free-base model with the trunk at rest at the origin and zero trunk
  acceleration, the free joint's qfrc_inverse is the wrench an external agent
  must apply to the trunk, so sum_i W_i = -(that) - (the trunk's weight wrench).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import random_gravity, random_theta, random_wrench

from quadvmc.model.params import LEG_NAMES, RobotParams
from quadvmc.sim.mjcf import MjcfOptions, ModelIndex, load_model

TOL = 1e-9
N_SAMPLES = 15


def skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


class MjReference:
    """A MuJoCo model of a robot with constraints and actuators switched off."""

    def __init__(self, robot: RobotParams, fixed_base: bool = True) -> None:
        self.robot = robot
        self.model = load_model(robot, MjcfOptions(fixed_base=fixed_base, floor=False))
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
        assert np.all(self.model.dof_armature == 0) and np.all(self.model.dof_damping == 0)
        self.data = mujoco.MjData(self.model)
        self.index = ModelIndex.from_model(self.model)

    def row(self, leg: str) -> int:
        return self.index.leg_row(leg)

    def qpos_adr(self, leg: str) -> np.ndarray:
        return self.index.qpos_adr[self.row(leg)]

    def dofs(self, leg: str) -> np.ndarray:
        return self.index.dof_adr[self.row(leg)]

    def calf_body(self, leg: str) -> int:
        return int(self.index.body_id[self.row(leg), 2])

    def hip_body(self, leg: str) -> int:
        return int(self.index.body_id[self.row(leg), 0])

    def set_state(
        self,
        rng: np.random.Generator,
        leg: str | None = None,
        theta: np.ndarray | None = None,
        theta_dot: np.ndarray | None = None,
        theta_ddot: np.ndarray | None = None,
    ) -> None:
        """Random state for every leg, then (theta, theta_dot, theta_ddot) for one leg."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        for other in LEG_NAMES:
            d.qpos[self.qpos_adr(other)] = random_theta(self.robot, other, rng)
            d.qvel[self.dofs(other)] = rng.normal(scale=2.0, size=3)
            d.qacc[self.dofs(other)] = rng.normal(scale=10.0, size=3)
        if self.index.root_qpos_adr is not None:  # free base: at rest at the origin
            a = self.index.root_qpos_adr
            d.qpos[a : a + 7] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
        if leg is not None:
            if theta is not None:
                d.qpos[self.qpos_adr(leg)] = theta
            if theta_dot is not None:
                d.qvel[self.dofs(leg)] = theta_dot
            if theta_ddot is not None:
                d.qacc[self.dofs(leg)] = theta_ddot

    def foot_pose(self, leg: str) -> np.ndarray:
        site = self.index.foot_site_id[self.row(leg)]
        T = np.eye(4)
        T[:3, :3] = self.data.site_xmat[site].reshape(3, 3)
        T[:3, 3] = self.data.site_xpos[site]
        return T

    def site_jacobians(self, leg: str) -> tuple[np.ndarray, np.ndarray]:
        """(jacp, jacr), each (3, 3): the leg's columns of mj_jacSite."""
        jacp = np.zeros((3, self.model.nv))
        jacr = np.zeros((3, self.model.nv))
        mujoco.mj_jacSite(
            self.model, self.data, jacp, jacr, int(self.index.foot_site_id[self.row(leg)])
        )
        return jacp[:, self.dofs(leg)], jacr[:, self.dofs(leg)]

    def foot_wrench_qfrc(self, leg: str, F_b: np.ndarray) -> np.ndarray:
        """Generalized force (nv,) of a wrench [m; f] in {b} at the foot centre (mj_applyFT)."""
        T = self.foot_pose(leg)
        R, p = T[:3, :3], T[:3, 3]
        qfrc = np.zeros(self.model.nv)
        mujoco.mj_applyFT(
            self.model, self.data, R @ F_b[3:], R @ F_b[:3], p, self.calf_body(leg), qfrc
        )
        return qfrc

    def foot_wrench_xfrc(self, leg: str, F_b: np.ndarray) -> None:
        """Apply a wrench [m; f] in {b} at the foot centre through xfrc_applied (at the CoM)."""
        T = self.foot_pose(leg)
        R, p = T[:3, :3], T[:3, 3]
        f, m = R @ F_b[3:], R @ F_b[:3]
        body = self.calf_body(leg)
        c = self.data.xipos[body]
        self.data.xfrc_applied[body, :3] = f
        self.data.xfrc_applied[body, 3:] = m + np.cross(p - c, f)


# ----------------------------------------------------------------------------- kinematics
def test_forward_kinematics(
    any_robot: RobotParams, leg_name: str, rng: np.random.Generator, leg_dynamics_cls: type
) -> None:
    ref = MjReference(any_robot)
    leg = leg_dynamics_cls(any_robot, leg_name)
    # {c}: at the hip joint, z_c along the hip axis (MuJoCo's xanchor and xaxis).
    ref.set_state(rng)
    mujoco.mj_kinematics(ref.model, ref.data)
    j_hip = ref.index.joint_id[ref.row(leg_name), 0]
    np.testing.assert_allclose(leg.T_sc[:3, 3], ref.data.xanchor[j_hip], atol=TOL)
    np.testing.assert_allclose(leg.T_sc[:3, 2], ref.data.xaxis[j_hip], atol=TOL)
    np.testing.assert_allclose(leg.T_sc[:3, :3].T @ leg.T_sc[:3, :3], np.eye(3), atol=TOL)
    assert np.linalg.det(leg.T_sc[:3, :3]) == pytest.approx(1.0)
    for _ in range(N_SAMPLES):
        theta = random_theta(any_robot, leg_name, rng)
        ref.set_state(rng, leg_name, theta)
        mujoco.mj_kinematics(ref.model, ref.data)
        T_sb = ref.foot_pose(leg_name)
        np.testing.assert_allclose(leg.fk(theta), T_sb, atol=TOL)
        np.testing.assert_allclose(leg.T_sc @ leg.fk(theta, frame="c"), T_sb, atol=TOL)
        np.testing.assert_allclose(leg.foot_position(theta), T_sb[:3, 3], atol=TOL)
        np.testing.assert_allclose(leg.fk_and_jacobian(theta)[0], T_sb, atol=TOL)
        np.testing.assert_allclose(leg.foot_position_and_jacobian(theta)[0], T_sb[:3, 3], atol=TOL)


def test_jacobians(
    any_robot: RobotParams, leg_name: str, rng: np.random.Generator, leg_dynamics_cls: type
) -> None:
    ref = MjReference(any_robot)
    leg = leg_dynamics_cls(any_robot, leg_name)
    for _ in range(N_SAMPLES):
        theta = random_theta(any_robot, leg_name, rng)
        ref.set_state(rng, leg_name, theta)
        mujoco.mj_forward(ref.model, ref.data)
        T_sb = ref.foot_pose(leg_name)
        R, p = T_sb[:3, :3], T_sb[:3, 3]
        jacp, jacr = ref.site_jacobians(leg_name)
        J_s = np.vstack([jacr, jacp + skew(p) @ jacr])
        J_b = np.vstack([R.T @ jacr, R.T @ jacp])
        np.testing.assert_allclose(leg.jacobian_space(theta), J_s, atol=TOL)
        np.testing.assert_allclose(leg.fk_and_jacobian(theta)[1], J_s, atol=TOL)
        np.testing.assert_allclose(leg.jacobian_body(theta), J_b, atol=TOL)
        np.testing.assert_allclose(leg.jacobian_foot(theta), jacp, atol=TOL)
        np.testing.assert_allclose(leg.foot_position_and_jacobian(theta)[1], jacp, atol=TOL)
        # J_c: twist in {c}, linear part = velocity of the point at the hip joint.
        R_sc, p_c = leg.T_sc[:3, :3], leg.T_sc[:3, 3]
        J_c = np.vstack([R_sc.T @ jacr, R_sc.T @ (jacp + skew(p - p_c) @ jacr)])
        np.testing.assert_allclose(leg.jacobian_space(theta, frame="c"), J_c, atol=TOL)


# ----------------------------------------------------------------------------- dynamics
def test_inverse_dynamics(
    any_robot: RobotParams, leg_name: str, rng: np.random.Generator, leg_dynamics_cls: type
) -> None:
    ref = MjReference(any_robot)
    leg = leg_dynamics_cls(any_robot, leg_name)
    dofs = ref.dofs(leg_name)
    for k in range(N_SAMPLES):
        g = np.array([0.0, 0.0, -9.81]) if k == 0 else random_gravity(rng)
        ref.model.opt.gravity[:] = g
        theta = random_theta(any_robot, leg_name, rng)
        theta_dot = rng.normal(scale=3.0, size=3)
        theta_ddot = rng.normal(scale=20.0, size=3)
        ref.set_state(rng, leg_name, theta, theta_dot, theta_ddot)
        mujoco.mj_inverse(ref.model, ref.data)
        tau_mj = ref.data.qfrc_inverse[dofs].copy()
        tau = leg.inverse_dynamics(theta, theta_dot, theta_ddot, gravity=g)
        np.testing.assert_allclose(tau, tau_mj, rtol=TOL, atol=TOL)
        # mj_rne computes the same from the full state
        rne = np.zeros(ref.model.nv)
        mujoco.mj_rne(ref.model, ref.data, 1, rne)
        np.testing.assert_allclose(tau, rne[dofs], rtol=TOL, atol=TOL)
        # a wrench on the foot by the environment relieves the joints by J^T F
        F_b = random_wrench(rng)
        tau_F = leg.inverse_dynamics(theta, theta_dot, theta_ddot, gravity=g, F_foot=F_b)
        expected = tau_mj - ref.foot_wrench_qfrc(leg_name, F_b)[dofs]
        np.testing.assert_allclose(tau_F, expected, rtol=TOL, atol=TOL)
    ref.model.opt.gravity[:] = (0.0, 0.0, -9.81)
    tau_default = leg.inverse_dynamics(theta, theta_dot, theta_ddot)
    np.testing.assert_allclose(
        tau_default, leg.inverse_dynamics(theta, theta_dot, theta_ddot, gravity=(0, 0, -9.81))
    )


def test_mass_matrix_and_bias(
    any_robot: RobotParams, leg_name: str, rng: np.random.Generator, leg_dynamics_cls: type
) -> None:
    ref = MjReference(any_robot)
    leg = leg_dynamics_cls(any_robot, leg_name)
    dofs = ref.dofs(leg_name)
    M_full = np.zeros((ref.model.nv, ref.model.nv))
    for k in range(N_SAMPLES):
        g = np.array([0.0, 0.0, -9.81]) if k == 0 else random_gravity(rng)
        ref.model.opt.gravity[:] = g
        theta = random_theta(any_robot, leg_name, rng)
        theta_dot = rng.normal(scale=3.0, size=3)
        ref.set_state(rng, leg_name, theta, theta_dot)
        mujoco.mj_forward(ref.model, ref.data)
        mujoco.mj_fullM(ref.model, ref.data, M_full)  # 4.x: (m, d, dst); no d.qM
        M = leg.mass_matrix(theta)
        np.testing.assert_allclose(M, M_full[np.ix_(dofs, dofs)], rtol=TOL, atol=TOL)
        np.testing.assert_allclose(M, M.T, atol=1e-12)
        np.testing.assert_allclose(
            leg.bias_forces(theta, theta_dot, gravity=g),
            ref.data.qfrc_bias[dofs],
            rtol=TOL,
            atol=TOL,
        )


def test_forward_dynamics(
    any_robot: RobotParams, leg_name: str, rng: np.random.Generator, leg_dynamics_cls: type
) -> None:
    ref = MjReference(any_robot)
    leg = leg_dynamics_cls(any_robot, leg_name)
    dofs = ref.dofs(leg_name)
    for k in range(N_SAMPLES):
        g = np.array([0.0, 0.0, -9.81]) if k == 0 else random_gravity(rng)
        ref.model.opt.gravity[:] = g
        theta = random_theta(any_robot, leg_name, rng)
        theta_dot = rng.normal(scale=3.0, size=3)
        tau = rng.normal(scale=30.0, size=3)
        F_b = random_wrench(rng) if k % 2 else None
        ref.set_state(rng, leg_name, theta, theta_dot)
        ref.data.qfrc_applied[dofs] = tau
        if F_b is not None:
            mujoco.mj_kinematics(ref.model, ref.data)
            mujoco.mj_comPos(ref.model, ref.data)
            ref.foot_wrench_xfrc(leg_name, F_b)
        mujoco.mj_forward(ref.model, ref.data)
        qacc = ref.data.qacc[dofs]
        theta_ddot = leg.forward_dynamics(theta, theta_dot, tau, gravity=g, F_foot=F_b)
        scale = max(1.0, float(np.max(np.abs(qacc))))
        np.testing.assert_allclose(theta_ddot, qacc, rtol=TOL, atol=TOL * scale)
        # and inverse dynamics undoes it
        np.testing.assert_allclose(
            leg.inverse_dynamics(theta, theta_dot, theta_ddot, gravity=g, F_foot=F_b),
            tau,
            rtol=TOL,
            atol=TOL * scale,
        )


def test_base_wrench_per_leg(
    any_robot: RobotParams, leg_name: str, rng: np.random.Generator, leg_dynamics_cls: type
) -> None:
    """Check (a): the leg's wrench on the trunk is minus MuJoCo's cfrc_int of the hip body."""
    ref = MjReference(any_robot)
    leg = leg_dynamics_cls(any_robot, leg_name)
    hip = ref.hip_body(leg_name)
    for k in range(N_SAMPLES):
        g = np.array([0.0, 0.0, -9.81]) if k == 0 else random_gravity(rng)
        ref.model.opt.gravity[:] = g
        theta = random_theta(any_robot, leg_name, rng)
        theta_dot = rng.normal(scale=3.0, size=3)
        theta_ddot = rng.normal(scale=20.0, size=3)
        F_b = random_wrench(rng) if k % 2 else None
        ref.set_state(rng, leg_name, theta, theta_dot, theta_ddot)
        mujoco.mj_forward(ref.model, ref.data)  # positions, velocities (qacc overwritten)
        ref.data.qacc[ref.dofs(leg_name)] = theta_ddot
        ref.data.xfrc_applied[:] = 0.0
        if F_b is not None:
            ref.foot_wrench_xfrc(leg_name, F_b)
        mujoco.mj_rnePostConstraint(ref.model, ref.data)
        m_c, f = ref.data.cfrc_int[hip, :3], ref.data.cfrc_int[hip, 3:]
        c = ref.data.subtree_com[ref.model.body_rootid[hip]]
        on_leg = np.concatenate([m_c + np.cross(c, f), f])  # about the {s} origin
        W = leg.base_wrench(theta, theta_dot, theta_ddot, gravity=g, F_foot=F_b)
        np.testing.assert_allclose(W, -on_leg, rtol=TOL, atol=TOL * 10)


def test_base_wrench_sum_on_free_trunk(
    any_robot: RobotParams, rng: np.random.Generator, leg_dynamics_cls: type
) -> None:
    """Check (b): free trunk at rest, zero trunk acceleration: the free joint's
    qfrc_inverse balances the four legs' wrenches and the trunk's weight (eq. 34)."""
    ref = MjReference(any_robot, fixed_base=False)
    legs = {name: leg_dynamics_cls(any_robot, name) for name in LEG_NAMES}
    root = ref.index.root_dof_adr
    assert root is not None
    mass = any_robot.trunk.mass
    com = np.asarray(any_robot.trunk.com, dtype=float)
    for k in range(N_SAMPLES):
        g = np.array([0.0, 0.0, -9.81]) if k == 0 else random_gravity(rng)
        ref.model.opt.gravity[:] = g
        ref.set_state(rng)
        ref.data.qvel[root : root + 6] = 0.0
        ref.data.qacc[root : root + 6] = 0.0
        mujoco.mj_inverse(ref.model, ref.data)
        applied = ref.data.qfrc_inverse[root : root + 6].copy()  # [f; m] at the origin
        total = np.zeros(6)
        for name, leg in legs.items():
            F_b = random_wrench(rng)
            applied -= ref.foot_wrench_qfrc(name, F_b)[root : root + 6]
            total += leg.base_wrench(
                ref.data.qpos[ref.qpos_adr(name)],
                ref.data.qvel[ref.dofs(name)],
                ref.data.qacc[ref.dofs(name)],
                gravity=g,
                F_foot=F_b,
            )
        weight = np.concatenate([np.cross(com, mass * g), mass * g])
        expected = -np.concatenate([applied[3:], applied[:3]]) - weight
        np.testing.assert_allclose(total, expected, rtol=TOL, atol=TOL * 10)
