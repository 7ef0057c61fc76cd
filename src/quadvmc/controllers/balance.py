"""``balance``: quadvmc's balance controller, beyond the paper.

Per tick:

1. **State**: the estimate the run loop gives (IMU + leg odometry over the feet
   this controller found loaded and settled the tick before, ``stance_feet``), or the
   true state for studies.
2. **Contact-driven leg phases**: a leg lifts off when the clock ends its stance;
   a swinging foot that the sensor finds on the ground after ``early_touchdown`` of
   its swing lands early; one still in the air at the end of its swing keeps
   reaching down until it touches, and so does one that bounces off the ground
   as it lands (its touchdown is undone).
3. **Desired body wrench** in the heading frame: weight compensation plus
   spring-dampers on the forward speed (toward the commanded speed), the forward
   and lateral position on the path the command integrates (saturated), the
   lateral velocity (toward the commanded one), the height, roll, pitch, and the
   heading toward the plan's (the yaw rate's integral), the yaw rate toward the
   commanded one.
4. **Force distribution** over the feet in contact by a QP with friction
   pyramids (:mod:`quadvmc.controllers.force_qp`); tau = -J_v^T R^T f.
5. **Compliant stance, stiff swing**: stance joints get low servo gains around
   the point where the foot touched down, plus the QP's torques; swing joints
   track the swing trajectory with the model's stiff gains.
6. **Foot placement** at hip + v_cmd T_st / 2 + k (v - v_cmd), k = sqrt(h / g) by
   default, clipped, fore-aft and lateral in the heading frame, plus the turning
   terms (the hip's rotation over half a stance, and the centripetal offset
   -(h / g) v_cmd omega_cmd); the lateral command (the commanded lateral speed)
   steers back toward the path (drift correction), and the lateral
   placement also answers the lateral error, with a softer speed gain (position
   placement).

Each part can be switched off (``BalanceParams.use_*``) for an ablation; switched
off, it falls back to what ``none`` / ``paper-vmc`` do in its place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quadvmc.controllers.common import (
    ContactDetector,
    ContactParams,
    Field,
    contact_update_into,
    foot_force_torques,
    record,
)
from quadvmc.controllers.force_qp import (
    FALLBACK,
    ForceDistributionQP,
    ForceQpParams,
    Qp,
    fallback_forces_into,
    qp_finish,
    qp_prepare,
)
from quadvmc.controllers.registry import ControllerConfig, register_controller
from quadvmc.errors import ParameterError, check_nonnegative, check_positive
from quadvmc.gait import Gait, GaitSchedule, cycloid, cycloid_lift, schedule_views
from quadvmc.interface import (
    BodyState,
    JointCommand,
    Observation,
    heading,
    matrix_rpy,
    split_readings,
    split_state,
)
from quadvmc.jit import index_names, kernel
from quadvmc.model.kinematics import LEG_PARAM_SIZE, LegKinematics, leg_ik, leg_pj
from quadvmc.model.params import LEG_NAMES, RobotParams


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


GAIN_FIELDS: tuple[str, ...] = (
    "kd_x",
    "kp_x",
    "max_x_error",
    "kp_y",
    "kd_y",
    "max_y_error",
    "kp_z",
    "kd_z",
    "kp_rp",
    "kd_rp",
    "kp_yaw",
    "kd_yaw",
    "max_attitude_error",
)
"""The gains :func:`body_wrench` takes, in its order (the rest are used outside it)."""

Gain = index_names("Gain", GAIN_FIELDS)
"""Positions of :data:`GAIN_FIELDS` in the gains array of :func:`body_wrench`."""

Setpoint = index_names(
    "Setpoint",
    (
        "v_cmd", "x_cmd", "z_des", "g", "mass", "path_gain", "max_path_speed",
        "vy_cmd", "yaw_rate_cmd", "y_cmd", "yaw_ref",
    ),
)  # fmt: skip
"""The set-point array of :func:`body_wrench`: commanded forward speed [m/s], the
path's x [m] in {w}, desired height [m], gravity [m/s^2], mass [kg], path gain [1/s],
its largest lateral speed [m/s], the commanded lateral speed [m/s] and yaw rate
[rad/s], the path's y [m] in {w} and the heading reference [rad]."""

Placement = index_names(
    "Placement",
    (
        "T_st", "k", "clip_x", "clip_y", "use_feedback", "foot_radius", "touchdown_depth",
        "use_position", "lateral_position_gain", "lateral_position_clip",
        "lateral_speed_gain_change", "lateral_speed_change_clip", "turning_gain",
    ),
)  # fmt: skip
"""The foot placement array of :func:`foot_offsets`: stance time [s], gain k [s], the
fore-aft and lateral clips [m], the velocity feedback on (1/0), foot radius [m],
touchdown depth [m], the position placement on (1/0), its gain [m/m] and clip [m],
the lateral speed gain's change [s] and its clip [m], the share [-] of the turning
term's centripetal offset."""


