"""``paper-vmc``: the paper's virtual spring-damping model (section 3.3, eq. 35-41)
on top of the planned trot's joint position control.

The virtual wrench (eq. 40, signs corrected) acts at the CoM; each stance foot's
share is realised as feedforward joint torques through its Jacobian transpose
(eq. 41). Options beside the paper's reading, each reported as a variant:

* ``desired_speed``: "commanded" (default) damps the forward CoM velocity toward
  the commanded walking speed, ramped with the gait (section 3.3's "desired speed
  in the forward direction"); "planned" toward the planned instantaneous body
  speed of the cycloid stance (0 -> 2 S / T_m -> 0 each half cycle), 0.1.0's reading.
* ``force_feet``: "contact" (default) shares the wrench over the feet that are on
  the ground by the foot sensors (and planned in stance, or late in their swing);
  "planned" over the feet the clock plans in stance, 0.1.0's choice.
* ``acceleration_feedforward``: the position control it adds to is ``none``'s: the
  planned stance legs also push the share of the force behind the plan's fore-aft
  acceleration (:class:`~quadvmc.controllers.position.PositionParams`, the same
  default 0.6); 0 gives 0.1.0's set-points (no feedforward beside the wrench).
  ``none``'s weight feedforward is not added: the wrench's height spring carries the
  body (with both it fell in 3 of 5 seeded trots).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quadvmc.controllers.common import (
    FOOT_FRAMES,
    STATE_CHANNELS,
    ContactDetector,
    ContactParams,
    PlannedTrot,
    StateSource,
    add_acceleration_feedforward,
    check_share,
    contact_update_into,
    foot_force_torques,
    legs_ik_or_hold,
    set_point_rates_into,
    trusted_stance_into,
)
from quadvmc.controllers.registry import ControllerConfig, register_controller
from quadvmc.errors import ParameterError, check_nonnegative
from quadvmc.estimation import estimator_update, quat_to_matrix_into
from quadvmc.gait import Gait, GaitSchedule, schedule_views
from quadvmc.interface import JointCommand, Observation, heading, split_readings
from quadvmc.jit import index_names, kernel
from quadvmc.model.kinematics import LegKinematics, leg_pj
from quadvmc.model.params import RobotParams

LATE_SWING = 0.8
"""Swing progress after which a foot sensed on the ground counts as landed."""

DESIRED_SPEEDS = ("commanded", "planned")
FORCE_FEET = ("contact", "planned")


@dataclass(frozen=True)
class VmcGains:
    """Gains of the virtual spring-damper at the CoM (eq. 40).

    The paper's two elements (spring k_cph, damper k_cdh, inclined at theta_x,
    theta_z) reduce to four gains; :meth:`from_paper` does the mapping.

    Defaults: for the 90 kg robot, kp_z = 5000 N/m gives a 1.2 Hz vertical mode
    (stiffness added to what the joint servos already give), kd_z = 1340 N s/m
    makes it critically damped (2 sqrt(k m)); kd_x = kd_y = 450 N s/m is a
    0.2 s velocity time constant (m / kd), slower than a gait half cycle so the
    damper does not fight the planned speed changes of each step.

    Attributes:
        kd_x: Forward velocity damping [N s/m].
        kd_y: Lateral velocity damping [N s/m].
        kp_z: Height stiffness [N/m].
        kd_z: Vertical velocity damping [N s/m].
        max_force: Saturation of each force component [N].
    """

    kd_x: float = 450.0
    kd_y: float = 450.0
    kp_z: float = 5000.0
    kd_z: float = 1340.0
    max_force: float = 900.0

    def __post_init__(self) -> None:
        for name in ("kd_x", "kd_y", "kp_z", "kd_z", "max_force"):
            check_nonnegative(f"gains.{name}", getattr(self, name))

    @classmethod
    def from_paper(
        cls, k_cph: float, k_cdh: float, theta_x: float, theta_z: float, max_force: float = 900.0
    ) -> VmcGains:
        """Gains from eq. (40)'s parameters.

        f_x = cos(theta_x) k_cdh (...), f_y = sin(theta_x) k_cdh (...),
        f_z = cos(theta_z) k_cph (...) + sin(theta_x) / tan(theta_z) k_cdh (...).

        Args:
            k_cph: Spring coefficient [N/m].
            k_cdh: Damping coefficient [N s/m].
            theta_x: Angle [rad] of the virtual element to the x axis of {b}.
            theta_z: Angle [rad] of the virtual element to the z axis of {b}.
        """
        for name, v in (
            ("k_cph", k_cph),
            ("k_cdh", k_cdh),
            ("theta_x", theta_x),
            ("theta_z", theta_z),
        ):
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"gains.{name}", v, "expected a finite number")
        if abs(math.tan(theta_z)) < 1e-9:
            raise ParameterError(
                "gains.theta_z", theta_z, "tan(theta_z) = 0: the damping term of f_z divides by it"
            )
        return cls(
            kd_x=abs(math.cos(theta_x)) * k_cdh,
            kd_y=abs(math.sin(theta_x)) * k_cdh,
            kp_z=abs(math.cos(theta_z)) * k_cph,
            kd_z=abs(math.sin(theta_x) / math.tan(theta_z)) * k_cdh,
            max_force=max_force,
        )


VmcGain = index_names("VmcGain", ("kd_x", "kd_y", "kp_z", "kd_z", "max_force"))
"""The gains array of :func:`vmc_wrench` (:class:`VmcGains`' fields of those names)."""


@kernel
def vmc_wrench(
    gains: np.ndarray, vx: float, vy: float, vz: float, z: float, vdx: float, vdy: float,
    vdz: float, z_des: float,
) -> tuple[float, float, float, float, float, float]:  # fmt: skip
    """The virtual spring-damper's wrench (m_x, m_y, m_z [N m], f_x, f_y, f_z [N]).

    Implements eq. (40), signs corrected (:class:`VirtualSpringDamper`): gains
    (kd_x, kd_y, kp_z, kd_z, max_force); velocity (vx, vy, vz) [m/s] and height z [m]
    against their desired values; each force component saturated at +-max_force;
    m = r x f with r = (0, 0, z - z_des).
    """
    lim = gains[VmcGain.max_force]
    fx = -gains[VmcGain.kd_x] * (vx - vdx)
    fy = -gains[VmcGain.kd_y] * (vy - vdy)
    dz = z - z_des
    fz = -gains[VmcGain.kp_z] * dz - gains[VmcGain.kd_z] * (vz - vdz)
    fx = lim if fx > lim else (-lim if fx < -lim else fx)
    fy = lim if fy > lim else (-lim if fy < -lim else fy)
    fz = lim if fz > lim else (-lim if fz < -lim else fz)
    return (-dz * fy, dz * fx, 0.0, fx, fy, fz)


class VirtualSpringDamper:
    """The paper's virtual model at the CoM (eq. 36-41, signs corrected).

    The wrench opposes the error (negative feedback)::

        f_x = -kd_x (xd - xd_des)      (velocity control, eq. 40 row 4)
        f_y = -kd_y (yd - yd_des)      (row 5; the printed y is the velocity yd)
        f_z = -kp_z (z - z_des) - kd_z (zd - zd_des)
        m   = r x f,  r = (0, 0, z - z_des)

    x and y are velocity controlled and have no position reference, so the
    lever arm r of the printed moment rows (which are not a cross product as
    printed) keeps only the height error; the moment is second order and small.

    The wrench is split equally over the n stance legs (eq. 37, 41: 1/2 each in
    a trot). A point foot transmits a force, not a moment, so each leg's share
    of the force is applied at its foot, tau_i = -J_v,i^T f / n, and its share
    of the moment through the foot's angular Jacobian, -J_w,i^T m / n
    (eq. 23 and 38-39 with the wrench the leg exerts on the body; the minus
    sign: the leg pushes the ground with -f so that the ground pushes the body
    with +f).
    """

    def __init__(self, gains: VmcGains) -> None:
        self.gains = gains
        g = gains
        self.kernel_gains = np.array([getattr(g, k.name) for k in VmcGain], dtype=float)

    def wrench(self, v: np.ndarray, z: float, v_des: np.ndarray, z_des: float) -> np.ndarray:
        """Control wrench F_control = [m; f] (6,) on the body, in the world frame (eq. 40).

        Args:
            v: CoM velocity (3,) [m/s] in {w}.
            z: CoM height [m].
            v_des: Desired CoM velocity (3,) [m/s].
            z_des: Desired CoM height [m].
        """
        vx, vy, vz = v.tolist()
        vdx, vdy, vdz = v_des.tolist()
        return np.array(self.wrench_scalar(vx, vy, vz, z, vdx, vdy, vdz, z_des))

    def wrench_scalar(
        self, vx: float, vy: float, vz: float, z: float, vdx: float, vdy: float, vdz: float,
        z_des: float,
    ) -> tuple[float, float, float, float, float, float]:  # fmt: skip
        """:meth:`wrench` of floats: velocity (vx, vy, vz) [m/s] and height z [m] against
        their desired values; returns (m_x, m_y, m_z [N m], f_x, f_y, f_z [N])."""
        return vmc_wrench(self.kernel_gains, vx, vy, vz, z, vdx, vdy, vdz, z_des)

    def leg_torques(
        self,
        F_w: np.ndarray,
        R_ws: np.ndarray,
        legs: list[LegKinematics],
        q: np.ndarray,
        stance: np.ndarray,
    ) -> np.ndarray:
        """Stance-leg joint torques (4, 3) [N m] realising F_w; zero for swing legs (eq. 41).

        Args:
            F_w: Wrench [m; f] (6,) on the body in the world frame.
            R_ws: Body orientation.
            legs: Leg models in LEG_NAMES order.
            q: Joint angles (4, 3) [rad].
            stance: (4,) bool.
        """
        out = np.empty((4, 3))
        legs_p = np.array([leg.kernel_params for leg in legs])
        vmc_leg_torques_into(
            np.asarray(F_w, dtype=float), np.asarray(R_ws, dtype=float), legs_p,
            np.asarray(q, dtype=float), np.asarray(stance, dtype=bool), out,
        )  # fmt: skip
        return out


@kernel
def vmc_leg_torques_into(
    F_w: np.ndarray, R_ws: np.ndarray, legs: np.ndarray, q: np.ndarray, stance: np.ndarray,
    out: np.ndarray,
) -> None:  # fmt: skip
    """Stance-leg joint torques (4, 3) [N m] realising F_w, into out (eq. 41).

    The wrench [m; f] (6,) on the body in {w} is shared equally by the n stance legs
    and taken into {s} (R_ws^T); each leg applies its force share at the foot,
    tau = -J_v^T f / n (:func:`foot_force_torques`), and its moment share through the
    foot's angular Jacobian in {s} (hip (-m, 0, 0); thigh and calf
    R_x(-m t1)(0, -iota, 0)). Swing legs get zero.

    Args:
        F_w: Wrench (6,) on the body in {w}.
        R_ws: Body orientation (3, 3).
        legs: The legs' kernel parameters (4, LEG_PARAM_SIZE).
        q: Joint angles (4, 3) [rad].
        stance: (4,) bool.
        out: (4, 3) torques [N m], written.
    """
    n = 0
    for i in range(4):
        if stance[i]:
            n += 1
    if n == 0:
        for i in range(4):
            out[i, 0] = out[i, 1] = out[i, 2] = 0.0
        return
    r00, r01, r02 = R_ws[0, 0], R_ws[0, 1], R_ws[0, 2]
    r10, r11, r12 = R_ws[1, 0], R_ws[1, 1], R_ws[1, 2]
    r20, r21, r22 = R_ws[2, 0], R_ws[2, 1], R_ws[2, 2]
    inv_n = 1.0 / n
    mx, my, mz = F_w[0] * inv_n, F_w[1] * inv_n, F_w[2] * inv_n
    fxw, fyw, fzw = F_w[3] * inv_n, F_w[4] * inv_n, F_w[5] * inv_n
    # the wrench in {s}: R^T [m; f]
    m0 = r00 * mx + r10 * my + r20 * mz
    m1 = r01 * mx + r11 * my + r21 * mz
    m2 = r02 * mx + r12 * my + r22 * mz
    fx = r00 * fxw + r10 * fyw + r20 * fzw
    fy = r01 * fxw + r11 * fyw + r21 * fzw
    fz = r02 * fxw + r12 * fyw + r22 * fzw
    for i in range(4):
        if not stance[i]:
            out[i, 0] = out[i, 1] = out[i, 2] = 0.0
            continue
        P = legs[i]
        t1, t2, t3 = q[i, 0], q[i, 1], q[i, 2]
        a, b, c = foot_force_torques(leg_pj(P, t1, t2, t3)[3:], fx, fy, fz)
        c1, s1 = math.cos(t1), math.sin(t1)
        m_w2 = -P[7] * c1 * m1 + P[7] * P[6] * s1 * m2
        out[i, 0] = a + P[6] * m0
        out[i, 1] = b - m_w2
        out[i, 2] = c - m_w2


VmcTick = index_names(
    "VmcTick",
    (
        "on_force", "off_force", "late_swing", "trusted_lo", "trusted_hi", "z_des",
        "force_feet_planned", "desired_speed_planned", "acceleration_mass",
    ),
)  # fmt: skip
"""The settings array of :func:`paper_vmc_tick`: contact on/off force [N], the late
swing share [-], the trusted stance window (low, high) [-], desired height [m], force
feet "planned" (1/0), desired speed "planned" (1/0), the accelerated mass s m [kg] of
the acceleration feedforward."""


@kernel
def paper_vmc_tick(
    planned_stance: np.ndarray, values: np.ndarray, legs: np.ndarray, params: np.ndarray,
    gains: np.ndarray, contact: np.ndarray, est_state: np.ndarray, est_params: np.ndarray,
    q_prev: np.ndarray, prev: np.ndarray, readings: np.ndarray, t: float, cmd: np.ndarray,
    misc: np.ndarray,
) -> int:  # fmt: skip
    """One ``paper-vmc`` tick in one call: the same kernels, in the order of
    :meth:`PaperVmcController.step` (estimator state, planned feet, the planned set-points
    by IK, the wrench of eq. (40), its stance-leg torques of eq. (41)).

    Args:
        planned_stance, values: This tick's :class:`~quadvmc.gait.GaitSchedule`.
        legs: The legs' kernel parameters (4, LEG_PARAM_SIZE).
        params: The settings (:data:`VmcTick`; the last: the accelerated mass s m [kg] of
            ``acceleration_feedforward``, 0 for none).
        gains: The virtual spring-damper's gains (:func:`vmc_wrench`).
        contact: (4,) contact state, updated (:func:`contact_update_into`).
        est_state, est_params: The estimator's state (updated) and settings.
        q_prev: (4, 3) last set-points [rad] (or the measured angles before the first).
        prev: (has previous set-points 1/0, their time [s]), updated to (1, t).
        readings, t: The observation (:attr:`Observation.readings`) and its time [s].
        cmd: (3, 4, 3) out: q_des [rad], qd_des [rad/s], tau_ff [N m].
        misc: (15,) out: the wrench F (6,) in {w}, R_ws (9,).

    Returns:
        The number of feet carrying the wrench, or -1 (nothing changed) for a zero or
        non-finite IMU quaternion.
    """
    quat, gyro, acc, q, qd, foot_force = split_readings(readings)
    R = misc[6:15].reshape(3, 3)
    if not quat_to_matrix_into(quat, R):
        return -1
    phase, _, _, _, body_ref, velocity, feet = schedule_views(values)
    planned = planned_stance
    # the feet that carry the wrench
    stance = planned.copy()
    if params[VmcTick.force_feet_planned] == 0.0:
        on, off = params[VmcTick.on_force], params[VmcTick.off_force]
        contact_update_into(contact, foot_force, on, off)
        for i in range(4):
            late = not planned[i] and phase[i] >= params[VmcTick.late_swing]
            stance[i] = contact[i] != 0.0 and (planned[i] or late)
    # the planned stance feet trusted to be still (PlannedTrot.trusted_stance)
    still = np.empty(4, dtype=np.bool_)
    trusted_stance_into(
        planned, values, params[VmcTick.trusted_lo], params[VmcTick.trusted_hi], still
    )
    for i in range(4):
        still[i] = still[i] and stance[i]
    estimator_update(est_state, est_params, legs, R, gyro, acc, q, qd, still, t)
    # planned set-points (PlannedTrot.set_points, foot frame "planned")
    q_des = cmd[0]
    legs_ik_or_hold(legs, feet[0], q_prev, q_des)
    set_point_rates_into(q_des, q_prev, prev[0] != 0.0, t - prev[1], cmd[1])
    # the wrench in the heading frame, eq. (40)
    yaw = math.atan2(R[1, 0], R[0, 0])
    cy, sy = math.cos(yaw), math.sin(yaw)
    vx, vy, vz = est_state[3], est_state[4], est_state[5]
    v_x_des = body_ref[1, 0] if params[VmcTick.desired_speed_planned] != 0.0 else velocity[0]
    m0, m1, m2, f0, f1, f2 = vmc_wrench(
        gains, cy * vx + sy * vy, -sy * vx + cy * vy, vz, est_state[2], v_x_des, 0.0, 0.0,
        params[VmcTick.z_des],
    )  # fmt: skip
    F = misc[0:6]
    F[0], F[1], F[2] = cy * m0 - sy * m1, sy * m0 + cy * m1, m2
    F[3], F[4], F[5] = cy * f0 - sy * f1, sy * f0 + cy * f1, f2
    vmc_leg_torques_into(F, R, legs, q, stance, cmd[2])
    s_m = params[VmcTick.acceleration_mass]
    if s_m != 0.0:  # none's acceleration feedforward on the planned stance legs
        add_acceleration_feedforward(legs, q, planned, s_m * body_ref[2, 0], cmd[2])
    n = 0
    for i in range(4):
        n += 1 if stance[i] else 0
    prev[0], prev[1] = 1.0, t
    return n


@dataclass(frozen=True)
class PaperVmcParams:
    """Settings of ``paper-vmc`` (module docstring).

    Attributes:
        gains: The virtual spring-damper's gains (eq. 40).
        desired_speed: "commanded" or "planned".
        force_feet: "contact" or "planned".
        foot_frame: "planned" or "measured-attitude" (see :class:`PlannedTrot`).
        contact: Foot-sensor contact thresholds.
        acceleration_feedforward: ``none``'s option of that name (module docstring).
    """

    gains: VmcGains = field(default_factory=VmcGains)
    desired_speed: str = "commanded"
    force_feet: str = "contact"
    foot_frame: str = "planned"
    contact: ContactParams = field(default_factory=ContactParams)
    acceleration_feedforward: float = 0.6

    def __post_init__(self) -> None:
        check_share("acceleration_feedforward", self.acceleration_feedforward)
        for name, allowed in (
            ("desired_speed", DESIRED_SPEEDS),
            ("force_feet", FORCE_FEET),
            ("foot_frame", FOOT_FRAMES),
        ):
            if getattr(self, name) not in allowed:
                raise ParameterError(name, getattr(self, name), f"expected one of {allowed}")


class PaperVmcController:
    """The planned trot by position control plus the virtual spring-damper's torques."""

    log_channels: tuple[str, ...] = (*STATE_CHANNELS, "body_fx", "body_fy", "body_fz")

    def __init__(
        self, robot: RobotParams, gait: Gait, params: PaperVmcParams, cfg: ControllerConfig
    ) -> None:
        self.name = cfg.name
        self.params = params
        self.gait = gait
        self.schedule = GaitSchedule()  # this tick's, written once a tick
        self.trot = PlannedTrot(robot, self.gait, params.foot_frame)
        self.state = StateSource(robot, cfg.state_source, cfg.estimator)
        self.contacts = ContactDetector(params.contact)
        self.vmc = VirtualSpringDamper(params.gains)
        self.legs = self.trot.legs
        self.z_des = self.gait.nominal_com_height
        self._window = cfg.estimator.stance_window
        self.last_wrench = np.zeros(6)
        # the one-call tick's other outputs (paper_vmc_tick's misc), kept between ticks:
        # the wrench and R are read until the next tick only
        self._misc = np.zeros(15)
        self._misc_wrench, self._misc_R = self._misc[0:6], self._misc[6:15].reshape(3, 3)
        self._force_ticks = 0
        self._ticks = 0
        # the one-call tick (paper_vmc_tick) covers the estimator's state in the planned
        # foot frame; the other set-ups run the steps one by one (step_by_parts)
        self.fused = cfg.state_source == "estimator" and params.foot_frame == "planned"
        lo, hi = self._window
        c = params.contact
        tp = self._tick_params = np.zeros(len(VmcTick))
        tp[VmcTick.on_force], tp[VmcTick.off_force] = c.on_force, c.off_force
        tp[VmcTick.late_swing] = LATE_SWING
        tp[VmcTick.trusted_lo], tp[VmcTick.trusted_hi] = lo, hi
        tp[VmcTick.z_des] = self.z_des
        tp[VmcTick.force_feet_planned] = 1.0 if params.force_feet == "planned" else 0.0
        tp[VmcTick.desired_speed_planned] = 1.0 if params.desired_speed == "planned" else 0.0
        tp[VmcTick.acceleration_mass] = params.acceleration_feedforward * robot.total_mass
        sched = self.schedule
        self._consts = (
            sched.planned_stance, sched.values, self.trot.kernel_legs, self._tick_params,
            self.vmc.kernel_gains,
        )  # fmt: skip
        self._prev = np.zeros(2)
        self._bind_kernel_args()

    def _bind_kernel_args(self) -> None:
        """The one-call tick's first arguments (the same arrays, changed in place, from
        tick to tick), as one tuple; made again when :meth:`reset` replaces the
        estimator."""
        est = self.state.estimator
        self._est_state = est.state
        self._t_tick = math.nan  # the time of the last one-call tick (prev then (1, it))
        self._tick_args = (*self._consts, self.contacts.state, est.state, est.kernel_params)

    def reset(self, p0: np.ndarray) -> None:
        self.trot.reset()
        self.state.reset(p0)
        self.contacts.reset()
        self.last_wrench = np.zeros(6)
        self._force_ticks = self._ticks = 0
        self._bind_kernel_args()

    def force_feet(self, t: float, obs: Observation, planned: np.ndarray) -> np.ndarray:
        """Feet (4,) bool that carry the virtual wrench (see ``force_feet``), given the
        planned stance (4,) bool at t."""
        if self.params.force_feet == "planned":
            return planned
        touching = np.array(self.contacts.update(obs.foot_force))
        late = ~planned & (self.schedule.phase >= LATE_SWING)
        return touching & (planned | late)

    def step(self, obs: Observation) -> JointCommand:
        if not self.fused:
            return self.step_by_parts(obs)
        t = float(obs.t)
        trot = self.trot
        q_prev, t_prev = trot.q_prev, trot.t_prev
        if q_prev is None or t_prev != self._t_tick:  # else prev is (1, t_prev) already
            prev = self._prev
            prev[0], prev[1] = (0.0 if q_prev is None else 1.0), t_prev
        cmd = np.empty((3, 4, 3))
        readings = obs.readings
        q_from = obs.q if q_prev is None else q_prev
        self.gait.schedule_into(t, self.schedule)  # read by the tick through _tick_args
        n = paper_vmc_tick(*self._tick_args, q_from, self._prev, readings, t, cmd, self._misc)
        if n < 0:  # a bad quaternion: the step by parts raises the error
            return self.step_by_parts(obs)
        q_des = cmd[0]
        trot.q_prev = q_des
        trot.t_prev = self._t_tick = t  # the kernel has set prev to (1, t)
        self.state.defer(self._est_state, self._misc_R, readings)
        self.last_wrench = self._misc_wrench  # the latest tick's (overwritten by the next)
        self._ticks += 1
        self._force_ticks += n
        return JointCommand(q_des, cmd[1], cmd[2])

    def step_by_parts(self, obs: Observation) -> JointCommand:
        """:meth:`step` one method at a time (any set-up; the reference of the one-call
        tick :func:`paper_vmc_tick`, which gives the same numbers)."""
        t = obs.t
        sched = self.gait.schedule_into(t, self.schedule)
        planned = sched.planned_stance.copy()
        stance = self.force_feet(t, obs, planned)
        still = self.trot.trusted_stance(t, planned, self._window) & stance
        state = self.state.update(obs, still)
        q_des, qd_des = self.trot.set_points(t, obs.q, state.rpy)
        # Errors in the heading frame (the body's x and y axes projected on the
        # ground, section 4.3): the plan walks along the body's own heading.
        R = state.R
        yaw = heading(R)
        cy, sy = math.cos(yaw), math.sin(yaw)
        vx, vy, vz = state.v.tolist()
        if self.params.desired_speed == "commanded":
            v_x_des = float(sched.velocity[0])
        else:
            v_x_des = float(sched.body_ref[1, 0])
        m0, m1, m2, f0, f1, f2 = self.vmc.wrench_scalar(
            cy * vx + sy * vy, -sy * vx + cy * vy, vz, float(state.p[2]), v_x_des, 0.0, 0.0,
            self.z_des,
        )  # fmt: skip
        F = np.array(
            (cy * m0 - sy * m1, sy * m0 + cy * m1, m2, cy * f0 - sy * f1, sy * f0 + cy * f1, f2)
        )
        self.last_wrench = F
        tau = np.empty((4, 3))
        vmc_leg_torques_into(F, R, self.trot.kernel_legs, obs.q, stance, tau)
        s_m = self._tick_params[VmcTick.acceleration_mass]
        if s_m != 0.0:  # none's acceleration feedforward
            add_acceleration_feedforward(
                self.trot.kernel_legs, obs.q, planned, s_m * float(sched.body_ref[2, 0]), tau
            )
        self._ticks += 1
        self._force_ticks += int(stance.sum())
        return JointCommand(q_des, qd_des, tau)

    def log_values(self) -> list[float]:
        W = self.last_wrench
        return [*self.state.log_values(), float(W[3]), float(W[4]), float(W[5])]

    def statistics(self) -> dict[str, Any]:
        return {
            "mean_force_feet": self._force_ticks / self._ticks if self._ticks else None,
        }


register_controller(
    "paper-vmc",
    PaperVmcParams,
    PaperVmcController,
    "the paper's virtual spring-damper (eq. 40) on the planned trot, shared by J^T",
)
