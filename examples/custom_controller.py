"""A controller of one's own: a parameters dataclass, a class, one registration.

Usage: python examples/custom_controller.py [--duration S] [--crouch M]

Registers "crouch" through quadvmc's public API: it lowers the body by ``crouch`` [m]
from the gait's stance height over ``ramp_time`` and holds it there with the joint
servos, each leg carrying a quarter of the weight by feedforward (tau = -J_v^T f,
:meth:`~quadvmc.model.quadruped.Quadruped.standing_torques`). It then runs a short
simulation with it through :func:`quadvmc.experiments.run` and checks that the robot
stands at the crouched height without falling (exit 1 otherwise).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadvmc.controllers import ControllerConfig, controller_names, register_controller
from quadvmc.errors import ParameterError, check_nonnegative, check_positive
from quadvmc.gait import Gait
from quadvmc.interface import BodyState, JointCommand, Observation
from quadvmc.model.params import RobotParams
from quadvmc.model.quadruped import Quadruped


@dataclass(frozen=True)
class CrouchParams:
    """Settings of ``crouch`` (``[controller.crouch]`` in TOML).

    Attributes:
        crouch: How far the body is lowered from the gait's stance height [m].
        ramp_time: Time over which it is lowered [s].
    """

    crouch: float = 0.08
    ramp_time: float = 1.0

    def __post_init__(self) -> None:
        check_nonnegative("crouch", self.crouch)
        check_positive("ramp_time", self.ramp_time)


class CrouchController:
    """Lowers the body and holds it (module docstring)."""

    log_channels: tuple[str, ...] = ("crouch_m",)
    estimator_name: str | None = None  # the servos hold the pose: no body state needed

    def __init__(
        self, robot: RobotParams, gait: Gait, params: CrouchParams, cfg: ControllerConfig
    ) -> None:
        self.name = cfg.name
        self.params = params
        self.quad = Quadruped(robot)
        self.S0 = gait.params.stance_height  # [m] the gait's, where a run starts
        if params.crouch >= self.S0:
            raise ParameterError("crouch", params.crouch, f"expected < the stance height {self.S0}")
        self.g = cfg.estimator.gravity  # [m/s^2]
        self._depth = 0.0
        self.stance_feet = np.ones(4, dtype=bool)  # read by an estimator (none here)

    def reset(self, p0: np.ndarray) -> None:
        self._depth = 0.0

    def step(self, obs: Observation, estimate: BodyState | None = None) -> JointCommand:
        """One tick: the joint set-points of the crouched pose at obs.t [s] (the body
        state is not needed: the servos hold the pose)."""
        share = min(1.0, float(obs.t) / self.params.ramp_time)
        self._depth = share * self.params.crouch
        q_des = self.quad.ik(self.quad.nominal_feet(self.S0 - self._depth))
        tau = self.quad.standing_torques(q_des, gravity=self.g)
        return JointCommand(q_des, np.zeros((4, 3)), tau)

    def log_values(self) -> list[float]:
        return [self._depth]

    def statistics(self) -> dict[str, Any]:
        return {"crouch_m": self._depth}


register_controller("crouch", CrouchParams, CrouchController, "example: crouch and hold")


def simulate(duration: float = 2.0, crouch: float = 0.08) -> dict[str, Any]:
    """A short run of ``crouch`` by :func:`quadvmc.experiments.run`; returns its metrics
    with ``final_height_m`` and ``start_height_m`` (the trunk's CoM height [m])."""
    from quadvmc.config import ExperimentConfig, SimParams
    from quadvmc.experiments import run

    config = ExperimentConfig(
        controller=ControllerConfig(name="crouch", settings={"crouch": CrouchParams(crouch)}),
        sim=SimParams(duration=duration),
    )
    result = run(config, figures=False)
    metrics: dict[str, Any] = dict(result.metrics)
    z = result.series["z"]
    metrics["start_height_m"], metrics["final_height_m"] = float(z[0]), float(z[-1])
    print(
        f"crouch {crouch} m for {duration} s: fell {metrics['fell']}, height "
        f"{metrics['start_height_m']:.3f} m -> {metrics['final_height_m']:.3f} m"
    )
    return metrics


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated time [s]")
    parser.add_argument("--crouch", type=float, default=0.08, help="lowering [m]")
    args = parser.parse_args(argv)
    if "crouch" not in controller_names():
        raise SystemExit("crouch is not registered")
    m = simulate(args.duration, args.crouch)
    lowered = m["start_height_m"] - m["final_height_m"]
    # the servos need a small position error to carry the load: within 2 cm
    if m["fell"] or abs(lowered - args.crouch) > 0.02:
        print(f"not crouched as asked: lowered {lowered:.3f} m")
        return 1
    print(f"lowered {lowered:.3f} m (asked {args.crouch} m): ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
