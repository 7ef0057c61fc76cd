"""Trot gait planning: compound-cycloid swing, stance trajectory, world->body transform.

Implements section 4 of the paper (eq. 42-47), with the misprints of eq. 43 and
eq. 45 fixed (see ``/work/shared/paper/README.md``).

Frames
------
* {w} -- inertial world frame on the ground, z up; the robot walks along +x_w.
* {s} -- body frame at the centre of mass (CoM), x forward, y left, z up.
* {h} -- level *walking frame*: origin at the planned CoM, z up (parallel to z_w),
  x along the walking direction (here x_w). It moves with the planned body, so
  in {h} the planned CoM is always at the origin; at the planned (level)
  attitude {h} and {s} coincide.

The foot trajectories of eq. 42-44 are *relative to the hip* in {h}: the
"+ a" and "- b" terms of the paper are the hip offset, and the stance line moves
the foot backward by S while it stands on the ground, so they cannot be
world-frame positions (the paper's {w} label is a misprint). Here

    p_foot^h = hip_position(leg) + (x_rel, 0, z_rel),

with ``hip_position(leg) = (iota a, m b, -h)`` from :class:`RobotParams`, x_rel
the trajectory along the walking direction (-S/2 at lift-off, +S/2 at
touch-down) and z_rel = -S0 + lift (S0 the stance height from the hip joint to
the foot centre, lift >= 0 during swing only).

The body plan follows from the stance feet: a stance foot is fixed in {w}, so the
planned CoM advances along x_w by exactly what the stance feet move backward
relative to the hips. The planned CoM is at (x_b(t), 0, z_com) in {w}, with the
constant height z_com = h + S0 + foot_radius (the foot centre one foot radius
above the ground), and a foot's planned world position is (x_b, 0, z_com) + p^h.
To express a target in the *actual* body frame {s}, map the world position
through the measured body pose with :func:`world_to_body` (eq. 45-47).

Gait timeline
-------------
* ``0 <= t < stand_time``: all four feet in stance under the hips, nothing moves.
* Then half cycles of length T_m (swing_time = stance_time): in even half cycles
  k = 0, 2, ... the diagonal pair RF+LH swings while LF+RH stand; in odd half
  cycles the pairs swap. Exactly two feet are always down.
* Ramp: the step length and lift height of half cycle k are
  S_k = S sigma(t_k / ramp_time), H_k = H sigma(t_k / ramp_time), with sigma the
  smoothstep 3x^2 - 2x^3 evaluated at the centre t_k of that half cycle (time
  from the start of walking). They are constant within a half cycle, so every
  trajectory stays twice continuously differentiable (the compound cycloid
  starts and ends each segment with zero velocity and acceleration) and the
  stance feet stay exactly fixed in the world. The first half cycle is a half
  step: the stance pair moves from under the hip (0) to -S_0/2 and the body
  advances S_0/2; afterwards a foot touches down at +S_k/2 and lifts off at
  -S_k/2 of the half cycle k it stands in, and the body advances S_k.
* Once ramped the body advances S per half cycle (S / T_m on average, 0.5 m/s
  with the defaults).

Stance profiles
---------------
* ``"cycloid"`` (default, eq. 44): the stance foot follows the cycloid from
  +S/2 to -S/2, so the body speed goes from 0 to 2 S / T_m and back to 0 in
  every half cycle; in steady state the swing is exactly eq. 42-43.
* ``"linear"``: the stance foot moves back at constant speed (constant body
  speed S / T_m). The swing then follows the compound cycloid *in the world*
  (zero world velocity and acceleration at lift-off and touch-down) minus the
  body motion, so relative to the hip it lifts off and lands with the stance
  velocity -S / T_m; it first moves back to about -0.61 S (and overshoots to
  +0.61 S before landing) while lifted. The body speed is piecewise constant: it
  jumps at the start of walking and between ramp steps.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeGuard

import numpy as np
import numpy.typing as npt

from quadvmc.errors import ParameterError, as_array, check_nonnegative, check_positive
from quadvmc.gait.base import (
    Gait,
    GaitCommand,
    GaitPattern,
    ScheduleKernel,
    as_kernel_vector,
    field_indices,
    schedule_views,
)
from quadvmc.gait.swing import cycloid, cycloid_lift
from quadvmc.jit import kernel
from quadvmc.model.params import LEG_NAMES, RobotParams

STANCE_PROFILES: tuple[str, ...] = ("cycloid", "linear", "blend")
"""Known stance profiles of :class:`GaitParams`."""

SWING_PAIRS: tuple[tuple[str, str], tuple[str, str]] = (("RF", "LH"), ("LF", "RH"))
"""Diagonal pairs: the first swings in even half cycles, the second in odd ones."""

_TWO_PI = 2.0 * math.pi
_LINEAR_SWING_REACH = 1.0 / 3.0 + math.sqrt(3.0) / (2.0 * math.pi)
"""max |x_rel| / S of the linear profile's swing (at r = 1/6 and 5/6)."""


