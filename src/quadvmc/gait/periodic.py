"""Periodic gaits: a phase offset per leg, a duty factor and a cycle time.

Leg i's phase in the cycle is phi_i = frac((t - stand_time) / T + offset_i): it stands
for phi_i in [0, duty) (touchdown at phi_i = 0) and swings for phi_i in [duty, 1).
Offsets (0, 0.5, 0, 0.5) in LEG_NAMES order (RF, LF, LH, RH) are a trot, (0, 0.5,
0.5, 0) a pace, (0, 0, 0.5, 0.5) a bound, all zero a pronk. Choose offsets with
phi_i <= duty at the start (every leg at or before its lift-off), so that no foot
starts in mid-air.

The body moves at the command (vx, vy in the heading frame [m/s], yaw rate [rad/s]),
ramped in by a smoothstep sigma over ``ramp_time`` after ``stand_time``: the heading
is psi = yaw_rate s(tau) with s the integral of sigma, and the planned CoM follows the
arc of that heading in closed form. The planned feet, relative to the planned CoM in
the heading frame {h}, are the nominal ones, scaled by the ramp sigma: at the full
command a stance foot moves back past its hip at the hip's velocity
v_i = (vx - r y_hip, vy + r x_hip) from +v_i T_st/2 to -v_i T_st/2, and a swing foot
flies from there to the next touchdown point on the compound cycloid
(:func:`~quadvmc.gait.swing.swing_foot_into`), lifted by ``lift_height``; velocities
and accelerations are the plan's time derivatives, the ramp's included. A stance foot
is world-fixed exactly at a constant command without yaw; a controller that places
its feet from the measured velocity uses the schedule and the swing curve, not these
points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadvmc.errors import ParameterError, check_nonnegative, check_positive
from quadvmc.gait.base import (
    N_LEGS,
    Gait,
    GaitCommand,
    GaitPattern,
    ScheduleKernel,
    as_kernel_vector,
    field_indices,
    schedule_views,
)
from quadvmc.gait.swing import swing_foot_into
from quadvmc.jit import kernel
from quadvmc.model.params import LEG_NAMES, RobotParams


@dataclass(frozen=True)
class PeriodicParams:
    """Parameters of a periodic gait.

    Attributes:
        offsets: Phase offset per leg in [0, 1), LEG_NAMES order (RF, LF, LH, RH).
        duty: Duty factor: each leg's stance share of the cycle, in (0, 1]; 1 stands
            (no leg ever swings: the ``stand`` gait a schedule can end in).
        cycle_time: Gait cycle T [s].
        lift_height: Swing lift H [m].
        stance_height: S0 [m], from the hip joint down to the foot centre in stance.
        stand_time: Time [s] standing on four feet before the gait starts.
        ramp_time: Time [s] over which the command is ramped in (0: at once).

    Raises:
        ParameterError: For offsets outside [0, 1) or not four of them, a duty outside
            (0, 1], or a non-positive or non-finite time or height.
    """

    offsets: tuple[float, float, float, float] = (0.0, 0.5, 0.0, 0.5)
    duty: float = 0.5
    cycle_time: float = 1.0
    lift_height: float = 0.08
    stance_height: float = 0.62
    stand_time: float = 1.0
    ramp_time: float = 1.0

    def __post_init__(self) -> None:
        offsets = tuple(self.offsets) if isinstance(self.offsets, (tuple, list)) else None
        if offsets is None or len(offsets) != N_LEGS:
            raise ParameterError("offsets", self.offsets, f"expected {N_LEGS} phases in [0, 1)")
        for leg, value in zip(LEG_NAMES, offsets, strict=True):
            v = check_nonnegative(f"offsets.{leg}", value)
            if v >= 1.0:
                raise ParameterError(f"offsets.{leg}", value, "expected a phase in [0, 1)")
        object.__setattr__(self, "offsets", tuple(float(v) for v in offsets))
        d = check_positive("duty", self.duty)
        if d > 1.0:
            raise ParameterError("duty", self.duty, "expected a stance share in (0, 1]")
        for name in ("cycle_time", "lift_height", "stance_height"):
            check_positive(name, getattr(self, name))
        for name in ("stand_time", "ramp_time"):
            check_nonnegative(name, getattr(self, name))

    @property
    def stance_time(self) -> float:
        """Each leg's stance duration duty T [s]."""
        return self.duty * self.cycle_time

    @property
    def swing_time(self) -> float:
        """Each leg's swing duration (1 - duty) T [s]."""
        return (1.0 - self.duty) * self.cycle_time


