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

from quadvmc.errors import as_array
from quadvmc.jit import kernel
from quadvmc.model import screws
from quadvmc.model.kinematics import LegKinematics
from quadvmc.model.params import RobotParams
from quadvmc.model.screws import adjoint_into, exp6_scalars

STANDARD_GRAVITY = 9.81
"""Gravitational acceleration [m/s^2] used by default."""

GRAVITY_IN_BODY = (0.0, 0.0, -STANDARD_GRAVITY)
"""Gravity vector [m/s^2] in {s} for a level body."""


@kernel
def _ad_times(V: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """[ad_V] x (6,) into out, V = [w; v]: [w x x_w; v x x_w + w x x_v] (eq. 29)."""
    w0, w1, w2, v0, v1, v2 = V[0], V[1], V[2], V[3], V[4], V[5]
    a0, a1, a2, b0, b1, b2 = x[0], x[1], x[2], x[3], x[4], x[5]
    out[0] = w1 * a2 - w2 * a1
    out[1] = w2 * a0 - w0 * a2
    out[2] = w0 * a1 - w1 * a0
    out[3] = v1 * a2 - v2 * a1 + w1 * b2 - w2 * b1
    out[4] = v2 * a0 - v0 * a2 + w2 * b0 - w0 * b2
    out[5] = v0 * a1 - v1 * a0 + w0 * b1 - w1 * b0


@kernel
def _ad_transpose_times(V: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """[ad_V]^T x (6,) into out, V = [w; v], x = [m; f]: [-w x m - v x f; -w x f]."""
    w0, w1, w2, v0, v1, v2 = V[0], V[1], V[2], V[3], V[4], V[5]
    m0, m1, m2, f0, f1, f2 = x[0], x[1], x[2], x[3], x[4], x[5]
    out[0] = -(w1 * m2 - w2 * m1) - (v1 * f2 - v2 * f1)
    out[1] = -(w2 * m0 - w0 * m2) - (v2 * f0 - v0 * f2)
    out[2] = -(w0 * m1 - w1 * m0) - (v0 * f1 - v1 * f0)
    out[3] = -(w1 * f2 - w2 * f1)
    out[4] = -(w2 * f0 - w0 * f2)
    out[5] = -(w0 * f1 - w1 * f0)


@kernel
def rne_into(
    A: np.ndarray,
    G: np.ndarray,
    M_rel_inv: np.ndarray,
    theta: np.ndarray,
    theta_dot: np.ndarray,
    theta_ddot: np.ndarray,
    gravity: np.ndarray,
    F_foot: np.ndarray,
    tau: np.ndarray,
    F_1: np.ndarray,
) -> None:
    """Recursive Newton-Euler inverse dynamics of an n-joint chain, eq. (25)-(33).

    Forward: T_{i,i-1} = e^{-[A_i] theta_i} M_{i-1,i}^{-1} (eq. 30),
    V_i = Ad V_{i-1} + A_i theta_dot_i, Vdot_i = Ad Vdot_{i-1} + [ad_{V_i}] A_i theta_dot_i
    + A_i theta_ddot_i (eq. 31), with the base acceleration -g. Backward (eq. 32-33):
    F_i = Ad_{T_{i+1,i}}^T F_{i+1} + G_i Vdot_i - [ad_{V_i}]^T G_i V_i, tau_i = F_i^T A_i,
    starting from the wrench the tip exerts on the environment, -F_foot.

    Args:
        A: Screw axes (n, 6), A_i in link frame {i}.
        G: Spatial inertias (n, 6, 6).
        M_rel_inv: (n + 1, 4, 4): M_{i-1,i}^{-1}, the last one the tip's.
        theta, theta_dot, theta_ddot: (n,) joint motion [rad, rad/s, rad/s^2].
        gravity: (3,) [m/s^2] in the base frame.
        F_foot: (6,) wrench [m; f] on the tip by the environment, in the tip frame.
        tau: (n,) joint torques [N m], written.
        F_1: (6,) wrench on link 1 in {1}, written.
    """
    n = A.shape[0]
    Ads = np.empty((n, 6, 6))
    Vs = np.empty((n, 6))
    Vds = np.empty((n, 6))
    V = np.zeros(6)
    Vd = np.zeros(6)
    Vd[3], Vd[4], Vd[5] = -gravity[0], -gravity[1], -gravity[2]
    R = np.empty((3, 3))
    p = np.empty(3)
    tmp = np.empty(6)
    for i in range(n):
        e = exp6_scalars(A[i, 0], A[i, 1], A[i, 2], A[i, 3], A[i, 4], A[i, 5], -theta[i])
        Mi = M_rel_inv[i]
        for r in range(3):
            for c in range(3):
                R[r, c] = e[3 * r] * Mi[0, c] + e[3 * r + 1] * Mi[1, c] + e[3 * r + 2] * Mi[2, c]
            p[r] = (
                e[3 * r] * Mi[0, 3] + e[3 * r + 1] * Mi[1, 3] + e[3 * r + 2] * Mi[2, 3] + e[9 + r]
            )
        Ad = Ads[i]
        adjoint_into(R, p, Ad)
        for r in range(6):
            acc_v = 0.0
            acc_a = 0.0
            for c in range(6):
                acc_v += Ad[r, c] * V[c]
                acc_a += Ad[r, c] * Vd[c]
            Vs[i, r] = acc_v + A[i, r] * theta_dot[i]
            Vds[i, r] = acc_a
        _ad_times(Vs[i], A[i], tmp)
        for r in range(6):
            Vds[i, r] += tmp[r] * theta_dot[i] + A[i, r] * theta_ddot[i]
            V[r] = Vs[i, r]
            Vd[r] = Vds[i, r]
    F = np.empty(6)
    for r in range(6):
        F[r] = -F_foot[r]
    Ad_next = np.empty((6, 6))
    Mt = M_rel_inv[n]
    for r in range(3):
        for c in range(3):
            R[r, c] = Mt[r, c]
        p[r] = Mt[r, 3]
    adjoint_into(R, p, Ad_next)
    GV = np.empty(6)
    F_new = np.empty(6)
    for i in range(n - 1, -1, -1):
        Gi = G[i]
        for r in range(6):
            acc = 0.0
            for c in range(6):
                acc += Gi[r, c] * Vs[i, c]
            GV[r] = acc
        _ad_transpose_times(Vs[i], GV, tmp)
        for r in range(6):
            acc = 0.0
            for c in range(6):
                acc += Ad_next[c, r] * F[c] + Gi[r, c] * Vds[i, c]
            F_new[r] = acc - tmp[r]
        t = 0.0
        for r in range(6):
            F[r] = F_new[r]
            t += F[r] * A[i, r]
        tau[i] = t
        Ad_next[:, :] = Ads[i]
    for r in range(6):
        F_1[r] = F[r]


def chain_frames(S_s: np.ndarray, M_links: np.ndarray) -> tuple[np.ndarray, ...]:
    """The RNE's frames of an n-joint chain (eq. 28-30) from its axes and link frames.

    Args:
        S_s: Screw axes (6, n) in {s}.
        M_links: Home poses (n + 1, 4, 4) in {s} of the link frames 1..n and the tip.

    Returns:
        (A (n, 6): A_i = [Ad_{M_i^{-1}}] S_i in {i}; M_rel (n + 1, 4, 4): M_{i-1,i} =
        M_{i-1}^{-1} M_i with M_0 = I; M_rel_inv: their inverses), contiguous.
    """
    n = S_s.shape[1]
    A = np.array([screws.adjoint(screws.trans_inv(M_links[i])) @ S_s[:, i] for i in range(n)])
    prev = [np.eye(4)] + [M_links[i] for i in range(n)]
    M_rel = np.array([screws.trans_inv(prev[i]) @ M_links[i] for i in range(n + 1)])
    M_rel_inv = np.array([screws.trans_inv(Mr) for Mr in M_rel])
    return np.ascontiguousarray(A), M_rel, M_rel_inv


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
        self.G = np.ascontiguousarray(np.array([link.G for link in links]), dtype=float)
        self.A, self._M_rel, self._M_rel_inv = chain_frames(self.S_s, M)

    # ---------------------------------------------------------------- RNE
    def _rne(
        self,
        theta: np.ndarray,
        theta_dot: np.ndarray,
        theta_ddot: np.ndarray,
        gravity: np.ndarray,
        F_foot: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Recursive Newton-Euler (:func:`rne_into`); returns (tau (3,), F_1 (6,) wrench on
        link 1 in {1})."""
        tau, F1 = np.empty(3), np.empty(6)
        rne_into(
            self.A, self.G, self._M_rel_inv, theta, theta_dot, theta_ddot, gravity, F_foot,
            tau, F1,
        )  # fmt: skip
        return tau, F1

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
