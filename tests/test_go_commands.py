"""``balance`` under velocity commands: the logged command, the tracking metrics, the
stand gait and a schedule through the gaits."""

from __future__ import annotations

import numpy as np
import pytest

from quadvmc.config import ExperimentConfig
from quadvmc.experiments import run
from quadvmc.gait import CommandSchedule, CommandStep, GaitSchedule, make_gait
from quadvmc.model.params import RobotParams


def _config(gait: str, command: CommandSchedule | None, duration: float) -> ExperimentConfig:
    return ExperimentConfig.from_dict(
        {
            "controller": {"name": "balance"},
            "gait": {"name": gait},
            "sim": {"duration": duration},
        }
    ).replace(command=command)


def test_stand_gait_keeps_every_foot_down() -> None:
    gait = make_gait("stand", RobotParams(), command=CommandSchedule(vx=0.3))
    s = GaitSchedule()
    for t in np.arange(0.0, 5.0, 0.01):
        assert gait.schedule_into(float(t), s).planned_stance.all()


def test_no_command_logs_the_gaits_own_speed() -> None:
    cfg = ExperimentConfig.from_dict({"controller": {"name": "none"}, "sim": {"duration": 4.5}})
    result = run(cfg, None, figures=False)
    m = result.metrics
    # the paper's trot walks 0.5 m/s, ramped in over 3 s after its 1 s stand
    assert m["tracking_vx_rms"] is not None and m["tracking_vx_rms"] < 0.15
    assert m["tracking_yaw_rate_rms"] is not None


def test_balance_follows_a_turning_command() -> None:
    command = CommandSchedule(vx=0.5, yaw_rate=0.5)
    result = run(_config("periodic", command, 7.0), None, figures=False)
    m = result.metrics
    assert not m["fell"]
    assert m["tracking_vx_rms"] < 0.1
    assert m["tracking_yaw_rate_rms"] < 0.1
    # the heading turned with the command: about 0.5 rad/s over the 5 s after the ramp
    assert result.series["yaw"][-1] > 1.5


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True, reason="balance falls in the bound (docs/gaits.md: what it follows today)"
)
def test_schedule_through_the_gaits_to_stand_does_not_fall() -> None:
    # trot -> walk -> pace -> bound -> trot -> stand, every 4 s
    steps = (
        CommandStep(t=4.0, vx=0.3, gait="walk"),
        CommandStep(t=8.0, vx=0.5, gait="pace"),
        CommandStep(t=12.0, vx=0.5, gait="bound"),
        CommandStep(t=16.0, vx=0.5, gait="periodic"),
        CommandStep(t=20.0, gait="stand"),
    )
    command = CommandSchedule(vx=0.5, schedule=steps)
    result = run(_config("periodic", command, 24.0), None, figures=False)
    assert not result.metrics["fell"], result.metrics["fall_reason"]