PRESETS: dict[str, tuple[PeriodicParams, str]] = {
    "periodic": (
        PeriodicParams(),
        "a periodic gait (a trot unless configured): offsets, duty, cycle",
    ),
    "walk": (
        PeriodicParams(offsets=(0.0, 0.5, 0.75, 0.25), duty=0.75, cycle_time=1.2),
        "four-beat crawl LH, LF, RH, RF, three feet down (duty 0.75, 1.2 s)",
    ),
    "pace": (
        PeriodicParams(offsets=(0.0, 0.5, 0.5, 0.0), duty=0.5, cycle_time=0.6),
        "pace: the right pair RF+RH, then the left pair (duty 0.5, 0.6 s)",
    ),
    "bound": (
        PeriodicParams(offsets=(0.0, 0.0, 0.5, 0.5), duty=0.5, cycle_time=0.5),
        "bound: the front pair, then the hind pair (duty 0.5, 0.5 s)",
    ),
    "pronk": (
        PeriodicParams(offsets=(0.0, 0.0, 0.0, 0.0), duty=0.6, cycle_time=0.5),
        "pronk: all four feet together (duty 0.6, 0.5 s)",
    ),
    "stand": (
        PeriodicParams(offsets=(0.0, 0.0, 0.0, 0.0), duty=1.0, cycle_time=1.0),
        "stand: all four feet down (duty 1); a schedule can end in it",
    ),
}
"""The registered periodic gaits: name -> (default parameters, description). Starting
points for this robot (cycle times of the robot's size, swings of 0.2-0.3 s), not yet
tuned in closed loop."""


@dataclass(frozen=True)
class PeriodicKernelParams:
    """A periodic gait's kernel parameter vector (:attr:`PeriodicGait.kernel_params`).

    Attributes:
        cycle_time: T [s].
        duty: Stance share of the cycle.
        stand_time: [s].
        ramp_time: [s].
        z_stance: The stance foot's z relative to the hip, -S0 [m].
        lift_height: H [m].
        vx, vy: Commanded speed in the heading frame [m/s].
        yaw_rate: Commanded turning rate [rad/s].
    """

    cycle_time: float
    duty: float
    stand_time: float
    ramp_time: float
    z_stance: float
    lift_height: float
    vx: float
    vy: float
    yaw_rate: float


(
    P_CYCLE_TIME,
    P_DUTY,
    P_STAND_TIME,
    P_RAMP_TIME,
    P_Z_STANCE,
    P_LIFT_HEIGHT,
    P_VX,
    P_VY,
    P_YAW_RATE,
) = field_indices(PeriodicKernelParams)

TABLE_OFFSET = 0
"""Column of a leg's phase offset in :attr:`PeriodicGait.kernel_table` (4, 1)."""


@kernel
def ramp(tau: float, R: float) -> tuple[float, float, float, float]:
    """The command's ramp at a time tau >= 0 [s] after the stand, over R [s]: the
    smoothstep sigma = 3x^2 - 2x^3 (x = tau/R), its first [1/s] and second [1/s^2]
    rates and its integral s(tau) [s]; (1, 0, 0, tau) for R = 0."""
    if R <= 0.0:
        return 1.0, 0.0, 0.0, tau
    if tau >= R:
        return 1.0, 0.0, 0.0, 0.5 * R + (tau - R)
    x = tau / R
    return (
        x * x * (3.0 - 2.0 * x),
        6.0 * x * (1.0 - x) / R,
        (6.0 - 12.0 * x) / (R * R),
        R * x * x * x * (1.0 - 0.5 * x),
    )


