"""``stand``: the minimal example controller (see ``docs/controllers.md``).

It holds the nominal standing pose with the joint servos and adds each leg's
share of the weight as feedforward (tau = -J_v^T f, f = m g / 4 up). It shows
everything a controller needs: a parameters dataclass, the four methods of
:class:`~quadvmc.interface.Controller`, and one registration.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from quadvmc.controllers.common import foot_force_torques
from quadvmc.controllers.registry import ControllerConfig, register_controller
from quadvmc.errors import check_nonnegative
from quadvmc.gait import Gait
from quadvmc.interface import BodyState, JointCommand, Observation
from quadvmc.model.kinematics import LegKinematics
from quadvmc.model.params import LEG_NAMES, RobotParams
from quadvmc.model.quadruped import Quadruped


@dataclass(frozen=True)
class StandParams:
    """Settings of ``stand``.

    Attributes:
        weight_share: Fraction of the weight fed forward [-] (0 = pure position control).
    """

    weight_share: float = 1.0

    def __post_init__(self) -> None:
        check_nonnegative("weight_share", self.weight_share)


class StandController:
    """Stands still on four feet (module docstring)."""

    log_channels: tuple[str, ...] = ()
    estimator_name: str | None = None  # it reads the joint encoders only

    def __init__(
        self, robot: RobotParams, gait: Gait, params: StandParams, cfg: ControllerConfig
    ) -> None:
        self.name = cfg.name
        quad = Quadruped(robot)
        self.q_des = quad.ik(quad.nominal_feet(gait.params.stance_height))
        g = cfg.estimator.gravity
        f_up = params.weight_share * robot.total_mass * g / 4.0
        legs = [LegKinematics(robot, n) for n in LEG_NAMES]
        # the ground pushes each foot up with f_up (so the leg pushes down)
        self.tau = np.array(
            [
                foot_force_torques(leg.pj_scalar(*q.tolist())[3:], 0.0, 0.0, f_up)
                for leg, q in zip(legs, self.q_des, strict=True)
            ]
        )

        self.stance_feet = np.ones(4, dtype=bool)

    def reset(self, p0: np.ndarray) -> None:
        pass

    def step(self, obs: Observation, estimate: BodyState | None) -> JointCommand:
        return JointCommand(self.q_des, np.zeros((4, 3)), self.tau)

    def log_values(self) -> list[float]:
        return []

    def statistics(self) -> dict[str, Any]:
        return {}


register_controller("stand", StandParams, StandController, "example: stand still")
