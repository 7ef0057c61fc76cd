"""The model of one leg of any described robot: PoE kinematics, IK and Newton-Euler dynamics.

The general path of the paper's formulation (eq. 7, 13, 15-16, 22, 25-33) on a
:class:`~quadvmc.model.description.LegDescription`: the same kernels as the paper robot's
general path (:func:`quadvmc.model.screws.poe_fk_into`,
:func:`~quadvmc.model.screws.poe_jacobian_space_into`,
:func:`quadvmc.model.dynamics.rne_into`). The inverse kinematics is analytic for the
hip-abduction / hip-flexion / knee family (joint 1 perpendicular to joints 2 and 3,
which are parallel) with any offsets, and damped least squares for any other leg.
"""

from __future__ import annotations

import math

import numpy as np

from quadvmc.errors import FootUnreachable, JointLimitError, as_array
from quadvmc.model import screws
from quadvmc.model.description import AXIS_TOL, LegDescription
from quadvmc.model.dynamics import GRAVITY_IN_BODY, chain_frames, rne_into
from quadvmc.model.params import JOINT_NAMES

DLS_DAMPING = 1e-3
"""Damping [m] of the damped least-squares IK step."""

IK_TOL = 1e-12
"""Foot position error [m] at which the iterative IK stops."""

IK_MAX_ITERATIONS = 200
"""Iterations of the damped least-squares IK before it reports the target unreachable."""


