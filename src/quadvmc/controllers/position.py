"""``none``: joint position control of the planned trot (the paper's "before
optimization"). The servos track the planned feet through analytic IK.

Three options, on by default, beside plain position control (``docs/controllers.md``
says why):

* ``weight_feedforward``: each planned stance leg's joints get the torque that
  carries its share of the weight (tau = -J_v^T (0, 0, m g / n)), so the servo no
  longer needs a position error to hold the body up;
* ``acceleration_feedforward``: ... and the share of the force that gives the
  planned body its fore-aft acceleration (eq. 44's profile): tau = -J_v^T
  (s m a_x / n, 0, ...), s the option's value, so the servos no longer need a
  lag to push the body along the cycloid (on a grippy floor that lag's catch-up
  saturated the thigh motors);
* ``swing_to_ground``: the swing ends where the foot meets the ground, by the
  stance legs' measured compression (:meth:`PlannedTrot._swing_to_ground`).

All read only the joint encoders and the plan; no IMU, no estimator.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from quadvmc.controllers.common import (
    FOOT_FRAMES,
    SAG_LIMIT,
    Field,
    PlannedTrot,
    check_share,
    feet_in_level_body_into,
    legs_ik_or_hold,
    record,
    set_point_rates_into,
    stance_force_torques_into,
    swing_to_ground_into,
    trusted_stance_into,
)
from quadvmc.controllers.registry import ControllerConfig, register_controller
from quadvmc.errors import ParameterError
from quadvmc.gait import Gait, GaitSchedule, schedule_views
from quadvmc.interface import BodyState, JointCommand, Observation, split_readings, split_state
from quadvmc.jit import index_names, kernel
from quadvmc.model.kinematics import LEG_PARAM_SIZE
from quadvmc.model.params import RobotParams


@dataclass(frozen=True)
class PositionParams:
    """Settings of ``none``.

    Attributes:
        foot_frame: "planned" or "measured-attitude" (see :class:`PlannedTrot`);
            "measured-attitude" needs the body state, so the estimator runs.
        weight_feedforward: Stance legs carry their weight share by feedforward.
        acceleration_feedforward: Share s >= 0 of the robot's mass m whose planned
            fore-aft acceleration a_x (the gait schedule's ``body_ref``) the planned
            stance legs push by feedforward, s m a_x / n each; 0 turns it off. The
            default 0.6 is inside the range 0.5 ... 0.8 over which the robustness
            cases of ``docs/controllers.md`` walk; 1 (the whole mass) was worse.
        swing_to_ground: The swing ends where the foot meets the ground.
    """

    foot_frame: str = "planned"
    weight_feedforward: bool = True
    acceleration_feedforward: float = 0.6
    swing_to_ground: bool = True

    def __post_init__(self) -> None:
        for name in ("weight_feedforward", "swing_to_ground"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(name, getattr(self, name), "expected true or false")
        check_share("acceleration_feedforward", self.acceleration_feedforward)
        if self.foot_frame not in FOOT_FRAMES:
            raise ParameterError("foot_frame", self.foot_frame, f"expected one of {FOOT_FRAMES}")


PositionTick = index_names(
    "PositionTick",
    (
        "weight", "weight_feedforward", "swing_to_ground", "sag_limit", "acceleration_mass",
        "measured_attitude",
    ),
)  # fmt: skip
"""The settings array of :func:`position_tick`: weight [N], the weight feedforward on
(1/0), swing to ground on (1/0), the sag limit [m], the accelerated mass s m [kg] of
the acceleration feedforward (0: none), the foot frame "measured-attitude" (1/0)."""


POSITION_CONFIG: tuple[Field, ...] = (
    ("legs", np.float64, (4, LEG_PARAM_SIZE)),
    ("params", np.float64, (len(PositionTick),)),
)
"""The constants of :func:`position_tick` (a :func:`record`): the legs' kernel
parameters and the settings (:data:`PositionTick`)."""

POSITION_STATE: tuple[Field, ...] = (
    ("has_prev", np.uint8, ()),
    ("t_prev", np.float64, ()),
    ("q_prev", np.float64, (4, 3)),
)
"""The state of :func:`position_tick` (a :func:`record`): the last set-points [rad]
(``has_prev``) and their time [s]."""


@kernel
def position_tick(
    planned_stance: np.ndarray, values: np.ndarray, config: np.ndarray, state: np.ndarray,
    readings: np.ndarray, t: float, estimate: np.ndarray, cmd: np.ndarray,
) -> None:  # fmt: skip
    """One ``none`` tick: the planned feet (raised by the sag, :func:`swing_to_ground_into`;
    in the measured attitude's frame, :func:`feet_in_level_body_into`), their set-points
    by IK and the feedforward torques of the planned stance legs.

    Args:
        planned_stance, values: This tick's :class:`~quadvmc.gait.GaitSchedule`.
        config: The constants (:data:`POSITION_CONFIG`).
        state: The state (:data:`POSITION_STATE`), updated.
        readings: The observation's readings (:attr:`Observation.readings`): the
            measured joint angles.
        t: Time [s].
        estimate: The body state estimate, packed (:attr:`BodyState.packed`; its R is
            read in the foot frame "measured-attitude" only).
        cmd: (3, 4, 3) out: q_des [rad], qd_des [rad/s], tau_ff [N m].
    """
    c, s = config[0], state[0]
    legs, params = c["legs"], c["params"]
    q = split_readings(readings)[3]
    _, _, _, _, body_ref, _, feet = schedule_views(values)
    stance = planned_stance
    p_h = feet[0].copy()  # the schedule stays as the gait wrote it
    if params[PositionTick.swing_to_ground] != 0.0:
        swing_to_ground_into(p_h, stance, legs, q, params[PositionTick.sag_limit])
    if params[PositionTick.measured_attitude] != 0.0:
        feet_in_level_body_into(p_h.copy(), split_state(estimate)[3], p_h)
    # an unreachable foot holds the last set-point (the measured angles first)
    has_prev = s["has_prev"] != 0
    q_prev = s["q_prev"]
    if not has_prev:
        q_prev[:, :] = q
    q_des = cmd[0]
    legs_ik_or_hold(legs, p_h, q_prev, q_des)
    set_point_rates_into(q_des, q_prev, has_prev, t - s["t_prev"], cmd[1])
    s["q_prev"][:, :] = q_des
    s["has_prev"], s["t_prev"] = 1, t
    weight_ff = params[PositionTick.weight_feedforward] != 0.0
    s_m = params[PositionTick.acceleration_mass]
    if not weight_ff and s_m == 0.0:
        cmd[2, :, :] = 0.0
        return
    n = 0
    for i in range(4):
        n += 1 if stance[i] else 0
    # the ground pushes each stance foot up with its share of the weight and forward
    # with its share of the planned body acceleration's force
    f_up = params[PositionTick.weight] / n if weight_ff else 0.0
    f_x = s_m * body_ref[2, 0] / n if s_m != 0.0 else 0.0
    stance_force_torques_into(legs, q, stance, f_x, 0.0, f_up, cmd[2])


class PositionController:
    """Tracks the planned trot with the joint servos (default gains, the feedforward
    of :class:`PositionParams`)."""

    log_channels: tuple[str, ...] = ()

    def __init__(
        self, robot: RobotParams, gait: Gait, params: PositionParams, cfg: ControllerConfig
    ) -> None:
        self.name = cfg.name
        self.params = params
        self.gait = gait
        self.schedule = GaitSchedule()  # this tick's, written once a tick
        self.trot = PlannedTrot(robot, self.gait, params.foot_frame, params.swing_to_ground)
        self.weight = robot.total_mass * cfg.estimator.gravity
        measured = params.foot_frame == "measured-attitude"
        # only the measured attitude needs a body state
        self.estimator_name: str | None = "leg-odometry" if measured else None
        self.stance_feet = np.ones(4, dtype=bool)
        self._window = cfg.estimator.stance_window
        self._level = BodyState(np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3)).packed
        self.config = record(POSITION_CONFIG)
        self.state = record(POSITION_STATE)
        c = self.config[0]
        c["legs"][:] = self.trot.kernel_legs
        tp = c["params"]
        tp[PositionTick.weight] = self.weight
        tp[PositionTick.weight_feedforward] = 1.0 if params.weight_feedforward else 0.0
        tp[PositionTick.swing_to_ground] = 1.0 if params.swing_to_ground else 0.0
        tp[PositionTick.sag_limit] = SAG_LIMIT
        tp[PositionTick.acceleration_mass] = params.acceleration_feedforward * robot.total_mass
        tp[PositionTick.measured_attitude] = 1.0 if measured else 0.0

    def reset(self, p0: np.ndarray) -> None:
        self.state[0] = 0
        self.stance_feet[:] = True

    def step(self, obs: Observation, estimate: BodyState | None) -> JointCommand:
        t = float(obs.t)
        cmd = np.empty((3, 4, 3))
        sched = self.gait.schedule_into(t, self.schedule)
        position_tick(
            sched.planned_stance, sched.values, self.config, self.state, obs.readings, t,
            self._level if estimate is None else estimate.packed, cmd,
        )  # fmt: skip
        if self.estimator_name is not None:  # the estimator's feet of the next tick
            lo, hi = self._window
            trusted_stance_into(sched.planned_stance, sched.values, lo, hi, self.stance_feet)
        return JointCommand(cmd[0], cmd[1], cmd[2])

    def log_values(self) -> list[float]:
        return []

    def statistics(self) -> dict[str, Any]:
        return {}


register_controller(
    "none",
    PositionParams,
    PositionController,
    "joint position control of the planned trot (the paper's 'before optimization')",
)
