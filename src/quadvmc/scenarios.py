"""Moved to :mod:`quadvmc.experiments.scenarios`; this module keeps the old names."""

from quadvmc.experiments.scenarios import (
    PushScenario,
    bench_push_scenarios,
    build_controller,
    start_pose,
)

__all__ = ["PushScenario", "bench_push_scenarios", "build_controller", "start_pose"]
