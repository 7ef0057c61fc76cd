"""Leg kinematics by product of exponentials (paper sections 2 and 3.1).

Frames (see ``docs/conventions.md``):

* {s}: body frame at the CoM, x forward, y left, z up.
* {c_i}: the hip (reference) frame of leg i, at the hip joint; its x axis points
  up, y along m y_s, z along -m x_s (eq. 19, corrected). The hip axis is z_c.
* {b_i}: the foot frame at the foot centre, parallel to {s} at zero angles.

Joint angles are the paper's theta: zero is the leg straight down (eq. 11),
positive about Table 3's screw axes: hip m(-1, 0, 0), thigh and calf
iota(0, -1, 0). Positive hip moves the foot inward (adduction) on every leg;
positive thigh and calf move a front foot forward and a hind foot backward.

Two code paths compute the same quantities:

* the general PoE path (:meth:`LegKinematics.fk`, :meth:`jacobian_space`),
  literally eq. (7), (13) and the Jacobian columns Ad(e^{[S1]t1}...) S_i, for any
  screw axes (the kernels :func:`quadvmc.model.screws.poe_fk_into` and
  :func:`quadvmc.model.screws.poe_jacobian_space_into`), and
* the closed form of the same products for this leg, written once as kernels
  (:func:`leg_pj`, :func:`leg_ik`, :func:`leg_pose_jacobian`) that every per-tick
  user calls (:meth:`foot_position_and_jacobian`, :meth:`fk_and_jacobian`, the batched
  forms, the estimator and the controllers); tests check it against the PoE path,
  finite differences, MuJoCo and Pinocchio.

Kernels are compiled by numba (:mod:`quadvmc.jit`); with ``QUADVMC_NO_JIT=1`` the
same source is interpreted.
"""

from __future__ import annotations

import math

import numpy as np

from quadvmc.errors import FootUnreachable, JointLimitError, ShapeError, as_array
from quadvmc.jit import hypot, kernel
from quadvmc.model import screws
from quadvmc.model.params import JOINT_NAMES, RobotParams, leg_signs

SINGULAR_TOL = 1e-9
"""Distance [m] from the hip axis below which the hip angle is undetermined (taken as 0)."""

# --------------------------------------------------------------------------
# Kernels: the leg's closed forms, written once (compiled by quadvmc.jit).
#
# A leg is described to the kernels by its parameter vector P (LEG_PARAM_SIZE,):
# hip joint position px, py, pz [m] in {s}, link lengths l1, l2, l3 [m], the signs
# m (+1 left, -1 right), iota (+1 front, -1 hind) and knee (+1: theta_3 > 0), and the
# reach (|l2 - l3|, l2 + l3) [m] of the foot from the thigh joint
# (:attr:`LegKinematics.kernel_params`).

LEG_PARAM_SIZE = 11
"""Length of a leg's kernel parameter vector (see :func:`leg_kernel_params`)."""

REACH_TOL = 1e-12
"""Slack [m] on the reach test of the inverse kinematics."""


def leg_kernel_params(robot: RobotParams, leg: str) -> np.ndarray:
    """The kernel parameter vector (LEG_PARAM_SIZE,) of one leg (see the kernels)."""
    sg = leg_signs(leg)
    p = robot.hip_position(leg)
    knee = robot.knee_sign[sg.index - 1]
    l1, l2, l3 = robot.l1, robot.l2, robot.l3
    return np.array(
        (p[0], p[1], p[2], l1, l2, l3, sg.m, sg.iota, knee, abs(l2 - l3), l2 + l3), dtype=float
    )


