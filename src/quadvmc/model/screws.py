"""Screw-theory primitives on SO(3) and SE(3) (paper section 2.1 and 3.1).

Twists are ``V = [omega; v]`` and wrenches ``F = [m; f]`` everywhere, as in the
paper and in Lynch & Park, *Modern Robotics*. All functions are closed form.
"""

from __future__ import annotations

import math

import numpy as np

from quadvmc.errors import ShapeError, as_array
from quadvmc.jit import kernel

SMALL_ANGLE = 1e-9
"""Below this rotation angle [rad] the exponential/log use their limits."""


def skew(w: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix [w] (3, 3) of a 3-vector, so that [w] x = w x x.

    Implements eq. (4), corrected: [[0, -wz, wy], [wz, 0, -wx], [-wy, wx, 0]].

    >>> skew([1.0, 2.0, 3.0]).tolist()
    [[0.0, -3.0, 2.0], [3.0, 0.0, -1.0], [-2.0, 1.0, 0.0]]
    """
    return _skew_raw(as_array(w, (3,), "w"))


def unskew(W: np.ndarray) -> np.ndarray:
    """The 3-vector w of a skew-symmetric matrix [w] (3, 3); inverse of :func:`skew`."""
    W = as_array(W, (3, 3), "W")
    if not np.allclose(W, -W.T, atol=1e-9):
        raise ShapeError("W", "a skew-symmetric (3, 3) matrix", "a non-skew matrix")
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


def exp3(omega_theta: np.ndarray) -> np.ndarray:
    """Rotation matrix e^{[omega] theta} (3, 3) of an exponential coordinate (3,).

    Rodrigues' formula; the same as eq. (45) with the unit axis and angle
    folded into one vector.
    """
    wx, wy, wz = as_array(omega_theta, (3,), "omega_theta").tolist()
    e = exp6_scalars(wx, wy, wz, 0.0, 0.0, 0.0, 1.0)
    return np.array(e[:9]).reshape(3, 3)


def log3(R: np.ndarray) -> np.ndarray:
    """Exponential coordinate omega*theta (3,) of a rotation matrix, theta in [0, pi]."""
    R = as_array(R, (3, 3), "R")
    cos_t = max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))
    theta = math.acos(cos_t)
    if theta < SMALL_ANGLE:
        return np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2.0
    if math.pi - theta < 1e-6:
        # Near pi: omega from the largest diagonal entry of (R + I) / 2 = w w^T.
        B = (R + np.eye(3)) / 2.0
        k = int(np.argmax(np.diag(B)))
        w = B[:, k] / math.sqrt(B[k, k])
        # Fix the sign from the antisymmetric part (exact at pi, informative near it).
        s = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
        if np.dot(s, w) < 0:
            w = -w
        return w / np.linalg.norm(w) * theta
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (
        2.0 * math.sin(theta)
    )
    return w * theta


def exp6(S_theta: np.ndarray) -> np.ndarray:
    """Homogeneous transform e^{[S] theta} (4, 4) of a twist coordinate [omega; v] theta (6,).

    Implements eq. (8), corrected: rotation e^{[omega] theta}, translation
    (I theta + (1 - cos theta)[omega] + (theta - sin theta)[omega]^2) v for a
    unit omega; a pure translation when omega = 0.
    """
    wx, wy, wz, vx, vy, vz = as_array(S_theta, (6,), "S_theta").tolist()
    e = exp6_scalars(wx, wy, wz, vx, vy, vz, 1.0)
    T = np.eye(4)
    T[:3, :3] = np.array(e[:9]).reshape(3, 3)
    T[:3, 3] = e[9:]
    return T


def log6(T: np.ndarray) -> np.ndarray:
    """Twist coordinate [omega; v] theta (6,) of a transform; inverse of :func:`exp6`."""
    T = check_transform(T)
    R, p = T[:3, :3], T[:3, 3]
    wt = log3(R)
    theta = float(np.linalg.norm(wt))
    if theta < SMALL_ANGLE:
        return np.concatenate([np.zeros(3), p])
    K = skew(wt / theta)
    G_inv = (
        np.eye(3) / theta - K / 2.0 + (1.0 / theta - 1.0 / math.tan(theta / 2.0) / 2.0) * (K @ K)
    )
    return np.concatenate([wt, (G_inv @ p) * theta])


def check_transform(T: np.ndarray, name: str = "T", tol: float = 1e-6) -> np.ndarray:
    """Return T as a float (4, 4) array after checking it is a rigid transform.

    Raises:
        ShapeError: Wrong shape, non-finite values, non-orthonormal rotation or bad last row.
    """
    T = as_array(T, (4, 4), name)
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=tol) or np.linalg.det(R) < 0:
        raise ShapeError(name, "a proper rotation block", "a non-orthonormal block")
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], atol=tol):
        raise ShapeError(name, "last row [0, 0, 0, 1]", f"{T[3].tolist()}")
    return T


def trans_inv(T: np.ndarray) -> np.ndarray:
    """Inverse (4, 4) of a rigid transform: [[R^T, -R^T p], [0, 1]]."""
    T = as_array(T, (4, 4), "T")
    R, p = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ p
    return out


def rp_to_trans(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Homogeneous transform (4, 4) from a rotation (3, 3) and a translation (3,) (eq. 46)."""
    T = np.eye(4)
    T[:3, :3] = as_array(R, (3, 3), "R")
    T[:3, 3] = as_array(p, (3,), "p")
    return T


def adjoint(T: np.ndarray) -> np.ndarray:
    """Adjoint representation [Ad_T] (6, 6) of T = (R, p), for twists [omega; v].

    Implements eq. (20): [[R, 0], [[p] R, R]]. Wrenches map with its transpose:
    F_a = Ad_{T_ba}^T F_b.
    """
    T = np.ascontiguousarray(as_array(T, (4, 4), "T"))
    out = np.empty((6, 6))
    adjoint_into(T[:3, :3], T[:3, 3], out)
    return out


def ad(V: np.ndarray) -> np.ndarray:
    """Lie bracket matrix [ad_V] (6, 6) of a twist V = [omega; v] (eq. 29)."""
    return _ad_raw(as_array(V, (6,), "V"))


def twist_matrix(V: np.ndarray) -> np.ndarray:
    """se(3) matrix [V] (4, 4) of a twist [omega; v] (eq. 3 and 14; last row zero)."""
    V = as_array(V, (6,), "V")
    out = np.zeros((4, 4))
    out[:3, :3] = skew(V[:3])
    out[:3, 3] = V[3:]
    return out


def screw_axis(omega: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Screw axis [omega; v] (6,) of a revolute joint with unit axis omega through point q.

    Implements eq. (5): v = -omega x q.
    """
    w = as_array(omega, (3,), "omega")
    q = as_array(q, (3,), "q")
    return np.concatenate([w, -np.cross(w, q)])


# --------------------------------------------------------------------------
# Unchecked versions for inner loops (inputs already validated by the caller).


def _skew_raw(w: np.ndarray) -> np.ndarray:
    return np.array(((0.0, -w[2], w[1]), (w[2], 0.0, -w[0]), (-w[1], w[0], 0.0)))


def _ad_raw(V: np.ndarray) -> np.ndarray:
    W = _skew_raw(V[:3])
    out = np.zeros((6, 6))
    out[:3, :3] = W
    out[3:, 3:] = W
    out[3:, :3] = _skew_raw(V[3:])
    return out


# --------------------------------------------------------------------------
# Kernels of the product of exponentials (compiled by quadvmc.jit).


@kernel
def exp6_scalars(
    wx: float, wy: float, wz: float, vx: float, vy: float, vz: float, theta: float
) -> tuple[float, ...]:
    """e^{[S] theta} of a screw S = [w; v] as 12 floats: R (3, 3) row-major, then p.

    Implements eq. (8): for a unit w, R = I + sin(theta)[w] + (1 - cos(theta))[w]^2 and
    p = (I theta + (1 - cos(theta))[w] + (theta - sin(theta))[w]^2) v; for w = 0 a
    translation v theta; any other w is taken as |w| times a unit axis (exponential
    coordinates S theta).
    """
    nw = math.sqrt(wx * wx + wy * wy + wz * wz)
    if nw * abs(theta) < SMALL_ANGLE:
        return (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, vx * theta, vy * theta, vz * theta)
    if nw != 1.0:
        wx, wy, wz, vx, vy, vz, theta = (
            wx / nw,
            wy / nw,
            wz / nw,
            vx / nw,
            vy / nw,
            vz / nw,
            (theta * nw),
        )
    s, c = math.sin(theta), math.cos(theta)
    k = 1.0 - c
    # [w]^2 = w w^T - I for a unit w
    a00, a11, a22 = wx * wx - 1.0, wy * wy - 1.0, wz * wz - 1.0
    a01, a02, a12 = wx * wy, wx * wz, wy * wz
    r00, r01, r02 = 1.0 + k * a00, -s * wz + k * a01, s * wy + k * a02
    r10, r11, r12 = s * wz + k * a01, 1.0 + k * a11, -s * wx + k * a12
    r20, r21, r22 = -s * wy + k * a02, s * wx + k * a12, 1.0 + k * a22
    ts = theta - s
    g00, g01, g02 = theta + ts * a00, -k * wz + ts * a01, k * wy + ts * a02
    g10, g11, g12 = k * wz + ts * a01, theta + ts * a11, -k * wx + ts * a12
    g20, g21, g22 = -k * wy + ts * a02, k * wx + ts * a12, theta + ts * a22
    return (
        r00, r01, r02, r10, r11, r12, r20, r21, r22,
        g00 * vx + g01 * vy + g02 * vz,
        g10 * vx + g11 * vy + g12 * vz,
        g20 * vx + g21 * vy + g22 * vz,
    )  # fmt: skip


@kernel
def adjoint_into(R: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """[Ad_T] (6, 6) of T = (R, p) into out, for twists [omega; v]: [[R, 0], [[p] R, R]]
    (eq. 20)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = R[i, j]
            out[i + 3, j + 3] = R[i, j]
            out[i, j + 3] = 0.0
    for j in range(3):
        out[3, j] = -p[2] * R[1, j] + p[1] * R[2, j]
        out[4, j] = p[2] * R[0, j] - p[0] * R[2, j]
        out[5, j] = -p[1] * R[0, j] + p[0] * R[1, j]


@kernel
def compose_pose(
    r00: float,
    r01: float,
    r02: float,
    r10: float,
    r11: float,
    r12: float,
    r20: float,
    r21: float,
    r22: float,
    px: float,
    py: float,
    pz: float,
    e: tuple[float, ...],
) -> tuple[float, ...]:
    """The product T E of T = (R, p) (R row-major) and E = (e_R, e_p) as 12 floats
    (:func:`exp6_scalars`' layout): (R e_R, R e_p + p)."""
    return (
        r00 * e[0] + r01 * e[3] + r02 * e[6],
        r00 * e[1] + r01 * e[4] + r02 * e[7],
        r00 * e[2] + r01 * e[5] + r02 * e[8],
        r10 * e[0] + r11 * e[3] + r12 * e[6],
        r10 * e[1] + r11 * e[4] + r12 * e[7],
        r10 * e[2] + r11 * e[5] + r12 * e[8],
        r20 * e[0] + r21 * e[3] + r22 * e[6],
        r20 * e[1] + r21 * e[4] + r22 * e[7],
        r20 * e[2] + r21 * e[5] + r22 * e[8],
        r00 * e[9] + r01 * e[10] + r02 * e[11] + px,
        r10 * e[9] + r11 * e[10] + r12 * e[11] + py,
        r20 * e[9] + r21 * e[10] + r22 * e[11] + pz,
    )


@kernel
def poe_fk_into(S: np.ndarray, M: np.ndarray, theta: np.ndarray, T: np.ndarray) -> None:
    """Forward kinematics by the product of exponentials, into T (4, 4).

    Implements eq. (7) and (13): T = e^{[S_1] theta_1} ... e^{[S_n] theta_n} M.

    Args:
        S: Screw axes (6, n), columns [w; v] in the frame of M.
        M: Home pose (4, 4) of the end effector.
        theta: Joint coordinates (n,) [rad or m].
        T: (4, 4) output.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    px = py = pz = 0.0
    for i in range(S.shape[1]):
        e = exp6_scalars(S[0, i], S[1, i], S[2, i], S[3, i], S[4, i], S[5, i], theta[i])
        r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz = compose_pose(
            r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz, e
        )
    for j in range(3):
        T[0, j] = r00 * M[0, j] + r01 * M[1, j] + r02 * M[2, j]
        T[1, j] = r10 * M[0, j] + r11 * M[1, j] + r12 * M[2, j]
        T[2, j] = r20 * M[0, j] + r21 * M[1, j] + r22 * M[2, j]
        T[3, j] = 0.0
    T[0, 3] = r00 * M[0, 3] + r01 * M[1, 3] + r02 * M[2, 3] + px
    T[1, 3] = r10 * M[0, 3] + r11 * M[1, 3] + r12 * M[2, 3] + py
    T[2, 3] = r20 * M[0, 3] + r21 * M[1, 3] + r22 * M[2, 3] + pz
    T[3, 3] = 1.0


@kernel
def poe_jacobian_space_into(S: np.ndarray, theta: np.ndarray, J: np.ndarray) -> None:
    """Space Jacobian (6, n) into J: column i is Ad_{e^{[S_1] t_1} ... e^{[S_(i-1)] t_(i-1)}} S_i.

    Implements eq. (15)-(16) and (22) in the frame of the axes S (6, n); with
    T = (R, p), Ad_T [w; v] = [R w; p x (R w) + R v] (eq. 20).
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    px = py = pz = 0.0
    for i in range(S.shape[1]):
        wx = r00 * S[0, i] + r01 * S[1, i] + r02 * S[2, i]
        wy = r10 * S[0, i] + r11 * S[1, i] + r12 * S[2, i]
        wz = r20 * S[0, i] + r21 * S[1, i] + r22 * S[2, i]
        J[0, i], J[1, i], J[2, i] = wx, wy, wz
        J[3, i] = py * wz - pz * wy + r00 * S[3, i] + r01 * S[4, i] + r02 * S[5, i]
        J[4, i] = pz * wx - px * wz + r10 * S[3, i] + r11 * S[4, i] + r12 * S[5, i]
        J[5, i] = px * wy - py * wx + r20 * S[3, i] + r21 * S[4, i] + r22 * S[5, i]
        e = exp6_scalars(S[0, i], S[1, i], S[2, i], S[3, i], S[4, i], S[5, i], theta[i])
        r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz = compose_pose(
            r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz, e
        )


def poe_fk(S: object, M: object, theta: object) -> np.ndarray:
    """Pose (4, 4) T = e^{[S_1] theta_1} ... e^{[S_n] theta_n} M (eq. 7, 13).

    Args:
        S: Screw axes (6, n).
        M: Home pose (4, 4).
        theta: Joint coordinates (n,).
    """
    S_ = np.ascontiguousarray(as_array(S, (6, -1), "S"))
    th = np.ascontiguousarray(as_array(theta, (S_.shape[1],), "theta"))
    T = np.empty((4, 4))
    poe_fk_into(S_, np.ascontiguousarray(as_array(M, (4, 4), "M")), th, T)
    return T


def poe_jacobian_space(S: object, theta: object) -> np.ndarray:
    """Space Jacobian (6, n) of screw axes S (6, n) at theta (n,) (eq. 15-16, 22)."""
    S_ = np.ascontiguousarray(as_array(S, (6, -1), "S"))
    th = np.ascontiguousarray(as_array(theta, (S_.shape[1],), "theta"))
    J = np.empty((6, S_.shape[1]))
    poe_jacobian_space_into(S_, th, J)
    return J
