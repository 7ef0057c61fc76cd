"""Controllers: joint position control of the planned trot, and the paper's
virtual spring-damping model (section 3.3, eq. 35-41).

A controller is a plain object: :meth:`TrotController.step` takes an
:class:`~quadvmc.estimation.Observation` and returns a :class:`JointCommand`
(servo set-points and feedforward torques). It never sees the simulator.

The hydraulic robot is position controlled (section 1): each joint's servo
applies ``kp (q_des - q) + kd (qd_des - qd) + tau_ff``, clipped at the torque
limit. ``none`` sends tau_ff = 0 (the paper's "before optimization");
``paper-vmc`` adds the stance legs' share of the virtual wrench.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from quadvmc.errors import FootUnreachable, ParameterError, check_nonnegative
from quadvmc.estimation import BodyState, EstimatorParams, LegOdometryEstimator, Observation
from quadvmc.gait import GaitParams, TrotGait, homogeneous_transform, world_to_body
from quadvmc.kinematics import LegKinematics
from quadvmc.params import LEG_NAMES, RobotParams

CONTROLLERS: tuple[str, ...] = ("none", "paper-vmc")
"""Names accepted by :func:`make_controller`."""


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
            check_nonnegative(f"vmc.{name}", getattr(self, name))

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
                raise ParameterError(f"vmc.{name}", v, "expected a finite number")
        if abs(math.tan(theta_z)) < 1e-9:
            raise ParameterError(
                "vmc.theta_z", theta_z, "tan(theta_z) = 0: the damping term of f_z divides by it"
            )
        return cls(
            kd_x=abs(math.cos(theta_x)) * k_cdh,
            kd_y=abs(math.sin(theta_x)) * k_cdh,
            kp_z=abs(math.cos(theta_z)) * k_cph,
            kd_z=abs(math.sin(theta_x) / math.tan(theta_z)) * k_cdh,
            max_force=max_force,
        )


FOOT_FRAMES = ("planned", "measured-attitude")


@dataclass(frozen=True)
class ControllerParams:
    """Settings of :class:`TrotController`.

    Attributes:
        name: "none" or "paper-vmc".
        vmc: Virtual spring-damper gains (used by paper-vmc).
        foot_frame: How planned feet in the walking frame {h} become targets in
            {s} (eq. 45-47): "planned" uses the planned body pose (level, at
            the planned height), so p_s = p_h and the position servos hold the
            body's attitude through the legs; "measured-attitude" uses the
            measured roll and pitch, p_s = R_ws^T p_h, so the feet stay level
            in the world and attitude errors are not resisted by the servos.
        state_source: "estimator" (IMU + leg odometry) or "ground-truth".
        estimator: Estimator settings.
    """

    name: str = "none"
    vmc: VmcGains = field(default_factory=VmcGains)
    foot_frame: str = "planned"
    state_source: str = "estimator"
    estimator: EstimatorParams = field(default_factory=EstimatorParams)

    def __post_init__(self) -> None:
        if self.name not in CONTROLLERS:
            raise ParameterError("controller.name", self.name, f"expected one of {CONTROLLERS}")
        if self.foot_frame not in FOOT_FRAMES:
            raise ParameterError(
                "controller.foot_frame", self.foot_frame, f"expected one of {FOOT_FRAMES}"
            )
        if self.state_source not in ("estimator", "ground-truth"):
            raise ParameterError(
                "controller.state_source",
                self.state_source,
                "expected 'estimator' or 'ground-truth'",
            )


@dataclass
class JointCommand:
    """Joint servo set-points and feedforward torques, (4, 3) each, legs in LEG_NAMES order.

    Attributes:
        q_des: Desired joint angles [rad].
        qd_des: Desired joint velocities [rad/s].
        tau_ff: Feedforward torques [N m] added to the servo's PD output.
    """

    q_des: np.ndarray
    qd_des: np.ndarray
    tau_ff: np.ndarray

    def joint_torques(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        kp: float,
        kd: float,
        torque_limits: tuple[float, float, float],
    ) -> np.ndarray:
        """The joint torques (4, 3) [N m] the position servos apply for this command.

        tau = clip(kp (q_des - q) + kd (qd_des - qd) + tau_ff, -limit, limit): the
        hydraulic joint servo in position mode (the simulator runs the same law).

        Args:
            q: Joint angles (4, 3) [rad].
            qd: Joint velocities (4, 3) [rad/s].
            kp: Servo stiffness [N m/rad].
            kd: Servo damping [N m s/rad].
            torque_limits: Limits [N m] of hip, thigh, calf.
        """
        lim = np.asarray(torque_limits, dtype=float)
        tau = kp * (self.q_des - q) + kd * (self.qd_des - qd) + self.tau_ff
        return np.clip(tau, -lim, lim)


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

    def wrench(self, v: np.ndarray, z: float, v_des: np.ndarray, z_des: float) -> np.ndarray:
        """Control wrench F_control = [m; f] (6,) on the body, in the world frame (eq. 40).

        Args:
            v: CoM velocity (3,) [m/s] in {w}.
            z: CoM height [m].
            v_des: Desired CoM velocity (3,) [m/s].
            z_des: Desired CoM height [m].
        """
        g = self.gains
        lim = g.max_force
        vx, vy, vz = v.tolist()
        vdx, vdy, vdz = v_des.tolist()
        fx = -g.kd_x * (vx - vdx)
        fy = -g.kd_y * (vy - vdy)
        dz = z - z_des
        fz = -g.kp_z * dz - g.kd_z * (vz - vdz)
        fx = lim if fx > lim else (-lim if fx < -lim else fx)
        fy = lim if fy > lim else (-lim if fy < -lim else fy)
        fz = lim if fz > lim else (-lim if fz < -lim else fz)
        # m = r x f with r = (0, 0, dz)
        return np.array((-dz * fy, dz * fx, 0.0, fx, fy, fz))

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
        flags = stance.tolist() if isinstance(stance, np.ndarray) else list(stance)
        n = sum(1 for f in flags if f)
        if n == 0:
            return np.zeros((4, 3))
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = R_ws.ravel().tolist()
        inv_n = 1.0 / n
        mx, my, mz, fxw, fyw, fzw = (v * inv_n for v in F_w.tolist())
        # the wrench in {s}: R^T [m; f]
        m0 = r00 * mx + r10 * my + r20 * mz
        m1 = r01 * mx + r11 * my + r21 * mz
        m2 = r02 * mx + r12 * my + r22 * mz
        fx = r00 * fxw + r10 * fyw + r20 * fzw
        fy = r01 * fxw + r11 * fyw + r21 * fzw
        fz = r02 * fxw + r12 * fyw + r22 * fzw
        qq = q.tolist() if isinstance(q, np.ndarray) else np.asarray(q, dtype=float).tolist()
        out: list[float] = []
        for i, leg in enumerate(legs):
            if not flags[i]:
                out += (0.0, 0.0, 0.0)
                continue
            t1, t2, t3 = qq[i]
            _, _, _, j00, j01, j02, j10, j11, j12, j20, j21, j22 = leg._pj_scalar(t1, t2, t3)
            c1, s1 = math.cos(t1), math.sin(t1)
            # angular Jacobian in {s}: hip (-m, 0, 0); thigh, calf R_x(-m t1)(0, -iota, 0)
            m_w2 = -leg.iota * c1 * m1 + leg.iota * leg.m * s1 * m2
            out += (
                -(j00 * fx + j10 * fy + j20 * fz) + leg.m * m0,
                -(j01 * fx + j11 * fy + j21 * fz) - m_w2,
                -(j02 * fx + j12 * fy + j22 * fz) - m_w2,
            )
        return np.array(out).reshape(4, 3)


class TrotController:
    """Trot gait tracking by joint position control, optionally with the virtual
    spring-damper (see the module docstring).

    Args:
        robot: Robot parameters.
        gait: Gait parameters.
        params: Controller settings.
    """

    def __init__(
        self, robot: RobotParams, gait: GaitParams, params: ControllerParams | None = None
    ) -> None:
        self.robot = robot
        self.params = params if params is not None else ControllerParams()
        self.name = self.params.name
        self.gait = TrotGait(gait, robot)
        self.legs = [LegKinematics(robot, n) for n in LEG_NAMES]
        self.vmc = VirtualSpringDamper(self.params.vmc) if self.name == "paper-vmc" else None
        self.estimator = LegOdometryEstimator(robot, self.params.estimator)
        self.z_des = self.gait.nominal_com_height
        self._q_prev: np.ndarray | None = None
        self._t_prev = 0.0
        self.last_state: BodyState | None = None
        self.last_wrench = np.zeros(6)

    def reset(self, p0: np.ndarray | None = None) -> None:
        """Forget the previous tick (call before a new run)."""
        self.estimator = LegOdometryEstimator(self.robot, self.params.estimator, p0)
        self._q_prev = None
        self.last_state = None
        self.last_wrench = np.zeros(6)

    def needs_state(self) -> bool:
        """Whether the body state is used (to skip the estimator otherwise)."""
        return self.vmc is not None or self.params.foot_frame == "measured-attitude"

    def _trusted_stance(self, t: float, stance: np.ndarray) -> np.ndarray:
        """Stance feet trusted for leg odometry: not too close to touch-down or lift-off."""
        if t < self.gait.gait.stand_time:
            return stance
        lo, hi = self.params.estimator.stance_window
        u = (self.gait.phase(t) % 0.5) / 0.5
        if lo <= u <= hi:
            return stance
        return np.zeros(4, dtype=bool)

    def body_state(self, obs: Observation, stance: np.ndarray) -> BodyState:
        """The body state the controller acts on: estimated, or ground truth if configured."""
        est = self.estimator.update(obs, stance)
        if self.params.state_source == "ground-truth":
            if obs.truth is None:
                raise ParameterError(
                    "observation.truth",
                    None,
                    "state_source 'ground-truth' needs a ground-truth state",
                )
            return obs.truth
        return est

    def step(self, obs: Observation) -> JointCommand:
        """One control tick: observation in, servo set-points and feedforward torques out."""
        t = obs.t
        p_h, _, _ = self.gait.foot_targets(t)
        stance = self.gait.in_stance(t)
        state = (
            self.body_state(obs, self._trusted_stance(t, stance)) if self.needs_state() else None
        )
        self.last_state = state
        if state is not None and self.params.foot_frame == "measured-attitude":
            roll, pitch, _ = state.rpy
            cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
            # eq. (45)-(47): the planned body pose with the measured roll and pitch,
            # R = Ry(pitch) Rx(roll), at the planned CoM (the origin of {h})
            R = np.array(((cp, sp * sr, sp * cr), (0.0, cr, -sr), (-sp, cp * sr, cp * cr)))
            p_s = world_to_body(homogeneous_transform(R, np.zeros(3)), p_h)
        else:
            p_s = p_h
        targets = p_s.tolist()
        rows: list[tuple[float, float, float]] = []
        for i, leg in enumerate(self.legs):
            try:
                rows.append(leg._ik_scalar(*targets[i]))
            except FootUnreachable:
                # keep the last reachable set-point rather than stopping the robot
                prev = self._q_prev[i] if self._q_prev is not None else obs.q[i]
                rows.append(tuple(prev.tolist()))
        q_des = np.array(rows)
        dt = t - self._t_prev
        if self._q_prev is None or dt <= 0:
            qd_des = np.zeros((4, 3))
        else:
            qd_des = (q_des - self._q_prev) / dt
        self._q_prev = q_des
        self._t_prev = t
        if self.vmc is not None and state is not None:
            # Errors in the heading frame (the body's x and y axes projected on the
            # ground, section 4.3): the plan walks along the body's own heading.
            R = state.R
            yaw = math.atan2(float(R[1, 0]), float(R[0, 0]))
            cy, sy = math.cos(yaw), math.sin(yaw)
            vx, vy, vz = state.v.tolist()
            v_h = np.array((cy * vx + sy * vy, -sy * vx + cy * vy, vz))
            v_des = np.array((self.gait.body_velocity(t), 0.0, 0.0))
            F_h = self.vmc.wrench(v_h, float(state.p[2]), v_des, self.z_des)
            m0, m1, m2, f0, f1, f2 = F_h.tolist()
            F = np.array(
                (cy * m0 - sy * m1, sy * m0 + cy * m1, m2, cy * f0 - sy * f1, sy * f0 + cy * f1, f2)
            )
            self.last_wrench = F
            tau = self.vmc.leg_torques(F, R, self.legs, obs.q, stance)
        else:
            tau = np.zeros((4, 3))
        return JointCommand(q_des, qd_des, tau)


def make_controller(
    name: str, robot: RobotParams, gait: GaitParams, params: ControllerParams | None = None
) -> TrotController:
    """A controller by name ("none" or "paper-vmc"), other settings from params."""
    if name not in CONTROLLERS:
        raise ParameterError("controller", name, f"expected one of {CONTROLLERS}")
    base = params if params is not None else ControllerParams()
    return TrotController(robot, gait, dataclasses.replace(base, name=name))
