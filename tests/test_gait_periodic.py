"""Tests of the periodic gaits (quadvmc.gait.periodic): schedules, body plan, feet."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadvmc.errors import ParameterError
from quadvmc.gait import PRESETS, GaitCommand, GaitSchedule, PeriodicParams, make_gait
from quadvmc.model.params import LEG_NAMES, RobotParams

ROBOT = RobotParams()
RF, LF, LH, RH = range(4)
NAMES = sorted(set(PRESETS) - {"stand"})  # stand: no leg ever changes phase (test_go_commands)


def sample(name: str, command: GaitCommand | None = None, cycles: int = 3, n: int = 4000):
    gait = make_gait(name, ROBOT, command=command)
    T, t0 = gait.cycle_time, gait.stand_time
    ts = t0 + np.arange(n * cycles) * (T / n)
    s = GaitSchedule()
    stance, phase, start, length, feet = [], [], [], [], []
    for t in ts.tolist():
        gait.schedule_into(t, s)
        stance.append(s.planned_stance.copy())
        phase.append(s.phase.copy())
        start.append(s.phase_start.copy())
        length.append(s.phase_length.copy())
        feet.append(s.feet.copy())
    return gait, ts, np.array(stance), np.array(phase), np.array(start), np.array(length), feet


@pytest.mark.parametrize("name", NAMES)
def test_each_legs_stance_fraction_is_the_duty(name: str) -> None:
    gait, _, stance, *_ = sample(name)
    np.testing.assert_allclose(stance.mean(axis=0), gait.params.duty, atol=1e-3)


@pytest.mark.parametrize(
    ("name", "pairs"),
    [
        ("periodic", ((RF, LH), (LF, RH))),  # trot: diagonal pairs
        ("pace", ((RF, RH), (LF, LH))),  # same side
        ("bound", ((RF, LF), (LH, RH))),  # front, hind
        ("pronk", ((RF, LF, LH, RH),)),  # all together
    ],
)
def test_offsets_give_the_leg_pairs(name: str, pairs: tuple[tuple[int, ...], ...]) -> None:
    _, _, stance, *_ = sample(name)
    for pair in pairs:
        for leg in pair[1:]:
            np.testing.assert_array_equal(stance[:, leg], stance[:, pair[0]])
    if len(pairs) == 2:  # the two pairs alternate
        np.testing.assert_array_equal(stance[:, pairs[0][0]], ~stance[:, pairs[1][0]])


def test_walk_is_a_four_beat_crawl_with_three_feet_down() -> None:
    gait, ts, stance, *_ = sample("walk")
    np.testing.assert_array_equal(stance.sum(axis=1), 3)  # one foot up at a time
    lift_offs = [ts[np.argmax(~stance[:, i])] for i in range(4)]  # first time in the air
    order = [LEG_NAMES[i] for i in np.argsort(lift_offs)]
    assert order == ["LH", "LF", "RH", "RF"]
    np.testing.assert_allclose(np.diff(np.sort(lift_offs)), gait.cycle_time / 4, atol=1e-3)


@pytest.mark.parametrize("name", NAMES)
def test_phases_are_continuous_and_restart_at_each_phase_change(name: str) -> None:
    gait, ts, stance, phase, start, length, _ = sample(name)
    dt = ts[1] - ts[0]
    np.testing.assert_allclose(start + phase * length, np.repeat(ts[:, None], 4, 1), atol=1e-9)
    assert np.all((phase >= 0.0) & (phase < 1.0))
    change = stance[1:] != stance[:-1]
    dphase = np.diff(phase, axis=0)
    # within a phase it grows at 1/length; at a change it restarts near 0
    np.testing.assert_allclose(dphase[~change], (dt / length[1:])[~change], atol=1e-9)
    assert np.all(phase[1:][change] < dt / length[1:][change] + 1e-9)
    p = gait.params
    np.testing.assert_allclose(length[stance], p.stance_time)
    np.testing.assert_allclose(length[~stance], p.swing_time)


@pytest.mark.parametrize("name", NAMES)
def test_feet_are_continuous_and_swing_lifts_by_the_lift_height(name: str) -> None:
    gait, ts, stance, _, _, _, feet = sample(name, GaitCommand(0.4, 0.1, 0.3), n=2000)
    p = np.array([f[0] for f in feet])
    v = np.array([f[1] for f in feet])
    dt = ts[1] - ts[0]
    a = np.array([f[2] for f in feet])
    np.testing.assert_allclose(np.diff(p, axis=0), 0.5 * (v[1:] + v[:-1]) * dt, atol=2e-6)
    # the smoothstep ramp is C1: its second rate, and so a, jumps where the ramp ends
    g = gait.params
    smooth = np.abs(ts[1:] - (g.stand_time + g.ramp_time)) > 1.5 * dt
    dv = np.diff(v, axis=0)[smooth]
    np.testing.assert_allclose(dv, (0.5 * (a[1:] + a[:-1]) * dt)[smooth], atol=2e-5)
    hips = np.array([ROBOT.hip_position(leg) for leg in LEG_NAMES])
    z = p[:, :, 2] - hips[:, 2]
    np.testing.assert_allclose(z[stance], -gait.params.stance_height)
    assert z.max() == pytest.approx(-gait.params.stance_height + gait.params.lift_height, abs=1e-5)


def test_stance_foot_moves_back_at_the_commanded_speed() -> None:
    gait = make_gait("pace", ROBOT, command=GaitCommand(0.5, 0.2, 0.0))
    s = gait.schedule(5.0)  # long after the ramp
    for i in np.flatnonzero(s.planned_stance):
        np.testing.assert_allclose(s.feet[1, i], [-0.5, -0.2, 0.0])


def test_body_follows_the_arc_of_the_command() -> None:
    cmd = GaitCommand(0.6, 0.2, 0.5)
    gait = make_gait("walk", ROBOT, command=cmd)
    p = gait.params
    dt = 1e-4
    ts = np.arange(0.0, 6.0, dt)
    ref = np.array([gait.body_reference(float(t)) for t in ts])
    # velocity and acceleration are the derivatives of position and velocity
    np.testing.assert_allclose(np.diff(ref[:, 0], axis=0) / dt, ref[1:, 1], atol=1e-3)
    np.testing.assert_allclose(np.diff(ref[:, 1], axis=0) / dt, ref[1:, 2], atol=5e-3)
    late = ts > p.stand_time + p.ramp_time
    np.testing.assert_allclose(ref[late, 1, 2], cmd.yaw_rate)  # yaw rate
    yaw = ref[late, 0, 2]
    speed_h = np.stack([
        np.cos(yaw) * ref[late, 1, 0] + np.sin(yaw) * ref[late, 1, 1],
        -np.sin(yaw) * ref[late, 1, 0] + np.cos(yaw) * ref[late, 1, 1],
    ], axis=1)  # fmt: skip
    np.testing.assert_allclose(speed_h, [[cmd.vx, cmd.vy]] * len(yaw), atol=1e-12)
    np.testing.assert_allclose(gait.commanded_velocity(5.0), cmd.as_array())
    np.testing.assert_array_equal(gait.body_reference(0.5), 0.0)


def test_zero_command_steps_in_place() -> None:
    gait = make_gait("bound", ROBOT)
    for t in np.linspace(0.0, 4.0, 81).tolist():
        np.testing.assert_array_equal(gait.body_reference(t), 0.0)
        p = gait.foot_targets(t)[0]
        hips = np.array([ROBOT.hip_position(leg) for leg in LEG_NAMES])
        np.testing.assert_allclose(p[:, :2], hips[:, :2], atol=1e-15)


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"offsets": (0.0, 0.5, 0.0)}, "offsets"),
        ({"offsets": (0.0, 0.5, 1.0, 0.5)}, "offsets.LH"),
        ({"offsets": (0.0, -0.1, 0.0, 0.5)}, "offsets.LF"),
        ({"duty": 1.5}, "duty"),
        ({"duty": 0.0}, "duty"),
        ({"cycle_time": math.nan}, "cycle_time"),
        ({"lift_height": -0.1}, "lift_height"),
        ({"ramp_time": -1.0}, "ramp_time"),
    ],
)
def test_periodic_params_reject_bad_values(changes: dict[str, object], field: str) -> None:
    with pytest.raises(ParameterError) as err:
        PeriodicParams(**changes)  # type: ignore[arg-type]
    assert err.value.field == field


def test_presets_are_documented_and_checked() -> None:
    assert set(PRESETS) == {"periodic", "walk", "pace", "bound", "pronk", "stand"}
    assert PRESETS["walk"][0].duty == 0.75
    for params, description in PRESETS.values():
        assert description
        for phi in params.offsets:
            assert phi <= params.duty or phi == 0.0  # every leg at or before lift-off at start
