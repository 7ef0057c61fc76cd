"""Gaits driven by a command schedule: the ramped command, the body plan, transitions."""

from __future__ import annotations

import numpy as np
import pytest

from quadvmc.errors import ParameterError
from quadvmc.gait import (
    CommandSchedule,
    CommandStep,
    GaitCommand,
    GaitSchedule,
    command_columns,
    make_gait,
)
from quadvmc.gait.scheduled import ScheduledGait
from quadvmc.model.params import RobotParams

ROBOT = RobotParams()
DT = 1e-3


def sample(gait, t_end: float):  # type: ignore[no-untyped-def]
    ts = np.arange(0.0, t_end, DT)
    s, st, ph, vel, body = GaitSchedule(), [], [], [], []
    for t in ts:
        gait.schedule_into(float(t), s)
        st.append(s.planned_stance.copy())
        ph.append(s.phase.copy())
        vel.append(s.velocity.copy())
        body.append(s.body_ref.copy())
    return ts, np.array(st), np.array(ph), np.array(vel), np.array(body)


def test_no_command_and_a_constant_one_make_the_gait_itself() -> None:
    plain = make_gait("walk", ROBOT, command=GaitCommand(0.3, 0.1, 0.2))
    same = make_gait("walk", ROBOT, command=CommandSchedule(0.3, 0.1, 0.2))
    assert type(same) is type(plain)
    np.testing.assert_array_equal(plain.kernel_params, same.kernel_params)


def test_velocity_follows_the_ramped_schedule_and_body_integrates_it() -> None:
    cmd = CommandSchedule(vx=0.4, schedule=(CommandStep(5.0, vx=0.2, vy=0.1, yaw_rate=0.5),))
    gait = make_gait("periodic", ROBOT, command=cmd)
    assert isinstance(gait, ScheduledGait)
    ts, _, _, vel, body = sample(gait, 9.0)
    cols = command_columns(cmd, ts, gait.stand_time, gait.ramp_time)
    np.testing.assert_allclose(vel[:, 0], cols["cmd_vx"], atol=1e-12)
    np.testing.assert_allclose(vel[:, 1], cols["cmd_vy"], atol=1e-12)
    np.testing.assert_allclose(vel[:, 2], cols["cmd_yaw_rate"], atol=1e-12)
    # the plan's position and yaw are the integrals of its rates (trapezoid, 1 ms)
    for j in range(3):
        integral = np.concatenate([[0.0], np.cumsum(0.5 * (body[1:, 1, j] + body[:-1, 1, j]) * DT)])
        np.testing.assert_allclose(body[:, 0, j], integral, atol=1e-6)
    # and the rates' derivatives are the planned accelerations
    for j in range(3):
        np.testing.assert_allclose(
            np.gradient(body[:, 1, j], DT)[5:-5], body[5:-5, 2, j], atol=2e-3
        )
    # the planned velocity in {w} is the command turned by the planned heading
    psi = body[:, 0, 2]
    vx_h = np.cos(psi) * body[:, 1, 0] + np.sin(psi) * body[:, 1, 1]
    np.testing.assert_allclose(vx_h, vel[:, 0], atol=1e-12)


def test_transitions_keep_every_leg_phase_continuous() -> None:
    gaits = ("walk", "pace", "bound", "trot")
    cmd = CommandSchedule(
        vx=0.5,
        schedule=tuple(CommandStep(4.0 * (i + 1), vx=0.5, gait=g) for i, g in enumerate(gaits)),
    )
    gait = make_gait("trot", ROBOT, command=cmd)
    ts, st, ph, _, _ = sample(gait, 22.0)
    walking = ts[1:] > gait.stand_time + DT
    flip = st[1:] != st[:-1]
    jump = np.abs(np.diff(ph, axis=0))
    # within a stance or a swing the phase moves on smoothly ...
    assert jump[~flip & walking[:, None]].max() < 0.01
    # ... and a leg changes between them only at the end of one (phase 1 -> 0)
    assert ph[:-1][flip & walking[:, None]].min() > 0.98
    assert ph[1:][flip & walking[:, None]].max() < 0.02
    # no more feet in the air than the gaits have (two in trot, pace, bound; one in walk)
    assert (~st).sum(axis=1).max() == 2
    # no leg's stance or swing cut short by a switch (the shortest swing: bound's 0.25 s)
    for i in range(4):
        changes = np.nonzero(flip[:, i])[0]
        assert np.diff(changes).min() * DT > 0.16


def test_switch_waits_for_a_whole_cycle() -> None:
    cmd = CommandSchedule(vx=0.3, schedule=(CommandStep(2.2, vx=0.3, gait="walk"),))
    gait = make_gait("periodic", ROBOT, command=cmd)  # 1 s cycles from t = 1 s
    assert isinstance(gait, ScheduledGait)
    starts = gait.kernel_table[-2:, 0]
    assert starts.tolist() == [1.0, 3.0]


def test_unknown_gait_in_a_schedule_is_named() -> None:
    cmd = CommandSchedule(schedule=(CommandStep(2.0, gait="gallopp"),))
    with pytest.raises(ParameterError) as err:
        make_gait("trot", ROBOT, command=cmd)
    assert err.value.field == "command.schedule[0].gait"
