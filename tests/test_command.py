"""The command schedule: validation, the command at a time, the ramp, the log columns."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadvmc.errors import ParameterError
from quadvmc.gait import CommandSchedule, CommandStep, GaitCommand, command_columns


def test_constant_command_at_every_time() -> None:
    c = CommandSchedule(vx=0.8, vy=0.2, yaw_rate=0.5)
    assert c.is_constant and c.change_times == ()
    assert c.at(0.0) == c.at(100.0) == GaitCommand(0.8, 0.2, 0.5)
    assert CommandSchedule.constant(GaitCommand(0.8, 0.2, 0.5)) == c


def test_schedule_steps_hold_until_the_next() -> None:
    c = CommandSchedule(
        vx=0.1,
        schedule=(CommandStep(2.0, vx=0.5), CommandStep(4.0, vy=0.3, gait="walk")),
    )
    assert c.change_times == (2.0, 4.0)
    assert c.at(1.99).vx == 0.1
    assert c.at(2.0).vx == 0.5
    assert c.at(5.0) == GaitCommand(0.0, 0.3, 0.0)
    assert c.gait_at(3.0, "trot") == "trot" and c.gait_at(4.0, "trot") == "walk"
    assert c.gait_changes == ((4.0, "walk"),)


def test_times_not_increasing_named_with_index() -> None:
    steps = (CommandStep(1.0), CommandStep(2.0), CommandStep(2.0))
    with pytest.raises(ParameterError) as e:
        CommandSchedule(schedule=steps)
    assert e.value.field == "command.schedule[2].t" and e.value.value == 2.0


def test_unknown_gait_and_non_finite_values_refused() -> None:
    with pytest.raises(ParameterError) as e:
        CommandStep(1.0, gait=3)  # type: ignore[arg-type]
    assert e.value.field == "gait"
    with pytest.raises(ParameterError) as e:
        CommandStep(1.0, vx=math.nan)
    assert e.value.field == "vx"
    with pytest.raises(ParameterError) as e:
        CommandSchedule(yaw_rate=math.inf)
    assert e.value.field == "command.yaw_rate"
    with pytest.raises(ParameterError) as e:
        CommandStep(-1.0)
    assert e.value.field == "t"


def test_ramp_starts_after_the_stand_and_is_continuous() -> None:
    c = CommandSchedule(vx=1.0, schedule=(CommandStep(2.5, vx=-0.5, yaw_rate=0.4),))
    stand, R = 1.0, 1.0
    assert np.all(c.ramped(0.5, stand, R) == 0.0)
    assert c.ramped(1.5, stand, R)[0] == pytest.approx(0.5)  # smoothstep's midpoint
    assert c.ramped(2.0, stand, R)[0] == pytest.approx(1.0)
    assert c.ramped(2.5, stand, R)[0] == pytest.approx(1.0)
    assert c.ramped(3.5, stand, R) == pytest.approx([-0.5, 0.0, 0.4])
    ts = np.arange(0.0, 5.0, 1e-3)
    cols = command_columns(c, ts, stand, R)
    assert np.max(np.abs(np.diff(cols["cmd_vx"]))) < 2.5e-3  # smoothstep slope 1.5 x 1.5 m/s
    for i in range(0, ts.size, 97):
        assert cols["cmd_vx"][i] == pytest.approx(c.ramped(ts[i], stand, R)[0], abs=1e-12)
        assert cols["cmd_yaw_rate"][i] == pytest.approx(c.ramped(ts[i], stand, R)[2], abs=1e-12)


def test_change_during_a_ramp_starts_from_the_value_reached() -> None:
    c = CommandSchedule(vx=1.0, schedule=(CommandStep(1.5, vx=0.0),))
    segs = c.segments(1.0, 1.0)
    assert segs[1].initial[0] == pytest.approx(0.5)
    assert c.ramped(1.5, 1.0, 1.0)[0] == pytest.approx(0.5)


def test_no_command_gives_zero_columns() -> None:
    cols = command_columns(None, np.linspace(0.0, 3.0, 7), 1.0, 3.0)
    assert set(cols) == {"cmd_vx", "cmd_vy", "cmd_yaw_rate"}
    assert all(np.all(v == 0.0) for v in cols.values())
