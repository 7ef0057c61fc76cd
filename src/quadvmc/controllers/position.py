"""``none``: joint position control of the planned trot (the paper's "before
optimization"). The servos track the planned feet through analytic IK; no
feedforward torque."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from quadvmc.controllers.common import FOOT_FRAMES, PlannedTrot, StateSource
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
    """

    foot_frame: str = "planned"

    def __post_init__(self) -> None:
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
        self.trot = PlannedTrot(robot, self.gait, params.foot_frame)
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
        return JointCommand(q_des, qd_des, self._zero)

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
