"""Push scenarios: the bench's pushes as data, shared by the Gymnasium environment and
the interactive viewer."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from quadvmc.config import ExperimentConfig, PushParams

__all__ = ["PushScenario", "bench_push_scenarios"]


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
    from quadvmc.experiments import experiment_configs, push_direction

    out = []
    for exp, by_ctrl in experiment_configs(base).items():
        cfg = next(iter(by_ctrl.values()))
        if cfg.push is None:
            continue
        push = dataclasses.replace(cfg.push, direction_deg=push_direction(cfg))
        out.append(PushScenario(exp, push, cfg.sim.duration))
    return tuple(out)
