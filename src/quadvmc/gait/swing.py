"""The compound cycloid of eq. (42)-(44) and a swing foot between two points.

Kernels (compiled by :mod:`quadvmc.jit`) shared by every gait: the trot of
:mod:`quadvmc.gait.trot` and the periodic gaits of :mod:`quadvmc.gait.periodic`.
"""

from __future__ import annotations

import math

import numpy as np

from quadvmc.jit import kernel

_TWO_PI = 2.0 * math.pi
_FOUR_PI = 4.0 * math.pi


@kernel
def cycloid(u: float, T: float) -> tuple[float, float, float]:
    """The compound cycloid c = u/T - sin(2 pi u/T) / (2 pi) of eq. (42) and (44), for
    a time u in [0, T] [s] of a segment of duration T [s], and its derivatives
    dc/du [1/s], d2c/du2 [1/s^2]. It runs from 0 to 1 with zero velocity and
    acceleration at both ends."""
    w = _TWO_PI * u / T
    sw, cw = math.sin(w), math.cos(w)
    return u / T - sw / _TWO_PI, (1.0 - cw) / T, _TWO_PI * sw / (T * T)


@kernel
def cycloid_lift(u: float, T: float, H: float) -> tuple[float, float, float]:
    """The swing's lift z [m] of eq. (43) at a time u in [0, T] [s] of a swing of
    duration T [s] and height H [m], with dz/du [m/s] and d2z/du2 [m/s^2]: with
    r = u/T, 2 H (r - sin(4 pi r) / (4 pi)) up to r = 1/2, then
    2 H (1 - r + sin(4 pi r) / (4 pi)) (0 -> H -> 0)."""
    w = _TWO_PI * u / T
    sw, cw = math.sin(w), math.cos(w)
    s2, c2 = 2.0 * sw * cw, cw * cw - sw * sw  # sin, cos of 2w
    r = u / T
    if r <= 0.5:
        return (
            2.0 * H * (r - s2 / _FOUR_PI),
            2.0 * H / T * (1.0 - c2),
            2.0 * _FOUR_PI * H / (T * T) * s2,
        )
    return (
        2.0 * H * (1.0 - r + s2 / _FOUR_PI),
        -2.0 * H / T * (1.0 - c2),
        -2.0 * _FOUR_PI * H / (T * T) * s2,
    )


@kernel
def swing_foot_into(
    lift_off: np.ndarray,
    touchdown: np.ndarray,
    body_velocity: np.ndarray,
    lift_height: float,
    u: float,
    duration: float,
    out: np.ndarray,
) -> None:
    """A swing foot relative to the hip at a time u in [0, duration] [s] of its swing.

    The foot follows the compound cycloid of eq. (42)-(43) *in the world* from the
    lift-off point to the touchdown point while the hip moves at the constant
    body_velocity (3,) [m/s]: relative to the hip

        p(u) = p_lo + (p_td - p_lo + v T) c(u) - v u,   z += lift(u),

    so the foot leaves and lands with the relative velocity -v of a stance foot that
    stands still in the world (zero impact); with v = 0 it is eq. (42)-(43) itself.

    Args:
        lift_off, touchdown: (3,) points relative to the hip [m].
        body_velocity: (3,) the hip's velocity over the swing [m/s].
        lift_height: H [m], the lift above the straight line at u = T/2.
        u: Time since lift-off [s], within [0, duration].
        duration: The swing's duration T [s], > 0.
        out: (3, 3) out: position [m], velocity [m/s], acceleration [m/s^2].
    """
    c, cd, cdd = cycloid(u, duration)
    for j in range(3):
        w = touchdown[j] - lift_off[j] + body_velocity[j] * duration
        out[0, j] = lift_off[j] + w * c - body_velocity[j] * u
        out[1, j] = w * cd - body_velocity[j]
        out[2, j] = w * cdd
    z, zd, zdd = cycloid_lift(u, duration, lift_height)
    out[0, 2] += z
    out[1, 2] += zd
    out[2, 2] += zdd