# --------------------------------------------------------------------- validation
def _is_real(value: object) -> TypeGuard[float]:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def _time_array(t: npt.ArrayLike, duration: float, name: str = "t") -> np.ndarray:
    """Validate times within one segment [0, duration] and clip rounding noise."""
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, t, "expected a number or an array of numbers [s]") from None
    if not np.all(np.isfinite(arr)):
        raise ParameterError(name, t, "expected finite times [s]")
    tol = 1e-9 * duration
    if np.any(arr < -tol) or np.any(arr > duration + tol):
        raise ParameterError(name, t, f"expected times within [0, {duration}] s")
    return np.clip(arr, 0.0, duration)


# ------------------------------------------------------------------ parameters
@dataclass(frozen=True)
class GaitParams:
    """Parameters of the trot gait (section 4 and the set-up of section 5).

    Attributes:
        swing_time: Swing duration T_m [s].
        stance_time: Stance duration T - T_m [s]; must equal ``swing_time`` for a
            trot with two feet always down.
        step_length: Step length S [m] (foot travel relative to the hip per
            half cycle, and the body's advance per half cycle). Zero trots in place.
        lift_height: Maximum foot lift H [m].
        stance_height: S0 [m], vertical distance from the hip joint to the foot
            centre during stance.
        stand_time: Time [s] standing still on four feet before walking (may be 0).
        ramp_time: Time [s] over which S and H grow from 0 to full (may be 0). The
            default 3 s: with 1 s (two half steps) the paper's robot falls over
            sideways within two seconds in our simulation.
        stance_profile: ``"cycloid"`` (eq. 44), ``"linear"`` (constant body speed) or
            ``"blend"`` (their mix by ``stance_blend``).
        stance_blend: For ``"blend"``: the cycloid's share alpha in [0, 1] of the
            body profile b(u) = u/T - alpha sin(2 pi u/T) / (2 pi): the body speed
            swings between (1 - alpha) and (1 + alpha) times the average.

    Raises:
        ParameterError: For a non-positive or non-finite value, an unknown
            profile, or swing and stance times that differ.
    """

    swing_time: float = 0.5
    stance_time: float = 0.5
    step_length: float = 0.25
    lift_height: float = 0.10
    stance_height: float = 0.62
    stand_time: float = 1.0
    ramp_time: float = 3.0
    stance_profile: str = "cycloid"
    stance_blend: float = 0.5

    def __post_init__(self) -> None:
        for name in ("swing_time", "stance_time", "lift_height", "stance_height"):
            check_positive(name, getattr(self, name))
        for name in ("step_length", "stand_time", "ramp_time"):
            check_nonnegative(name, getattr(self, name))
        if not _is_real(self.stance_blend) or not 0.0 <= float(self.stance_blend) <= 1.0:
            raise ParameterError("stance_blend", self.stance_blend, "expected 0 ... 1")
        if self.stance_profile not in STANCE_PROFILES:
            raise ParameterError(
                "stance_profile", self.stance_profile, f"expected one of {STANCE_PROFILES}"
            )
        if not math.isclose(self.swing_time, self.stance_time, rel_tol=1e-12, abs_tol=0.0):
            raise ParameterError(
                "stance_time",
                self.stance_time,
                f"a trot with two feet always down needs stance_time == swing_time "
                f"({self.swing_time} s)",
            )

    @property
    def cycle_time(self) -> float:
        """Gait cycle T = swing_time + stance_time [s]."""
        return self.swing_time + self.stance_time

    @property
    def average_speed(self) -> float:
        """Average body speed once ramped, S / T_m [m/s]."""
        return self.step_length / self.swing_time

    def nominal_com_height(self, robot: RobotParams) -> float:
        """Planned CoM height above the ground, h + S0 + foot_radius [m]."""
        return robot.h + self.stance_height + robot.foot_radius


