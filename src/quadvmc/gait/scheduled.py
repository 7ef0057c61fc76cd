"""A gait driven by a command schedule: the ramped command and gait switches.

:class:`ScheduledGait` runs the periodic pattern (:class:`~quadvmc.gait.base.GaitPattern`)
of the gait in effect. Its body follows the ramped command of
:meth:`~quadvmc.gait.command.CommandSchedule.segments`: the heading integrates the
yaw rate, the planned CoM the commanded velocity turned by the heading (closed form
at a constant command, Gauss-Legendre quadrature over a ramp).

Gait switches keep every leg's phase continuous: a step naming a gait takes effect
at the next whole cycle theta = n of the current gait (theta the cycles since walking
began; at once when it comes during the stand); from there the cycle time is the new
gait's, and over its first cycle each leg's offset and the duty factor move linearly
from the old gait's to the new one's (an offset by the shorter way round the circle),
so leg i's phase frac(theta + offset_i) never jumps and no leg is reset.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from quadvmc.gait.base import (
    N_LEGS,
    Gait,
    GaitPattern,
    ScheduleKernel,
    as_kernel_vector,
    field_indices,
    schedule_views,
)
from quadvmc.gait.command import CommandSchedule
from quadvmc.gait.periodic import ramp
from quadvmc.gait.swing import swing_foot_into
from quadvmc.jit import kernel
from quadvmc.model.params import LEG_NAMES, RobotParams


@dataclass(frozen=True)
class ScheduledKernelParams:
    """The kernel parameter vector of :class:`ScheduledGait`.

    Attributes:
        stand_time: [s] on four feet before walking.
        ramp_time: R [s] of each command change.
        z_stance: The stance foot's z relative to the hip, -S0 [m].
        lift_height: H [m].
        n_command: Rows of command ramps at the top of the table.
        n_gait: Rows of gait segments below them.
    """

    stand_time: float
    ramp_time: float
    z_stance: float
    lift_height: float
    n_command: float
    n_gait: float


(S_STAND_TIME, S_RAMP_TIME, S_Z_STANCE, S_LIFT_HEIGHT, S_N_COMMAND, S_N_GAIT) = field_indices(
    ScheduledKernelParams
)


@dataclass(frozen=True)
class CommandRow:
    """A command ramp's table row: start [s], initial and target (vx, vy [m/s], yaw
    rate [rad/s]), the planned body x, y [m], yaw [rad] at its start."""

    start: float
    a_vx: float
    a_vy: float
    a_w: float
    b_vx: float
    b_vy: float
    b_w: float
    x0: float
    y0: float
    psi0: float


@dataclass(frozen=True)
class GaitRow:
    """A gait segment's table row: its start [s] and cycles theta there, its cycle time
    [s], the duty factor blended from ``duty0`` to ``duty1`` and each leg's offset from
    ``off*`` by ``d*`` over its first cycle."""

    start: float
    theta0: float
    cycle_time: float
    duty0: float
    duty1: float
    off_rf: float
    off_lf: float
    off_lh: float
    off_rh: float
    d_rf: float
    d_lf: float
    d_lh: float
    d_rh: float


TABLE_WIDTH = max(len(field_indices(CommandRow)), len(field_indices(GaitRow)))
(C_START, C_A, _CA1, _CA2, C_B, _CB1, _CB2, C_X0, C_Y0, C_PSI0) = field_indices(CommandRow)
(G_START, G_THETA0, G_CYCLE, G_DUTY0, G_DUTY1, G_OFF, _O1, _O2, _O3, G_D, _D1, _D2, _D3) = (
    field_indices(GaitRow)
)

_GL_NODES = (-0.8611363115940526, -0.3399810435848563, 0.3399810435848563, 0.8611363115940526)
_GL_WEIGHTS = (0.3478548451374538, 0.6521451548625461, 0.6521451548625461, 0.3478548451374538)
_GL_INTERVALS = 8
"""Composite 4-point Gauss-Legendre over a ramp: the planned body to ~1e-12 m."""


@kernel
def command_body(
    row: np.ndarray, tau: float, R: float
) -> tuple[float, float, float, float, float, float, float, float, float, float, float, float]:
    """The body at tau >= 0 [s] into a command ramp ``row`` (:class:`CommandRow`): x, y
    [m], yaw [rad] in {w}, their rates, their second derivatives, and the ramped
    command vx, vy [m/s], yaw rate [rad/s] in the heading frame."""
    sigma, sigma_dot, _, _ = ramp(tau, R)
    dvx, dvy, dw = row[C_B] - row[C_A], row[C_B + 1] - row[C_A + 1], row[C_B + 2] - row[C_A + 2]
    vx, vy, w = row[C_A] + sigma * dvx, row[C_A + 1] + sigma * dvy, row[C_A + 2] + sigma * dw
    x, y = row[C_X0], row[C_Y0]
    tr = min(tau, R)
    if tr > 0.0:  # quadrature over the ramp
        h = tr / _GL_INTERVALS
        for k in range(_GL_INTERVALS):
            for j in range(4):
                s = (k + 0.5 + 0.5 * _GL_NODES[j]) * h
                sg, _, _, S = ramp(s, R)
                ps = row[C_PSI0] + row[C_A + 2] * s + dw * S
                ux, uy = row[C_A] + sg * dvx, row[C_A + 1] + sg * dvy
                wt = 0.5 * h * _GL_WEIGHTS[j]
                x += wt * (math.cos(ps) * ux - math.sin(ps) * uy)
                y += wt * (math.sin(ps) * ux + math.cos(ps) * uy)
    S_tr = ramp(tr, R)[3] if R > 0.0 else tr
    psi_r = row[C_PSI0] + row[C_A + 2] * tr + dw * S_tr
    d = tau - tr
    psi = psi_r + w * d
    if d > 0.0:  # the arc at the constant command after the ramp
        if w == 0.0:
            hx, hy = vx * d, vy * d
        else:
            sn = math.sin(w * d)
            cm1 = -2.0 * math.sin(0.5 * w * d) ** 2
            hx, hy = (vx * sn + vy * cm1) / w, (-vx * cm1 + vy * sn) / w
        c0, s0 = math.cos(psi_r), math.sin(psi_r)
        x += c0 * hx - s0 * hy
        y += s0 * hx + c0 * hy
    c, sn = math.cos(psi), math.sin(psi)
    ux, uy = c * vx - sn * vy, sn * vx + c * vy
    ax = c * sigma_dot * dvx - sn * sigma_dot * dvy - w * uy
    ay = sn * sigma_dot * dvx + c * sigma_dot * dvy + w * ux
    return x, y, psi, ux, uy, w, ax, ay, sigma_dot * dw, vx, vy, w


@kernel
def scheduled_schedule_into(
    p: np.ndarray,
    table: np.ndarray,
    hips: np.ndarray,
    t: float,
    planned_stance: np.ndarray,
    values: np.ndarray,
) -> int:
    """A scheduled gait's schedule at time t [s] into (planned_stance (4,), values)
    (:class:`~quadvmc.gait.base.GaitSchedule`; the module docstring). Returns 0."""
    phase, phase_start, phase_length, clock, body_ref, velocity, feet = schedule_views(values)
    stand = p[S_STAND_TIME]
    z0 = p[S_Z_STANCE]
    for r in range(3):
        velocity[r] = 0.0
        for j in range(3):
            body_ref[r, j] = 0.0
    if t < stand:
        for i in range(N_LEGS):
            planned_stance[i] = True
            phase[i] = t / stand
            phase_start[i] = 0.0
            phase_length[i] = stand
            feet[0, i, 0] = hips[i, 0]
            feet[0, i, 1] = hips[i, 1]
            feet[0, i, 2] = hips[i, 2] + z0
            for j in range(3):
                feet[1, i, j] = 0.0
                feet[2, i, j] = 0.0
        clock[0], clock[1] = -1.0, 0.0
        return 0
    n_c = int(p[S_N_COMMAND])
    n_g = int(p[S_N_GAIT])
    k = 0
    while k + 1 < n_c and table[k + 1, C_START] <= t:
        k += 1
    x, y, psi, xd, yd, psid, xdd, ydd, psidd, vx, vy, w = command_body(
        table[k], t - table[k, C_START], p[S_RAMP_TIME]
    )
    body_ref[0, 0], body_ref[0, 1], body_ref[0, 2] = x, y, psi
    body_ref[1, 0], body_ref[1, 1], body_ref[1, 2] = xd, yd, psid
    body_ref[2, 0], body_ref[2, 1], body_ref[2, 2] = xdd, ydd, psidd
    velocity[0], velocity[1], velocity[2] = vx, vy, w
    g = n_c
    while g + 1 < n_c + n_g and table[g + 1, G_START] <= t:
        g += 1
    T = table[g, G_CYCLE]
    theta = table[g, G_THETA0] + (t - table[g, G_START]) / T
    beta = min(1.0, theta - table[g, G_THETA0])
    n = math.floor(theta)
    clock[0], clock[1] = float(n), theta - n
    duty = table[g, G_DUTY0] + beta * (table[g, G_DUTY1] - table[g, G_DUTY0])
    T_st, T_sw = duty * T, (1.0 - duty) * T
    lo = np.empty(3)
    td = np.empty(3)
    v_hip = np.empty(3)
    q = np.empty((3, 3))
    for i in range(N_LEGS):
        ph = theta + table[g, G_OFF + i] + beta * table[g, G_D + i]
        ph -= math.floor(ph)
        v_hip[0] = vx - w * hips[i, 1]
        v_hip[1] = vy + w * hips[i, 0]
        v_hip[2] = 0.0
        if ph < duty:
            u = ph / duty * T_st
            planned_stance[i] = True
            phase[i] = ph / duty
            phase_start[i] = t - u
            phase_length[i] = T_st
            for j in range(2):
                q[0, j] = v_hip[j] * (0.5 * T_st - u)
                q[1, j] = -v_hip[j]
                q[2, j] = 0.0
            q[0, 2], q[1, 2], q[2, 2] = z0, 0.0, 0.0
        else:
            r = (ph - duty) / (1.0 - duty)
            u = r * T_sw
            planned_stance[i] = False
            phase[i] = r
            phase_start[i] = t - u
            phase_length[i] = T_sw
            for j in range(2):
                lo[j] = -0.5 * T_st * v_hip[j]
                td[j] = 0.5 * T_st * v_hip[j]
            lo[2], td[2] = z0, z0
            swing_foot_into(lo, td, v_hip, p[S_LIFT_HEIGHT], min(u, T_sw), T_sw, q)
        for r3 in range(3):
            feet[0, i, r3] = hips[i, r3] + q[0, r3]
            feet[1, i, r3] = q[1, r3]
            feet[2, i, r3] = q[2, r3]
    return 0


def _wrapped(d: float) -> float:
    """d [cycles] in (-0.5, 0.5]: the shorter way round."""
    d -= math.floor(d + 0.5)
    return 0.5 if d == -0.5 else d


class ScheduledGait(Gait):
    """A gait following a command schedule, switching gaits at its steps.

    Args:
        robot: Robot parameters.
        base: The starting gait (its stand, ramp, height and lift are kept).
        command: The schedule.
        switches: (t [s], gait) of each step that names a gait, times increasing.

    Raises:
        ParameterError: For a gait without a periodic pattern.
    """

    def __init__(
        self,
        robot: RobotParams,
        base: Gait,
        command: CommandSchedule,
        switches: Sequence[tuple[float, Gait]] = (),
    ) -> None:
        self.robot = robot
        self.base = base
        self.params = base.params
        self.schedule_command = command
        self.command = command.initial
        self.switches = tuple(switches)
        pattern = base.pattern
        self._stand = base.stand_time
        self._ramp = base.ramp_time
        rows: list[list[float]] = []
        body = np.zeros((1, TABLE_WIDTH))
        for seg in command.segments(self._stand, self._ramp):
            if rows:  # the body where the last ramp has brought it
                prev = body[0]
                x, y, psi = command_body(prev, seg.start - prev[C_START], self._ramp)[:3]
            else:
                x, y, psi = 0.0, 0.0, 0.0
            row = as_kernel_vector(CommandRow(seg.start, *seg.initial, *seg.target, x, y, psi))
            body = np.zeros((1, TABLE_WIDTH))
            body[0, : row.size] = row
            rows.append(body[0].tolist())
        n_c = len(rows)
        gait_rows = [self._gait_row(self._stand, 0.0, pattern, pattern)]
        for t_switch, gait in self.switches:
            new = gait.pattern
            last = gait_rows[-1]
            start, theta0, T = last[G_START], last[G_THETA0], last[G_CYCLE]
            if t_switch <= self._stand:
                gait_rows[-1] = self._gait_row(self._stand, 0.0, new, new)
                continue
            theta_s = theta0 + (t_switch - start) / T
            n = max(math.ceil(theta_s - 1e-12), theta0 + 1.0)  # a whole cycle, blend done
            old = self._pattern_at_end(last)
            gait_rows.append(self._gait_row(start + (n - theta0) * T, float(n), old, new))
        table = np.zeros((n_c + len(gait_rows), TABLE_WIDTH))
        table[:n_c] = np.array(rows)
        for i, r in enumerate(gait_rows):
            table[n_c + i, : len(r)] = r
        self.kernel_table = table
        self.kernel_params = as_kernel_vector(
            ScheduledKernelParams(
                self._stand, self._ramp, -pattern.stance_height, pattern.lift_height,
                n_c, len(gait_rows),
            )
        )  # fmt: skip
        self.kernel_hips = np.array([robot.hip_position(leg) for leg in LEG_NAMES], dtype=float)

    @staticmethod
    def _gait_row(start: float, theta0: float, old: GaitPattern, new: GaitPattern) -> list[float]:
        d = [_wrapped(b - a) for a, b in zip(old.offsets, new.offsets, strict=True)]
        return as_kernel_vector(
            GaitRow(start, theta0, new.cycle_time, old.duty, new.duty, *old.offsets, *d)
        ).tolist()

    @staticmethod
    def _pattern_at_end(row: list[float]) -> GaitPattern:
        """The pattern a gait row has blended to."""
        offsets = tuple((row[G_OFF + i] + row[G_D + i]) % 1.0 for i in range(N_LEGS))
        return GaitPattern(offsets, row[G_DUTY1], row[G_CYCLE], 0.0, 0.0)  # type: ignore[arg-type]

    @property
    def schedule_kernel(self) -> ScheduleKernel:
        """:func:`scheduled_schedule_into`."""
        return scheduled_schedule_into

    @property
    def cycle_time(self) -> float:
        """The starting gait's cycle [s]."""
        return self.base.cycle_time

    @property
    def stand_time(self) -> float:
        """Time [s] standing before walking."""
        return self._stand

    @property
    def ramp_time(self) -> float:
        """Time [s] each command change is ramped over."""
        return self._ramp

    @property
    def nominal_com_height(self) -> float:
        """The starting gait's planned CoM height [m]."""
        return self.base.nominal_com_height

    @property
    def pattern(self) -> GaitPattern:
        """The starting gait's pattern."""
        return self.base.pattern