@kernel
def leg_pj(P: np.ndarray, t1: float, t2: float, t3: float) -> tuple[float, ...]:
    """Foot centre in {s} and translational Jacobian d p / d theta as 12 floats.

    Implements the translation of eq. (13) multiplied out (the leg stays in the plane
    of its hip joint): with X = l2 sin t2 + l3 sin(t2 + t3) and
    r = l1 + l2 cos t2 + l3 cos(t2 + t3),
    p = p_hip + (iota X, -m sin(t1) r, -cos(t1) r); J its derivative (row-major).

    Args:
        P: The leg's kernel parameters (LEG_PARAM_SIZE,).
        t1, t2, t3: Joint angles [rad].

    Returns:
        (px, py, pz [m], J00, J01, ..., J22 [m/rad]).
    """
    s1, c1 = math.sin(t1), math.cos(t1)
    s2, c2 = math.sin(t2), math.cos(t2)
    s23, c23 = math.sin(t2 + t3), math.cos(t2 + t3)
    l1, l2, l3, m, io = P[3], P[4], P[5], P[6], P[7]
    X = l2 * s2 + l3 * s23
    r = l1 + l2 * c2 + l3 * c23
    Xd2 = l2 * c2 + l3 * c23
    return (
        P[0] + io * X, P[1] - m * s1 * r, P[2] - c1 * r,
        0.0, io * Xd2, io * l3 * c23,
        -m * c1 * r, m * s1 * X, m * s1 * l3 * s23,
        s1 * r, c1 * X, c1 * l3 * s23,
    )  # fmt: skip


@kernel
def leg_ik(
    P: np.ndarray, x: float, y: float, z: float, flip: bool
) -> tuple[float, float, float, float, bool]:
    """Analytic inverse kinematics of one foot target (eq. 9-10, corrected).

    theta_1 = atan2(-m dy, -dz) (``flip``: the other hip branch atan2(m dy, dz), the
    leg folded above the hip axis), D = sqrt(dy^2 + dz^2) - l1 (``flip``: -r - l1);
    theta_3 = knee acos((X^2 + D^2 - l2^2 - l3^2) / (2 l2 l3)) with X = iota dx;
    theta_2 = atan2(X, D) - atan2(l3 sin t3, l2 + l3 cos t3), wrapped into (-pi, pi].

    Args:
        P: The leg's kernel parameters (LEG_PARAM_SIZE,).
        x, y, z: Target foot centre in {s} [m].
        flip: Take the hip branch theta_1 + pi.

    Returns:
        (t1, t2, t3 [rad], d [m], reachable): d is the distance of the target from the
        thigh joint; the angles are meaningful only if it is reachable,
        |l2 - l3| <= d <= l2 + l3 within :data:`REACH_TOL`.
    """
    dx, dy, dz = x - P[0], y - P[1], z - P[2]
    l1, l2, l3, m = P[3], P[4], P[5], P[6]
    r_yz = hypot(dy, dz)  # as CPython computes it (quadvmc.jit.hypot)
    if flip:
        t1 = math.atan2(m * dy, dz)
        D = -r_yz - l1
    else:
        t1 = math.atan2(-m * dy, -dz)
        D = r_yz - l1
    if r_yz < SINGULAR_TOL:
        # on the hip axis every hip angle puts the foot there: the leg plane
        # straight down (theta_1 = 0), or up on the other branch (pi)
        t1 = math.pi if flip else 0.0
    X = P[7] * dx
    d2 = X * X + D * D
    d = math.sqrt(d2)
    c3 = max(-1.0, min(1.0, (d2 - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)))
    t3 = P[8] * math.acos(c3)
    t2 = math.atan2(X, D) - math.atan2(l3 * math.sin(t3), l2 + l3 * math.cos(t3))
    if t2 <= -math.pi:  # wrap into (-pi, pi]
        t2 += 2.0 * math.pi
    elif t2 > math.pi:
        t2 -= 2.0 * math.pi
    return t1, t2, t3, d, not (d > P[10] + REACH_TOL or d < P[9] - REACH_TOL)


