"""Screw-theory primitives on SO(3) and SE(3) (paper section 2.1 and 3.1).

Twists are ``V = [omega; v]`` and wrenches ``F = [m; f]`` everywhere, as in the
paper and in Lynch & Park, *Modern Robotics*. All functions are closed form.
"""

from __future__ import annotations

import math

import numpy as np

from quadvmc.errors import ShapeError, as_array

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
    wt = as_array(omega_theta, (3,), "omega_theta")
    theta = float(np.linalg.norm(wt))
    if theta < SMALL_ANGLE:
        return np.eye(3) + skew(wt)
    K = skew(wt / theta)
    return np.eye(3) + math.sin(theta) * K + (1.0 - math.cos(theta)) * (K @ K)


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
    St = as_array(S_theta, (6,), "S_theta")
    T = np.eye(4)
    wt, vt = St[:3], St[3:]
    theta = float(np.linalg.norm(wt))
    if theta < SMALL_ANGLE:
        T[:3, 3] = vt
        return T
    w = wt / theta
    v = vt / theta
    K = skew(w)
    K2 = K @ K
    T[:3, :3] = np.eye(3) + math.sin(theta) * K + (1.0 - math.cos(theta)) * K2
    T[:3, 3] = (
        np.eye(3) * theta + (1.0 - math.cos(theta)) * K + (theta - math.sin(theta)) * K2
    ) @ v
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
    T = as_array(T, (4, 4), "T")
    return _adjoint_raw(T[:3, :3], T[:3, 3])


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


def _exp6_raw(S: np.ndarray, theta: float) -> tuple[np.ndarray, np.ndarray]:
    """(R, p) of e^{[S] theta} for a screw S with unit omega (revolute joint)."""
    K = _skew_raw(S[:3])
    K2 = K @ K
    s, c = math.sin(theta), math.cos(theta)
    R = np.eye(3) + s * K + (1.0 - c) * K2
    p = (theta * S[3:]) + (1.0 - c) * (K @ S[3:]) + (theta - s) * (K2 @ S[3:])
    return R, p


def _adjoint_raw(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    Ad = np.zeros((6, 6))
    Ad[:3, :3] = R
    Ad[3:, 3:] = R
    Ad[3:, :3] = _skew_raw(p) @ R
    return Ad


def _ad_raw(V: np.ndarray) -> np.ndarray:
    W = _skew_raw(V[:3])
    out = np.zeros((6, 6))
    out[:3, :3] = W
    out[3:, 3:] = W
    out[3:, :3] = _skew_raw(V[3:])
    return out