def _wrap(a: float) -> float:
    """An angle [rad] wrapped into (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


class ChainLeg:
    """Kinematics and dynamics of one described leg, the base fixed.

    Args:
        leg: The leg's description.

    Attributes:
        name: The leg name (RF, LF, LH, RH).
        S_s: Screw axes (6, 3) in {s}, base outward.
        M_sb: Foot home pose (4, 4) in {s}.
        limits: Joint limits (3, 2) [rad].
        analytic: Whether the leg is of the family with the analytic IK.
        A, G: The RNE's screw axes (3, 6) in the link CoM frames and spatial inertias (3, 6, 6).
    """

    def __init__(self, leg: LegDescription) -> None:
        self.description = leg
        self.name = leg.name
        self.S_s = np.ascontiguousarray(leg.S)
        self.M_sb = np.ascontiguousarray(leg.M)
        self.limits = np.array(leg.limits)
        self.theta_stand = np.array(leg.theta_stand)
        M = np.tile(np.eye(4), (4, 1, 1))
        for i, link in enumerate(leg.links):
            M[i, :3, 3] = link.com
        M[3] = self.M_sb
        self.M_links = M
        self.G = np.ascontiguousarray(np.array([link.G for link in leg.links]))
        self.A, self._M_rel, self._M_rel_inv = chain_frames(self.S_s, M)
        w = self.S_s[:3].T
        q = leg.joint_points
        self.analytic = bool(
            abs(w[0] @ w[1]) < AXIS_TOL and np.linalg.norm(np.cross(w[1], w[2])) < AXIS_TOL
        )
        if self.analytic:
            self._ik_setup(w, q)

    # ----------------------------------------------------------- kinematics
    def fk(self, theta: object) -> np.ndarray:
        """Foot pose T_sb (4, 4) in {s}: e^{[S1]t1} e^{[S2]t2} e^{[S3]t3} M_sb (eq. 13)."""
        th = as_array(theta, (3,), "theta")
        T = np.empty((4, 4))
        screws.poe_fk_into(self.S_s, self.M_sb, th, T)
        return T

    def jacobian_space(self, theta: object) -> np.ndarray:
        """Space Jacobian J_s (6, 3) in {s}: columns Ad(e^{[S1]t1}...) S_i (eq. 15-16, 22)."""
        th = as_array(theta, (3,), "theta")
        J = np.empty((6, 3))
        screws.poe_jacobian_space_into(self.S_s, th, J)
        return J

    def foot_position(self, theta: object) -> np.ndarray:
        """Foot point p_foot_in_body (3,) [m]."""
        return self.fk(theta)[:3, 3].copy()

    def foot_position_and_jacobian(self, theta: object) -> tuple[np.ndarray, np.ndarray]:
        """Foot point (3,) in {s} [m] and its linear Jacobian d p / d theta (3, 3) [m/rad].

        From the space Jacobian: the foot point's velocity is v + w x p, so
        J = J_s[3:] - [p] J_s[:3].
        """
        th = as_array(theta, (3,), "theta")
        T = np.empty((4, 4))
        J = np.empty((6, 3))
        screws.poe_fk_into(self.S_s, self.M_sb, th, T)
        screws.poe_jacobian_space_into(self.S_s, th, J)
        p = T[:3, 3].copy()
        return p, J[3:] - np.cross(p, J[:3].T).T

    def pj_scalar(self, t1: float, t2: float, t3: float) -> tuple[float, ...]:
        """Foot position and linear Jacobian as 12 floats (p, then J row-major)."""
        p, J = self.foot_position_and_jacobian(np.array((t1, t2, t3)))
        return tuple(p.tolist()) + tuple(J.ravel().tolist())

    def foot_position_and_jacobian_batch(self, theta: object) -> tuple[np.ndarray, np.ndarray]:
        """Foot points (N, 3) and linear Jacobians (N, 3, 3) for angles (N, 3)."""
        th = as_array(theta, (-1, 3), "theta")
        out = [self.foot_position_and_jacobian(t) for t in th]
        return np.array([o[0] for o in out]).reshape(-1, 3), np.array([o[1] for o in out]).reshape(
            -1, 3, 3
        )

    def foot_position_batch(self, theta: object) -> np.ndarray:
        """Foot points (N, 3) in {s} for angles (N, 3)."""
        return self.foot_position_and_jacobian_batch(theta)[0]

    # ------------------------------------------------------------------ IK
    def _ik_setup(self, w: np.ndarray, q: np.ndarray) -> None:
        """Constants of the analytic IK: joint 1's frame and the planar 2R chain of 2, 3."""
        w1, w2 = w[0], w[1]
        e3 = np.cross(w1, w2)
        self._w1, self._w2, self._e3 = w1, w2, e3
        self._q1, self._q2 = q[0], q[1]
        self._s3 = float(np.sign(w[2] @ w2))
        foot = self.M_sb[:3, 3]
        # the foot's component along w2 is kept by joints 2 and 3 (their axes are w2)
        self._d1 = float(w2 @ (foot - q[0]))
        # the plane of joints 2 and 3: u1, u2 with u1 x u2 = w2; a point v is u1.v + i u2.v
        self._u1, self._u2 = e3, w1
        # joint 3's axis point projected on the plane through q2 normal to w2
        q3 = q[2] - (w2 @ (q[2] - q[1])) * w2
        self._A = self._cplx(q3 - q[1])
        self._B = self._cplx(foot - q3)
        r0 = foot - q[0]
        alpha0 = math.atan2(float(e3 @ r0), float(w2 @ r0))
        self._sigma = -1.0 if alpha0 > 0 else 1.0
        a, b = abs(self._A), abs(self._B)
        self.reach = (abs(a - b), a + b)

    def _cplx(self, v: np.ndarray) -> complex:
        return complex(float(self._u1 @ v), float(self._u2 @ v))

    def _ik_candidates(self, p: np.ndarray) -> tuple[list[np.ndarray], float]:
        """All analytic solutions (up to 4) and the distance [m] from joint 2 in the plane."""
        r = p - self._q1
        y, z = float(self._w2 @ r), float(self._e3 @ r)
        rho = math.hypot(y, z)
        if rho < abs(self._d1) - 1e-12:
            return [], rho
        alpha = math.atan2(z, y)
        beta = math.acos(max(-1.0, min(1.0, self._d1 / rho))) if rho > 0 else 0.0
        out: list[np.ndarray] = []
        dist = 0.0
        for sigma in (self._sigma, -self._sigma):
            t1 = _wrap(alpha + sigma * beta)
            # undo joint 1: rotate the target by -t1 about its axis through q1
            R1 = screws.exp3(self._w1 * -t1)
            p1 = self._q1 + R1 @ r
            U = self._cplx(p1 - self._q2)
            A, B = self._A, self._B
            dist = abs(U)
            c = (dist**2 - abs(A) ** 2 - abs(B) ** 2) / (2.0 * abs(A) * abs(B))
            if abs(c) > 1.0 + 1e-12:
                continue
            phi = math.atan2((A.conjugate() * B).imag, (A.conjugate() * B).real)
            for knee in (1.0, -1.0):
                u3 = knee * math.acos(max(-1.0, min(1.0, c))) - phi
                V = A + B * complex(math.cos(u3), math.sin(u3))
                t2 = math.atan2(U.imag, U.real) - math.atan2(V.imag, V.real)
                out.append(np.array([t1, _wrap(float(t2)), _wrap(self._s3 * u3)]))
        return out, dist

    def ik(
        self,
        p_foot_in_body: object,
        check_limits: bool = True,
        limit_tol: float = 1e-9,
        theta_ref: object = None,
    ) -> np.ndarray:
        """Joint angles (3,) [rad] that put the foot point at a target (3,) in {s} [m].

        Analytic for the hip-abduction / hip-flexion / knee family (of the up to four
        solutions, the one within the limits nearest ``theta_ref``), damped least squares
        from ``theta_ref`` otherwise.

        Args:
            p_foot_in_body: Target (3,) in {s} [m].
            check_limits: Refuse solutions outside the joint limits.
            limit_tol: Slack [rad] on the limits.
            theta_ref: Preferred configuration (3,) [rad]; default the standing one.

        Raises:
            FootUnreachable: No solution (names the leg, the distance and the reach).
            JointLimitError: Solutions only outside the joint limits.
        """
        p = as_array(p_foot_in_body, (3,), "p_foot_in_body")
        ref = self.theta_stand if theta_ref is None else as_array(theta_ref, (3,), "theta_ref")
        if not self.analytic:
            return self.ik_dls(p, ref, check_limits=check_limits, limit_tol=limit_tol)
        cands, dist = self._ik_candidates(p)
        if not cands:
            raise FootUnreachable(self.name, dist, self.reach)
        lo, hi = self.limits[:, 0] - limit_tol, self.limits[:, 1] + limit_tol
        ok = [c for c in cands if not check_limits or bool(np.all((c >= lo) & (c <= hi)))]
        if not ok:
            c = cands[0]
            j = int(np.argmax((c < lo) | (c > hi)))
            raise JointLimitError(self.name, JOINT_NAMES[j], c[j], tuple(self.limits[j]))
        return min(ok, key=lambda c: float(np.sum((c - ref) ** 2)))

    def ik_dls(
        self,
        p_foot_in_body: object,
        theta0: object = None,
        damping: float = DLS_DAMPING,
        tol: float = IK_TOL,
        max_iterations: int = IK_MAX_ITERATIONS,
        check_limits: bool = True,
        limit_tol: float = 1e-9,
    ) -> np.ndarray:
        """Damped least-squares IK: theta += J^T (J J^T + damping^2 I)^-1 (p - p(theta)).

        Args:
            p_foot_in_body: Target (3,) in {s} [m].
            theta0: Start (3,) [rad]; default the standing configuration.
            damping: Damping [m] of the step.
            tol: Position error [m] that ends the iteration.
            max_iterations: Iterations before giving up.

        Raises:
            FootUnreachable: Not converged (the distance is the remaining error [m]).
            JointLimitError: The solution is outside the joint limits.
        """
        p = as_array(p_foot_in_body, (3,), "p_foot_in_body")
        th = np.array(self.theta_stand if theta0 is None else as_array(theta0, (3,), "theta0"))
        err = math.inf
        for _ in range(max_iterations):
            x, J = self.foot_position_and_jacobian(th)
            e = p - x
            err = float(np.linalg.norm(e))
            if err < tol:
                break
            th = th + J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(3), e)
        else:
            raise FootUnreachable(self.name, err, (0.0, tol))
        th = np.array([_wrap(float(t)) for t in th])
        if check_limits:
            bad = (th < self.limits[:, 0] - limit_tol) | (th > self.limits[:, 1] + limit_tol)
            if bad.any():
                j = int(np.argmax(bad))
                raise JointLimitError(self.name, JOINT_NAMES[j], th[j], tuple(self.limits[j]))
        return th

    def ik_batch(self, p_foot_in_body: object, check_limits: bool = True) -> np.ndarray:
        """:meth:`ik` of many targets (N, 3) -> (N, 3)."""
        P = as_array(p_foot_in_body, (-1, 3), "p_foot_in_body")
        return np.array([self.ik(p, check_limits=check_limits) for p in P]).reshape(-1, 3)

    # ------------------------------------------------------------- dynamics
    def _rne(
        self, th: np.ndarray, thd: np.ndarray, thdd: np.ndarray, g: np.ndarray, F: np.ndarray
    ) -> np.ndarray:
        tau, F1 = np.empty(3), np.empty(6)
        rne_into(self.A, self.G, self._M_rel_inv, th, thd, thdd, g, F, tau, F1)
        return tau

    def inverse_dynamics(
        self,
        theta: object,
        theta_dot: object,
        theta_ddot: object,
        gravity: object = GRAVITY_IN_BODY,
        F_foot: object = None,
    ) -> np.ndarray:
        """Joint torques (3,) [N m]: recursive Newton-Euler, eq. (25)-(33).

        Args:
            theta, theta_dot, theta_ddot: Joint motion (3,) [rad, rad/s, rad/s^2].
            gravity: Gravity (3,) [m/s^2] in {s} (the base is fixed).
            F_foot: Wrench (6,) [N m, N] on the foot by the environment, in the foot
                frame {b}; None for zero.
        """
        F = np.zeros(6) if F_foot is None else as_array(F_foot, (6,), "F_foot")
        return self._rne(
            as_array(theta, (3,), "theta"),
            as_array(theta_dot, (3,), "theta_dot"),
            as_array(theta_ddot, (3,), "theta_ddot"),
            as_array(gravity, (3,), "gravity"),
            F,
        )

    def mass_matrix(self, theta: object) -> np.ndarray:
        """Joint-space mass matrix M(theta) (3, 3) [kg m^2] of eq. (24), column by column."""
        th = as_array(theta, (3,), "theta")
        z, Z6 = np.zeros(3), np.zeros(6)
        return np.column_stack([self._rne(th, z, e, z, Z6) for e in np.eye(3)])

    def gravity_torques(self, theta: object, gravity: object = GRAVITY_IN_BODY) -> np.ndarray:
        """Joint torques (3,) [N m] that hold the leg still against gravity."""
        z = np.zeros(3)
        return self.inverse_dynamics(theta, z, z, gravity)

    def inverse_dynamics_batch(
        self,
        theta: object,
        theta_dot: object,
        theta_ddot: object,
        gravity: object = GRAVITY_IN_BODY,
    ) -> np.ndarray:
        """:meth:`inverse_dynamics` of N motions (N, 3) each -> (N, 3) [N m]."""
        th = as_array(theta, (-1, 3), "theta")
        thd = as_array(theta_dot, th.shape, "theta_dot")
        thdd = as_array(theta_ddot, th.shape, "theta_ddot")
        return np.array(
            [self.inverse_dynamics(a, b, c, gravity) for a, b, c in zip(th, thd, thdd, strict=True)]
        ).reshape(-1, 3)

    def mass_matrix_batch(self, theta: object) -> np.ndarray:
        """:meth:`mass_matrix` of N configurations (N, 3) -> (N, 3, 3) [kg m^2]."""
        th = as_array(theta, (-1, 3), "theta")
        return np.array([self.mass_matrix(t) for t in th]).reshape(-1, 3, 3)
