"""Tests of the trot gait planner (paper section 4, eq. 42-47)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quadvmc.errors import ParameterError, ShapeError
from quadvmc.gait import (
    GaitParams,
    TrotGait,
    compound_cycloid_swing,
    cycloid_stance,
    homogeneous_transform,
    linear_stance,
    rotation_axis_angle,
    world_to_body,
)
from quadvmc.model.params import LEG_NAMES, RobotParams, small_robot

ROBOT = RobotParams()
T_HALF = 0.5
RF, LF, LH, RH = range(4)


def make(**changes: object) -> TrotGait:
    return TrotGait(GaitParams(**changes), ROBOT)  # type: ignore[arg-type]


def hips() -> np.ndarray:
    return np.array([ROBOT.hip_position(leg) for leg in LEG_NAMES])


def sample(gait: TrotGait, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    out = [gait.foot_targets(float(t)) for t in ts]
    return (
        np.array([o[0] for o in out]),
        np.array([o[1] for o in out]),
        np.array([o[2] for o in out]),
    )


def boundaries(gait: TrotGait, n_half: int) -> list[float]:
    g = gait.gait
    return [g.stand_time + k * g.swing_time for k in range(n_half + 1)]


PROFILES = ["cycloid", "linear"]


# ------------------------------------------------------------------ GaitParams
def test_gait_params_defaults_match_paper_setup() -> None:
    g = GaitParams()
    assert (g.swing_time, g.stance_time, g.step_length, g.lift_height) == (0.5, 0.5, 0.25, 0.10)
    assert g.stance_profile == "cycloid"
    assert g.cycle_time == pytest.approx(1.0)
    assert g.average_speed == pytest.approx(0.5)
    assert g.nominal_com_height(ROBOT) == pytest.approx(ROBOT.h + 0.62 + ROBOT.foot_radius)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("swing_time", -0.5),
        ("swing_time", 0.0),
        ("stance_time", math.nan),
        ("step_length", -0.1),
        ("lift_height", 0.0),
        ("stance_height", math.inf),
        ("stand_time", -1.0),
        ("ramp_time", -0.1),
        ("ramp_time", True),
        ("stance_profile", "bezier"),
        ("step_length", "0.25"),
    ],
)
def test_gait_params_rejects_bad_values(field: str, value: object) -> None:
    with pytest.raises(ParameterError) as err:
        GaitParams(**{field: value})  # type: ignore[arg-type]
    assert err.value.field == field
    assert field in str(err.value)


def test_gait_params_rejects_unequal_swing_and_stance() -> None:
    with pytest.raises(ParameterError) as err:
        GaitParams(swing_time=0.5, stance_time=0.6)
    assert err.value.field == "stance_time"
    assert err.value.value == 0.6


def test_gait_params_accepts_zero_stand_ramp_and_step() -> None:
    g = GaitParams(stand_time=0.0, ramp_time=0.0, step_length=0.0)
    assert g.average_speed == 0.0


# ------------------------------------------------------------ swing and stance
def test_compound_cycloid_swing_end_points_and_apex() -> None:
    Tm, S, H = 0.5, 0.25, 0.1
    x, z, xd, zd, xdd, zdd = compound_cycloid_swing(np.array([0.0, Tm / 2, Tm]), Tm, S, H)
    np.testing.assert_allclose(x, [-S / 2, 0.0, S / 2], atol=1e-15)
    np.testing.assert_allclose(z, [0.0, H, 0.0], atol=1e-15)
    # zero velocity and acceleration at lift-off and touch-down (zero impact)
    for arr in (xd, zd, xdd, zdd):
        assert abs(arr[0]) < 1e-12 and abs(arr[2]) < 1e-12
    # at the apex z is stationary and x moves fastest (2 S / Tm)
    assert abs(zd[1]) < 1e-12
    assert xd[1] == pytest.approx(2 * S / Tm)
    # z never leaves [0, H]
    zs = compound_cycloid_swing(np.linspace(0, Tm, 1001), Tm, S, H)[1]
    assert zs.min() >= -1e-15 and zs.max() <= H + 1e-15
    assert int(np.argmax(zs)) == 500


def test_compound_cycloid_swing_halves_join_smoothly() -> None:
    Tm, S, H = 0.4, 0.3, 0.08
    eps = 1e-9
    below = compound_cycloid_swing(Tm / 2 - eps, Tm, S, H)
    above = compound_cycloid_swing(Tm / 2 + eps, Tm, S, H)
    for lo, hi in zip(below, above, strict=True):
        assert float(hi) == pytest.approx(float(lo), abs=1e-6)


def test_compound_cycloid_swing_scalar_gives_0d() -> None:
    out = compound_cycloid_swing(0.1, 0.5, 0.25, 0.1)
    assert all(np.ndim(o) == 0 for o in out)


@pytest.mark.parametrize(
    "func",
    [
        lambda t: compound_cycloid_swing(t, 0.5, 0.25, 0.1),
        lambda t: cycloid_stance(t, 0.5, 0.25),
        lambda t: linear_stance(t, 0.5, 0.25),
    ],
)
def test_trajectory_derivatives_match_finite_differences(func: object) -> None:
    dt = 1e-6
    t = np.linspace(2e-6, 0.5 - 2e-6, 401)
    x, z, xd, zd, xdd, zdd = func(t)  # type: ignore[operator]
    xp, zp, xdp, zdp, _, _ = func(t + dt)  # type: ignore[operator]
    xm, zm, xdm, zdm, _, _ = func(t - dt)  # type: ignore[operator]
    np.testing.assert_allclose((xp - xm) / (2 * dt), xd, atol=1e-6)
    np.testing.assert_allclose((zp - zm) / (2 * dt), zd, atol=1e-6)
    # the compound cycloid's jerk changes sign at the apex (z_ddot has a kink there),
    # so the central difference of z_dot is off by about dt * jerk / 2 = 1.3e-4 there
    np.testing.assert_allclose((xdp - xdm) / (2 * dt), xdd, atol=1e-4)
    np.testing.assert_allclose((zdp - zdm) / (2 * dt), zdd, atol=3e-4)


def test_stance_trajectories_run_from_front_to_back() -> None:
    S = 0.25
    x, z, xd, _, xdd, _ = cycloid_stance(np.array([0.0, 0.25, 0.5]), 0.5, S)
    np.testing.assert_allclose(x, [S / 2, 0.0, -S / 2], atol=1e-15)
    np.testing.assert_array_equal(z, 0.0)
    assert abs(xd[0]) < 1e-12 and abs(xd[2]) < 1e-12
    assert xd[1] == pytest.approx(-2 * S / 0.5)
    assert abs(xdd[0]) < 1e-12 and abs(xdd[2]) < 1e-12
    x, _, xd, _, xdd, _ = linear_stance(np.array([0.0, 0.25, 0.5]), 0.5, S)
    np.testing.assert_allclose(x, [S / 2, 0.0, -S / 2], atol=1e-15)
    np.testing.assert_allclose(xd, -S / 0.5)
    np.testing.assert_array_equal(xdd, 0.0)


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: compound_cycloid_swing(-0.1, 0.5, 0.25, 0.1), "t"),
        (lambda: compound_cycloid_swing(0.6, 0.5, 0.25, 0.1), "t"),
        (lambda: compound_cycloid_swing([0.1, math.nan], 0.5, 0.25, 0.1), "t"),
        (lambda: compound_cycloid_swing(0.1, 0.0, 0.25, 0.1), "T_m"),
        (lambda: compound_cycloid_swing(0.1, 0.5, -0.25, 0.1), "S"),
        (lambda: compound_cycloid_swing(0.1, 0.5, 0.25, math.nan), "H"),
        (lambda: cycloid_stance(-1e-3, 0.5, 0.25), "t"),
        (lambda: cycloid_stance(0.1, -0.5, 0.25), "T_st"),
        (lambda: linear_stance("soon", 0.5, 0.25), "t"),
    ],
)
def test_trajectory_functions_reject_bad_input(call: object, field: str) -> None:
    with pytest.raises(ParameterError) as err:
        call()  # type: ignore[operator]
    assert err.value.field == field


# ------------------------------------------------------------------ transforms
def test_rotation_axis_angle_matches_scipy() -> None:
    rng = np.random.default_rng(42)
    for _ in range(200):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        theta = float(rng.uniform(-2 * np.pi, 2 * np.pi))
        R = rotation_axis_angle(axis, theta)
        np.testing.assert_allclose(R, Rotation.from_rotvec(axis * theta).as_matrix(), atol=1e-12)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)


def test_rotation_axis_angle_third_row_has_the_plus() -> None:
    # eq. 45's misprinted entry R[2, 0] = wx wz (1 - c) - wy s: rotation about y by 90 deg
    R = rotation_axis_angle([0.0, 1.0, 0.0], math.pi / 2)
    np.testing.assert_allclose(R @ [1.0, 0.0, 0.0], [0.0, 0.0, -1.0], atol=1e-15)


def test_rotation_axis_angle_rejects_bad_input() -> None:
    with pytest.raises(ParameterError) as err:
        rotation_axis_angle([1.0, 1.0, 0.0], 0.3)
    assert err.value.field == "omega_hat"
    with pytest.raises(ShapeError) as shape_err:
        rotation_axis_angle([1.0, 0.0], 0.3)
    assert shape_err.value.name == "omega_hat"
    with pytest.raises(ShapeError):
        rotation_axis_angle([math.nan, 0.0, 1.0], 0.3)
    with pytest.raises(ParameterError) as err:
        rotation_axis_angle([0.0, 0.0, 1.0], math.nan)
    assert err.value.field == "theta"


def random_transform(rng: np.random.Generator) -> np.ndarray:
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    R = rotation_axis_angle(axis, float(rng.uniform(-np.pi, np.pi)))
    return homogeneous_transform(R, rng.normal(size=3))


def test_world_to_body_is_the_inverse_transform() -> None:
    rng = np.random.default_rng(7)
    for _ in range(50):
        T = random_transform(rng)
        pts = rng.normal(size=(6, 3))
        homog = np.hstack([pts, np.ones((6, 1))])
        expected = (np.linalg.inv(T) @ homog.T).T[:, :3]
        np.testing.assert_allclose(world_to_body(T, pts), expected, atol=1e-12)
        np.testing.assert_allclose(world_to_body(T, pts[2]), expected[2], atol=1e-12)
        assert world_to_body(T, pts[2]).shape == (3,)


def test_homogeneous_transform_layout() -> None:
    R = rotation_axis_angle([0.0, 0.0, 1.0], 0.4)
    T = homogeneous_transform(R, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(T[:3, :3], R)
    np.testing.assert_array_equal(T[:3, 3], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(T[3], [0.0, 0.0, 0.0, 1.0])


def test_world_to_body_rejects_bad_input() -> None:
    T = np.eye(4)
    with pytest.raises(ShapeError) as err:
        world_to_body(T, np.zeros((4, 2)))
    assert err.value.name == "p_w"
    with pytest.raises(ShapeError):
        world_to_body(T, [0.0, 0.0])
    with pytest.raises(ShapeError):
        world_to_body(T, [0.0, math.nan, 0.0])
    with pytest.raises(ShapeError) as err:
        world_to_body(np.eye(3), [0.0, 0.0, 0.0])
    assert err.value.name == "T_ws"
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(ParameterError) as perr:
        world_to_body(bad, [0.0, 0.0, 0.0])
    assert perr.value.field == "T_ws"
    mirror = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(ParameterError):
        world_to_body(mirror, [0.0, 0.0, 0.0])
    bottom = np.eye(4)
    bottom[3, 0] = 0.1
    with pytest.raises(ParameterError):
        world_to_body(bottom, [0.0, 0.0, 0.0])
    with pytest.raises(ParameterError) as perr:
        homogeneous_transform(2 * np.eye(3), [0.0, 0.0, 0.0])
    assert perr.value.field == "R_ws"


# -------------------------------------------------------------------- TrotGait
def test_standing_phase() -> None:
    gait = make()
    for t in (0.0, 0.4, 0.999):
        p, v, a = gait.foot_targets(t)
        expected = hips() + [0.0, 0.0, -0.62]
        np.testing.assert_allclose(p, expected, atol=1e-15)
        np.testing.assert_array_equal(v, 0.0)
        np.testing.assert_array_equal(a, 0.0)
        assert gait.in_stance(t).all()
        assert np.isnan(gait.swing_progress(t)).all()
        assert gait.body_position(t) == 0.0 and gait.body_velocity(t) == 0.0
        assert gait.phase(t) == 0.0


def test_phase_and_diagonal_pairs() -> None:
    gait = make()
    ts = np.arange(1.0, 6.0, 0.01) + 0.003
    for t in ts:
        st = gait.in_stance(float(t))
        ph = gait.phase(float(t))
        assert 0.0 <= ph < 1.0
        assert ph == pytest.approx(((t - 1.0) % 1.0), abs=1e-9)
        assert st.sum() == 2  # always exactly two feet down
        assert st[RF] == st[LH] and st[LF] == st[RH] and st[RF] != st[LF]
        assert st[RF] == (ph >= 0.5)  # RF + LH swing in the first half cycle
        prog = gait.swing_progress(float(t))
        assert np.isnan(prog[st]).all()
        np.testing.assert_allclose(prog[~st], (ph % 0.5) / 0.5, atol=1e-9)


def test_in_stance_returns_a_fresh_array() -> None:
    gait = make()
    st = gait.in_stance(1.2)
    st[:] = True
    assert gait.in_stance(1.2).sum() == 2


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize(("stand", "ramp"), [(1.0, 1.0), (0.0, 0.0), (0.3, 1.7)])
def test_velocity_and_acceleration_match_finite_differences(
    profile: str, stand: float, ramp: float
) -> None:
    gait = make(stance_profile=profile, stand_time=stand, ramp_time=ramp)
    dt = 1e-6
    # avoid exact boundaries where the linear profile's velocity jumps
    ts = np.arange(0.0, stand + ramp + 3.0, 0.0037) + 1.1e-4
    if profile == "linear":
        ts = ts[((ts - stand) % T_HALF > 2e-5) & ((ts - stand) % T_HALF < T_HALF - 2e-5)]
        ts = ts[np.abs(ts - stand) > 2e-5]
    p, v, a = sample(gait, ts)
    pp, vp, _ = sample(gait, ts + dt)
    pm, vm, _ = sample(gait, ts - dt)
    np.testing.assert_allclose((pp - pm) / (2 * dt), v, atol=2e-6)
    np.testing.assert_allclose((vp - vm) / (2 * dt), a, atol=2e-4)
    bp = np.array([gait.body_position(float(t)) for t in ts])
    bv = np.array([gait.body_velocity(float(t)) for t in ts])
    ba = np.array([gait.body_acceleration(float(t)) for t in ts])
    bpp = np.array([gait.body_position(float(t + dt)) for t in ts])
    bpm = np.array([gait.body_position(float(t - dt)) for t in ts])
    bvp = np.array([gait.body_velocity(float(t + dt)) for t in ts])
    bvm = np.array([gait.body_velocity(float(t - dt)) for t in ts])
    np.testing.assert_allclose((bpp - bpm) / (2 * dt), bv, atol=2e-6)
    np.testing.assert_allclose((bvp - bvm) / (2 * dt), ba, atol=2e-4)
    assert np.all(np.diff(bp) >= -1e-15)  # the body never walks backward


@pytest.mark.parametrize(("stand", "ramp"), [(1.0, 1.0), (0.0, 0.0), (0.3, 1.7)])
def test_cycloid_targets_are_continuous_across_every_boundary(stand: float, ramp: float) -> None:
    gait = make(stand_time=stand, ramp_time=ramp)
    eps = 1e-9
    for tb in boundaries(gait, 12)[1:] if stand == 0.0 else boundaries(gait, 12):
        before = gait.foot_targets(tb - eps)
        after = gait.foot_targets(tb + eps)
        for lo, hi, tol in zip(before, after, (1e-8, 1e-7, 1e-5), strict=True):
            np.testing.assert_allclose(hi, lo, atol=tol)
        assert gait.body_position(tb + eps) == pytest.approx(gait.body_position(tb - eps), abs=1e-8)
        assert gait.body_velocity(tb + eps) == pytest.approx(gait.body_velocity(tb - eps), abs=1e-7)


@pytest.mark.parametrize("profile", PROFILES)
def test_targets_have_no_jumps_on_a_dense_grid(profile: str) -> None:
    gait = make(stance_profile=profile)
    dt = 1e-4
    ts = np.arange(0.0, 8.0, dt)
    p, v, _ = sample(gait, ts)
    dp = np.abs(np.diff(p, axis=0)).max()
    # bounded by the top relative foot speed: 2 S / Tm (cycloid), 3 S / Tm (linear swing)
    top_speed = (2.0 if profile == "cycloid" else 3.0) * 0.25 / 0.5
    assert dp <= top_speed * dt * 1.0001
    dv = np.abs(np.diff(v, axis=0))
    if profile == "cycloid":
        assert dv.max() < 20.0 * dt  # C1: no velocity jump anywhere
    else:
        # linear: relative velocity jumps only where the body speed changes (ramp steps)
        g = gait.gait
        walk = ts[1:] >= g.stand_time + g.ramp_time + 0.5
        assert dv[walk].max() < 20.0 * dt


@pytest.mark.parametrize(("stand", "ramp"), [(1.0, 1.0), (0.0, 0.0), (0.2, 2.3)])
def test_swing_lifts_off_and_lands_with_zero_relative_velocity(stand: float, ramp: float) -> None:
    gait = make(stand_time=stand, ramp_time=ramp)
    for k, tb in enumerate(boundaries(gait, 10)[:-1]):
        swing = [RF, LH] if k % 2 == 0 else [LF, RH]
        for t in (tb + 1e-12, tb + T_HALF - 1e-12):
            _, v, a = gait.foot_targets(t)
            np.testing.assert_allclose(v[swing], 0.0, atol=1e-9)
            np.testing.assert_allclose(a[swing], 0.0, atol=1e-8)


def test_steady_state_reproduces_eq_42_to_44() -> None:
    gait = make()
    S, H, S0 = 0.25, 0.10, 0.62
    u = np.linspace(0.0, T_HALF, 51)[:-1]
    t0 = 1.0 + 2.0 + 2 * T_HALF * 3  # an even half cycle well after the ramp
    sw = compound_cycloid_swing(u, T_HALF, S, H)
    st = cycloid_stance(u, T_HALF, S)
    p, v, a = sample(gait, t0 + u)
    hip = hips()
    for legs, traj in (([RF, LH], sw), ([LF, RH], st)):
        for leg in legs:
            np.testing.assert_allclose(p[:, leg, 0] - hip[leg, 0], traj[0], atol=1e-12)
            np.testing.assert_allclose(p[:, leg, 1], hip[leg, 1], atol=0)
            np.testing.assert_allclose(p[:, leg, 2] - hip[leg, 2] + S0, traj[1], atol=1e-12)
            np.testing.assert_allclose(v[:, leg, 0], traj[2], atol=1e-10)
            np.testing.assert_allclose(v[:, leg, 2], traj[3], atol=1e-10)
            np.testing.assert_allclose(a[:, leg, 0], traj[4], atol=1e-8)
            np.testing.assert_allclose(a[:, leg, 2], traj[5], atol=1e-8)
    # apex at Tm/2
    pa = gait.foot_targets(t0 + T_HALF / 2)[0]
    assert pa[RF, 2] - hip[RF, 2] + S0 == pytest.approx(H)
    assert pa[LH, 2] - hip[LH, 2] + S0 == pytest.approx(H)


@pytest.mark.parametrize("profile", PROFILES)
def test_body_advances_one_step_per_half_cycle(profile: str) -> None:
    gait = make(stance_profile=profile)
    starts = boundaries(gait, 40)
    x = np.array([gait.body_position(t) for t in starts])
    steps = np.diff(x)
    assert np.all(np.diff(steps) >= -1e-15)  # the ramp only grows the step
    assert steps[0] > 0.0 and steps[0] < 0.25
    n_ramp = int(np.ceil(gait.gait.ramp_time / T_HALF)) + 1
    np.testing.assert_allclose(steps[n_ramp:], 0.25, atol=1e-12)  # ramped
    # 0.5 m/s average over whole cycles once ramped
    t1, t2 = starts[10], starts[30]
    assert (gait.body_position(t2) - gait.body_position(t1)) / (t2 - t1) == pytest.approx(0.5)
    if profile == "linear":
        for t in np.linspace(starts[n_ramp + 2] + 0.01, starts[20] - 0.01, 50):
            assert gait.body_velocity(float(t)) == pytest.approx(0.5)
            assert gait.body_acceleration(float(t)) == 0.0


def test_body_position_is_closed_form_far_in_time() -> None:
    gait = make()
    base = gait.body_position(4.0)  # start of a half cycle after the ramp
    n = 200_000  # half cycles later
    assert gait.body_position(4.0 + n * T_HALF) == pytest.approx(base + n * 0.25, abs=1e-9)
    assert gait.body_position(4.0 + n * T_HALF + 0.25) == pytest.approx(
        base + n * 0.25 + 0.125, abs=1e-9
    )


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize(("stand", "ramp"), [(1.0, 1.0), (0.0, 0.0), (0.45, 2.2)])
def test_stance_feet_are_stationary_in_the_world(profile: str, stand: float, ramp: float) -> None:
    """Key consistency: planned body x + stance foot x in {h} is constant in a stance phase."""
    gait = make(stance_profile=profile, stand_time=stand, ramp_time=ramp)
    z_com = gait.nominal_com_height
    for k, tb in enumerate(boundaries(gait, 12)[:-1]):
        stance = [LF, RH] if k % 2 == 0 else [RF, LH]
        ts = np.linspace(tb + 1e-9, tb + T_HALF - 1e-9, 41)
        world = np.array([gait.foot_positions_world(float(t)) for t in ts])
        for leg in stance:
            np.testing.assert_allclose(world[:, leg] - world[0, leg], 0.0, atol=1e-12)
            assert world[0, leg, 2] == pytest.approx(ROBOT.foot_radius)  # on the ground
            for t in ts:
                _, v, a = gait.foot_targets(float(t))
                bx = gait.body_position(float(t))
                p = gait.foot_targets(float(t))[0]
                assert bx + p[leg, 0] == pytest.approx(world[0, leg, 0], abs=1e-12)
                assert v[leg, 0] + gait.body_velocity(float(t)) == pytest.approx(0.0, abs=1e-12)
                assert a[leg, 0] + gait.body_acceleration(float(t)) == pytest.approx(0.0, abs=1e-9)
                np.testing.assert_array_equal(v[leg, 1:], 0.0)
        assert z_com == pytest.approx(ROBOT.h + 0.62 + ROBOT.foot_radius)


@pytest.mark.parametrize("profile", PROFILES)
def test_foot_lands_where_it_stands_and_never_drifts(profile: str) -> None:
    """Touch-down spot = the spot it stands on, and each step moves it 2 S once ramped."""
    gait = make(stance_profile=profile)
    starts = boundaries(gait, 20)
    landing = []
    for k in range(1, 20, 2):  # RF stands in odd half cycles
        w_end_swing = gait.foot_positions_world(starts[k] - 1e-12)[RF]
        w_stance = gait.foot_positions_world(starts[k] + 0.2)[RF]
        np.testing.assert_allclose(w_end_swing, w_stance, atol=1e-9)
        landing.append(w_stance[0])
    np.testing.assert_allclose(np.diff(landing)[3:], 0.5, atol=1e-12)
    # the swing foot's world velocity is zero at lift-off and touch-down (zero impact)
    for tb in starts[4:12]:
        for t in (tb + 1e-12, tb + T_HALF - 1e-12):
            v = gait.foot_targets(t)[1]
            vb = gait.body_velocity(t)
            np.testing.assert_allclose(v[:, 0] + vb, 0.0, atol=1e-9)


def test_feet_stay_within_half_a_step_of_the_hip_and_lift_at_most_H() -> None:
    for ramp in (0.0, 1.0, 2.5):
        gait = make(ramp_time=ramp)
        ts = np.arange(0.0, 8.0, 0.002)
        p, _, _ = sample(gait, ts)
        rel = p - hips()
        assert np.abs(rel[:, :, 0]).max() <= 0.125 + 1e-12
        np.testing.assert_array_equal(rel[:, :, 1], 0.0)
        assert rel[:, :, 2].min() >= -0.62 - 1e-12
        assert rel[:, :, 2].max() <= -0.62 + 0.10 + 1e-12


def test_ramp_grows_step_length_and_lift_smoothly() -> None:
    gait = make(ramp_time=3.0)
    starts = boundaries(gait, 12)
    lifts = [
        gait.foot_targets(tb + T_HALF / 2)[0][RF if k % 2 == 0 else LF, 2] - (-ROBOT.h - 0.62)
        for k, tb in enumerate(starts[:-1])
    ]
    assert all(b >= a for a, b in zip(lifts, lifts[1:], strict=False))
    assert 0.0 < lifts[0] < 0.02
    assert lifts[-1] == pytest.approx(0.10)


def test_trot_in_place() -> None:
    gait = make(step_length=0.0)
    for t in np.linspace(0.0, 5.0, 101):
        assert gait.body_position(float(t)) == 0.0
        p = gait.foot_targets(float(t))[0]
        np.testing.assert_allclose(p[:, 0], hips()[:, 0], atol=1e-15)


@pytest.mark.parametrize("t", [-0.001, math.nan, math.inf, -math.inf])
def test_bad_times_raise(t: float) -> None:
    gait = make()
    for method in (
        gait.foot_targets,
        gait.in_stance,
        gait.phase,
        gait.body_position,
        gait.body_velocity,
        gait.swing_progress,
    ):
        with pytest.raises(ParameterError) as err:
            method(t)
        assert err.value.field == "t"


def test_unreachable_gait_is_rejected() -> None:
    with pytest.raises(ParameterError) as err:
        TrotGait(GaitParams(), small_robot())
    assert err.value.field == "stance_height"
    with pytest.raises(ParameterError) as err:
        TrotGait(GaitParams(lift_height=0.6), ROBOT)
    assert err.value.field == "lift_height"
    TrotGait(GaitParams(stance_height=0.33, step_length=0.1, lift_height=0.06), small_robot())
    with pytest.raises(ParameterError) as err:
        TrotGait({"step_length": 0.25}, ROBOT)  # type: ignore[arg-type]
    assert err.value.field == "gait"


def test_body_positions_are_body_position_at_each_time() -> None:
    plan = TrotGait(GaitParams(), RobotParams())
    ts = np.linspace(0.0, 9.0, 901)
    xs = plan.body_positions(ts)
    assert xs.tolist() == [plan.body_position(t) for t in ts.tolist()]
    assert plan.body_positions(ts.reshape(17, 53)).shape == (17, 53)
    with pytest.raises(ParameterError):
        plan.body_positions([1.0, -0.5])


def test_log_plan_is_the_plans_position_speed_and_stance() -> None:
    from quadvmc.gait import GaitParams, TrotGait

    plan = TrotGait(GaitParams(), RobotParams())
    for t in np.linspace(0.0, 6.0, 613):
        x, v, stance = plan.log_plan(float(t))
        assert x == plan.body_position(float(t)) and v == plan.body_velocity(float(t))
        assert stance == tuple(plan.in_stance(float(t)).astype(float).tolist())
    with pytest.raises(ParameterError):
        plan.log_plan(-1.0)
