"""Pieces several controllers share: the planned trot as joint set-points and foot
contact from the foot sensors."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadvmc.errors import ParameterError, check_nonnegative
from quadvmc.gait import Gait, schedule_views
from quadvmc.interface import matrix_rpy
from quadvmc.jit import kernel
from quadvmc.model.kinematics import LegKinematics, leg_ik, leg_pj
from quadvmc.model.params import LEG_NAMES, RobotParams

FOOT_FRAMES = ("planned", "measured-attitude")
"""How planned feet in {h} become targets in {s} (see :class:`PlannedTrot`)."""

SAG_LIMIT = 0.05
"""Largest swing-height correction [m] of :func:`swing_to_ground_into`."""


Field = tuple[str, Any, tuple[int, ...]]
"""A record field: name, numpy scalar type, shape (``()`` for a scalar)."""


def record(fields: Sequence[Field]) -> np.ndarray:
    """One zeroed record of named fields (a structured array of shape (1,)): a compiled
    tick takes a controller's constants or state in one argument and reads each field by
    name, ``config[0]["legs"]`` (numba's dispatch costs per argument; flag arrays are
    uint8, as numba records hold no bool arrays)."""
    return np.zeros(1, np.dtype([(name, kind, shape) for name, kind, shape in fields]))


@dataclass(frozen=True)
class ContactParams:
    """Foot contact from the foot sensors' normal force, with hysteresis.

    Attributes:
        on_force: A foot is in contact once its sensor reads more than this [N].
        off_force: ... and leaves contact when it reads less than this [N].
    """

    on_force: float = 40.0
    off_force: float = 15.0

    def __post_init__(self) -> None:
        check_nonnegative("contact.on_force", self.on_force)
        check_nonnegative("contact.off_force", self.off_force)
        if self.off_force > self.on_force:
            raise ParameterError(
                "contact.off_force", self.off_force, f"must not exceed on_force {self.on_force}"
            )


@kernel
def contact_update_into(contact: np.ndarray, foot_force: np.ndarray, on: float, off: float) -> None:
    """Foot contact with hysteresis, in place: a foot in contact (1.0) leaves it when
    its normal force [N] drops below ``off``, a foot off the ground (0.0) touches down
    when it exceeds ``on``."""
    for i in range(4):
        f = foot_force[i]
        if contact[i] != 0.0:
            if f < off:
                contact[i] = 0.0
        elif f > on:
            contact[i] = 1.0


class ContactDetector:
    """Which feet touch the ground, from the foot sensors (see :class:`ContactParams`).

    Attributes:
        state: (4,) 1.0 for a foot in contact, 0.0 otherwise (:func:`contact_update_into`).
    """

    def __init__(self, params: ContactParams) -> None:
        self.params = params
        self.state = np.ones(4)

    @property
    def contact(self) -> list[bool]:
        """Contact flags (4,) now."""
        return [v != 0.0 for v in self.state.tolist()]

    def reset(self) -> None:
        """All feet on the ground (a run starts standing)."""
        self.state[:] = 1.0

    def update(self, foot_force: np.ndarray) -> list[bool]:
        """Contact flags (4,) after this reading."""
        contact_update_into(
            self.state, np.asarray(foot_force, dtype=float), self.params.on_force,
            self.params.off_force,
        )  # fmt: skip
        return self.contact


@kernel
def foot_force_torques(
    jac: Sequence[float] | np.ndarray, fx: float, fy: float, fz: float
) -> tuple[float, float, float]:
    """tau = -J_v^T f (statics, eq. 23; the stance share of eq. 41): the joint torques
    [N m] with which a leg makes the ground push the body with f at its foot.

    The leg pushes the ground with -f, so that the ground pushes the body with +f.

    Args:
        jac: The translational foot Jacobian in {s}, 9 numbers row-major (a tuple or array)
            (``LegKinematics.pj_scalar(...)[3:]``).
        fx, fy, fz: The force [N] on the body, in {s}.
    """
    return (
        -(jac[0] * fx + jac[3] * fy + jac[6] * fz),
        -(jac[1] * fx + jac[4] * fy + jac[7] * fz),
        -(jac[2] * fx + jac[5] * fy + jac[8] * fz),
    )


@kernel
def add_acceleration_feedforward(
    legs: np.ndarray, q: np.ndarray, feet: np.ndarray, force: float, tau: np.ndarray
) -> None:
    """Add to tau (4, 3) [N m] each of the n ``feet``' (4,) bool share of a fore-aft
    force [N] on the body, in {s}: tau_i += -J_v,i^T (force / n, 0, 0) (eq. 23)."""
    n = 0
    for i in range(4):
        n += 1 if feet[i] else 0
    if n == 0:
        return
    fx = force / n
    for i in range(4):
        if feet[i]:
            jac = leg_pj(legs[i], q[i, 0], q[i, 1], q[i, 2])[3:]
            t0, t1, t2 = foot_force_torques(jac, fx, 0.0, 0.0)
            tau[i, 0] += t0
            tau[i, 1] += t1
            tau[i, 2] += t2


def check_share(name: str, value: object) -> None:
    """A share of the robot's mass: a real number >= 0 (not a bool), else ParameterError."""
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not 0.0 <= value < math.inf
    ):
        raise ParameterError(name, value, "expected a number >= 0")