ABLATION_SWITCHES: tuple[str, ...] = (
    "use_attitude",
    "use_qp",
    "use_compliant_stance",
    "use_contact_events",
    "use_foot_placement",
    "use_drift_correction",
    "use_position_placement",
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
            foot to be still (it slides and bounces as it lands). With contact
            events, a foot whose sensor loses the ground within this time of its
            touchdown bounced: it has carried nothing, so it is swinging again, late,
            and reaches down for the ground, once a step (held at the touchdown
            point, unloaded, it stayed off the ground: after a lateral push both feet
            of the catching step bounced and the old pair carried the robot alone).
        touchdown_depth: The swing aims this far [m] below the ground, so the foot
            lands with some speed and load inside the swing instead of at its end.
        reach_down_speed: Speed [m/s] at which a late foot keeps reaching down.
        reach_down_max: Furthest [m] a late foot reaches below the planned touchdown.
        placement_gain: k [s] of the velocity feedback; None: sqrt(h / g).
        placement_clip: Largest offset [m] (fore-aft, lateral) of the feedback term.
        path_gain: Lateral speed command per lateral error [1/s] (drift correction).
        max_path_speed: Saturation of that command [m/s].
        lateral_position_gain: Lateral placement per lateral error [m/m] (the
            placement term of ``use_position_placement``).
        lateral_position_clip: Saturation of that term [m].
        lateral_speed_gain_change: Added to k [s] on the measured lateral speed
            alone (``use_position_placement``): a softer lateral speed capture,
            which the position term lets the trot afford.
        lateral_speed_change_clip: Largest size [m] of that change's term: beyond it
            the term fades back to 0 at twice it, so that after a push (lateral
            speeds beyond 0.6-1.25 m/s) the capture is k's again (unbounded, 3 of the
            36 lateral pushes of 300-450 N of the quick suite fell).
        turning_gain: Share [-] of the centripetal offset -(h / g) v_x omega_cmd in
            the lateral placement while turning (the stance's mean lateral force
            then turns the body's velocity with the heading).
        inertia: Body inertia diag [kg m^2] for the moment; None: the robot's
            composite inertia at the nominal stance.
        use_attitude: Roll, pitch and yaw spring-dampers in the wrench.
        use_qp: Distribute by the QP; off: :func:`fallback_forces` (equal split).
        use_compliant_stance: Low stance gains; off: the model's stiff gains.
        use_contact_events: Touchdown/lift-off from contact; off: the clock only.
        use_foot_placement: Velocity feedback in the foot placement; off: v_cmd T_st/2 only.
        use_drift_correction: Lateral position and yaw feedback; off: neither
            the lateral position spring nor the yaw spring, nor the path speed command.
        use_position_placement: The lateral placement also answers the lateral
            error (``lateral_position_gain``, saturated) and its speed term is
            k + ``lateral_speed_gain_change``; off: v_cmd,y T_st / 2 + k (v - v_cmd,y).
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
    lateral_position_gain: float = 0.05
    lateral_position_clip: float = 0.005
    lateral_speed_gain_change: float = -0.04
    lateral_speed_change_clip: float = 0.025
    turning_gain: float = 1.0
    inertia: tuple[float, float, float] | None = None
    use_attitude: bool = True
    use_qp: bool = True
    use_compliant_stance: bool = True
    use_contact_events: bool = True
    use_foot_placement: bool = True
    use_drift_correction: bool = True
    use_position_placement: bool = True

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
        check_nonnegative("lateral_position_gain", self.lateral_position_gain)
        check_nonnegative("lateral_position_clip", self.lateral_position_clip)
        check_nonnegative("lateral_speed_change_clip", self.lateral_speed_change_clip)
        check_nonnegative("turning_gain", self.turning_gain)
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


@kernel
def body_wrench(
    R: np.ndarray,
    p: np.ndarray,
    v: np.ndarray,
    omega: np.ndarray,
    roll: float,
    pitch: float,
    fk: np.ndarray,
    G: np.ndarray,
    setpoint: np.ndarray,
    inertia: np.ndarray,
    lateral_share: float,
    use_drift_correction: bool,
    use_attitude: bool,
    r_w: np.ndarray,
    wrench: np.ndarray,
) -> tuple[float, float, float, float, float]:
    """Step 2 of the module docstring: the desired body wrench, in world axes.

    Args:
        R: Body orientation (3, 3); p, v: CoM position [m] and velocity [m/s] (3,);
            omega: angular velocity (3,) [rad/s] in {s}; roll, pitch [rad].
        fk: Per leg (4, 12) the foot position in {s} and its Jacobian (:func:`leg_pj`).
        G: The gains (:data:`Gain`).
        setpoint: The set-points (:data:`Setpoint`).
        inertia: Diagonal body inertia (3,) [kg m^2].
        lateral_share: Share of the lateral terms (1 on three or four feet).
        use_drift_correction, use_attitude: The switches of :class:`BalanceParams`.
        r_w: Output (4, 3): the feet relative to the CoM, world axes [m].
        wrench: Output (6,): [moment; force] [N m, N], world axes.

    The path is the point (x_cmd, y_cmd) in {w} that the commanded velocity,
    turned by the heading reference, integrates to; the position errors are the
    path's offset from the CoM in the heading frame, the heading error the
    reference's from the measured heading (wrapped to +/- pi).

    Returns:
        (yaw [rad], forward and lateral speed in the heading frame [m/s], the
        lateral speed command [m/s]: the commanded one plus the drift correction's,
        the CoM's lateral offset from the path [m], heading frame).
    """
    for i in range(4):
        for a in range(3):
            r_w[i, a] = R[a, 0] * fk[i, 0] + R[a, 1] * fk[i, 1] + R[a, 2] * fk[i, 2]
    yaw = heading(R)
    cy, sy = math.cos(yaw), math.sin(yaw)
    px, py, pz = p[0], p[1], p[2]
    vx, vy, vz = v[0], v[1], v[2]
    v_fwd, v_lat = cy * vx + sy * vy, -sy * vx + cy * vy
    v_cmd, z_des = setpoint[Setpoint.v_cmd], setpoint[Setpoint.z_des]
    g, m = setpoint[Setpoint.g], setpoint[Setpoint.mass]
    path_gain, max_path_speed = setpoint[Setpoint.path_gain], setpoint[Setpoint.max_path_speed]
    vy_cmd, w_cmd = setpoint[Setpoint.vy_cmd], setpoint[Setpoint.yaw_rate_cmd]
    dx, dy = px - setpoint[Setpoint.x_cmd], py - setpoint[Setpoint.y_cmd]
    x_fwd, y_lat = cy * dx + sy * dy, -sy * dx + cy * dy  # the CoM from the path
    v_lat_cmd = vy_cmd
    if use_drift_correction:
        v_lat_cmd += max(-max_path_speed, min(max_path_speed, -path_gain * y_lat))
    kd_x, kp_x, max_x = G[Gain.kd_x], G[Gain.kp_x], G[Gain.max_x_error]
    kp_y, kd_y, max_y = G[Gain.kp_y], G[Gain.kd_y], G[Gain.max_y_error]
    kp_z, kd_z, kp_rp, kd_rp = G[Gain.kp_z], G[Gain.kd_z], G[Gain.kp_rp], G[Gain.kd_rp]
    kp_yaw, kd_yaw, lim = G[Gain.kp_yaw], G[Gain.kd_yaw], G[Gain.max_attitude_error]
    e_x = max(-max_x, min(max_x, -x_fwd))
    a_x = kd_x * (v_cmd - v_fwd) + kp_x * e_x
    e_y = max(-max_y, min(max_y, -y_lat)) if use_drift_correction else 0.0
    a_y = lateral_share * (kp_y * e_y + kd_y * (vy_cmd - v_lat))
    a_z = kp_z * (z_des - pz) + kd_z * (0.0 - vz) + g
    fh0, fh1 = m * a_x, m * a_y
    wrench[3] = cy * fh0 - sy * fh1
    wrench[4] = sy * fh0 + cy * fh1
    wrench[5] = m * a_z
    wrench[0] = wrench[1] = wrench[2] = 0.0
    if use_attitude:
        wx_s, wy_s, wz_s = omega[0], omega[1], omega[2]
        w0 = R[0, 0] * wx_s + R[0, 1] * wy_s + R[0, 2] * wz_s
        w1 = R[1, 0] * wx_s + R[1, 1] * wy_s + R[1, 2] * wz_s
        w2 = R[2, 0] * wx_s + R[2, 1] * wy_s + R[2, 2] * wz_s
        wh0, wh1 = cy * w0 + sy * w1, -sy * w0 + cy * w1
        e_r = max(-lim, min(lim, -roll))
        e_p = max(-lim, min(lim, -pitch))
        d_yaw = setpoint[Setpoint.yaw_ref] - yaw
        d_yaw -= 2.0 * math.pi * math.floor((d_yaw + math.pi) / (2.0 * math.pi))
        e_yaw = max(-lim, min(lim, d_yaw)) if use_drift_correction else 0.0
        mh0 = inertia[0] * (kp_rp * e_r - kd_rp * wh0)
        mh1 = inertia[1] * (kp_rp * e_p - kd_rp * wh1)
        wrench[0] = cy * mh0 - sy * mh1
        wrench[1] = sy * mh0 + cy * mh1
        wrench[2] = inertia[2] * (kp_yaw * e_yaw + kd_yaw * (w_cmd - w2))
    return yaw, v_fwd, v_lat, v_lat_cmd, y_lat


@kernel
def swing_target(
    R: np.ndarray,
    hip: np.ndarray,
    z_body: float,
    r: float,
    lift: np.ndarray,
    offset: tuple[float, float],
    turn: float,
    yaw: float,
    drop: float,
    lift_height: float,
) -> tuple[float, float, float]:
    """Swing foot target in {s}: the compound cycloid of eq. (42)-(43) from the
    lift-off point to the placement.

    Args:
        R: Body orientation (3, 3); hip: the hip in {s} (3,) [m]; z_body: CoM height [m].
        r: Swing progress (may pass 1 for a late foot).
        lift: Lift-off point (3,) in {s} [m].
        offset: Placement (fore-aft, lateral) [m] from the hip, heading frame.
        turn: The hip's turn [rad] over half a stance, omega_cmd T_st / 2: the
            placement moves by turn z x (hip - CoM), the hip's own motion while turning.
        yaw: Heading [rad].
        drop: How far below the CoM [m] the touchdown point lies (negative z).
        lift_height: H [m].
    """
    hw0 = R[0, 0] * hip[0] + R[0, 1] * hip[1] + R[0, 2] * hip[2]
    hw1 = R[1, 0] * hip[0] + R[1, 1] * hip[1] + R[1, 2] * hip[2]
    cy, sy = math.cos(yaw), math.sin(yaw)
    td0 = hw0 + cy * offset[0] - sy * offset[1] - turn * hw1
    td1 = hw1 + sy * offset[0] + cy * offset[1] + turn * hw0
    td2 = drop
    tx = R[0, 0] * td0 + R[1, 0] * td1 + R[2, 0] * td2
    ty = R[0, 1] * td0 + R[1, 1] * td1 + R[2, 1] * td2
    tz = R[0, 2] * td0 + R[1, 2] * td1 + R[2, 2] * td2
    rr = min(1.0, max(0.0, r))
    c = cycloid(rr, 1.0)[0]  # eq. (42)'s fore-aft profile, 0 -> 1
    up = cycloid_lift(rr, 1.0, 1.0)[0]  # eq. (42)-(43)'s lift profile, 0 -> 1 -> 0
    lx, ly, lz = lift[0], lift[1], lift[2]
    return lx + (tx - lx) * c, ly + (ty - ly) * c, lz + (tz - lz) * c + lift_height * up


@kernel
def reachable_ik(
    P: np.ndarray, target: tuple[float, float, float], shrink: np.ndarray
) -> tuple[float, float, float, int]:
    """IK of a target (:func:`leg_ik`); one out of reach is pulled toward the hip by
    the factors ``shrink`` until it is reachable (a large placement near the
    workspace's edge), so the foot still goes toward it instead of freezing.

    Returns:
        (t1, t2, t3 [rad], k): k the index of the factor used; len(shrink) if none
        reached (the angles are then meaningless).
    """
    hx, hy, hz = P[0], P[1], P[2]
    tx, ty, tz = target
    for k in range(shrink.shape[0]):
        s = shrink[k]
        x, y, z = hx + s * (tx - hx), hy + s * (ty - hy), hz + s * (tz - hz)
        t1, t2, t3, _, reachable = leg_ik(P, x, y, z, False)
        if reachable:
            return t1, t2, t3, k
    return 0.0, 0.0, 0.0, shrink.shape[0]


@kernel
def leg_commands(
    P: np.ndarray,
    fk: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
    stance: np.ndarray,
    loaded: np.ndarray,
    f: np.ndarray,
    anchor: np.ndarray,
    has_anchor: np.ndarray,
    t: float,
    t_event: np.ndarray,
    swing_time: np.ndarray,
    lift: np.ndarray,
    offset: tuple[float, float],
    turn: float,
    yaw: float,
    drop: float,
    reach_down: tuple[float, float],
    lift_height: float,
    shrink: np.ndarray,
    q_prev: np.ndarray,
    dt: float,
    gains: tuple[float, float, float, float],
    q_des: np.ndarray,
    qd_des: np.ndarray,
    tau: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
) -> int:
    """Steps 4-5 of the module docstring for the four legs.

    A stance leg holds the point where it touched down (``anchor`` in world axes,
    set on the first stance tick, ``has_anchor``) and, loaded, gets
    tau = -J_v^T R^T f (:func:`foot_force_torques`); a swing leg follows
    :func:`swing_target`. Each target goes through :func:`reachable_ik`; one that
    cannot be reached keeps the last set-point ``q_prev``.

    Args:
        P: Legs' kernel parameters (4, LEG_PARAM_SIZE); fk: (4, 12) from :func:`leg_pj`.
        R, p: Body orientation (3, 3) and CoM position (3,) [m].
        stance, loaded: (4,) bool, the legs in stance and those carrying force.
        f: QP foot forces (4, 3) [N], world axes (ground on foot).
        anchor, has_anchor: (4, 3) [m] and (4,) bool, updated in place.
        t: Time [s]; t_event, swing_time: (4,) each swing's start and duration [s].
        lift: Lift-off points (4, 3) in {s}.
        offset, turn, yaw, lift_height: See :func:`swing_target`.
        drop: The touchdown point's height below the CoM [m] (negative) on time;
            a late foot reaches further down, at ``reach_down`` = (speed [m/s],
            furthest [m]).
        shrink: Reach factors (:func:`reachable_ik`).
        q_prev: Last set-points (4, 3) [rad]; dt: time since them [s] (0: none).
        gains: Servo (kp, kd) of stance legs, then of swing legs [N m/rad, N m s/rad].
        q_des, qd_des, tau: Outputs (4, 3) [rad, rad/s, N m]; stance rates are zero.
        kp, kd: Outputs (4, 3), the servo gains per joint.

    Returns:
        The number of targets that were out of reach as asked.
    """
    unreachable = 0
    px, py, pz = p[0], p[1], p[2]
    for i in range(4):
        tau[i, 0] = tau[i, 1] = tau[i, 2] = 0.0
        g_p, g_d = (gains[0], gains[1]) if stance[i] else (gains[2], gains[3])
        kp[i, 0] = kp[i, 1] = kp[i, 2] = g_p
        kd[i, 0] = kd[i, 1] = kd[i, 2] = g_d
        if stance[i]:
            if not has_anchor[i]:
                for a in range(3):
                    r_a = R[a, 0] * fk[i, 0] + R[a, 1] * fk[i, 1] + R[a, 2] * fk[i, 2]
                    anchor[i, a] = p[a] + r_a
                has_anchor[i] = True
            dx, dy, dz = anchor[i, 0] - px, anchor[i, 1] - py, anchor[i, 2] - pz
            target = (
                R[0, 0] * dx + R[1, 0] * dy + R[2, 0] * dz,
                R[0, 1] * dx + R[1, 1] * dy + R[2, 1] * dz,
                R[0, 2] * dx + R[1, 2] * dy + R[2, 2] * dz,
            )
            if loaded[i]:
                fx, fy, fz = f[i, 0], f[i, 1], f[i, 2]
                # the force in {s}: R^T f
                gx = R[0, 0] * fx + R[1, 0] * fy + R[2, 0] * fz
                gy = R[0, 1] * fx + R[1, 1] * fy + R[2, 1] * fz
                gz = R[0, 2] * fx + R[1, 2] * fy + R[2, 2] * fz
                tau[i, 0], tau[i, 1], tau[i, 2] = foot_force_torques(fk[i, 3:], gx, gy, gz)
        else:
            has_anchor[i] = False
            T_i = swing_time[i]
            r = (t - t_event[i]) / T_i
            reach = min(reach_down[1], reach_down[0] * (r - 1.0) * T_i) if r > 1.0 else 0.0
            target = swing_target(
                R, P[i, 0:3], pz, r, lift[i], offset, turn, yaw, drop - reach, lift_height
            )
        t1, t2, t3, k = reachable_ik(P[i], target, shrink)
        if k > 0:
            unreachable += 1
        if k == shrink.shape[0]:
            t1, t2, t3 = q_prev[i, 0], q_prev[i, 1], q_prev[i, 2]
        q_des[i, 0], q_des[i, 1], q_des[i, 2] = t1, t2, t3
        for a in range(3):
            if stance[i] or dt <= 0.0:
                qd_des[i, a] = 0.0
            else:
                qd_des[i, a] = (q_des[i, a] - q_prev[i, a]) / max(1e-6, dt)
    return unreachable


@kernel
def legs_pj(P: np.ndarray, q: np.ndarray, out: np.ndarray) -> None:
    """:func:`leg_pj` of the four legs (P (4, LEG_PARAM_SIZE), q (4, 3)) into out (4, 12)."""
    for i in range(4):
        v = leg_pj(P[i], q[i, 0], q[i, 1], q[i, 2])
        for k in range(12):
            out[i, k] = v[k]


STANCE, SWING = 0, 1

MIN_SWING = 0.6
"""Shortest swing, as a fraction of the planned swing time (after a delayed lift-off)."""

REACH_SHRINK = (1.0, 0.99, 0.98, 0.96, 0.94, 0.92, 0.9, 0.85, 0.8)
"""Factors toward the hip tried for a target out of the leg's reach."""


@kernel
def leg_phases(
    t: float,
    planned: np.ndarray,
    contact: np.ndarray,
    fk: np.ndarray,
    phase: np.ndarray,
    planned_prev: np.ndarray,
    lift_due: np.ndarray,
    t_event: np.ndarray,
    swing_time: np.ndarray,
    lift: np.ndarray,
    bounced: np.ndarray,
    use_contact_events: bool,
    timing: tuple[float, float, float, float],
    stance: np.ndarray,
    loaded: np.ndarray,
    still: np.ndarray,
) -> tuple[int, int, int]:
    """Step 1 of the module docstring: the legs' phases, in place.

    A leg lifts off when the clock ends its planned stance (an early touchdown stays
    down until then) but, with contact events, not while fewer than two other feet
    are on the ground and staying (a late touchdown), for at most
    ``max_liftoff_delay``; a delayed lift-off swings faster, to land on the clock.
    A swinging foot that touches after ``early_touchdown`` of its swing lands
    (with contact events; else the clock lands it). With contact events, a foot that
    loses contact within ``odometry_settle_time`` of its touchdown bounced: it is in
    swing again, at its end (late: it reaches down until it touches; the touchdown
    that follows is counted as late, the bounced one was counted too). A foot
    bounces once a step: its next landing is kept until its lift-off (a sensor that
    flickers, slipping or noisy, would otherwise undo touchdown after touchdown).

    Args:
        t: Time [s]; planned: (4,) bool, the clock's stance.
        contact: (4,) 1.0 for a foot the sensors find on the ground, else 0.0
            (:attr:`ContactDetector.state`).
        fk: (4, 12) from :func:`leg_pj` (the lift-off points).
        phase: (4,) int, STANCE or SWING; planned_prev: (4,) bool, last tick's clock;
            lift_due: (4,) the time the clock ended the stance (NaN: not due);
            t_event: (4,) [s] last touchdown or lift-off; swing_time: (4,) [s];
            lift: (4, 3) lift-off points in {s}; bounced: (4,) bool, the foot's
            landing was undone this step. All updated.
        use_contact_events: :class:`BalanceParams` switch.
        timing: (T_sw [s], max_liftoff_delay [s], early_touchdown [-],
            odometry_settle_time [s]).
        stance, loaded, still: Outputs (4,) bool: in stance; carrying force (in
            stance and touching, or the clock alone without contact events); trusted
            by leg odometry (loaded and settled since touchdown).

    Returns:
        (delayed lift-offs, early touchdowns, late touchdowns) of this tick.
    """
    T_sw, max_delay, early_td, settle = timing
    delayed = early = late = 0
    for i in range(4):
        if phase[i] == STANCE and planned_prev[i] and not planned[i]:
            lift_due[i] = t  # the clock ends this stance
        planned_prev[i] = planned[i]
    for i in range(4):
        due = lift_due[i]
        if phase[i] == STANCE and not math.isnan(due):
            # the feet that stay: on the ground and not about to lift off
            others = 0
            for j in range(4):
                if j != i and phase[j] == STANCE and contact[j] != 0.0 and math.isnan(lift_due[j]):
                    others += 1
            if not use_contact_events or others >= 2 or t - due >= max_delay:
                delayed += t > due
                lift_due[i] = math.nan
            else:
                continue
            phase[i] = SWING
            bounced[i] = False
            t_event[i] = t
            swing_time[i] = max(MIN_SWING * T_sw, T_sw - (t - due))
            for a in range(3):
                lift[i, a] = fk[i, a]
        elif phase[i] == STANCE and use_contact_events and contact[i] == 0.0:
            if not bounced[i] and t - t_event[i] < settle <= t:
                # it bounced off as it landed: still swinging, at its end (late)
                phase[i] = SWING
                bounced[i] = True
                t_event[i] = t - swing_time[i]
        elif phase[i] == SWING:
            r = (t - t_event[i]) / swing_time[i]
            if use_contact_events:
                if contact[i] != 0.0 and r >= early_td:
                    phase[i] = STANCE
                    early += r < 1.0
                    late += r > 1.0
                    t_event[i] = t
            elif planned[i]:
                phase[i] = STANCE
                t_event[i] = t
    for i in range(4):
        stance[i] = phase[i] == STANCE
        loaded[i] = stance[i] and (contact[i] != 0.0 or not use_contact_events)
        still[i] = loaded[i] and (t - t_event[i] >= settle or t < settle)
    return delayed, early, late


@kernel
def foot_offsets(
    placement: np.ndarray, p: np.ndarray, yaw: float, speeds: np.ndarray
) -> tuple[float, float]:
    """Step 4's foot placement: the touchdown's (fore-aft, lateral) offset [m] from
    the hip, heading frame: v_cmd T_st / 2 + k (v - v_cmd), each feedback term
    clipped, and laterally the turning term -c v_cmd omega_cmd (c: ``turning_gain``
    [s^2]; the mean lateral force of the stance turns the velocity with the heading,
    v x omega of Raibert-style placement); with the position placement
    (``use_position`` 1) the lateral one adds
    ``lateral_speed_gain_change`` times v_y (up to its clip, then fading back to 0 at
    twice the clip) and ``lateral_position_gain`` times the lateral error y
    (saturated), then is clipped again.

    Args:
        placement: As :func:`balance_commands`.
        p: CoM position (3,) [m], world axes; yaw: heading [rad].
        speeds: (v_cmd, v_fwd, v_lat, v_lat_cmd [m/s], the CoM's lateral offset from
            the path [m], omega_cmd [rad/s]) (:data:`SPEEDS`).
    """
    v_cmd, v_fwd, v_lat, v_lat_cmd = speeds[0], speeds[1], speeds[2], speeds[3]
    y_lat, w_cmd = speeds[4], speeds[5]
    T_st, k = placement[Placement.T_st], placement[Placement.k]
    off_x, off_y = v_cmd * T_st / 2.0, v_lat_cmd * T_st / 2.0
    off_y -= placement[Placement.turning_gain] * v_cmd * w_cmd
    if placement[Placement.use_feedback] != 0.0:
        cx, cyl = placement[Placement.clip_x], placement[Placement.clip_y]
        off_x += max(-cx, min(cx, k * (v_fwd - v_cmd)))
        off_y += max(-cyl, min(cyl, k * (v_lat - v_lat_cmd)))
        if placement[Placement.use_position] != 0.0:
            lim = placement[Placement.lateral_position_clip]
            dy = max(-lim, min(lim, placement[Placement.lateral_position_gain] * y_lat))
            # the softer speed capture for the trot's own sway only: up to lim_v it
            # is the gain's, then it fades back to 0 at 2 lim_v (a push: k's capture)
            lim_v = placement[Placement.lateral_speed_change_clip]
            dv = placement[Placement.lateral_speed_gain_change] * v_lat
            if abs(dv) > lim_v:
                dv = math.copysign(max(0.0, 2.0 * lim_v - abs(dv)), dv)
            off_y = max(-cyl, min(cyl, off_y + dy + dv))
    return off_x, off_y


@kernel
def balance_commands(
    P: np.ndarray, fk: np.ndarray, R: np.ndarray, p: np.ndarray, stance: np.ndarray,
    loaded: np.ndarray, anchor: np.ndarray, has_anchor: np.ndarray, t_event: np.ndarray,
    swing_time: np.ndarray, lift: np.ndarray, speeds: np.ndarray, placement: np.ndarray,
    reach_down: tuple[float, float], lift_height: float, shrink: np.ndarray,
    gains: tuple[float, float, float, float], f: np.ndarray, t: float, yaw: float,
    q_prev: np.ndarray, dt: float, cmd: np.ndarray,
) -> int:  # fmt: skip
    """Step 4 of the module docstring: the foot placement offsets,
    then :func:`leg_commands` into ``cmd`` (5, 4, 3): q_des, qd_des, tau, kp, kd.

    The arguments that do not change from tick to tick come first.

    Args:
        speeds: As :func:`foot_offsets`.
        placement: The foot placement settings (:data:`Placement`).
        The rest: as :func:`leg_commands`.

    Returns:
        The number of targets that were out of reach as asked.
    """
    off_x, off_y = foot_offsets(placement, p, yaw, speeds)
    drop = placement[Placement.foot_radius] - p[2] - placement[Placement.touchdown_depth]
    turn = speeds[5] * placement[Placement.T_st] / 2.0
    return leg_commands(
        P, fk, R, p, stance, loaded, f, anchor, has_anchor, t, t_event, swing_time, lift,
        (off_x, off_y), turn, yaw, drop, reach_down, lift_height, shrink, q_prev, dt, gains,
        cmd[0], cmd[1], cmd[2], cmd[3], cmd[4],
    )  # fmt: skip


BALANCE_CONFIG: tuple[Field, ...] = (
    ("legs", np.float64, (4, LEG_PARAM_SIZE)),
    ("on_force", np.float64, ()),
    ("off_force", np.float64, ()),
    ("use_contact_events", np.bool_, ()),
    ("swing_time", np.float64, ()),
    ("max_liftoff_delay", np.float64, ()),
    ("early_touchdown", np.float64, ()),
    ("odometry_settle_time", np.float64, ()),
    ("gains", np.float64, (len(Gain),)),
    ("inertia", np.float64, (3,)),
    ("two_foot_lateral_scale", np.float64, ()),
    ("use_drift_correction", np.bool_, ()),
    ("use_attitude", np.bool_, ()),
    ("use_qp", np.bool_, ()),
    ("many_feet_weights", np.float64, (6,)),
    ("placement", np.float64, (len(Placement),)),
    ("reach_down_speed", np.float64, ()),
    ("reach_down_max", np.float64, ()),
    ("lift_height", np.float64, ()),
    ("shrink", np.float64, (len(REACH_SHRINK),)),
    ("stance_kp", np.float64, ()),
    ("stance_kd", np.float64, ()),
    ("swing_kp", np.float64, ()),
    ("swing_kd", np.float64, ()),
)
"""The constants of the balance tick (a :func:`record`): the legs' kernel parameters,
the contact thresholds [N], the contact events on, the leg phases' timing
(:func:`leg_phases`: T_sw [s], max lift-off delay [s], early touchdown [-], odometry
settle time [s]), the body wrench's gains (:data:`Gain`) and inertia [kg m^2], the
lateral share on two feet, the switches, the QP's row weights on three or four feet,
the foot placement (:data:`Placement`), the late foot's reach down (speed [m/s],
furthest [m]), the lift height H [m], the reach factors (:func:`reachable_ik`) and the
servo gains of stance and swing legs [N m/rad, N m s/rad]."""

BALANCE_STATE: tuple[Field, ...] = (
    ("contact", np.float64, (4,)),
    ("fk", np.float64, (4, 12)),
    ("phase", np.int64, (4,)),
    ("planned_prev", np.uint8, (4,)),
    ("lift_due", np.float64, (4,)),
    ("t_event", np.float64, (4,)),
    ("swing_time", np.float64, (4,)),
    ("lift", np.float64, (4, 3)),
    ("bounced", np.uint8, (4,)),
    ("stance", np.uint8, (4,)),
    ("loaded", np.uint8, (4,)),
    ("has_prev", np.uint8, ()),
    ("t_prev", np.float64, ()),
    ("x_cmd", np.float64, ()),
    ("setpoint", np.float64, (len(Setpoint),)),
    ("r_w", np.float64, (4, 3)),
    ("wrench", np.float64, (6,)),
    ("anchor", np.float64, (4, 3)),
    ("has_anchor", np.uint8, (4,)),
    ("y_cmd", np.float64, ()),
    ("speeds", np.float64, (6,)),
    ("f", np.float64, (4, 3)),
    ("q_prev", np.float64, (4, 3)),
    ("n_loaded", np.int64, ()),
    ("yaw", np.float64, ()),
    ("dt", np.float64, ()),
    ("fallback", np.float64, ()),
    ("delayed", np.int64, ()),
    ("early", np.int64, ()),
    ("late", np.int64, ()),
    ("unreachable", np.int64, ()),
)
"""The state of the balance tick (a :func:`record`): the contact state, the feet
(:func:`legs_pj`), the leg phases and their events (:func:`leg_phases`), the last tick
(``has_prev``, its time [s]) and the path (x_cmd, y_cmd) [m] in {w} the commanded
velocity integrates (turned by the heading reference), the set-points of
:func:`body_wrench` (:data:`Setpoint`), the feet relative to the CoM [m] and the
desired wrench [N m, N] in world axes, the stance anchors [m], the speeds and path
offset of :func:`foot_offsets`, the foot forces [N], the last set-points [rad],
this tick's loaded feet, heading [rad] and time step [s], the QP's fallback (1/0), and
the counts of delayed lift-offs, early and late touchdowns and unreachable targets."""


@kernel
def balance_before_qp(
    planned_stance: np.ndarray, values: np.ndarray, config: np.ndarray, state: np.ndarray,
    qp: np.ndarray, readings: np.ndarray, t: float, estimate: np.ndarray, still: np.ndarray,
) -> int:  # fmt: skip
    """Steps 1-3 of the module docstring up to the force QP: the contact state
    (:func:`contact_update_into`), the feet (:func:`legs_pj`), the leg phases
    (:func:`leg_phases`), the commanded speed and its integral, the desired wrench
    (:func:`body_wrench`), then the QP's problem over the loaded feet
    (:func:`~quadvmc.controllers.force_qp.qp_prepare`, the QP's row weights S on fewer
    than three feet, ``many_feet_weights`` on more) where the QP is used.

    Args:
        planned_stance, values: This tick's :class:`~quadvmc.gait.GaitSchedule`.
        config: The constants (:data:`BALANCE_CONFIG`).
        state: The state (:data:`BALANCE_STATE`), updated.
        qp: The QP's record (:data:`~quadvmc.controllers.force_qp.QP_DATA`).
        readings, t: The observation (:attr:`Observation.readings`) and its time [s].
        estimate: The body state estimate, packed (:attr:`BodyState.packed`).
        still: (4,) bool out: the loaded feet settled since touchdown (the estimator's
            stance feet of the next tick).

    Returns:
        The number of loaded feet.
    """
    c, s, d = config[0], state[0], qp[0]
    _, _, _, q, _, foot_force = split_readings(readings)
    p, v, omega, R = split_state(estimate)
    contact, fk, loaded = s["contact"], s["fk"], s["loaded"]
    contact_update_into(contact, foot_force, c["on_force"], c["off_force"])
    legs_pj(c["legs"], q, fk)
    timing = (c["swing_time"], c["max_liftoff_delay"], c["early_touchdown"],
              c["odometry_settle_time"])  # fmt: skip
    delayed, early, late = leg_phases(
        t, planned_stance, contact, fk, s["phase"], s["planned_prev"], s["lift_due"],
        s["t_event"], s["swing_time"], s["lift"], s["bounced"], c["use_contact_events"],
        timing, s["stance"], loaded, still,
    )  # fmt: skip
    s["delayed"] += delayed
    s["early"] += early
    s["late"] += late
    dt = t - s["t_prev"] if s["has_prev"] != 0 else 0.0
    _, _, _, _, body_ref, velocity, _ = schedule_views(values)
    v_cmd, vy_cmd, w_cmd = velocity[0], velocity[1], velocity[2]
    yaw_ref = body_ref[0, 2]  # the plan's heading, the yaw rate's integral
    c_ref, s_ref = math.cos(yaw_ref), math.sin(yaw_ref)
    s["x_cmd"] += (c_ref * v_cmd - s_ref * vy_cmd) * dt
    s["y_cmd"] += (s_ref * v_cmd + c_ref * vy_cmd) * dt
    setpoint = s["setpoint"]
    setpoint[Setpoint.v_cmd], setpoint[Setpoint.x_cmd] = v_cmd, s["x_cmd"]
    setpoint[Setpoint.vy_cmd], setpoint[Setpoint.y_cmd] = vy_cmd, s["y_cmd"]
    setpoint[Setpoint.yaw_rate_cmd], setpoint[Setpoint.yaw_ref] = w_cmd, yaw_ref
    n_loaded = 0
    for i in range(4):
        n_loaded += 1 if loaded[i] else 0
    roll, pitch, _ = matrix_rpy(R)
    r_w, wrench = s["r_w"], s["wrench"]
    yaw, v_fwd, v_lat, v_lat_cmd, y_lat = body_wrench(
        R, p, v, omega, roll, pitch, fk, c["gains"], setpoint, c["inertia"],
        # on two diagonal feet a sideways force comes with a roll moment about the
        # support line: the lateral terms act (scaled) only on more
        1.0 if n_loaded >= 3 else c["two_foot_lateral_scale"], c["use_drift_correction"],
        c["use_attitude"], r_w, wrench,
    )  # fmt: skip
    speeds = s["speeds"]
    speeds[0], speeds[1], speeds[2], speeds[3] = v_cmd, v_fwd, v_lat, v_lat_cmd
    speeds[4], speeds[5] = y_lat, w_cmd
    s["n_loaded"], s["yaw"], s["dt"] = n_loaded, yaw, dt
    if c["use_qp"] and n_loaded > 0:
        S = c["many_feet_weights"] if n_loaded >= 3 else d["S"]
        qp_prepare(r_w, loaded, n_loaded, S, wrench, d["f_prev"], d["buf"], d["params"])
    return n_loaded


@kernel
def balance_after_qp(
    flag: int, config: np.ndarray, state: np.ndarray, qp: np.ndarray, readings: np.ndarray,
    t: float, estimate: np.ndarray, cmd: np.ndarray,
) -> int:  # fmt: skip
    """A tick after the force QP: the foot forces (the QP's solution, checked,
    :func:`~quadvmc.controllers.force_qp.qp_finish`, with DAQP's exit ``flag``; without
    the QP, the fallback rule), then :func:`balance_commands` into ``cmd`` (5, 4, 3):
    q_des [rad], qd_des [rad/s], tau [N m], kp, kd.

    Args:
        flag: DAQP's exit flag.
        config, state, qp, readings, t, estimate: As :func:`balance_before_qp`.
        cmd: (5, 4, 3) out.

    Returns:
        The QP's status code (0 without the QP).
    """
    c, s, d = config[0], state[0], qp[0]
    n_loaded, loaded, wrench, f = s["n_loaded"], s["loaded"], s["wrench"], s["f"]
    params = d["params"]
    code = 0
    lo, hi = params[Qp.fz_min], params[Qp.fz_max]
    if c["use_qp"]:
        code = qp_finish(flag, n_loaded, loaded, wrench, d["buf"], d["counts"], params, lo, hi,
                         d["f_prev"], f)  # fmt: skip
    else:
        fallback_forces_into(wrench[3:], loaded, params[Qp.mu], lo, hi, f)
    p, _, _, R = split_state(estimate)
    # an unreachable target holds the last set-point (the measured angles first)
    q_prev = s["q_prev"]
    if s["has_prev"] == 0:
        q_prev[:, :] = split_readings(readings)[3]
    gains = (c["stance_kp"], c["stance_kd"], c["swing_kp"], c["swing_kd"])
    s["unreachable"] += balance_commands(
        c["legs"], s["fk"], R, p, s["stance"], loaded, s["anchor"], s["has_anchor"],
        s["t_event"], s["swing_time"], s["lift"], s["speeds"], c["placement"],
        (c["reach_down_speed"], c["reach_down_max"]), c["lift_height"], c["shrink"], gains, f,
        t, s["yaw"], q_prev, s["dt"], cmd,
    )  # fmt: skip
    q_prev[:, :] = cmd[0]
    s["has_prev"], s["t_prev"] = 1, t
    s["fallback"] = 1.0 if code == FALLBACK else 0.0
    return code


class BalanceController:
    """The balance controller of the module docstring."""

    log_channels: tuple[str, ...] = (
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
    estimator_name: str | None = "leg-odometry"

    def __init__(
        self, robot: RobotParams, gait: Gait, params: BalanceParams, cfg: ControllerConfig
    ) -> None:
        self.name = cfg.name
        self.robot = robot
        self.params = params
        self.gait = gait
        self.schedule = GaitSchedule()  # this tick's, written once a tick
        plan = gait.params  # swing and stance times, lift and stance height
        self.legs = [LegKinematics(robot, n) for n in LEG_NAMES]
        self.contacts = ContactDetector(params.contact)
        self.qp = ForceDistributionQP(params.qp)
        self.mass = robot.total_mass
        self.g = cfg.estimator.gravity
        self.inertia = (
            params.inertia
            if params.inertia is not None
            else composite_inertia(robot, plan.stance_height)
        )
        self.z_des = gait.nominal_com_height
        self.T_sw = plan.swing_time
        self.T_st = plan.stance_time
        self.H = plan.lift_height
        self.k_place = (
            params.placement_gain
            if params.placement_gain is not None
            else math.sqrt(self.z_des / self.g)
        )
        self.foot_radius = robot.foot_radius
        kp_sw, kd_sw = params.swing_kp, params.swing_kd
        compliant = params.use_compliant_stance
        self.config = record(BALANCE_CONFIG)
        c = self.config[0]
        c["legs"][:] = [leg.kernel_params for leg in self.legs]
        c["on_force"], c["off_force"] = params.contact.on_force, params.contact.off_force
        c["use_contact_events"] = params.use_contact_events
        c["swing_time"], c["max_liftoff_delay"] = self.T_sw, params.max_liftoff_delay
        c["early_touchdown"] = params.early_touchdown
        c["odometry_settle_time"] = params.odometry_settle_time
        c["gains"][:] = [getattr(params.gains, g.name) for g in Gain]
        c["inertia"][:] = self.inertia
        c["two_foot_lateral_scale"] = params.gains.two_foot_lateral_scale
        c["use_drift_correction"] = params.use_drift_correction
        c["use_attitude"], c["use_qp"] = params.use_attitude, params.use_qp
        c["many_feet_weights"][:] = (*params.qp.moment_weights, *params.many_feet_force_weights)
        pl = c["placement"]
        pl[Placement.T_st], pl[Placement.k] = self.T_st, self.k_place
        pl[Placement.clip_x], pl[Placement.clip_y] = params.placement_clip
        pl[Placement.use_feedback] = 1.0 if params.use_foot_placement else 0.0
        pl[Placement.foot_radius] = self.foot_radius
        pl[Placement.touchdown_depth] = params.touchdown_depth
        pl[Placement.use_position] = 1.0 if params.use_position_placement else 0.0
        pl[Placement.lateral_position_gain] = params.lateral_position_gain
        pl[Placement.lateral_position_clip] = params.lateral_position_clip
        pl[Placement.lateral_speed_gain_change] = params.lateral_speed_gain_change
        pl[Placement.lateral_speed_change_clip] = params.lateral_speed_change_clip
        pl[Placement.turning_gain] = params.turning_gain * self.z_des / self.g
        c["reach_down_speed"], c["reach_down_max"] = params.reach_down_speed, params.reach_down_max
        c["lift_height"] = self.H
        c["shrink"][:] = REACH_SHRINK
        c["stance_kp"] = params.stance_kp if compliant else kp_sw
        c["stance_kd"] = params.stance_kd if compliant else kd_sw
        c["swing_kp"], c["swing_kd"] = kp_sw, kd_sw
        self.state = record(BALANCE_STATE)
        s = self.state[0]
        # the state's fields by name, for the Python side (views: the tick writes them)
        self.phase = s["phase"]
        self.t_event, self.swing_time, self.lift_due = s["t_event"], s["swing_time"], s["lift_due"]
        self.contacts.state = s["contact"]
        self.last_wrench = s["wrench"]  # the latest tick's (overwritten by the next)
        # the loaded feet settled since touchdown: the estimator's stance feet of the
        # next tick (written by the tick)
        self.stance_feet = np.ones(4, dtype=bool)
        self.reset(np.zeros(3))

    @property
    def x_cmd(self) -> float:
        """The path's x [m] in {w} the commanded velocity has integrated to (the
        target of the forward and lateral position springs, with :attr:`y_cmd`)."""
        return float(self.state[0]["x_cmd"])

    @property
    def y_cmd(self) -> float:
        """The path's y [m] in {w} (:attr:`x_cmd`)."""
        return float(self.state[0]["y_cmd"])

    @property
    def last_fallback(self) -> float:
        """1.0 where the last tick's QP fell back to the fallback rule, else 0.0."""
        return float(self.state[0]["fallback"])

    def reset(self, p0: np.ndarray) -> None:
        s = self.state[0]
        self.state[0] = 0
        self.contacts.reset()
        self.qp.reset()
        self.stance_feet[:] = True
        s["phase"][:] = STANCE
        s["planned_prev"][:] = 1
        s["lift_due"][:] = math.nan  # NaN: no lift-off due
        s["swing_time"][:] = self.T_sw
        s["stance"][:] = s["loaded"][:] = 1
        sp = s["setpoint"]
        sp[Setpoint.z_des], sp[Setpoint.g], sp[Setpoint.mass] = self.z_des, self.g, self.mass
        sp[Setpoint.path_gain] = self.params.path_gain
        sp[Setpoint.max_path_speed] = self.params.max_path_speed
        # the path the commanded velocity integrates from
        s["x_cmd"], s["y_cmd"] = float(p0[0]), float(p0[1])

    # ------------------------------------------------------------------- tick
    def step(self, obs: Observation, estimate: BodyState | None) -> JointCommand:
        if estimate is None:
            raise ParameterError("estimate", None, "balance acts on a body state estimate")
        t = float(obs.t)
        sched = self.gait.schedule_into(t, self.schedule)
        packed, readings, qp = estimate.packed, obs.readings, self.qp
        n_loaded = balance_before_qp(
            sched.planned_stance, sched.values, self.config, self.state, qp.data, readings, t,
            packed, self.stance_feet,
        )  # fmt: skip
        use_qp = self.params.use_qp
        flag = qp.solve_prepared(n_loaded) if use_qp and n_loaded > 0 else 0
        cmd = np.empty((5, 4, 3))
        code = balance_after_qp(flag, self.config, self.state, qp.data, readings, t, packed, cmd)
        if use_qp:
            qp.finished(n_loaded, code)
        return JointCommand(cmd[0], cmd[1], cmd[2], cmd[3], cmd[4])

    def log_values(self) -> list[float]:
        W = self.last_wrench
        c = [float(self.phase[i] == STANCE) for i in range(4)]
        return [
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
        s = self.state[0]
        return {
            "qp_solves": self.qp.solves,
            "qp_fallbacks": self.qp.fallbacks,
            "early_touchdowns": int(s["early"]),
            "late_touchdowns": int(s["late"]),
            "delayed_liftoffs": int(s["delayed"]),
            "unreachable_targets": int(s["unreachable"]),
        }


register_controller(
    "balance",
    BalanceParams,
    BalanceController,
    "body wrench with attitude terms, friction-cone force QP, compliant stance, "
    "contact events, foot placement and drift correction",
)
