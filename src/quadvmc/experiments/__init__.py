"""Runs and experiments: one closed-loop run, the paper's section 5 experiments, and
the disturbance bench.

* :mod:`~quadvmc.experiments.runner`: :func:`run`, one closed-loop run;
* :mod:`~quadvmc.experiments.scenarios`: scenarios as data;
* :mod:`~quadvmc.experiments.reproduce`: the paper's experiments (:func:`reproduce`);
* :mod:`~quadvmc.experiments.engines`: the worker processes.
"""

from quadvmc.experiments.engines import PARENT_POLL_S, STOP_GRACE_S, stop_pool, worker_init
from quadvmc.experiments.reproduce import (
    BASELINE,
    FRICTION_SPREAD,
    LATERAL_DIRECTION_DEG,
    NOISE_SEEDS,
    PHASE_RUN_AFTER,
    PHASES,
    REALISTIC_NOISE,
    RECOVERY_TIME,
    REPRODUCE_FIGURES,
    VARIANTS,
    experiment_configs,
    perturbed_friction,
    report_notes,
    reproduce,
    variant_config,
)
from quadvmc.experiments.runner import (
    BODY_FORCE_CHANNELS,
    RUN_FIGURES,
    Progress,
    RunResult,
    jsonable,
    prepare_out_dir,
    push_direction,
    run,
)

__all__ = [
    "BASELINE",
    "BODY_FORCE_CHANNELS",
    "FRICTION_SPREAD",
    "LATERAL_DIRECTION_DEG",
    "NOISE_SEEDS",
    "PARENT_POLL_S",
    "PHASES",
    "PHASE_RUN_AFTER",
    "REALISTIC_NOISE",
    "RECOVERY_TIME",
    "REPRODUCE_FIGURES",
    "RUN_FIGURES",
    "STOP_GRACE_S",
    "VARIANTS",
    "Progress",
    "RunResult",
    "experiment_configs",
    "jsonable",
    "perturbed_friction",
    "prepare_out_dir",
    "push_direction",
    "report_notes",
    "reproduce",
    "run",
    "stop_pool",
    "variant_config",
    "worker_init",
]