@kernel
def periodic_schedule_into(
    p: np.ndarray,
    table: np.ndarray,
    hips: np.ndarray,
    t: float,
    planned_stance: np.ndarray,
    values: np.ndarray,
) -> int:
    """A periodic gait's schedule at time t [s] into (planned_stance (4,), values)
    (:class:`~quadvmc.gait.base.GaitSchedule`; the module docstring). Returns 0."""
    phase, phase_start, phase_length, clock, body_ref, velocity, feet = schedule_views(values)
    T = p[P_CYCLE_TIME]
    duty = p[P_DUTY]
    tau = t - p[P_STAND_TIME]
    for r in range(3):
        velocity[r] = 0.0
        for j in range(3):
            body_ref[r, j] = 0.0
    if tau < 0.0:  # standing: one stance phase from 0 to stand_time > t
        for i in range(N_LEGS):
            planned_stance[i] = True
            phase[i] = t / p[P_STAND_TIME]
            phase_start[i] = 0.0
            phase_length[i] = p[P_STAND_TIME]
            feet[0, i, 0] = hips[i, 0]
            feet[0, i, 1] = hips[i, 1]
            feet[0, i, 2] = hips[i, 2] + p[P_Z_STANCE]
            for j in range(3):
                feet[1, i, j] = 0.0
                feet[2, i, j] = 0.0
        clock[0], clock[1] = -1.0, 0.0
        return 0
    cycles = tau / T
    n = math.floor(cycles)
    clock[0], clock[1] = float(n), cycles - n
    # the body on the arc of the ramped command
    sigma, sigma_dot, sigma_ddot, s = ramp(tau, p[P_RAMP_TIME])
    vx, vy, w = p[P_VX], p[P_VY], p[P_YAW_RATE]
    psi = w * s
    c, sn = math.cos(psi), math.sin(psi)
    if w == 0.0:
        x, y = vx * s, vy * s
    else:
        cm1 = -2.0 * math.sin(0.5 * psi) ** 2  # cos(psi) - 1 without cancellation
        x, y = (vx * sn + vy * cm1) / w, (-vx * cm1 + vy * sn) / w
    ux, uy = c * vx - sn * vy, sn * vx + c * vy  # the command's direction in {w}
    body_ref[0, 0], body_ref[0, 1], body_ref[0, 2] = x, y, psi
    body_ref[1, 0], body_ref[1, 1], body_ref[1, 2] = sigma * ux, sigma * uy, sigma * w
    body_ref[2, 0] = sigma_dot * ux - w * sigma * sigma * uy
    body_ref[2, 1] = sigma_dot * uy + w * sigma * sigma * ux
    body_ref[2, 2] = sigma_dot * w
    velocity[0], velocity[1], velocity[2] = sigma * vx, sigma * vy, sigma * w
    # the legs: the horizontal plan is sigma(t) q(u), q the plan at the full command
    T_st, T_sw = duty * T, (1.0 - duty) * T
    lo = np.empty(3)
    td = np.empty(3)
    v_hip = np.empty(3)
    q = np.empty((3, 3))  # q, dq/du, d2q/du2 (and the lift in z)
    for i in range(N_LEGS):
        ph = cycles + table[i, TABLE_OFFSET]
        ph -= math.floor(ph)
        v_hip[0] = vx - w * hips[i, 1]
        v_hip[1] = vy + w * hips[i, 0]
        v_hip[2] = 0.0
        if ph < duty:
            u = ph * T
            planned_stance[i] = True
            phase[i] = ph / duty
            phase_start[i] = t - u
            phase_length[i] = T_st
            for j in range(2):
                q[0, j] = v_hip[j] * (0.5 * T_st - u)
                q[1, j] = -v_hip[j]
                q[2, j] = 0.0
            q[0, 2], q[1, 2], q[2, 2] = p[P_Z_STANCE], 0.0, 0.0
        else:
            u = (ph - duty) * T
            planned_stance[i] = False
            phase[i] = (ph - duty) / (1.0 - duty)
            phase_start[i] = t - u
            phase_length[i] = T_sw
            for j in range(2):
                lo[j] = -0.5 * T_st * v_hip[j]
                td[j] = 0.5 * T_st * v_hip[j]
            lo[2], td[2] = p[P_Z_STANCE], p[P_Z_STANCE]
            swing_foot_into(lo, td, v_hip, p[P_LIFT_HEIGHT], min(u, T_sw), T_sw, q)
        for j in range(2):
            feet[0, i, j] = hips[i, j] + sigma * q[0, j]
            feet[1, i, j] = sigma_dot * q[0, j] + sigma * q[1, j]
            feet[2, i, j] = sigma_ddot * q[0, j] + 2.0 * sigma_dot * q[1, j] + sigma * q[2, j]
        feet[0, i, 2] = hips[i, 2] + q[0, 2]
        feet[1, i, 2] = q[1, 2]
        feet[2, i, 2] = q[2, 2]
    return 0