@kernel
def swing_to_ground_into(
    p_h: np.ndarray, stance: np.ndarray, legs: np.ndarray, q: np.ndarray, limit: float
) -> None:
    """Raise the swing feet of p_h (4, 3) [m] by the stance legs' measured sag, in place.

    A position servo carries the weight only with a position error, so the body stands
    lower than planned and a swing planned to end at -S0 would meet the ground early,
    still moving; raised by the sag, the swing ends where the foot meets the ground.
    The sag is the mean height [m] of the stance feet in {s} (forward kinematics of
    the measured angles q (4, 3), :func:`leg_pj`) above their planned height, clipped
    to +-limit [m]; nothing changes while every foot is in stance.

    Args:
        p_h: Planned feet (4, 3) in {h} [m].
        stance: Planned stance (4,) bool.
        legs: The legs' kernel parameters (4, LEG_PARAM_SIZE).
        q: Measured joint angles (4, 3) [rad].
        limit: Largest correction [m].
    """
    sag = 0.0
    n = 0
    for i in range(4):
        if stance[i]:
            sag += leg_pj(legs[i], q[i, 0], q[i, 1], q[i, 2])[2] - p_h[i, 2]
            n += 1
    if n == 4 or n == 0:
        return
    sag = max(-limit, min(limit, sag / n))
    for i in range(4):
        if not stance[i]:
            p_h[i, 2] += sag


@kernel
def legs_ik_or_hold(
    legs: np.ndarray, targets: np.ndarray, hold: np.ndarray, out: np.ndarray
) -> int:
    """Joint angles (4, 3) [rad] into out by :func:`leg_ik` of each target (4, 3) in {s}
    [m]; an unreachable target keeps that leg at ``hold`` (4, 3) [rad]. Returns how
    many were unreachable."""
    missed = 0
    for i in range(4):
        t1, t2, t3, _, ok = leg_ik(legs[i], targets[i, 0], targets[i, 1], targets[i, 2], False)
        if ok:
            out[i, 0], out[i, 1], out[i, 2] = t1, t2, t3
        else:
            out[i, 0], out[i, 1], out[i, 2] = hold[i, 0], hold[i, 1], hold[i, 2]
            missed += 1
    return missed


