"""``none``: joint position control of the planned trot (the paper's "before
optimization"). The servos track the planned feet through analytic IK.

Two options, on by default, change what 0.1.0 did (``docs/controllers.md`` says why):

* ``weight_feedforward``: each planned stance leg's joints get the torque that
  carries its share of the weight (tau = -J_v^T (0, 0, m g / n)), so the servo no
  longer needs a position error to hold the body up (0.1.0's body stood 7 mm low);
* ``swing_to_ground``: the swing ends where the foot meets the ground, by the
  stance legs' measured compression (:meth:`PlannedTrot._swing_to_ground`).

Both read only the joint encoders; no IMU, no estimator.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from quadvmc.controllers.common import (
    FOOT_FRAMES,
    PlannedTrot,
    StateSource,
    stance_force_torques_into,
)
from quadvmc.controllers.registry import ControllerConfig, register_controller
from quadvmc.errors import ParameterError
from quadvmc.gait import GaitParams, TrotGait
from quadvmc.interface import JointCommand, Observation
from quadvmc.params import RobotParams


@dataclass(frozen=True)
class PositionParams:
    """Settings of ``none``.

    Attributes:
        foot_frame: "planned" or "measured-attitude" (see :class:`PlannedTrot`);
            "measured-attitude" needs the body state, so the estimator runs.
        weight_feedforward: Stance legs carry their weight share by feedforward.
        swing_to_ground: The swing ends where the foot meets the ground.
    """

    foot_frame: str = "planned"
    weight_feedforward: bool = True
    swing_to_ground: bool = True

    def __post_init__(self) -> None:
        for name in ("weight_feedforward", "swing_to_ground"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(name, getattr(self, name), "expected true or false")
        if self.foot_frame not in FOOT_FRAMES:
            raise ParameterError("foot_frame", self.foot_frame, f"expected one of {FOOT_FRAMES}")


class PositionController:
    """Tracks the planned trot with the joint servos (default gains, no feedforward)."""

    log_channels: tuple[str, ...] = ()

    def __init__(
        self, robot: RobotParams, gait: GaitParams, params: PositionParams, cfg: ControllerConfig
    ) -> None:
        self.name = cfg.name
        self.params = params
        self.gait = TrotGait(gait, robot)
        self.trot = PlannedTrot(robot, self.gait, params.foot_frame, params.swing_to_ground)
        self.weight = robot.total_mass * cfg.estimator.gravity
        self.state = StateSource(robot, cfg.state_source, cfg.estimator)
        self._window = cfg.estimator.stance_window
        self._zero = np.zeros((4, 3))

    def reset(self, p0: np.ndarray) -> None:
        self.trot.reset()
        self.state.reset(p0)

    def step(self, obs: Observation) -> JointCommand:
        t = obs.t
        rpy = None
        if self.params.foot_frame == "measured-attitude":
            still = self.trot.trusted_stance(t, self.gait.in_stance(t), self._window)
            rpy = self.state.update(obs, still).rpy
        q_des, qd_des = self.trot.set_points(t, obs.q, rpy)
        if not self.params.weight_feedforward:
            return JointCommand(q_des, qd_des, self._zero)
        stance = self.gait.in_stance(t)
        f_up = self.weight / int(stance.sum())
        tau = np.empty((4, 3))
        # the ground pushes each stance foot up with f_up
        stance_force_torques_into(self.trot.kernel_legs, obs.q, stance, 0.0, 0.0, f_up, tau)
        return JointCommand(q_des, qd_des, tau)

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
