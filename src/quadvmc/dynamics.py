"""Newton-Euler dynamics of one leg on a fixed body (paper section 3.2).

The recursive algorithm follows Lynch & Park, *Modern Robotics* ch. 8.3, in
the paper's notation (eq. 28-34): link frames {i} at each link's centre of
mass, parallel to {s} at zero angles; screw axes A_i in {i}; spatial inertias
G_i (eq. 29). Gravity enters as a base acceleration of -g. The foot is frame
{4} = {b}.

Sign convention for contact: ``F_foot`` is the wrench [m; f] exerted ON the
foot BY the environment (the ground reaction), in {b}, about the foot centre.
Then

    tau = M(theta) theta_ddot + h(theta, theta_dot) - J_b(theta)^T F_foot      (eq. 24)

so the torque that holds a foot pressed on the ground by a reaction f is
tau = h - J_v^T f.
"""

from __future__ import annotations

import numpy as np

from quadvmc import screws
from quadvmc.errors import as_array
from quadvmc.kinematics import LegKinematics
from quadvmc.params import RobotParams

STANDARD_GRAVITY = 9.81
"""Gravitational acceleration [m/s^2] used by default."""

GRAVITY_IN_BODY = (0.0, 0.0, -STANDARD_GRAVITY)
"""Gravity vector [m/s^2] in {s} for a level body."""