@kernel
def leg_pose_jacobian(P: np.ndarray, t1: float, t2: float, t3: float, out: np.ndarray) -> None:
    """Closed-form foot pose T_sb and space Jacobian J_s of one leg, into ``out`` (34,).

    The same numbers as the PoE path (eq. 13 and 22) with the three exponentials
    multiplied out: R_sb = R_x(-m t1) R_y(-iota (t2 + t3)); the axes are
    w1 = (-m, 0, 0) through the hip, w2 = w3 = R_x(-m t1)(0, -iota, 0) through the
    thigh and calf joints q2, q3, with v = q x w. ``out[:16]`` is T_sb row-major,
    ``out[16:]`` J_s (6, 3) row-major.
    """
    s1, c1 = math.sin(t1), math.cos(t1)
    s2, c2 = math.sin(t2), math.cos(t2)
    s23, c23 = math.sin(t2 + t3), math.cos(t2 + t3)
    px, py, pz = P[0], P[1], P[2]
    l1, l2, l3, m, io = P[3], P[4], P[5], P[6], P[7]
    X = l2 * s2 + l3 * s23
    r = l1 + l2 * c2 + l3 * c23
    sa, ca = -m * s1, c1
    sb, cb = -io * s23, c23
    w2x, w2y, w2z = 0.0, -io * c1, io * m * s1
    q2x, q2y, q2z = px, py - m * s1 * l1, pz - c1 * l1
    r3 = l1 + l2 * c2
    q3x, q3y, q3z = px + io * l2 * s2, py - m * s1 * r3, pz - c1 * r3
    vals = (
        cb, 0.0, sb, px + io * X,
        sa * sb, ca, -sa * cb, py - m * s1 * r,
        -ca * sb, sa, ca * cb, pz - c1 * r,
        0.0, 0.0, 0.0, 1.0,
        -m, w2x, w2x,
        0.0, w2y, w2y,
        0.0, w2z, w2z,
        0.0, q2y * w2z - q2z * w2y, q3y * w2z - q3z * w2y,
        -pz * m, q2z * w2x - q2x * w2z, q3z * w2x - q3x * w2z,
        py * m, q2x * w2y - q2y * w2x, q3x * w2y - q3y * w2x,
    )  # fmt: skip
    for i in range(34):
        out[i] = vals[i]


@kernel
def leg_pj_into(P: np.ndarray, theta: np.ndarray, out: np.ndarray) -> bool:
    """:func:`leg_pj` of theta (3,) [rad] into out (4, 3): row 0 the foot centre [m],
    rows 1-3 the Jacobian [m/rad]. Returns False (out unspecified) for non-finite theta."""
    t1, t2, t3 = theta[0], theta[1], theta[2]
    if not math.isfinite(t1 + t2 + t3):
        return False
    v = leg_pj(P, t1, t2, t3)
    for i in range(3):
        out[0, i] = v[i]
        out[1, i] = v[3 + i]
        out[2, i] = v[6 + i]
        out[3, i] = v[9 + i]
    return True


@kernel
def leg_pj_batch(P: np.ndarray, theta: np.ndarray, p: np.ndarray, J: np.ndarray) -> None:
    """:func:`leg_pj` for N configurations theta (N, 3): into p (N, 3) and J (N, 3, 3)."""
    for k in range(theta.shape[0]):
        v = leg_pj(P, theta[k, 0], theta[k, 1], theta[k, 2])
        for i in range(3):
            p[k, i] = v[i]
            for j in range(3):
                J[k, i, j] = v[3 + 3 * i + j]


@kernel
def leg_ik_batch(P: np.ndarray, targets: np.ndarray, flip: bool, out: np.ndarray) -> None:
    """:func:`leg_ik` for N targets (N, 3): into out (N, 5), rows (t1, t2, t3, d,
    1.0 if reachable else 0.0)."""
    for k in range(targets.shape[0]):
        t1, t2, t3, d, ok = leg_ik(P, targets[k, 0], targets[k, 1], targets[k, 2], flip)
        out[k, 0] = t1
        out[k, 1] = t2
        out[k, 2] = t3
        out[k, 3] = d
        out[k, 4] = 1.0 if ok else 0.0


