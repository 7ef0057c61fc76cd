"""``paper-vmc``: the paper's virtual spring-damping model (section 3.3, eq. 35-41)
on top of the planned trot's joint position control.

The virtual wrench (eq. 40, signs corrected) acts at the CoM; each stance foot's
share is realised as feedforward joint torques through its Jacobian transpose
(eq. 41). Options beside the paper's reading, each reported as a variant:

* ``desired_speed``: "commanded" (default) damps the forward CoM velocity toward
  the commanded walking speed, ramped with the gait (section 3.3's "desired speed
  in the forward direction"); "planned" toward the planned instantaneous body
  speed of the cycloid stance (0 -> 2 S / T_m -> 0 each half cycle), the other reading.
* ``force_feet``: "contact" (default) shares the wrench over the feet that are on
  the ground by the foot sensors (and planned in stance, or late in their swing);
  "planned" over the feet the clock plans in stance.
* ``acceleration_feedforward``: the position control it adds to is ``none``'s: the
  planned stance legs also push the share of the force behind the plan's fore-aft
  acceleration (:class:`~quadvmc.controllers.position.PositionParams`, the same
  default 0.6); 0 gives the wrench alone as feedforward.
  ``none``'s weight feedforward is not added: the wrench's height spring carries the
  body (docs/controllers.md says why).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quadvmc.controllers.common import (
    FOOT_FRAMES,
    ContactDetector,
    ContactParams,
    Field,
    PlannedTrot,
    add_acceleration_feedforward,
    check_share,
    contact_update_into,
    feet_in_level_body_into,
    foot_force_torques,
    legs_ik_or_hold,
    record,
    set_point_rates_into,
    trusted_stance_into,
)
from quadvmc.controllers.registry import ControllerConfig, register_controller
from quadvmc.errors import ParameterError, check_nonnegative
from quadvmc.gait import Gait, GaitSchedule, schedule_views
from quadvmc.interface import (
    BodyState,
    JointCommand,
    Observation,
    heading,
    split_readings,
    split_state,
)
from quadvmc.jit import index_names, kernel
from quadvmc.model.kinematics import LEG_PARAM_SIZE, LegKinematics, leg_pj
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
        "measured_attitude",
    ),
)  # fmt: skip
"""The settings array of :func:`paper_vmc_tick`: contact on/off force [N], the late
swing share [-], the trusted stance window (low, high) [-], desired height [m], force
feet "planned" (1/0), desired speed "planned" (1/0), the accelerated mass s m [kg] of
the acceleration feedforward, the foot frame "measured-attitude" (1/0)."""


VMC_CONFIG: tuple[Field, ...] = (
    ("legs", np.float64, (4, LEG_PARAM_SIZE)),
    ("params", np.float64, (len(VmcTick),)),
    ("gains", np.float64, (len(VmcGain),)),
)
"""The constants of :func:`paper_vmc_tick` (a :func:`record`): the legs' kernel
parameters, the settings (:data:`VmcTick`), the virtual spring-damper's gains
(:data:`VmcGain`)."""

VMC_STATE: tuple[Field, ...] = (
    ("contact", np.float64, (4,)),
    ("has_prev", np.uint8, ()),
    ("t_prev", np.float64, ()),
    ("q_prev", np.float64, (4, 3)),
    ("wrench", np.float64, (6,)),
    ("ticks", np.int64, ()),
    ("force_ticks", np.int64, ()),
)
"""The state of :func:`paper_vmc_tick` (a :func:`record`): the contact state
(:func:`contact_update_into`), the last set-points [rad] (``has_prev``) and their time
[s], the last wrench [m; f] in {w} [N m, N], the ticks and the feet that carried the
wrench, summed over them."""


@kernel
def paper_vmc_tick(
    planned_stance: np.ndarray, values: np.ndarray, config: np.ndarray, state: np.ndarray,
    readings: np.ndarray, t: float, estimate: np.ndarray, cmd: np.ndarray, still: np.ndarray,
) -> None:  # fmt: skip
    """One ``paper-vmc`` tick: the feet that carry the wrench, the planned set-points by
    IK, the wrench of eq. (40) in the heading frame, its stance-leg torques of eq. (41).

    Args:
        planned_stance, values: This tick's :class:`~quadvmc.gait.GaitSchedule`.
        config: The constants (:data:`VMC_CONFIG`).
        state: The state (:data:`VMC_STATE`), updated.
        readings, t: The observation (:attr:`Observation.readings`) and its time [s].
        estimate: The body state estimate, packed (:attr:`BodyState.packed`).
        cmd: (3, 4, 3) out: q_des [rad], qd_des [rad/s], tau_ff [N m].
        still: (4,) bool out: the carrying feet trusted to be still (the estimator's
            stance feet of the next tick).
    """
    c, s = config[0], state[0]
    legs, params, contact = c["legs"], c["params"], s["contact"]
    _, _, _, q, _, foot_force = split_readings(readings)
    p, v, _, R = split_state(estimate)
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
    # the planned stance feet trusted to be still, away from touch-down and lift-off
    trusted_stance_into(
        planned, values, params[VmcTick.trusted_lo], params[VmcTick.trusted_hi], still
    )
    for i in range(4):
        still[i] = still[i] and stance[i]
    # planned set-points; an unreachable foot holds the last (the measured angles first)
    p_s = feet[0]
    if params[VmcTick.measured_attitude] != 0.0:
        p_s = np.empty((4, 3))
        feet_in_level_body_into(feet[0], R, p_s)
    has_prev = s["has_prev"] != 0
    q_prev = s["q_prev"]
    if not has_prev:
        q_prev[:, :] = q
    q_des = cmd[0]
    legs_ik_or_hold(legs, p_s, q_prev, q_des)
    set_point_rates_into(q_des, q_prev, has_prev, t - s["t_prev"], cmd[1])
    # errors in the heading frame (the body's x and y axes projected on the ground,
    # section 4.3): the plan walks along the body's own heading; eq. (40)
    yaw = heading(R)
    cy, sy = math.cos(yaw), math.sin(yaw)
    vx, vy, vz = v[0], v[1], v[2]
    v_x_des = body_ref[1, 0] if params[VmcTick.desired_speed_planned] != 0.0 else velocity[0]
    m0, m1, m2, f0, f1, f2 = vmc_wrench(
        c["gains"], cy * vx + sy * vy, -sy * vx + cy * vy, vz, p[2], v_x_des, 0.0, 0.0,
        params[VmcTick.z_des],
    )  # fmt: skip
    F = s["wrench"]
    F[0], F[1], F[2] = cy * m0 - sy * m1, sy * m0 + cy * m1, m2
    F[3], F[4], F[5] = cy * f0 - sy * f1, sy * f0 + cy * f1, f2
    vmc_leg_torques_into(F, R, legs, q, stance, cmd[2])
    s_m = params[VmcTick.acceleration_mass]
    if s_m != 0.0:  # none's acceleration feedforward on the planned stance legs
        add_acceleration_feedforward(legs, q, planned, s_m * body_ref[2, 0], cmd[2])
    n = 0
    for i in range(4):
        n += 1 if stance[i] else 0
    s["q_prev"][:, :] = q_des
    s["has_prev"], s["t_prev"] = 1, t
    s["ticks"] += 1
    s["force_ticks"] += n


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

    log_channels: tuple[str, ...] = ("body_fx", "body_fy", "body_fz")
    estimator_name: str | None = "leg-odometry"

    def __init__(
        self, robot: RobotParams, gait: Gait, params: PaperVmcParams, cfg: ControllerConfig
    ) -> None:
        self.name = cfg.name
        self.params = params
        self.gait = gait
        self.schedule = GaitSchedule()  # this tick's, written once a tick
        self.trot = PlannedTrot(robot, self.gait, params.foot_frame)
        self.vmc = VirtualSpringDamper(params.gains)
        self.legs = self.trot.legs
        self.z_des = self.gait.nominal_com_height
        self.stance_feet = np.ones(4, dtype=bool)
        self.config = record(VMC_CONFIG)
        self.state = record(VMC_STATE)
        c, s = self.config[0], self.state[0]
        c["legs"][:] = self.trot.kernel_legs
        c["gains"][:] = self.vmc.kernel_gains
        lo, hi = cfg.estimator.stance_window
        co = params.contact
        tp = c["params"]
        tp[VmcTick.on_force], tp[VmcTick.off_force] = co.on_force, co.off_force
        tp[VmcTick.late_swing] = LATE_SWING
        tp[VmcTick.trusted_lo], tp[VmcTick.trusted_hi] = lo, hi
        tp[VmcTick.z_des] = self.z_des
        tp[VmcTick.force_feet_planned] = 1.0 if params.force_feet == "planned" else 0.0
        tp[VmcTick.desired_speed_planned] = 1.0 if params.desired_speed == "planned" else 0.0
        tp[VmcTick.acceleration_mass] = params.acceleration_feedforward * robot.total_mass
        tp[VmcTick.measured_attitude] = 1.0 if params.foot_frame == "measured-attitude" else 0.0
        self.contacts = ContactDetector(params.contact)
        self.contacts.state = s["contact"]  # the tick's, updated in place
        self.last_wrench = s["wrench"]  # the latest tick's (overwritten by the next)
        self.reset(np.zeros(3))

    def reset(self, p0: np.ndarray) -> None:
        self.state[0] = 0
        self.contacts.reset()
        self.stance_feet[:] = True

    def step(self, obs: Observation, estimate: BodyState | None) -> JointCommand:
        if estimate is None:
            raise ParameterError("estimate", None, "paper-vmc acts on a body state estimate")
        t = float(obs.t)
        sched = self.gait.schedule_into(t, self.schedule)
        cmd = np.empty((3, 4, 3))
        paper_vmc_tick(
            sched.planned_stance, sched.values, self.config, self.state, obs.readings, t,
            estimate.packed, cmd, self.stance_feet,
        )  # fmt: skip
        return JointCommand(cmd[0], cmd[1], cmd[2])

    def log_values(self) -> list[float]:
        W = self.last_wrench
        return [float(W[3]), float(W[4]), float(W[5])]

    def statistics(self) -> dict[str, Any]:
        s = self.state[0]
        ticks = int(s["ticks"])
        return {"mean_force_feet": int(s["force_ticks"]) / ticks if ticks else None}


register_controller(
    "paper-vmc",
    PaperVmcParams,
    PaperVmcController,
    "the paper's virtual spring-damper (eq. 40) on the planned trot, shared by J^T",
)