class PeriodicGait(Gait):
    """A periodic gait (module docstring) driven by a :class:`GaitCommand`.

    Args:
        params: Its parameters.
        robot: Robot parameters (hip positions, foot radius).
        command: The commanded velocity (None: stand still, stepping in place).

    Raises:
        ParameterError: For arguments of the wrong types.
    """

    def __init__(
        self, params: PeriodicParams, robot: RobotParams, command: GaitCommand | None = None
    ) -> None:
        if not isinstance(params, PeriodicParams):
            raise ParameterError("gait", params, "expected a PeriodicParams")
        if not isinstance(robot, RobotParams):
            raise ParameterError("robot", robot, "expected a RobotParams")
        if command is not None and not isinstance(command, GaitCommand):
            raise ParameterError("command", command, "expected a GaitCommand")
        self.params = params
        self.robot = robot
        self.command = GaitCommand() if command is None else command
        c = self.command
        self.kernel_params = as_kernel_vector(
            PeriodicKernelParams(
                params.cycle_time, params.duty, params.stand_time, params.ramp_time,
                -params.stance_height, params.lift_height, c.vx, c.vy, c.yaw_rate,
            )
        )  # fmt: skip
        self.kernel_table = np.array(params.offsets, dtype=float).reshape(N_LEGS, 1)
        self.kernel_hips = np.array([robot.hip_position(leg) for leg in LEG_NAMES], dtype=float)

    @property
    def schedule_kernel(self) -> ScheduleKernel:
        """:func:`periodic_schedule_into`."""
        return periodic_schedule_into

    @property
    def cycle_time(self) -> float:
        """Gait cycle T [s]."""
        return float(self.params.cycle_time)

    @property
    def stand_time(self) -> float:
        """Time [s] standing before the gait starts."""
        return float(self.params.stand_time)

    @property
    def nominal_com_height(self) -> float:
        """Planned CoM height above the ground, h + S0 + foot_radius [m]."""
        return float(self.robot.h + self.params.stance_height + self.robot.foot_radius)

    @property
    def pattern(self) -> GaitPattern:
        """Its offsets, duty, cycle, lift and stance height."""
        p = self.params
        return GaitPattern(p.offsets, p.duty, p.cycle_time, p.lift_height, p.stance_height)


def make_periodic(
    robot: RobotParams, params: PeriodicParams, command: GaitCommand | None
) -> PeriodicGait:
    """The registry's factory of the periodic gaits."""
    return PeriodicGait(params, robot, command)
