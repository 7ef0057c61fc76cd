"""What the interactive viewer and the Gymnasium environment share with
:func:`quadvmc.experiments.run`: the bench's push runs as data, the controller
built by name, the pose a run starts from.

:func:`build_controller` is the one place outside ``run()`` that builds a
controller: the viewer and the environments call it, nothing else does.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from quadvmc.config import ExperimentConfig, PushParams
from quadvmc.interface import Controller

__all__ = [
    "PushScenario",
    "bench_push_scenarios",
    "build_controller",
    "start_pose",
]


def build_controller(config: ExperimentConfig, name: str | None = None) -> Controller:
    """A controller by name (None: the configuration's), as ``run()`` builds it.

    Raises:
        ParameterError: No controller of that name.
    """
    from quadvmc.controllers import make_controller

    chosen = name if name is not None else config.controller.name
    return make_controller(chosen, config.robot, config.gait, config.controller)


def start_pose(config: ExperimentConfig) -> tuple[np.ndarray, float]:
    """Joint angles (4, 3) [rad] and trunk height [m] of a run's start, as in ``run()``:
    standing on the nominal feet at the planned CoM height, at rest."""
    from quadvmc.gait import TrotGait
    from quadvmc.quadruped import Quadruped

    quad = Quadruped(config.robot)
    q0 = quad.ik(quad.nominal_feet(config.gait.stance_height))
    return q0, TrotGait(config.gait, config.robot).nominal_com_height


@dataclass(frozen=True)
class PushScenario:
    """One push of an episode.

    Attributes:
        name: Label (the bench experiment's name).
        push: The push (direction resolved, in [deg]).
        duration: Episode length [s].
    """

    name: str
    push: PushParams
    duration: float


def bench_push_scenarios(base: ExperimentConfig) -> tuple[PushScenario, ...]:
    """The push runs of ``quadvmc reproduce`` as scenarios: seeded, lateral, 8 phases."""
    from quadvmc.experiments.reproduce import experiment_configs
    from quadvmc.experiments.runner import push_direction

    out = []
    for exp, by_ctrl in experiment_configs(base).items():
        cfg = next(iter(by_ctrl.values()))
        if cfg.push is None:
            continue
        push = dataclasses.replace(cfg.push, direction_deg=push_direction(cfg))
        out.append(PushScenario(exp, push, cfg.sim.duration))
    return tuple(out)