def _theta3(theta: object) -> tuple[float, float, float]:
    """Fast validation of a joint vector for the per-tick paths."""
    return _vec3(theta, "theta")


class LegKinematics:
    """Kinematics of one leg of a :class:`~quadvmc.model.params.RobotParams` robot.

    Args:
        robot: Robot parameters.
        leg: Leg name, one of RF, LF, LH, RH.

    Attributes:
        name: The leg name.
        m: +1 left, -1 right (eq. 2).
        iota: +1 front, -1 hind (eq. 6, 12).
        knee: Knee branch sign (+1: theta_3 > 0).
        p_hip: Hip joint position (3,) in {s} [m].
        S_s: Screw axes (6, 3) in {s}, columns hip, thigh, calf (Table 3).
        S_c: Screw axes (6, 3) in {c} (Table 2).
        M_sb: Foot home pose (4, 4) in {s} (eq. 11).
        M_cb: Foot home pose (4, 4) in {c} (eq. 1).
        T_sc: Pose (4, 4) of {c} in {s} (eq. 19).
        limits: Joint limits (3, 2) [rad].
    """

    def __init__(self, robot: RobotParams, leg: str) -> None:
        sg = leg_signs(leg)
        self.robot = robot
        self.name = sg.name
        self.m = sg.m
        self.iota = sg.iota
        self.knee = robot.knee_sign[sg.index - 1]
        self.l1, self.l2, self.l3 = robot.l1, robot.l2, robot.l3
        self.p_hip = robot.hip_position(leg)
        self.limits = robot.joint_limits(leg)
        self._limits = tuple((float(lo), float(hi)) for lo, hi in self.limits)
        L = self.l1 + self.l2 + self.l3
        m, io = self.m, self.iota
        w_hip = np.array([-m, 0.0, 0.0])
        w_sag = np.array([0.0, -io, 0.0])
        q = [
            self.p_hip,
            self.p_hip + np.array([0.0, 0.0, -self.l1]),
            self.p_hip + np.array([0.0, 0.0, -self.l1 - self.l2]),
        ]
        self.joint_points_home = np.array(q)
        self.S_s = np.column_stack(
            [
                screws.screw_axis(w_hip, q[0]),
                screws.screw_axis(w_sag, q[1]),
                screws.screw_axis(w_sag, q[2]),
            ]
        )
        self.M_sb = np.eye(4)
        self.M_sb[:3, 3] = self.p_hip + np.array([0.0, 0.0, -L])
        R_sc = np.array([[0.0, 0.0, -m], [0.0, m, 0.0], [1.0, 0.0, 0.0]])
        self.T_sc = screws.rp_to_trans(R_sc, self.p_hip)
        self.T_cs = screws.trans_inv(self.T_sc)
        self.S_c = screws.adjoint(self.T_cs) @ self.S_s
        self.M_cb = self.T_cs @ self.M_sb
        self.S_s, self.S_c = np.ascontiguousarray(self.S_s), np.ascontiguousarray(self.S_c)
        self.M_sb, self.M_cb = np.ascontiguousarray(self.M_sb), np.ascontiguousarray(self.M_cb)
        self._Ad_cs = screws.adjoint(self.T_cs)
        self.reach = (abs(self.l2 - self.l3), self.l2 + self.l3)
        self.kernel_params = leg_kernel_params(robot, leg)

    # ----------------------------------------------------------- PoE (general)
    def fk(self, theta: object, frame: str = "s") -> np.ndarray:
        """Foot pose by the product of exponentials.

        Implements eq. (13) for ``frame="s"`` (T_sb = e^{[S1]t1} e^{[S2]t2} e^{[S3]t3} M_sb)
        and eq. (7) for ``frame="c"`` (T_cb, with Table 2's axes). T_sc @ T_cb = T_sb.

        Args:
            theta: Joint angles (3,) [rad].
            frame: "s" (body) or "c" (hip reference frame).

        Returns:
            The (4, 4) pose of {b} in the chosen frame.
        """
        th = as_array(theta, (3,), "theta")
        S, M = self._frame_axes(frame)
        T = np.empty((4, 4))
        screws.poe_fk_into(S, M, th, T)
        return T

    def jacobian_space(self, theta: object, frame: str = "s") -> np.ndarray:
        """Space Jacobian (6, 3), columns Ad(e^{[S1]t1} ... e^{[S(i-1)]t(i-1)}) S_i.

        ``frame="c"`` gives J_cb of eq. (15)-(16) and Table 4; ``frame="s"`` gives
        J_sb = [Ad_T_sc] J_cb of eq. (22). V = J theta_dot is the foot twist
        [omega; v] in that frame, v being the velocity of the point at the frame origin.
        """
        th = as_array(theta, (3,), "theta")
        S, _ = self._frame_axes(frame)
        J = np.empty((6, 3))
        screws.poe_jacobian_space_into(S, th, J)
        return J

    def jacobian_body(self, theta: object) -> np.ndarray:
        """Body Jacobian J_b (6, 3) in the foot frame {b}: J_b = [Ad_{T_bs}] J_s."""
        T_sb = self.fk(theta)
        return screws.adjoint(screws.trans_inv(T_sb)) @ self.jacobian_space(theta)

    def _frame_axes(self, frame: str) -> tuple[np.ndarray, np.ndarray]:
        if frame == "s":
            return self.S_s, self.M_sb
        if frame == "c":
            return self.S_c, self.M_cb
        raise ShapeError("frame", "'s' or 'c'", repr(frame))

    # ------------------------------------------------------ closed form (fast)
    def foot_position(self, theta: object) -> np.ndarray:
        """Foot centre p_foot_in_body (3,) [m]: the translation of eq. (13) (:func:`leg_pj`)."""
        return np.array(leg_pj(self.kernel_params, *_theta3(theta))[:3])

    def pj_scalar(self, t1: float, t2: float, t3: float) -> tuple[float, ...]:
        """Foot position and translational Jacobian as 12 floats (p, then J row-major).

        The unchecked per-tick form of :meth:`foot_position_and_jacobian` (:func:`leg_pj`).
        """
        return leg_pj(self.kernel_params, t1, t2, t3)

    def foot_position_and_jacobian(self, theta: object) -> tuple[np.ndarray, np.ndarray]:
        """Foot centre (3,) in {s} and the translational Jacobian d p / d theta (3, 3).

        The translational rows equal R_sb times the linear rows of J_b (eq. 15),
        i.e. the velocity of the foot point in {s}. Statics for a foot force f
        exerted on the environment: tau = J^T f (eq. 23 with the wrench at the foot).
        """
        th = theta
        if not (type(th) is np.ndarray and th.dtype == np.float64 and th.shape == (3,)):
            th = np.array(_theta3(theta))
        buf = np.empty((4, 3))  # one allocation, two views
        if not leg_pj_into(self.kernel_params, th, buf):
            _theta3(theta)  # raises the ShapeError for the non-finite angles
        return buf[0], buf[1:]

    def jacobian_foot(self, theta: object) -> np.ndarray:
        """Translational foot Jacobian (3, 3) in {s}; see :meth:`foot_position_and_jacobian`."""
        return self.foot_position_and_jacobian(theta)[1]

    def fk_and_jacobian(self, theta: object) -> tuple[np.ndarray, np.ndarray]:
        """Closed-form T_sb (4, 4) and space Jacobian J_s (6, 3) in {s}.

        The same numbers as :meth:`fk` and :meth:`jacobian_space` (eq. 13, 22), with
        the three exponentials multiplied out by hand for speed.
        """
        buf = np.empty(34)  # one allocation, two views
        leg_pose_jacobian(self.kernel_params, *_theta3(theta), buf)
        return buf[:16].reshape(4, 4), buf[16:].reshape(6, 3)

    # ------------------------------------------------------------------ IK
    def ik(
        self, p_foot_in_body: object, check_limits: bool = True, limit_tol: float = 1e-9
    ) -> np.ndarray:
        """Analytic inverse kinematics (eq. 9-10, corrected) of the foot centre.

        theta_1 = atan2(-m y, -z) of the foot relative to the hip; D = sqrt(y^2 + z^2) - l1
        (eq. 10); theta_3 = knee * acos((X^2 + D^2 - l2^2 - l3^2) / (2 l2 l3)) with
        X = iota x; theta_2 = atan2(X, D) - atan2(l3 sin t3, l2 + l3 cos t3).

        Args:
            p_foot_in_body: Target foot centre (3,) in {s} [m].
            check_limits: Raise :class:`JointLimitError` outside the joint limits.
            limit_tol: Slack [rad] allowed on the limits.

        Raises:
            FootUnreachable: The target is out of the leg's reach (names the leg,
                the distance from the thigh joint and the reach).
            JointLimitError: Reachable only outside the joint limits.
        """
        x, y, z = _vec3(p_foot_in_body)
        try:
            sol = self.ik_scalar(x, y, z)
        except FootUnreachable as exc:
            # The other hip branch (theta_1 + pi, the leg folded above the hip axis)
            # has its thigh joint elsewhere; it may reach the point.
            try:
                alt = self.ik_scalar(x, y, z, flip=True)
            except FootUnreachable:
                raise exc from None
            if check_limits and self._limit_violation(alt, limit_tol) is not None:
                raise exc from None
            return np.array(alt)
        if check_limits:
            bad = self._limit_violation(sol, limit_tol)
            if bad is not None:
                other: tuple[float, float, float] | None
                try:
                    other = self.ik_scalar(x, y, z, flip=True)
                except FootUnreachable:
                    other = None
                if other is None or self._limit_violation(other, limit_tol) is not None:
                    lo, hi = self._limits[bad]
                    raise JointLimitError(self.name, JOINT_NAMES[bad], sol[bad], (lo, hi))
                sol = other
        return np.array(sol)

    def _limit_violation(self, sol: tuple[float, float, float], tol: float) -> int | None:
        """Index of the first joint outside its limits, or None."""
        for j, t in enumerate(sol):
            lo, hi = self._limits[j]
            if t < lo - tol or t > hi + tol:
                return j
        return None

    def ik_scalar(
        self, x: float, y: float, z: float, flip: bool = False
    ) -> tuple[float, float, float]:
        """IK of one target (:func:`leg_ik`); ``flip`` takes the hip branch theta_1 + pi.

        Raises:
            FootUnreachable: The target is out of the leg's reach.
        """
        t1, t2, t3, d, ok = leg_ik(self.kernel_params, x, y, z, flip)
        if not ok:
            raise FootUnreachable(self.name, d, self.reach)
        return t1, t2, t3

    # ------------------------------------------------------------- batched
    def foot_position_batch(self, theta: object) -> np.ndarray:
        """Foot centres (N, 3) in {s} for joint angles (N, 3) (:func:`leg_pj_batch`)."""
        return self.foot_position_and_jacobian_batch(theta)[0]

    def foot_position_and_jacobian_batch(self, theta: object) -> tuple[np.ndarray, np.ndarray]:
        """Foot centres (N, 3) and translational Jacobians (N, 3, 3) for angles (N, 3)."""
        th = np.ascontiguousarray(as_array(theta, (-1, 3), "theta"))
        n = th.shape[0]
        p, J = np.empty((n, 3)), np.empty((n, 3, 3))
        leg_pj_batch(self.kernel_params, th, p, J)
        return p, J

    def ik_batch(
        self,
        p_foot_in_body: object,
        on_error: str = "raise",
        check_limits: bool = True,
        limit_tol: float = 1e-9,
    ) -> np.ndarray:
        """Inverse kinematics of many targets (N, 3) -> (N, 3).

        Args:
            p_foot_in_body: Targets (N, 3) in {s} [m].
            on_error: "raise" raises for the first bad target (as :meth:`ik`);
                "nan" fills rows of unreachable or out-of-limit targets with NaN.
        """
        if on_error not in ("raise", "nan"):
            raise ShapeError("on_error", "'raise' or 'nan'", repr(on_error))
        P = as_array(p_foot_in_body, (-1, 3), "p_foot_in_body")
        out, bad_reach, bad_lim, dist = self._ik_branch(P, False, check_limits, limit_tol)
        alt, alt_reach, alt_lim, _ = self._ik_branch(P, True, check_limits, limit_tol)
        # the other hip branch where the first fails and it does not (see ik)
        use_alt = (bad_reach | bad_lim) & ~(alt_reach | alt_lim)
        out[use_alt] = alt[use_alt]
        bad_reach &= ~use_alt
        bad_lim &= ~use_alt
        if on_error == "raise":
            if bad_reach.any():
                k = int(np.argmax(bad_reach))
                raise FootUnreachable(self.name, float(dist[k]), self.reach)
            if bad_lim.any():
                k = int(np.argmax(bad_lim))
                self.ik(P[k], check_limits=True, limit_tol=limit_tol)
        out[bad_reach | bad_lim] = np.nan
        return out

    def _ik_branch(
        self, P: np.ndarray, flip: bool, check_limits: bool, limit_tol: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised IK of one hip branch: (angles, unreachable, out of limits, distance)."""
        res = np.empty((len(P), 5))
        leg_ik_batch(self.kernel_params, np.ascontiguousarray(P), flip, res)
        out, dist, bad_reach = res[:, :3].copy(), res[:, 3], res[:, 4] == 0.0
        bad_lim = np.zeros(len(P), dtype=bool)
        if check_limits:
            lim = self.limits
            bad_lim = np.any((out < lim[:, 0] - limit_tol) | (out > lim[:, 1] + limit_tol), axis=1)
        return out, bad_reach, bad_lim, dist


def _vec3(p: object, name: str = "p_foot_in_body") -> tuple[float, float, float]:
    """Fast validation of a 3-vector for the per-tick paths."""
    if isinstance(p, np.ndarray) and p.dtype.kind not in "fiub":
        raise ShapeError(name, "a real array of shape (3,)", f"dtype {p.dtype}, shape {p.shape}")
    try:
        if isinstance(p, np.ndarray):
            if p.shape != (3,):
                raise ValueError
            x, y, z = p.tolist()
        else:
            vals = list(p)  # type: ignore[call-overload]
            if len(vals) != 3:
                raise ValueError
            x, y, z = float(vals[0]), float(vals[1]), float(vals[2])
    except (TypeError, ValueError):
        arr = np.asarray(p, dtype=object)
        if arr.shape == (3,):
            raise ShapeError(name, "three real numbers", repr(p)) from None
        raise ShapeError(name, "shape (3,)", f"shape {arr.shape}") from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ShapeError(name, "finite values", f"{[x, y, z]}")
    return x, y, z


def jacobian_statics(J: object, F: object) -> np.ndarray:
    """Joint torques tau = J^T F (eq. 18, 23, 35).

    Args:
        J: Jacobian (6, n) or (3, n), in the frame in which F is expressed.
        F: Wrench [m; f] (6,) or force (3,) exerted by the end effector on the
            environment, in the same frame and about the same reference point as J.
    """
    J = np.asarray(J, dtype=float)
    if J.ndim != 2 or J.shape[0] not in (3, 6):
        raise ShapeError("J", "shape (6, n) or (3, n)", f"shape {J.shape}")
    Fv = as_array(F, (J.shape[0],), "F")
    return J.T @ Fv