class LegDynamics(LegKinematics):
    """Kinematics and Newton-Euler dynamics of one leg (trunk fixed).

    Args:
        robot: Robot parameters (mass model included).
        leg: Leg name, one of RF, LF, LH, RH.

    Attributes:
        M_links: Home poses (4, 4, 4) in {s} of the link CoM frames 1..3 and the foot {4}.
        A: Screw axes (3, 6), A_i expressed in link frame {i}.
        G: Spatial inertias (3, 6, 6) at the link CoMs (eq. 29).
    """

    def __init__(self, robot: RobotParams, leg: str) -> None:
        super().__init__(robot, leg)
        links = (robot.hip_link, robot.thigh, robot.calf)
        joints = self.joint_points_home
        M = np.tile(np.eye(4), (4, 1, 1))
        for i, link in enumerate(links):
            M[i, :3, 3] = joints[i] + np.asarray(link.com, dtype=float)
        M[3] = self.M_sb
        self.M_links = M
        self.G = np.array([link.G for link in links])
        self.A = np.array(
            [screws.adjoint(screws.trans_inv(M[i])) @ self.S_s[:, i] for i in range(3)]
        )
        # M_{i-1,i} = M_{i-1}^{-1} M_i, with M_0 = I (the {s} frame).
        prev = [np.eye(4), M[0], M[1], M[2]]
        self._M_rel = np.array([screws.trans_inv(prev[i]) @ M[i] for i in range(4)])
        self._M_rel_inv = np.array([screws.trans_inv(Mr) for Mr in self._M_rel])
        self._Ad_foot = screws.adjoint(self._M_rel_inv[3])

    # ---------------------------------------------------------------- RNE
    def _rne(
        self,
        theta: np.ndarray,
        theta_dot: np.ndarray,
        theta_ddot: np.ndarray,
        gravity: np.ndarray,
        F_foot: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Recursive Newton-Euler; returns (tau (3,), F_1 (6,) wrench on link 1 in {1})."""
        V = np.zeros(6)
        Vd = np.concatenate([np.zeros(3), -gravity])  # base acceleration -g (eq. 31 trick)
        Ad_list = []
        Vs, Vds = [], []
        for i in range(3):
            # T_{i,i-1} = e^{-[A_i] theta_i} M_{i-1,i}^{-1}      (eq. 30)
            R, p = screws._exp6_raw(self.A[i], -float(theta[i]))
            Mi = self._M_rel_inv[i]
            Ad_T = screws._adjoint_raw(R @ Mi[:3, :3], R @ Mi[:3, 3] + p)
            Ad_list.append(Ad_T)
            V_new = Ad_T @ V + self.A[i] * theta_dot[i]
            # eq. (31): Vdot_i = Ad Vdot_{i-1} + ad_{V_i} A_i theta_dot_i + A_i theta_ddot_i
            Vd = (
                Ad_T @ Vd
                + screws._ad_raw(V_new) @ self.A[i] * theta_dot[i]
                + self.A[i] * theta_ddot[i]
            )
            V = V_new
            Vs.append(V)
            Vds.append(Vd)
        # Backward pass, eq. (32)-(33). F_tip is what the foot exerts on the environment.
        F = -F_foot
        Ad_next = self._Ad_foot  # Ad of T_{4,3} = M_{3,4}^{-1}
        tau = np.zeros(3)
        for i in (2, 1, 0):
            Gi = self.G[i]
            F = Ad_next.T @ F + Gi @ Vds[i] - screws._ad_raw(Vs[i]).T @ (Gi @ Vs[i])
            tau[i] = F @ self.A[i]
            Ad_next = Ad_list[i]
        return tau, F

    def _args(
        self,
        theta: object,
        theta_dot: object,
        theta_ddot: object,
        gravity: object,
        F_foot: object,
    ) -> tuple[np.ndarray, ...]:
        th = as_array(theta, (3,), "theta")
        thd = as_array(theta_dot, (3,), "theta_dot")
        thdd = as_array(theta_ddot, (3,), "theta_ddot")
        g = as_array(gravity, (3,), "gravity")
        F = np.zeros(6) if F_foot is None else as_array(F_foot, (6,), "F_foot")
        return th, thd, thdd, g, F

    def inverse_dynamics(
        self,
        theta: object,
        theta_dot: object,
        theta_ddot: object,
        gravity: object = GRAVITY_IN_BODY,
        F_foot: object = None,
    ) -> np.ndarray:
        """Joint torques (3,) [N m] for a motion: recursive Newton-Euler, eq. (25)-(33).

        Args:
            theta: Joint angles (3,) [rad].
            theta_dot: Joint velocities (3,) [rad/s].
            theta_ddot: Joint accelerations (3,) [rad/s^2].
            gravity: Gravity (3,) [m/s^2] in {s} (the trunk is fixed).
            F_foot: Wrench (6,) [N m, N] on the foot by the environment, in {b}; None for zero.
        """
        return self._rne(*self._args(theta, theta_dot, theta_ddot, gravity, F_foot))[0]

    def base_wrench(
        self,
        theta: object,
        theta_dot: object,
        theta_ddot: object,
        gravity: object = GRAVITY_IN_BODY,
        F_foot: object = None,
    ) -> np.ndarray:
        """Wrench [m; f] (6,) the leg exerts ON the trunk, in {s} about the {s} origin.

        The reaction of the joint-1 wrench F_1: -Ad_{T_10}^T F_1. Summed over the
        four legs this is F_0 of eq. (34).
        """
        th, thd, thdd, g, F = self._args(theta, theta_dot, theta_ddot, gravity, F_foot)
        _, F1 = self._rne(th, thd, thdd, g, F)
        T10 = screws.exp6(-self.A[0] * th[0]) @ self._M_rel_inv[0]
        return -screws.adjoint(T10).T @ F1

    def mass_matrix(self, theta: object) -> np.ndarray:
        """Joint-space mass matrix M(theta) (3, 3) [kg m^2] of eq. (24), column by column."""
        th = as_array(theta, (3,), "theta")
        z = np.zeros(3)
        Z6 = np.zeros(6)
        return np.column_stack([self._rne(th, z, e, z, Z6)[0] for e in np.eye(3)])

    def bias_forces(
        self, theta: object, theta_dot: object, gravity: object = GRAVITY_IN_BODY
    ) -> np.ndarray:
        """Bias h(theta, theta_dot) (3,) [N m]: Coriolis, centripetal and gravity (eq. 24)."""
        th, thd, _, g, F = self._args(theta, theta_dot, np.zeros(3), gravity, None)
        return self._rne(th, thd, np.zeros(3), g, F)[0]

    def gravity_torques(self, theta: object, gravity: object = GRAVITY_IN_BODY) -> np.ndarray:
        """Joint torques (3,) [N m] that hold the leg still against gravity."""
        return self.bias_forces(theta, np.zeros(3), gravity)

    def forward_dynamics(
        self,
        theta: object,
        theta_dot: object,
        tau: object,
        gravity: object = GRAVITY_IN_BODY,
        F_foot: object = None,
    ) -> np.ndarray:
        """Joint accelerations (3,) [rad/s^2] from torques: solve eq. (24) for theta_ddot.

        theta_ddot = M^{-1} (tau - h + J_b^T F_foot).
        """
        th, thd, _, g, F = self._args(theta, theta_dot, np.zeros(3), gravity, F_foot)
        t = as_array(tau, (3,), "tau")
        rhs = t - self._rne(th, thd, np.zeros(3), g, F)[0]
        return np.linalg.solve(self.mass_matrix(th), rhs)
