"""``balance``: quadvmc's balance controller, beyond the paper.

Per tick:

1. **State** from the robot's own sensors (IMU + leg odometry over the feet that
   the foot sensors say are on the ground), or the true state for studies.
2. **Contact-driven leg phases**: a leg lifts off when the clock ends its stance;
   a swinging foot that the sensor finds on the ground after ``early_touchdown`` of
   its swing lands early; one still in the air at the end of its swing keeps
   reaching down until it touches.
3. **Desired body wrench** in the heading frame: weight compensation plus
   spring-dampers on the forward speed (toward the commanded walking speed), the
   lateral position (saturated) and velocity, the height, and roll, pitch, yaw.
4. **Force distribution** over the feet in contact by a QP with friction
   pyramids (:mod:`quadvmc.controllers.force_qp`); tau = -J_v^T R^T f.
5. **Compliant stance, stiff swing**: stance joints get low servo gains around
   the point where the foot touched down, plus the QP's torques; swing joints
   track the swing trajectory with the model's stiff gains.
6. **Foot placement** at hip + v_cmd T_st / 2 + k (v - v_cmd), k = sqrt(h / g) by
   default, clipped, fore-aft and lateral in the heading frame; the lateral
   command steers back toward the path (drift correction).

Each part can be switched off (``BalanceParams.use_*``) for an ablation; switched
off, it falls back to what ``none`` / ``paper-vmc`` do in its place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quadvmc.controllers.common import (
    STATE_CHANNELS,
    ContactDetector,
    ContactParams,
    StateSource,
    foot_force_torques,
)
from quadvmc.controllers.force_qp import ForceDistributionQP, ForceQpParams, fallback_forces
from quadvmc.controllers.registry import ControllerConfig, register_controller
from quadvmc.errors import FootUnreachable, ParameterError, check_nonnegative, check_positive
from quadvmc.gait import GaitParams, TrotGait
from quadvmc.interface import JointCommand, Observation, heading
from quadvmc.kinematics import LegKinematics
from quadvmc.params import LEG_NAMES, RobotParams

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class BodyGains:
    """Spring-damper gains of the desired body wrench, as accelerations.

    The force is the robot's mass times, the moment the composite inertia times,
    these accelerations; the errors are taken in the heading frame.

    Attributes:
        kd_x: Forward speed gain [1/s] (toward the commanded speed).
        kp_x: Forward position gain [1/s^2] toward the integral of the commanded
            speed (keeps the distance walked on plan).
        max_x_error: Saturation of the forward position error [m].
        kp_y: Lateral position stiffness [1/s^2], with three or four feet down.
        kd_y: Lateral velocity damping [1/s], with three or four feet down.
        two_foot_lateral_scale: Share [0, 1] of the lateral terms on two feet.
            0 by default: on two diagonal feet a sideways force comes with a roll
            moment about the support line, so asking for one costs attitude
            (measured: the roll width doubles); foot placement and its path
            command hold the lateral position while trotting.
        max_y_error: Saturation of the lateral position error [m].
        kp_z: Height stiffness [1/s^2].
        kd_z: Vertical damping [1/s].
        kp_rp: Roll and pitch stiffness [1/s^2].
        kd_rp: Roll and pitch damping [1/s].
        kp_yaw: Yaw stiffness [1/s^2].
        kd_yaw: Yaw damping [1/s].
        max_attitude_error: Saturation of roll, pitch and yaw errors [rad].
    """

    kd_x: float = 15.0
    kp_x: float = 10.0
    max_x_error: float = 0.1
    kp_y: float = 30.0
    kd_y: float = 10.0
    two_foot_lateral_scale: float = 0.0
    max_y_error: float = 0.1
    kp_z: float = 600.0
    kd_z: float = 70.0
    kp_rp: float = 600.0
    kd_rp: float = 50.0
    kp_yaw: float = 100.0
    kd_yaw: float = 20.0
    max_attitude_error: float = 0.3

    def __post_init__(self) -> None:
        for f in self.__dataclass_fields__:
            check_nonnegative(f"gains.{f}", getattr(self, f))


ABLATION_SWITCHES: tuple[str, ...] = (
    "use_attitude",
    "use_qp",
    "use_compliant_stance",
    "use_contact_events",
    "use_foot_placement",
    "use_drift_correction",
)
"""The parts of ``balance`` that :class:`BalanceParams` can switch off, for an ablation."""


@dataclass(frozen=True)
class BalanceParams:
    """Settings of ``balance`` (module docstring).

    Attributes:
        gains: Body wrench gains.
        qp: Force QP settings (its force weights apply on two feet).
        many_feet_force_weights: The QP's force weights with three or four feet
            down, where the feet can make a moment without a sideways force: with
            the two-foot weights the standing robot slid sideways under 0.001 rad
            of IMU attitude noise (0.9 m in 2 s).
        contact: Foot-sensor contact thresholds.
        stance_kp: Stance joint stiffness [N m/rad] (compliant).
        stance_kd: Stance joint damping [N m s/rad].
        swing_kp: Swing joint stiffness [N m/rad] (the stiff servo of ``none``).
        swing_kd: Swing joint damping [N m s/rad].
        early_touchdown: Swing progress [0, 1] after which a sensed contact lands the foot.
        max_liftoff_delay: Longest time [s] a stance foot waits past its planned
            lift-off for the other pair to touch down.
        odometry_settle_time: Time [s] after touchdown before leg odometry trusts a
            foot to be still (it slides and bounces as it lands).
        touchdown_depth: The swing aims this far [m] below the ground, so the foot
            lands with some speed and load inside the swing instead of at its end.
        reach_down_speed: Speed [m/s] at which a late foot keeps reaching down.
        reach_down_max: Furthest [m] a late foot reaches below the planned touchdown.
        placement_gain: k [s] of the velocity feedback; None: sqrt(h / g).
        placement_clip: Largest offset [m] (fore-aft, lateral) of the feedback term.
        path_gain: Lateral speed command per lateral error [1/s] (drift correction).
        max_path_speed: Saturation of that command [m/s].
        inertia: Body inertia diag [kg m^2] for the moment; None: the robot's
            composite inertia at the nominal stance.
        use_attitude: Roll, pitch and yaw spring-dampers in the wrench.
        use_qp: Distribute by the QP; off: :func:`fallback_forces` (equal split).
        use_compliant_stance: Low stance gains; off: the model's stiff gains.
        use_contact_events: Touchdown/lift-off from contact; off: the clock only.
        use_foot_placement: Velocity feedback in the foot placement; off: v_cmd T_st/2 only.
        use_drift_correction: Lateral position and yaw feedback; off: neither
            the lateral position spring nor the yaw spring, nor the path speed command.
    """

    gains: BodyGains = field(default_factory=BodyGains)
    qp: ForceQpParams = field(default_factory=ForceQpParams)
    many_feet_force_weights: tuple[float, float, float] = (100.0, 100.0, 100.0)
    contact: ContactParams = field(default_factory=ContactParams)
    stance_kp: float = 400.0
    stance_kd: float = 10.0
    swing_kp: float = 2000.0
    swing_kd: float = 40.0
    early_touchdown: float = 0.8
    max_liftoff_delay: float = 0.1
    odometry_settle_time: float = 0.05
    touchdown_depth: float = 0.005
    reach_down_speed: float = 1.0
    reach_down_max: float = 0.06
    placement_gain: float | None = None
    placement_clip: tuple[float, float] = (0.3, 0.4)
    path_gain: float = 0.5
    max_path_speed: float = 0.2
    inertia: tuple[float, float, float] | None = None
    use_attitude: bool = True
    use_qp: bool = True
    use_compliant_stance: bool = True
    use_contact_events: bool = True
    use_foot_placement: bool = True
    use_drift_correction: bool = True

    def __post_init__(self) -> None:
        for name in (
            "stance_kp",
            "stance_kd",
            "swing_kp",
            "swing_kd",
            "touchdown_depth",
            "odometry_settle_time",
            "max_liftoff_delay",
            "reach_down_speed",
            "reach_down_max",
        ):
            check_nonnegative(name, getattr(self, name))
        if self.placement_gain is not None:
            check_nonnegative("placement_gain", self.placement_gain)
        if not 0.0 <= self.early_touchdown <= 1.0:
            raise ParameterError("early_touchdown", self.early_touchdown, "expected 0 ... 1")
        if len(self.placement_clip) != 2:
            raise ParameterError("placement_clip", self.placement_clip, "expected (x, y) [m]")
        object.__setattr__(self, "placement_clip", tuple(float(v) for v in self.placement_clip))
        for v in self.placement_clip:
            check_nonnegative("placement_clip", v)
        check_nonnegative("path_gain", self.path_gain)
        check_nonnegative("max_path_speed", self.max_path_speed)
        if len(self.many_feet_force_weights) != 3:
            raise ParameterError(
                "many_feet_force_weights", self.many_feet_force_weights, "expected three"
            )
        object.__setattr__(
            self, "many_feet_force_weights", tuple(float(v) for v in self.many_feet_force_weights)
        )
        for v in self.many_feet_force_weights:
            check_nonnegative("many_feet_force_weights", v)
        if self.inertia is not None:
            if len(self.inertia) != 3:
                raise ParameterError("inertia", self.inertia, "expected three moments")
            object.__setattr__(self, "inertia", tuple(float(v) for v in self.inertia))
            for v in self.inertia:
                check_positive("inertia", v)
        for name in ABLATION_SWITCHES:
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(name, getattr(self, name), "expected true or false")


def composite_inertia(robot: RobotParams, stance_height: float) -> tuple[float, float, float]:
    """Diagonal of the whole robot's inertia [kg m^2] about the trunk CoM, legs
    straight below the hips at the stance height (links as point masses at their
    segment midpoints plus their own moments; a controller's estimate)."""
    I = np.array(robot.trunk.inertia, dtype=float)
    for leg in LEG_NAMES:
        hx, hy, hz = robot.hip_position(leg).tolist()
        S = stance_height
        l1 = robot.l1
        seg = (
            (robot.hip_link, hz - l1 / 2),
            (robot.thigh, hz - l1 - (S - l1) / 4),
            (robot.calf, hz - l1 - 3 * (S - l1) / 4),
        )
        for link, z in seg:
            m = link.mass
            I += np.array(link.inertia) + m * np.array(
                (hy * hy + z * z, hx * hx + z * z, hx * hx + hy * hy)
            )
    return float(I[0]), float(I[1]), float(I[2])


STANCE, SWING = 0, 1

MIN_SWING = 0.6
"""Shortest swing, as a fraction of the planned swing time (after a delayed lift-off)."""

REACH_SHRINK = (1.0, 0.99, 0.98, 0.96, 0.94, 0.92, 0.9, 0.85, 0.8)
"""Factors toward the hip tried for a target out of the leg's reach."""


class BalanceController:
    """The balance controller of the module docstring."""

    log_channels: tuple[str, ...] = (
        *STATE_CHANNELS,
        "body_fx",
        "body_fy",
        "body_fz",
        "body_mx",
        "body_my",
        "body_mz",
        "contact_RF",
        "contact_LF",
        "contact_LH",
        "contact_RH",
        "qp_fallback",
    )

    def __init__(
        self, robot: RobotParams, gait: GaitParams, params: BalanceParams, cfg: ControllerConfig
    ) -> None:
        self.name = cfg.name
        self.robot = robot
        self.params = params
        self.gait = TrotGait(gait, robot)
        self.legs = [LegKinematics(robot, n) for n in LEG_NAMES]
        self.state = StateSource(robot, cfg.state_source, cfg.estimator)
        self.contacts = ContactDetector(params.contact)
        self.qp = ForceDistributionQP(params.qp)
        self._S_many = np.array((*params.qp.moment_weights, *params.many_feet_force_weights))
        self.mass = robot.total_mass
        self.g = cfg.estimator.gravity
        self.inertia = (
            params.inertia
            if params.inertia is not None
            else composite_inertia(robot, gait.stance_height)
        )
        self.z_des = self.gait.nominal_com_height
        self.T_sw = gait.swing_time
        self.T_st = gait.stance_time
        self.H = gait.lift_height
        self.k_place = (
            params.placement_gain
            if params.placement_gain is not None
            else math.sqrt(self.z_des / self.g)
        )
        self.hips = [tuple(robot.hip_position(n).tolist()) for n in LEG_NAMES]
        self.foot_radius = robot.foot_radius
        n = len(LEG_NAMES)
        self.kp = np.empty((n, 3))
        self.kd = np.empty((n, 3))
        self._reset_legs()
        self.last_wrench = np.zeros(6)
        self.last_fallback = 0.0
        self._early = 0
        self._late = 0
        self._delayed = 0
        self._unreachable = 0

    # ------------------------------------------------------------------ state
    def _reset_legs(self) -> None:
        self.phase = [STANCE] * 4
        self.planned_prev = [True] * 4
        self.lift_due: list[float | None] = [None] * 4
        self.swing_time = [self.T_sw] * 4
        self.x_cmd = 0.0
        self._t_prev = 0.0
        self.t_event = [0.0] * 4
        self.anchor_w: list[tuple[float, float, float] | None] = [None] * 4
        self.lift_s: list[tuple[float, float, float]] = [(0.0, 0.0, 0.0)] * 4
        self.q_prev: np.ndarray | None = None

    def reset(self, p0: np.ndarray) -> None:
        self.state.reset(p0)
        self.contacts.reset()
        self.qp.reset()
        self._reset_legs()
        self.x_cmd = float(p0[0])  # the forward position the commanded speed integrates from
        self.last_wrench = np.zeros(6)
        self._early = self._late = self._delayed = self._unreachable = 0

    # ------------------------------------------------------------------- tick
    def step(self, obs: Observation) -> JointCommand:
        p = self.params
        t = obs.t
        q = obs.q
        contact = self.contacts.update(obs.foot_force)
        planned = self.gait.in_stance(t).tolist()
        qq = q.tolist()
        fk = [leg.pj_scalar(*qq[i]) for i, leg in enumerate(self.legs)]
        # 1. leg phases: lift-off from the clock; touchdown from contact (or clock)
        was = self.planned_prev
        self.planned_prev = planned
        for i in range(4):
            if self.phase[i] == STANCE and was[i] and not planned[i]:
                self.lift_due[i] = t  # the clock ends this stance
        for i in range(4):
            # lift-off when the clock ends the planned stance (an early touchdown
            # stays down until then), but, with contact events, not while fewer
            # than two other feet are on the ground (a late touchdown), for at
            # most max_liftoff_delay
            due = self.lift_due[i]
            if self.phase[i] == STANCE and due is not None:
                # the feet that stay: on the ground and not about to lift off
                others = sum(
                    1
                    for j in range(4)
                    if j != i
                    and self.phase[j] == STANCE
                    and contact[j]
                    and self.lift_due[j] is None
                )
                if not p.use_contact_events or others >= 2 or t - due >= p.max_liftoff_delay:
                    self._delayed += int(t > due)
                    self.lift_due[i] = None
                else:
                    continue
                self.phase[i] = SWING
                self.t_event[i] = t
                # a delayed lift-off swings faster, to land on the clock
                self.swing_time[i] = max(MIN_SWING * self.T_sw, self.T_sw - (t - due))
                self.anchor_w[i] = None
                self.lift_s[i] = (fk[i][0], fk[i][1], fk[i][2])
            elif self.phase[i] == SWING:
                r = (t - self.t_event[i]) / self.swing_time[i]
                if p.use_contact_events:
                    if contact[i] and r >= p.early_touchdown:
                        self.phase[i] = STANCE
                        self._early += int(r < 1.0)
                        self._late += int(r > 1.0)
                        self.t_event[i] = t
                elif planned[i]:
                    self.phase[i] = STANCE
                    self.t_event[i] = t
        stance = [self.phase[i] == STANCE for i in range(4)]
        # feet that carry force: in stance and touching (the clock alone when off)
        loaded = [stance[i] and (contact[i] or not p.use_contact_events) for i in range(4)]
        # leg odometry trusts a loaded foot once it has settled after touchdown
        settle = p.odometry_settle_time
        still = [loaded[i] and (t - self.t_event[i] >= settle or t < settle) for i in range(4)]
        state = self.state.update(obs, still)
        R = state.R
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = R.ravel().tolist()
        px, py, pz = state.p.tolist()
        # foot positions relative to the CoM in world axes
        r_w = np.empty((4, 3))
        for i in range(4):
            fx, fy, fz = fk[i][:3]
            r_w[i] = (
                r00 * fx + r01 * fy + r02 * fz,
                r10 * fx + r11 * fy + r12 * fz,
                r20 * fx + r21 * fy + r22 * fz,
            )
        yaw = heading(R)
        cy, sy = math.cos(yaw), math.sin(yaw)
        vx, vy, vz = state.v.tolist()
        v_fwd, v_lat = cy * vx + sy * vy, -sy * vx + cy * vy
        v_cmd = self.gait.commanded_speed(t)
        y_lat = -sy * px + cy * py  # the path is the x axis of {w}
        v_lat_cmd = 0.0
        if p.use_drift_correction:
            v_lat_cmd = max(-p.max_path_speed, min(p.max_path_speed, -p.path_gain * y_lat))

        # 2. desired wrench (heading frame), then world axes
        G = p.gains
        m = self.mass
        dt = t - self._t_prev if self.q_prev is not None else 0.0
        self.x_cmd += v_cmd * dt
        x_fwd = cy * px + sy * py
        e_x = max(-G.max_x_error, min(G.max_x_error, self.x_cmd - x_fwd))
        a_x = G.kd_x * (v_cmd - v_fwd) + G.kp_x * e_x
        e_y = max(-G.max_y_error, min(G.max_y_error, -y_lat)) if p.use_drift_correction else 0.0
        # on two diagonal feet a sideways force comes with a roll moment about the
        # support line: the lateral terms act (scaled) only there
        n_loaded = sum(loaded)
        lat = 1.0 if n_loaded >= 3 else G.two_foot_lateral_scale
        a_y = lat * (G.kp_y * e_y + G.kd_y * (0.0 - v_lat))
        a_z = G.kp_z * (self.z_des - pz) + G.kd_z * (0.0 - vz) + self.g
        f_h = (m * a_x, m * a_y, m * a_z)
        F_w = (cy * f_h[0] - sy * f_h[1], sy * f_h[0] + cy * f_h[1], f_h[2])
        M_w = (0.0, 0.0, 0.0)
        if p.use_attitude:
            roll, pitch, _ = state.rpy
            wx_s, wy_s, wz_s = state.omega.tolist()
            w_w = (
                r00 * wx_s + r01 * wy_s + r02 * wz_s,
                r10 * wx_s + r11 * wy_s + r12 * wz_s,
                r20 * wx_s + r21 * wy_s + r22 * wz_s,
            )
            w_h = (cy * w_w[0] + sy * w_w[1], -sy * w_w[0] + cy * w_w[1], w_w[2])
            lim = G.max_attitude_error
            e_r = max(-lim, min(lim, -roll))
            e_p = max(-lim, min(lim, -pitch))
            e_yaw = max(-lim, min(lim, -yaw)) if p.use_drift_correction else 0.0
            kd_yaw_rate = G.kd_yaw * (0.0 - w_h[2])
            Ix, Iy, Iz = self.inertia
            m_h = (
                Ix * (G.kp_rp * e_r - G.kd_rp * w_h[0]),
                Iy * (G.kp_rp * e_p - G.kd_rp * w_h[1]),
                Iz * (G.kp_yaw * e_yaw + kd_yaw_rate),
            )
            M_w = (cy * m_h[0] - sy * m_h[1], sy * m_h[0] + cy * m_h[1], m_h[2])
        wrench = np.array((*M_w, *F_w))
        self.last_wrench = wrench

        # 3. force distribution
        loaded_a = np.array(loaded)
        if p.use_qp:
            f = self.qp.solve(
                r_w, loaded_a, wrench, weights=self._S_many if n_loaded >= 3 else None
            )
            self.last_fallback = 1.0 if self.qp.last_status == "fallback" else 0.0
        else:
            q_ = p.qp
            f = fallback_forces(np.array(F_w), loaded_a, q_.mu, q_.fz_min, q_.fz_max)
            self.last_fallback = 0.0

        # 4. set-points, gains and torques per leg
        q_des = np.empty((4, 3))
        tau = np.zeros((4, 3))
        kp_sw, kd_sw = p.swing_kp, p.swing_kd
        kp_st = p.stance_kp if p.use_compliant_stance else kp_sw
        kd_st = p.stance_kd if p.use_compliant_stance else kd_sw
        for i in range(4):
            f_leg = fk[i]
            if stance[i]:
                if self.anchor_w[i] is None:
                    rx, ry, rz = r_w[i].tolist()
                    self.anchor_w[i] = (px + rx, py + ry, pz + rz)
                ax, ay, az = self.anchor_w[i]  # type: ignore[misc]
                dx, dy, dz = ax - px, ay - py, az - pz
                target = (
                    r00 * dx + r10 * dy + r20 * dz,
                    r01 * dx + r11 * dy + r21 * dz,
                    r02 * dx + r12 * dy + r22 * dz,
                )
                self.kp[i] = kp_st
                self.kd[i] = kd_st
                if loaded[i]:
                    fx, fy, fz = f[i].tolist()
                    # the force in {s}: R^T f
                    gx = r00 * fx + r10 * fy + r20 * fz
                    gy = r01 * fx + r11 * fy + r21 * fz
                    gz = r02 * fx + r12 * fy + r22 * fz
                    tau[i] = foot_force_torques(f_leg[3:], gx, gy, gz)
            else:
                target = self._swing_target(i, t, R, pz, (v_fwd, v_lat), (v_cmd, v_lat_cmd), yaw)
                self.kp[i] = kp_sw
                self.kd[i] = kd_sw
            q_des[i] = self._reachable_ik(i, target, qq[i])
        if self.q_prev is None:
            qd_des = np.zeros((4, 3))
        else:
            qd_des = (q_des - self.q_prev) / max(1e-6, t - self._t_prev)
            for i in range(4):
                if stance[i]:
                    qd_des[i] = 0.0
        self.q_prev = q_des
        self._t_prev = t
        return JointCommand(q_des, qd_des, tau, self.kp.copy(), self.kd.copy())

    def _swing_target(
        self,
        i: int,
        t: float,
        R: np.ndarray,
        z_body: float,
        v: tuple[float, float],
        v_cmd: tuple[float, float],
        yaw: float,
    ) -> tuple[float, float, float]:
        """Swing foot target (3,) in {s}: compound cycloid from lift-off to the placement."""
        p = self.params
        T_i = self.swing_time[i]
        r = (t - self.t_event[i]) / T_i
        hx, hy, hz = self.hips[i]
        # placement in the heading frame, relative to the hip
        off_x = v_cmd[0] * self.T_st / 2.0
        off_y = v_cmd[1] * self.T_st / 2.0
        if p.use_foot_placement:
            cx, cyl = p.placement_clip
            k = self.k_place
            off_x += max(-cx, min(cx, k * (v[0] - v_cmd[0])))
            off_y += max(-cyl, min(cyl, k * (v[1] - v_cmd[1])))
        # hip position in world axes relative to the CoM, then the touchdown point
        h_w = R @ np.array((hx, hy, hz))
        cy, sy = math.cos(yaw), math.sin(yaw)
        reach = 0.0
        if r > 1.0:
            reach = min(p.reach_down_max, p.reach_down_speed * (r - 1.0) * T_i)
        td_w = np.array(
            (
                h_w[0] + cy * off_x - sy * off_y,
                h_w[1] + sy * off_x + cy * off_y,
                self.foot_radius - z_body - p.touchdown_depth - reach,
            )
        )
        td_s = R.T @ td_w
        lx, ly, lz = self.lift_s[i]
        rr = min(1.0, max(0.0, r))
        c = rr - math.sin(_TWO_PI * rr) / _TWO_PI  # eq. (42)'s x profile, 0 -> 1
        # eq. (42)-(43)'s lift profile, 0 -> 1 -> 0
        if rr <= 0.5:
            lift = 2.0 * (rr - math.sin(2.0 * _TWO_PI * rr) / (2.0 * _TWO_PI))
        else:
            lift = 2.0 * (1.0 - rr + math.sin(2.0 * _TWO_PI * rr) / (2.0 * _TWO_PI))
        tx, ty, tz = td_s.tolist()
        return (lx + (tx - lx) * c, ly + (ty - ly) * c, lz + (tz - lz) * c + self.H * lift)

    def _reachable_ik(
        self, i: int, target: tuple[float, float, float], q_now: list[float]
    ) -> tuple[float, float, float]:
        """IK of a target; one out of reach is pulled toward the hip until it is
        reachable (a large placement near the workspace's edge), so the foot still
        goes toward it instead of freezing in the air."""
        leg = self.legs[i]
        hx, hy, hz = self.hips[i]
        tx, ty, tz = target
        for s in REACH_SHRINK:
            try:
                return leg.ik_scalar(hx + s * (tx - hx), hy + s * (ty - hy), hz + s * (tz - hz))
            except FootUnreachable:
                self._unreachable += int(s == 1.0)
        prev = self.q_prev[i] if self.q_prev is not None else q_now
        return (float(prev[0]), float(prev[1]), float(prev[2]))

    def log_values(self) -> list[float]:
        W = self.last_wrench
        c = [float(self.phase[i] == STANCE) for i in range(4)]
        return [
            *self.state.log_values(),
            float(W[3]),
            float(W[4]),
            float(W[5]),
            float(W[0]),
            float(W[1]),
            float(W[2]),
            *c,
            self.last_fallback,
        ]

    def statistics(self) -> dict[str, Any]:
        return {
            "qp_solves": self.qp.solves,
            "qp_fallbacks": self.qp.fallbacks,
            "early_touchdowns": self._early,
            "late_touchdowns": self._late,
            "delayed_liftoffs": self._delayed,
            "unreachable_targets": self._unreachable,
        }


register_controller(
    "balance",
    BalanceParams,
    BalanceController,
    "body wrench with attitude terms, friction-cone force QP, compliant stance, "
    "contact events, foot placement and drift correction",
)