# ------------------------------------------------------------ trajectory formulas
def compound_cycloid_swing(
    t: npt.ArrayLike, T_m: float, S: float, H: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Compound-cycloid ("zero-impact") swing relative to the stance point.

    Implements eq. (42) for 0 <= t <= T_m/2 and the corrected eq. (43) for
    T_m/2 <= t <= T_m, without the hip offset and the -S0 (see the module docstring):

        x = S [t/T_m - sin(2 pi t/T_m) / (2 pi)] - S/2          (whole swing)
        z = 2H [t/T_m - sin(4 pi t/T_m) / (4 pi)]               (first half)
        z = 2H [1 - t/T_m + sin(4 pi t/T_m) / (4 pi)]           (second half)

    x runs from -S/2 to +S/2, z from 0 up to H at T_m/2 and back to 0; velocity
    and acceleration are zero at both ends.

    Args:
        t: Time since lift-off [s], a scalar or an array, within [0, T_m].
        T_m: Swing duration [s].
        S: Step length [m].
        H: Lift height [m].

    Returns:
        (x, z, x_dot, z_dot, x_ddot, z_ddot) in [m], [m/s], [m/s^2], arrays of t's
        shape (0-d for a scalar t).

    Raises:
        ParameterError: For a bad duration, length or height, or times outside [0, T_m].
    """
    T_m = check_positive("T_m", T_m)
    S = check_nonnegative("S", S)
    H = check_nonnegative("H", H)
    u = _time_array(t, T_m)
    c, cd, cdd = _elementwise(cycloid, u, T_m)
    z, z_dot, z_ddot = _elementwise(cycloid_lift, u, T_m, H)
    return S * c - 0.5 * S, z, S * cd, z_dot, S * cdd, z_ddot


def _elementwise(
    fn: Callable[..., tuple[float, float, float]], u: np.ndarray, *args: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A scalar kernel returning three floats, applied to every element of u."""
    vals = np.array([fn(x, *args) for x in u.ravel().tolist()], dtype=float).reshape(-1, 3)
    return vals[:, 0].reshape(u.shape), vals[:, 1].reshape(u.shape), vals[:, 2].reshape(u.shape)


def cycloid_stance(
    t: npt.ArrayLike, T_st: float, S: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cycloid stance trajectory relative to the stance point.

    Implements eq. (44) with t measured from touch-down (the paper's t - T_m),
    without the hip offset and the -S0:

        x = -S [t/T_st - sin(2 pi t/T_st) / (2 pi)] + S/2,   z = 0.

    x runs from +S/2 to -S/2 with zero velocity and acceleration at both ends.

    Args:
        t: Time since touch-down [s], a scalar or an array, within [0, T_st].
        T_st: Stance duration [s].
        S: Step length [m].

    Returns:
        (x, z, x_dot, z_dot, x_ddot, z_ddot), arrays of t's shape; z and its
        derivatives are zero.

    Raises:
        ParameterError: For a bad duration or length, or times outside [0, T_st].
    """
    T_st = check_positive("T_st", T_st)
    S = check_nonnegative("S", S)
    u = _time_array(t, T_st)
    c, cd, cdd = _elementwise(cycloid, u, T_st)
    zero = np.zeros_like(u)
    return -S * c + 0.5 * S, zero, -S * cd, zero.copy(), -S * cdd, zero.copy()


def linear_stance(
    t: npt.ArrayLike, T_st: float, S: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Constant-speed stance trajectory relative to the stance point.

    The alternative to eq. (44) for a constant body speed: x = S/2 - S t/T_st, z = 0.

    Args:
        t: Time since touch-down [s], a scalar or an array, within [0, T_st].
        T_st: Stance duration [s].
        S: Step length [m].

    Returns:
        (x, z, x_dot, z_dot, x_ddot, z_ddot), arrays of t's shape.

    Raises:
        ParameterError: For a bad duration or length, or times outside [0, T_st].
    """
    T_st = check_positive("T_st", T_st)
    S = check_nonnegative("S", S)
    r = _time_array(t, T_st) / T_st
    zero = np.zeros_like(r)
    x = 0.5 * S - S * r
    x_dot = np.full_like(r, -S / T_st)
    return x, zero, x_dot, zero.copy(), zero.copy(), zero.copy()


# ------------------------------------------------------------------- transforms
def rotation_axis_angle(omega_hat: npt.ArrayLike, theta: float) -> np.ndarray:
    """Rotation matrix R_ws = Rot(omega_hat, theta) (Rodrigues' formula).

    Implements eq. (45), with the operator missing from its third row restored: it is a
    minus, R[2, 0] = wx wz (1 - c) - wy s (the paper notes call it a missing "+").

    Args:
        omega_hat: Unit rotation axis (3,).
        theta: Rotation angle [rad] about ``omega_hat``.

    Returns:
        The rotation matrix (3, 3).

    Raises:
        ShapeError: If ``omega_hat`` is not a finite (3,) array.
        ParameterError: If ``omega_hat`` is not of unit length or ``theta`` is not finite.
    """
    w = as_array(omega_hat, (3,), "omega_hat")
    norm = float(np.linalg.norm(w))
    if abs(norm - 1.0) > 1e-6:
        raise ParameterError("omega_hat", omega_hat, f"expected a unit axis (norm {norm})")
    if not _is_real(theta) or not math.isfinite(float(theta)):
        raise ParameterError("theta", theta, "expected a finite angle [rad]")
    theta = float(theta)
    wx, wy, wz = (float(v) for v in w)
    c = math.cos(theta)
    s = math.sin(theta)
    v = 1.0 - c
    return np.array(
        [
            [c + wx * wx * v, wx * wy * v - wz * s, wx * wz * v + wy * s],
            [wx * wy * v + wz * s, c + wy * wy * v, wy * wz * v - wx * s],
            [wx * wz * v - wy * s, wy * wz * v + wx * s, c + wz * wz * v],
        ]
    )


def homogeneous_transform(R_ws: npt.ArrayLike, p_ws: npt.ArrayLike) -> np.ndarray:
    """Homogeneous transform T_ws (4, 4) of {s} in {w}.

    Implements eq. (46): T_ws = [[R_ws, p_ws], [0, 1]].

    Args:
        R_ws: Rotation (3, 3) of {s} in {w}.
        p_ws: Origin of {s} in {w} (3,) [m].

    Raises:
        ShapeError: For wrong shapes or non-finite values.
        ParameterError: If ``R_ws`` is not a rotation matrix.
    """
    R = as_array(R_ws, (3, 3), "R_ws")
    p = as_array(p_ws, (3,), "p_ws")
    _check_rotation("R_ws", R)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def _check_rotation(name: str, R: np.ndarray) -> None:
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0.0:
        raise ParameterError(name, R, "expected a rotation matrix (orthonormal, det +1)")


def world_to_body(T_ws: npt.ArrayLike, p_w: npt.ArrayLike) -> np.ndarray:
    """Express world points in the body frame {s}.

    Implements eq. (47): p_s = T_ws^-1 p_w, evaluated as R_ws^T (p_w - p_ws)
    (no matrix inversion).

    Args:
        T_ws: Homogeneous transform (4, 4) of {s} in {w} (eq. 46).
        p_w: A point (3,) or points (N, 3) in {w} [m].

    Returns:
        The points in {s}, of the shape of ``p_w`` [m].

    Raises:
        ShapeError: For wrong shapes or non-finite values.
        ParameterError: If ``T_ws`` is not a rigid transform.
    """
    T = as_array(T_ws, (4, 4), "T_ws")
    if not np.allclose(T[3], (0.0, 0.0, 0.0, 1.0), atol=0.0, rtol=0.0):
        raise ParameterError("T_ws", T_ws, "expected a bottom row (0, 0, 0, 1)")
    R = T[:3, :3]
    _check_rotation("T_ws", R)
    if np.ndim(p_w) == 1:
        p = as_array(p_w, (3,), "p_w")
    else:
        p = as_array(p_w, (-1, 3), "p_w")
    return (p - T[:3, 3]) @ R


# ---------------------------------------------------------------------- kernels
# The trot's closed forms, written once (compiled by quadvmc.jit). A gait is described
# to them by TrotGait's parameter vector g (fields of TrotKernelParams, read through the
# index constants below) and its ramp table (n, 6) of rows (X_k, A_k, H_k, x0, x_lo, W).


@dataclass(frozen=True)
class TrotKernelParams:
    """The trot's kernel parameter vector g (:attr:`TrotGait.kernel_params`), by name.

    Attributes:
        half_time: Half-cycle time T_m [s].
        stand_time: Time standing before walking [s].
        alpha: The stance profile's cycloid share (1 cycloid, 0 linear).
        z_stance: The stance foot's z relative to the hip, -S0 [m].
        n_table: Rows of the ramp table.
        x_end: Body x at the start of the first half cycle past the table [m].
        step: Step length S [m] (the body's advance per steady half cycle).
        steady_advance, steady_lift, steady_x0, steady_x_lo, steady_travel: The steady
            row (A, H, x0, x_lo, W) [m] beyond the table.
    """

    half_time: float
    stand_time: float
    alpha: float
    z_stance: float
    n_table: float
    x_end: float
    step: float
    steady_advance: float
    steady_lift: float
    steady_x0: float
    steady_x_lo: float
    steady_travel: float


(
    G_HALF_TIME,
    G_STAND_TIME,
    G_ALPHA,
    G_Z_STANCE,
    G_N_TABLE,
    G_X_END,
    G_STEP,
    G_STEADY_ADVANCE,
    G_STEADY_LIFT,
    G_STEADY_X0,
    G_STEADY_X_LO,
    G_STEADY_TRAVEL,
) = field_indices(TrotKernelParams)

GAIT_PARAM_SIZE = len(field_indices(TrotKernelParams))
"""Length of TrotGait's kernel parameter vector."""


@kernel
def trot_half(g: np.ndarray, t: float) -> tuple[int, float]:
    """Half-cycle index k and time u [s] in it at time t [s]; k = -1 while standing."""
    tau = t - g[G_STAND_TIME]
    if tau < 0.0:
        return -1, 0.0
    T = g[G_HALF_TIME]
    k = int(tau // T)
    u = tau - k * T
    if u < 0.0:
        u = 0.0
    elif u > T:
        u = T
    return k, u


@kernel
def trot_row(
    g: np.ndarray, table: np.ndarray, k: int
) -> tuple[float, float, float, float, float, float]:
    """Row (X_k, A_k, H_k, x0, x_lo, W) of half cycle k >= 0 (steady beyond the table)."""
    n = table.shape[0]
    if k < n:
        return table[k, 0], table[k, 1], table[k, 2], table[k, 3], table[k, 4], table[k, 5]
    return (
        g[G_X_END] + (k - n) * g[G_STEP],
        g[G_STEADY_ADVANCE],
        g[G_STEADY_LIFT],
        g[G_STEADY_X0],
        g[G_STEADY_X_LO],
        g[G_STEADY_TRAVEL],
    )


@kernel
def trot_body_profile(g: np.ndarray, u: float) -> tuple[float, float, float]:
    """Normalised body advance b(u) in [0, 1] in a half cycle and its derivatives.

    b(u) = u/T - alpha sin(2 pi u/T) / (2 pi): eq. (44)'s cycloid for alpha = 1, a
    constant speed for alpha = 0.
    """
    T = g[G_HALF_TIME]
    a = g[G_ALPHA]
    if a == 0.0:
        return u / T, 1.0 / T, 0.0
    w = _TWO_PI * u / T
    return (
        u / T - a * math.sin(w) / _TWO_PI,
        (1.0 - a * math.cos(w)) / T,
        a * _TWO_PI * math.sin(w) / T**2,
    )


@kernel
def trot_body(g: np.ndarray, table: np.ndarray, t: float) -> tuple[float, float, float, float]:
    """The planned CoM along x_w at time t [s]: position X_k + A_k b(u) [m], velocity
    A_k b'(u) [m/s], acceleration A_k b''(u) [m/s^2], and the commanded (average)
    speed A_k / T_m [m/s] of its half cycle; zeros while standing."""
    k, u = trot_half(g, t)
    if k < 0:
        return 0.0, 0.0, 0.0, 0.0
    X, A = trot_row(g, table, k)[:2]
    b, bd, bdd = trot_body_profile(g, u)
    return X + A * b, A * bd, A * bdd, A / g[G_HALF_TIME]


@kernel
def trot_body_positions_into(
    g: np.ndarray, table: np.ndarray, t: np.ndarray, out: np.ndarray
) -> None:
    """:func:`trot_body`'s position at each time of t (N,) [s] into out (N,) [m]."""
    for i in range(t.shape[0]):
        out[i] = trot_body(g, table, t[i])[0]


@kernel
def trot_targets(
    g: np.ndarray, table: np.ndarray, hips: np.ndarray, t: float, out: np.ndarray
) -> int:
    """Planned feet in {h} at time t [s] into out (3, 4, 3): positions [m], velocities
    [m/s], accelerations [m/s^2], legs in LEG_NAMES order (:meth:`TrotGait.foot_targets`).

    Implements eq. (42)-(44) with the hip offset and the ramp (module docstring): the
    stance pair at x0 - A b(u), the swing pair on the world compound cycloid over W
    less the body advance, lifted by eq. (43). Returns the half cycle k (-1 standing).
    """
    k, u = trot_half(g, t)
    z0 = g[G_Z_STANCE]
    if k < 0:
        for i in range(4):
            out[0, i, 0] = hips[i, 0]
            out[0, i, 1] = hips[i, 1]
            out[0, i, 2] = hips[i, 2] + z0
            for j in range(3):
                out[1, i, j] = 0.0
                out[2, i, j] = 0.0
        return k
    _, A, H, x0, x_lo, W = trot_row(g, table, k)
    b, bd, bdd = trot_body_profile(g, u)
    T = g[G_HALF_TIME]
    # stance pair: x = x0 - A b(u)
    st_x, st_v, st_a = x0 - A * b, -A * bd, -A * bdd
    # swing pair: world compound cycloid over W minus the body advance
    c, cd, cdd = cycloid(u, T)
    sw_x, sw_v, sw_a = x_lo + W * c - A * b, W * cd - A * bd, W * cdd - A * bdd
    z, zd, zdd = cycloid_lift(u, T, H)
    if k % 2 == 0:  # RF (0) and LH (2) swing in even half cycles
        xa, va, aa, za, zva, zaa = sw_x, sw_v, sw_a, z0 + z, zd, zdd  # RF, LH
        xb, vb, ab, zb, zvb, zab = st_x, st_v, st_a, z0, 0.0, 0.0  # LF, RH
    else:
        xa, va, aa, za, zva, zaa = st_x, st_v, st_a, z0, 0.0, 0.0
        xb, vb, ab, zb, zvb, zab = sw_x, sw_v, sw_a, z0 + z, zd, zdd
    for i in range(4):
        if i == 0 or i == 2:
            x, v, a, zz, zv, za_ = xa, va, aa, za, zva, zaa
        else:
            x, v, a, zz, zv, za_ = xb, vb, ab, zb, zvb, zab
        out[0, i, 0] = hips[i, 0] + x
        out[0, i, 1] = hips[i, 1]
        out[0, i, 2] = hips[i, 2] + zz
        out[1, i, 0] = v
        out[1, i, 1] = 0.0
        out[1, i, 2] = zv
        out[2, i, 0] = a
        out[2, i, 1] = 0.0
        out[2, i, 2] = za_
    return k


@kernel
def trot_schedule_into(
    g: np.ndarray,
    table: np.ndarray,
    hips: np.ndarray,
    t: float,
    planned_stance: np.ndarray,
    values: np.ndarray,
) -> int:
    """The trot's schedule at time t [s] into (planned_stance (4,), values): the
    :class:`~quadvmc.gait.base.GaitSchedule` fields of :meth:`TrotGait.in_stance`,
    :meth:`TrotGait.swing_progress`, :meth:`TrotGait.foot_targets` (eq. (42)-(44)) and
    :meth:`TrotGait.body_position` and its rates; no lateral motion, no yaw. Returns 0.
    """
    phase, phase_start, phase_length, clock, body_ref, velocity, feet = schedule_views(values)
    k, u = trot_half(g, t)
    T = g[G_HALF_TIME]
    if k < 0:  # standing: one stance phase from 0 to stand_time > t
        for i in range(4):
            planned_stance[i] = True
            phase[i] = t / g[G_STAND_TIME]
            phase_start[i] = 0.0
            phase_length[i] = g[G_STAND_TIME]
        clock[0], clock[1] = -1.0, 0.0
    else:
        odd = k % 2 == 1
        for i in range(4):
            planned_stance[i] = (i == 0 or i == 2) == odd  # RF and LH swing in even ones
            phase[i] = u / T
            phase_start[i] = g[G_STAND_TIME] + k * T
            phase_length[i] = T
        ph = ((k % 2) * T + u) / (2.0 * T)
        clock[0], clock[1] = float(k // 2), ph if ph < 1.0 else 0.0
    x, v, a, v_cmd = trot_body(g, table, t)
    for r in range(3):
        for j in range(3):
            body_ref[r, j] = 0.0
    body_ref[0, 0], body_ref[1, 0], body_ref[2, 0] = x, v, a
    velocity[0], velocity[1], velocity[2] = v_cmd, 0.0, 0.0
    trot_targets(g, table, hips, t, feet)
    return 0


# ------------------------------------------------------------------------- gait
def _smoothstep(x: float) -> float:
    x = min(1.0, max(0.0, x))
    return x * x * (3.0 - 2.0 * x)


class TrotGait(Gait):
    """Planned trot: foot targets in the walking frame {h} and the body plan.

    All time arguments are absolute times t [s] since the start (t = 0 begins the
    standing phase). The per-tick methods use scalar maths only (one small array
    allocation per returned array) for a 1 kHz control loop.

    Args:
        gait: Gait parameters.
        robot: Robot parameters (hip positions, foot radius, leg lengths).
        command: The commanded velocity; the paper's trot walks straight ahead, at
            vx >= 0 [m/s] with the step length S = vx T_m, or at its own
            S / T_m (:attr:`GaitParams.average_speed`) for None.

    Raises:
        ParameterError: If the arguments have the wrong types, the stance height and
            step length put a foot out of the leg's reach, or the command asks for
            a backward or lateral speed or a yaw rate (naming that field).
    """

    def __init__(
        self, gait: GaitParams, robot: RobotParams, command: GaitCommand | None = None
    ) -> None:
        if not isinstance(gait, GaitParams):
            raise ParameterError("gait", gait, "expected a GaitParams")
        if not isinstance(robot, RobotParams):
            raise ParameterError("robot", robot, "expected a RobotParams")
        gait = _trot_command(gait, command)
        self.gait = gait
        self.params = gait
        self.robot = robot
        self.command = GaitCommand(vx=gait.average_speed)
        try:
            _check_reach(gait, robot)
        except ParameterError as exc:
            if command is None or gait.step_length == 0.0:
                raise
            raise ParameterError(
                "command.vx", command.vx, f"its step length is out of reach: {exc}"
            ) from None

        self._T_half = gait.swing_time
        self._stand = gait.stand_time
        self._alpha = {"cycloid": 1.0, "linear": 0.0}.get(
            gait.stance_profile, float(gait.stance_blend)
        )
        self._hips = [tuple(float(v) for v in robot.hip_position(leg)) for leg in LEG_NAMES]
        self._z_stance = -gait.stance_height
        idx = {leg: i for i, leg in enumerate(LEG_NAMES)}
        self._swing_idx = tuple(
            tuple(idx[leg] for leg in pair) for pair in SWING_PAIRS
        )  # per parity
        stance_even = np.ones(4, dtype=bool)
        stance_even[list(self._swing_idx[0])] = False
        self._stance_masks = (stance_even, ~stance_even)
        self.stance_masks = (stance_even.copy(), ~stance_even)
        """Planned stance (4,) bool in even and in odd half cycles."""
        self._all_stance = np.ones(4, dtype=bool)
        # in_stance as floats, even and odd half cycles, then standing (for log_plan)
        self._stance_floats = (
            *(tuple(float(v) for v in m) for m in self._stance_masks),
            (1.0, 1.0, 1.0, 1.0),
        )

        # Per-half-cycle table (closed form, no integration): X_k body x at the start
        # of half cycle k, A_k its advance in it, H_k the lift, stance_x0 the stance
        # pair's x_rel at touch-down, swing_x_lo the swing pair's x_rel at lift-off,
        # swing_W the swing foot's world travel (touch-down - lift-off + A_k). Beyond
        # the table everything is steady and X_k grows by S per half cycle.
        S, H, T = gait.step_length, gait.lift_height, self._T_half

        def scale(k: int) -> float:
            if k < 0:
                return 0.0
            if gait.ramp_time == 0.0:
                return 1.0
            return _smoothstep((k + 0.5) * T / gait.ramp_time)

        n = math.ceil(gait.ramp_time / T) + 3
        table: list[tuple[float, float, float, float, float, float]] = []
        X = 0.0
        for k in range(n):
            S_prev, S_k, S_next = S * scale(k - 1), S * scale(k), S * scale(k + 1)
            if k == 0:
                A, x0, x_lo = 0.5 * S_k, 0.0, 0.0
            else:
                A, x0, x_lo = S_k, 0.5 * S_k, -0.5 * S_prev
            x_td = 0.5 * S_next
            table.append((X, A, H * scale(k), x0, x_lo, x_td - x_lo + A))
            X += A
        self._table = table
        self._n_table = n
        self._X_end = X  # body position at the start of half cycle n
        self._steady = (S, H, 0.5 * S, -0.5 * S, 2.0 * S)
        self._S = S
        self.kernel_table = np.array(table, dtype=float).reshape(n, 6)
        self.kernel_params = as_kernel_vector(
            TrotKernelParams(
                T, gait.stand_time, self._alpha, self._z_stance, n, X, S, *self._steady
            )
        )
        self.kernel_hips = np.array(self._hips, dtype=float)

    # ------------------------------------------------------------ interface
    @property
    def schedule_kernel(self) -> ScheduleKernel:
        """:func:`trot_schedule_into`."""
        return trot_schedule_into

    @property
    def cycle_time(self) -> float:
        """Gait cycle T = swing_time + stance_time [s]."""
        return self.gait.cycle_time

    @property
    def stand_time(self) -> float:
        """Time [s] standing on four feet before walking."""
        return self.gait.stand_time

    @property
    def pattern(self) -> GaitPattern:
        """The trot as a periodic pattern: RF+LH swing in the first half cycle."""
        g = self.gait
        return GaitPattern((0.5, 0.0, 0.5, 0.0), 0.5, g.cycle_time, g.lift_height, g.stance_height)

    # ------------------------------------------------------------ internals
    def _half(self, t: float) -> tuple[int, float] | None:
        """Half-cycle index k and time u in it, or None while standing."""
        if not (0.0 <= t < math.inf):
            raise ParameterError("t", t, "expected a finite time >= 0 [s]")
        k, u = trot_half(self.kernel_params, t)
        return None if k < 0 else (k, u)

    def _row(self, k: int) -> tuple[float, float, float, float, float, float]:
        return trot_row(self.kernel_params, self.kernel_table, k)

    def _body_profile(self, u: float) -> tuple[float, float, float]:
        """Normalised body advance b(u) in [0, 1] and its derivatives."""
        return trot_body_profile(self.kernel_params, u)

    # -------------------------------------------------------------- queries
    @property
    def nominal_com_height(self) -> float:
        """Planned (constant) CoM height above the ground [m]."""
        return self.gait.nominal_com_height(self.robot)

    def phase(self, t: float) -> float:
        """Phase in [0, 1) of the gait cycle, from t - stand_time (0 while standing).

        In [0, 0.5) the pair RF+LH swings, in [0.5, 1) the pair LF+RH.
        """
        h = self._half(t)
        if h is None:
            return 0.0
        k, u = h
        ph = ((k % 2) * self._T_half + u) / self.gait.cycle_time
        return ph if ph < 1.0 else 0.0

    def in_stance(self, t: float) -> np.ndarray:
        """Planned contact (4,) bool in LEG_NAMES order (all True while standing)."""
        h = self._half(t)
        if h is None:
            return self._all_stance.copy()
        return self._stance_masks[h[0] % 2].copy()

    def log_plan(self, t: float) -> tuple[float, float, tuple[float, ...]]:
        """The plan's part of a log row at t: the CoM's x [m] and x velocity [m/s] (as
        :meth:`body_position`, :meth:`body_velocity`) and the planned contact (4,) as
        1.0 / 0.0 (:meth:`in_stance`), from one evaluation."""
        x, v = self._body(t)[:2]
        k, _ = trot_half(self.kernel_params, t)
        return x, v, self._stance_floats[2 if k < 0 else k % 2]

    def swing_progress(self, t: float) -> np.ndarray:
        """Swing progress (4,) in [0, 1] of swinging legs; NaN for legs in stance."""
        vals = [math.nan] * 4
        h = self._half(t)
        if h is not None:
            k, u = h
            r = u / self._T_half
            for i in self._swing_idx[k % 2]:
                vals[i] = r
        return np.array(vals)

    def foot_targets(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Planned feet in {h}, relative to the planned CoM.

        Implements eq. (42)-(44) with the hip offset and the ramp (module docstring).

        Args:
            t: Time [s], >= 0.

        Returns:
            (p, v, a): positions [m], velocities [m/s] and accelerations [m/s^2],
            each (4, 3) in LEG_NAMES order. Velocities and accelerations are
            relative to the planned CoM (the frame {h} does not rotate).

        Raises:
            ParameterError: For a negative or non-finite t.
        """
        if not (0.0 <= t < math.inf):
            raise ParameterError("t", t, "expected a finite time >= 0 [s]")
        out = np.empty((3, 4, 3))
        trot_targets(self.kernel_params, self.kernel_table, self.kernel_hips, t, out)
        return out[0], out[1], out[2]

    def _body(self, t: float) -> tuple[float, float, float, float]:
        if not (0.0 <= t < math.inf):
            raise ParameterError("t", t, "expected a finite time >= 0 [s]")
        return trot_body(self.kernel_params, self.kernel_table, t)

    def body_position(self, t: float) -> float:
        """Planned CoM x [m] in {w} (0 until walking starts); exact closed form."""
        return self._body(t)[0]

    def body_velocity(self, t: float) -> float:
        """Planned CoM velocity along x_w [m/s]."""
        return self._body(t)[1]

    def body_positions(self, t: npt.ArrayLike) -> np.ndarray:
        """:meth:`body_position` at every time of ``t`` [s] (any shape), same numbers."""
        ts = np.asarray(t, dtype=float)
        if not np.all((ts >= 0.0) & (ts < math.inf)):
            raise ParameterError("t", ts.min(initial=0.0), "expected finite times >= 0 [s]")
        out = np.empty(ts.size)
        trot_body_positions_into(self.kernel_params, self.kernel_table, ts.ravel(), out)
        return out.reshape(ts.shape)

    def lateral_positions(self, t: npt.ArrayLike) -> np.ndarray:
        """The planned CoM's y [m] in {w}: zero (the trot walks straight along x_w)."""
        return np.zeros(np.shape(np.asarray(t, dtype=float)))

    def commanded_speed(self, t: float) -> float:
        """Commanded (average) walking speed [m/s] at t: the body's advance in this
        half cycle over its duration, S_k / T_m, so it ramps with the step length
        (0 while standing; S / T_m once ramped). The planned body speed
        :meth:`body_velocity` swings about it within each half cycle."""
        return self._body(t)[3]

    def body_acceleration(self, t: float) -> float:
        """Planned CoM acceleration along x_w [m/s^2]."""
        return self._body(t)[2]

    def foot_positions_world(self, t: float) -> np.ndarray:
        """Planned foot centres (4, 3) in {w} [m]: (x_b, 0, z_com) + p^h."""
        p = self.foot_targets(t)[0]
        p[:, 0] += self.body_position(t)
        p[:, 2] += self.nominal_com_height
        return p


def _trot_command(gait: GaitParams, command: GaitCommand | None) -> GaitParams:
    """The trot's parameters for a command: straight ahead at vx >= 0 with the step
    length S = vx T_m (eq. (42)-(47) move the body S per half cycle T_m); the gait's
    own speed S / T_m (and None) keeps its parameters exactly."""
    if command is None:
        return gait
    if not isinstance(command, GaitCommand):
        raise ParameterError("command", command, "expected a GaitCommand")
    for name in ("vy", "yaw_rate"):
        if getattr(command, name) != 0.0:
            raise ParameterError(
                f"command.{name}",
                getattr(command, name),
                "the paper's trot walks straight ahead (a periodic gait such as "
                "'periodic' takes a lateral speed and a yaw rate)",
            )
    if command.vx < 0.0:
        raise ParameterError(
            "command.vx", command.vx, "the paper's trot walks forward: expected vx >= 0 [m/s]"
        )
    if math.isclose(command.vx, gait.average_speed, rel_tol=1e-9, abs_tol=1e-12):
        return gait
    return dataclasses.replace(gait, step_length=command.vx * gait.swing_time)


def _check_reach(gait: GaitParams, robot: RobotParams) -> None:
    """Reject stance heights and steps that leave the leg's workspace.

    The thigh joint sits l1 below the hip joint (leg straight down at zero); the
    foot must stay between |l2 - l3| and l2 + l3 from it, at the farthest point
    (x = +-S/2, or +-0.609 S for the linear profile's swing overshoot, taken at
    z = -S0 to be conservative) and at the highest swing point (x = 0, z = -S0 + H).
    """
    reach_max = robot.l2 + robot.l3
    reach_min = abs(robot.l2 - robot.l3)
    # the linear profile's swing overshoot bounds every blend's (conservative)
    x_far = (0.5 if gait.stance_profile == "cycloid" else _LINEAR_SWING_REACH) * gait.step_length
    far = math.hypot(x_far, gait.stance_height - robot.l1)
    near = gait.stance_height - gait.lift_height - robot.l1
    if far > reach_max:
        raise ParameterError(
            "stance_height",
            gait.stance_height,
            f"with step_length {gait.step_length} m the foot is {far:.4f} m from the thigh "
            f"joint, beyond the leg's reach {reach_max:.4f} m",
        )
    if near < reach_min:
        raise ParameterError(
            "lift_height",
            gait.lift_height,
            f"the lifted foot comes {near:.4f} m below the thigh joint, closer than the "
            f"leg's minimum reach {reach_min:.4f} m",
        )


def make_trot(robot: RobotParams, params: GaitParams, command: GaitCommand | None) -> TrotGait:
    """The registry's factory of the paper's trot."""
    return TrotGait(params, robot, command)
