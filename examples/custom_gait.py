"""A gait of one's own: a parameters dataclass, a factory, one registration.

Usage: python examples/custom_gait.py [--duration S]

Registers "creep-trot" (a slow trot whose diagonal pairs overlap on the ground: duty
0.6, so four feet are down twice a cycle) through quadvmc's public API, makes it from
the registry, prints its contact schedule over one cycle and checks it (each leg on
the ground for the duty's share of the cycle, the diagonal pairs in step), then runs
a short closed loop in that gait (:func:`simulate`).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

import numpy as np

from quadvmc.gait import (
    GaitCommand,
    GaitSchedule,
    PeriodicGait,
    PeriodicParams,
    gait_names,
    make_gait,
    register_gait,
)
from quadvmc.model.params import LEG_NAMES, RobotParams


@dataclass(frozen=True)
class CreepTrotParams:
    """The creep trot's parameters.

    Attributes:
        cycle_time: Gait cycle [s].
        duty: Each leg's stance share of the cycle, in (0.5, 1): overlapping pairs.
        speed: Forward speed [m/s] when the registry is given no command.
    """

    cycle_time: float = 1.0
    duty: float = 0.6
    speed: float = 0.3


def make_creep_trot(
    robot: RobotParams, params: CreepTrotParams, command: GaitCommand | None
) -> PeriodicGait:
    """The registry's factory: a periodic gait with the diagonal pairs half a cycle apart."""
    periodic = PeriodicParams(
        offsets=(0.0, 0.5, 0.0, 0.5), duty=params.duty, cycle_time=params.cycle_time
    )
    return PeriodicGait(
        periodic, robot, GaitCommand(vx=params.speed) if command is None else command
    )


register_gait("creep-trot", CreepTrotParams, make_creep_trot, "example: a trot with duty 0.6")


def check_schedule(name: str, command: GaitCommand, samples: int = 1000) -> np.ndarray:
    """The gait's planned contact over one cycle (samples, 4); prints a few rows and
    checks each leg's stance share against the duty."""
    gait = make_gait(name, RobotParams(), command=command)
    s = GaitSchedule()
    T = gait.cycle_time
    ts = gait.stand_time + np.arange(samples) * (T / samples)
    stance = np.empty((samples, len(LEG_NAMES)), dtype=bool)
    print(f"{name}: cycle {T} s; phase  " + "  ".join(LEG_NAMES) + "   body x [m]")
    for n, t in enumerate(ts.tolist()):
        gait.schedule_into(t, s)
        stance[n] = s.planned_stance
        if n % (samples // 8) == 0:
            feet = " ".join(" ##" if c else " ^^" for c in s.planned_stance)
            print(f"  {s.clock[1]:5.3f}     {feet}   {s.body_ref[0, 0]:7.4f}")
    duty = gait.params.duty
    share = stance.mean(axis=0)
    if not np.allclose(share, duty, atol=2.0 / samples):
        raise SystemExit(f"{name}: stance shares {share} differ from the duty {duty}")
    if not (stance[:, 0] == stance[:, 2]).all() or not (stance[:, 1] == stance[:, 3]).all():
        raise SystemExit(f"{name}: the diagonal pairs are not in step")
    print(f"  stance share per leg {share.round(3).tolist()} (duty {duty}): ok")
    return stance


def simulate(name: str, duration: float = 4.0) -> dict[str, object]:
    """A short closed-loop run of ``balance`` in the registered gait ``name``.

    Uses only public APIs: an :class:`~quadvmc.config.ExperimentConfig` whose gait
    (``gait_name``, TOML ``[gait] name``) is the registered one, with its registered
    default parameters, run by :func:`quadvmc.experiments.run`. Returns the run's
    metrics.
    """
    from quadvmc.config import ExperimentConfig, SimParams
    from quadvmc.controllers import ControllerConfig
    from quadvmc.experiments import run
    from quadvmc.gait import gait_spec

    config = ExperimentConfig(
        gait=gait_spec(name).defaults,
        gait_name=name,
        controller=ControllerConfig(name="balance"),
        sim=SimParams(duration=duration),
    )
    result = run(config, figures=False)
    metrics: dict[str, object] = dict(result.metrics)
    x = result.series["x"]
    metrics["distance_m"] = float(x[-1] - x[0])
    print(
        f"simulate({name!r}): {duration} s, fell: {metrics.get('fell')}, "
        f"walked {metrics['distance_m']:.3f} m"
    )
    return metrics


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=4.0, help="simulated time [s]")
    args = parser.parse_args(argv)
    if "creep-trot" not in gait_names():
        raise SystemExit("creep-trot is not registered")
    check_schedule("creep-trot", GaitCommand(vx=0.3))
    metrics = simulate("creep-trot", args.duration)
    if metrics.get("fell"):
        print("the robot fell")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