@kernel
def stance_force_torques_into(
    legs: np.ndarray, q: np.ndarray, feet: np.ndarray, fx: float, fy: float, fz: float,
    out: np.ndarray,
) -> None:  # fmt: skip
    """:func:`foot_force_torques` of the force (fx, fy, fz) [N] in {s} on every foot of
    ``feet`` (4,) bool, into out (4, 3) [N m]; zero for the other legs.

    Args:
        legs: The legs' kernel parameters (4, LEG_PARAM_SIZE).
        q: Joint angles (4, 3) [rad].
        feet: (4,) bool.
        fx, fy, fz: The force [N] on the body at each of those feet, in {s}.
        out: (4, 3) torques [N m], written.
    """
    for i in range(4):
        if feet[i]:
            jac = leg_pj(legs[i], q[i, 0], q[i, 1], q[i, 2])[3:]
            out[i, 0], out[i, 1], out[i, 2] = foot_force_torques(jac, fx, fy, fz)
        else:
            out[i, 0] = out[i, 1] = out[i, 2] = 0.0


@kernel
def set_point_rates_into(
    q_des: np.ndarray, q_prev: np.ndarray, has_prev: bool, dt: float, out: np.ndarray
) -> None:
    """qd_des (4, 3) [rad/s] into out by differencing successive set-points [rad] over
    dt [s]; zero before the first set-point or for dt <= 0."""
    for i in range(4):
        for j in range(3):
            if not has_prev or dt <= 0:
                out[i, j] = 0.0
            else:
                out[i, j] = (q_des[i, j] - q_prev[i, j]) / dt


@kernel
def trusted_stance_into(
    planned_stance: np.ndarray, values: np.ndarray, lo: float, hi: float, out: np.ndarray
) -> None:
    """The planned stance feet trusted to be still, into out (4,) bool: every one while
    standing (the schedule's clock is -1), else those within the part [lo, hi] of
    their stance phase (away from touch-down and lift-off).

    Args:
        planned_stance, values: One tick's :class:`~quadvmc.gait.GaitSchedule`.
        lo, hi: The trusted part of a stance phase [-].
        out: (4,) bool, written.
    """
    phase, _, _, clock, _, _, _ = schedule_views(values)
    standing = clock[0] < 0.0
    for i in range(4):
        out[i] = planned_stance[i] and (standing or lo <= phase[i] <= hi)


@kernel
def feet_in_level_body_into(p_h: np.ndarray, R: np.ndarray, out: np.ndarray) -> None:
    """Planned feet (4, 3) in {h} [m] into {s} of the planned body pose with the measured
    roll and pitch of R (3, 3), into out (4, 3) [m]: p_s = R_rp^T p_h, R_rp = Ry(pitch)
    Rx(roll), at the planned CoM (the origin of {h}).

    Implements eq. (45)-(47) for the foot frame "measured-attitude".
    """
    roll, pitch, _ = matrix_rpy(R)
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    # R_rp = ((cp, sp sr, sp cr), (0, cr, -sr), (-sp, cp sr, cp cr)); out = R_rp^T p_h
    for i in range(4):
        x, y, z = p_h[i, 0], p_h[i, 1], p_h[i, 2]
        out[i, 0] = cp * x - sp * z
        out[i, 1] = sp * sr * x + cr * y + cp * sr * z
        out[i, 2] = sp * cr * x - sr * y + cp * cr * z


class PlannedTrot:
    """The planned gait (for the trot eq. 42-47) as joint set-points, by analytic IK per
    leg: the gait, the foot frame and the legs' kernel parameters the compiled ticks take.

    ``foot_frame``: "planned" uses the planned body pose (level, at the planned
    height), so p_s = p_h and the position servos hold the body's attitude through
    the legs; "measured-attitude" uses the measured roll and pitch,
    p_s = R^T p_h (eq. 45-47, :func:`feet_in_level_body_into`), so the feet stay level
    in the world and attitude errors are not resisted by the servos.
    """

    def __init__(
        self, robot: RobotParams, gait: Gait, foot_frame: str, swing_to_ground: bool = False
    ) -> None:
        if foot_frame not in FOOT_FRAMES:
            raise ParameterError("foot_frame", foot_frame, f"expected one of {FOOT_FRAMES}")
        self.gait = gait
        self.foot_frame = foot_frame
        self.swing_to_ground = swing_to_ground
        self.legs = [LegKinematics(robot, n) for n in LEG_NAMES]
        self.kernel_legs = np.array([leg.kernel_params for leg in self.legs])
