"""Tests of the generated MuJoCo model (quadvmc.sim.mjcf)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from quadvmc.errors import ParameterError
from quadvmc.model.params import (
    JOINT_NAMES,
    LEG_NAMES,
    RobotParams,
    leg_signs,
    paper_robot,
    small_robot,
)
from quadvmc.sim.mjcf import (
    IMU_SENSORS,
    MjcfOptions,
    ModelIndex,
    actuator_names,
    all_joint_names,
    build_mjcf,
    default_trunk_height,
    foot_names,
    joint_names,
    joint_sensor_names,
    load_model,
    servo_ctrl,
    touch_sensor_names,
)

ROBOTS = {"paper": paper_robot(), "small": small_robot()}


def _jid(model: mujoco.MjModel, name: str) -> int:
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    assert i >= 0, name
    return i


def _no_warnings(data: mujoco.MjData) -> dict[str, int]:
    """Names and counts of every MuJoCo warning raised so far."""
    out = {}
    for i in range(int(mujoco.mjtWarning.mjNWARNING)):
        if data.warning[i].number:
            out[mujoco.mjtWarning(i).name] = int(data.warning[i].number)
    return out


def standing_pose(robot: RobotParams, thigh: float = -0.6) -> tuple[np.ndarray, float]:
    """Joint angles (3,) putting each foot straight below its thigh joint, and the
    trunk height [m] at which the feet then touch the floor (independent of the
    kinematics module: plain trigonometry of the sagittal chain)."""
    t2 = thigh
    t23 = math.asin(-robot.l2 * math.sin(t2) / robot.l3)
    theta = np.array([0.0, t2, t23 - t2])
    z = robot.h + robot.l1 + robot.l2 * math.cos(t2) + robot.l3 * math.cos(t23) + robot.foot_radius
    return theta, z


# ----------------------------------------------------------------------------- structure
@pytest.mark.parametrize("robot_name", sorted(ROBOTS))
@pytest.mark.parametrize("fixed_base", [False, True])
def test_model_loads_with_named_joints(robot_name: str, fixed_base: bool) -> None:
    robot = ROBOTS[robot_name]
    model = load_model(robot, MjcfOptions(fixed_base=fixed_base))
    hinges = [
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
        for j in range(model.njnt)
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
    ]
    assert sorted(hinges) == sorted(all_joint_names())
    assert len(hinges) == 12
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    if fixed_base:
        assert free == []
        assert model.nq == model.nv == 12
    else:
        assert [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in free] == ["root"]
        assert model.nq == 19 and model.nv == 18
    assert model.nu == 12
    for name in actuator_names():
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name) >= 0
    for name in ("trunk", *(f"{leg}_{j}" for leg in LEG_NAMES for j in JOINT_NAMES)):
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0, name
    for name in ("imu", *foot_names()):
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name) >= 0, name
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "track") >= 0
    assert model.cam_mode[0] == mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM


@pytest.mark.parametrize("robot_name", sorted(ROBOTS))
def test_joint_ranges_equal_params(robot_name: str) -> None:
    robot = ROBOTS[robot_name].replace(knee_sign=(1, -1, 1, -1))
    model = load_model(robot)
    for leg in LEG_NAMES:
        limits = robot.joint_limits(leg)
        for k, name in enumerate(joint_names(leg)):
            j = _jid(model, name)
            assert model.jnt_limited[j] == 1
            np.testing.assert_array_equal(model.jnt_range[j], limits[k])


@pytest.mark.parametrize("robot_name", sorted(ROBOTS))
def test_mass_and_inertia_equal_params(robot_name: str) -> None:
    robot = ROBOTS[robot_name]
    model = load_model(robot)
    assert abs(float(np.sum(model.body_mass)) - robot.total_mass) < 1e-12
    links = {"hip": robot.hip_link, "thigh": robot.thigh, "calf": robot.calf}
    bodies = {"trunk": robot.trunk} | {
        f"{leg}_{j}": links[j] for leg in LEG_NAMES for j in JOINT_NAMES
    }
    for name, link in bodies.items():
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        assert model.body_mass[b] == pytest.approx(link.mass, abs=1e-12)
        np.testing.assert_allclose(model.body_ipos[b], link.com, atol=1e-12)
        np.testing.assert_allclose(model.body_inertia[b], link.inertia, atol=1e-12)
        # principal axes along the body (= trunk-parallel) axes
        np.testing.assert_allclose(model.body_iquat[b], [1, 0, 0, 0], atol=1e-12)


def test_only_feet_collide_and_only_with_the_floor() -> None:
    model = load_model(paper_robot())
    feet = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in foot_names()}
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    assert floor >= 0
    np.testing.assert_allclose(model.geom_friction[floor, 0], 0.6)

    def collides(g1: int, g2: int) -> bool:
        return bool(
            (model.geom_contype[g1] & model.geom_conaffinity[g2])
            or (model.geom_contype[g2] & model.geom_conaffinity[g1])
        )

    for g in range(model.ngeom):
        if g in feet:
            assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
            assert collides(g, floor)
            assert not any(collides(g, f) for f in feet)
            np.testing.assert_allclose(model.geom_friction[g, 0], 0.6)
        elif g != floor:
            assert model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0


def test_sensors_named_and_read_the_state() -> None:
    robot = paper_robot()
    model = load_model(robot, MjcfOptions(floor=False))
    index = ModelIndex.from_model(model)
    names = set(index.sensor_adr)
    expected = set(IMU_SENSORS) | {n for pair in joint_sensor_names() for n in pair}
    expected |= set(touch_sensor_names())
    assert names == expected
    assert index.sensor_adr["imu_quat"][1] == 4
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    root = index.root_qpos_adr
    assert root is not None
    data.qpos[index.qpos_adr.ravel()] = rng.uniform(-0.5, 0.5, 12)
    quat = rng.normal(size=4)
    data.qpos[root + 3 : root + 7] = quat / np.linalg.norm(quat)
    data.qvel[:] = rng.normal(size=model.nv)
    mujoco.mj_forward(model, data)
    for leg in LEG_NAMES:
        row = index.leg_row(leg)
        for k, jname in enumerate(joint_names(leg)):
            assert index.sensor(data, f"{jname}_pos")[0] == data.qpos[index.qpos_adr[row, k]]
            assert index.sensor(data, f"{jname}_vel")[0] == data.qvel[index.dof_adr[row, k]]
    q_imu = index.sensor(data, "imu_quat")  # [w, x, y, z], sign-ambiguous
    q_root = data.qpos[root + 3 : root + 7]
    assert abs(abs(float(q_imu @ q_root)) - 1.0) < 1e-12
    # gyro: angular velocity in the trunk frame = the free joint's rotational qvel
    adr = index.root_dof_adr
    assert adr is not None
    np.testing.assert_allclose(index.sensor(data, "imu_gyro"), data.qvel[adr + 3 : adr + 6])
    # accelerometer of the trunk held still: +g, up in the trunk frame
    fixed = load_model(robot, MjcfOptions(fixed_base=True, floor=False))
    fixed_data = mujoco.MjData(fixed)
    mujoco.mj_forward(fixed, fixed_data)
    fixed_index = ModelIndex.from_model(fixed)
    np.testing.assert_allclose(fixed_index.sensor(fixed_data, "imu_acc"), [0, 0, 9.81], atol=1e-12)
    np.testing.assert_allclose(fixed_index.sensor(fixed_data, "imu_quat"), [1, 0, 0, 0])
    with pytest.raises(ParameterError) as err:
        index.sensor(data, "imu_framepos")
    assert err.value.field == "sensor"


# ----------------------------------------------------------------------------- geometry
@pytest.mark.parametrize("robot_name", sorted(ROBOTS))
@pytest.mark.parametrize("fixed_base", [False, True])
def test_zero_configuration_geometry(robot_name: str, fixed_base: bool) -> None:
    robot = ROBOTS[robot_name]
    options = MjcfOptions(fixed_base=fixed_base, trunk_height=None if fixed_base else 1.3)
    model = load_model(robot, options)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    offset = np.zeros(3) if fixed_base else np.array([0.0, 0.0, 1.3])
    index = ModelIndex.from_model(model)
    L = robot.l1 + robot.l2 + robot.l3
    for leg in LEG_NAMES:
        s = leg_signs(leg)
        p_hip = np.array([s.iota * robot.a, s.m * robot.b, -robot.h])
        points = [p_hip, p_hip + [0, 0, -robot.l1], p_hip + [0, 0, -robot.l1 - robot.l2]]
        axes = [np.array([-s.m, 0, 0]), np.array([0, -s.iota, 0]), np.array([0, -s.iota, 0])]
        for k, name in enumerate(joint_names(leg)):
            j = _jid(model, name)
            np.testing.assert_allclose(data.xanchor[j] - offset, points[k], atol=1e-12)
            np.testing.assert_allclose(data.xaxis[j], axes[k], atol=1e-12)
            body = index.body_id[index.leg_row(leg), k]
            np.testing.assert_allclose(data.xpos[body] - offset, points[k], atol=1e-12)
            np.testing.assert_allclose(data.xmat[body].reshape(3, 3), np.eye(3), atol=1e-12)
        site = index.foot_site_id[index.leg_row(leg)]
        np.testing.assert_allclose(data.site_xpos[site] - offset, p_hip + [0, 0, -L], atol=1e-12)
        geom = index.foot_geom_id[index.leg_row(leg)]
        np.testing.assert_allclose(data.geom_xpos[geom], data.site_xpos[site], atol=1e-12)
        assert model.geom_size[geom, 0] == robot.foot_radius
    np.testing.assert_allclose(data.site_xpos[index.imu_site_id] - offset, 0.0, atol=1e-12)


def test_default_trunk_height_puts_straight_feet_on_the_floor() -> None:
    robot = paper_robot()
    model = load_model(robot)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    index = ModelIndex.from_model(model)
    assert data.xpos[index.trunk_body_id][2] == pytest.approx(default_trunk_height(robot))
    for site in index.foot_site_id:
        assert data.site_xpos[site][2] == pytest.approx(robot.foot_radius, abs=1e-12)


# ----------------------------------------------------------------------------- dynamics
@pytest.mark.parametrize("robot_name", sorted(ROBOTS))
def test_standing_500_steps_without_warning(robot_name: str) -> None:
    """The free-base robot held by its servos stands on the floor for 0.5 s: no MuJoCo
    warning, no NaN, all four feet in contact, the trunk neither falls nor tips."""
    robot = ROBOTS[robot_name]
    theta, z0 = standing_pose(robot)
    options = MjcfOptions(trunk_height=z0)
    model = load_model(robot, options)
    data = mujoco.MjData(model)
    index = ModelIndex.from_model(model)
    for row in range(4):
        data.qpos[index.qpos_adr[row]] = theta
        data.ctrl[index.actuator_id[row]] = options.servo_kp * theta
    mujoco.mj_forward(model, data)
    for site in index.foot_site_id:
        assert data.site_xpos[site][2] == pytest.approx(robot.foot_radius, abs=1e-9)
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert _no_warnings(data) == {}
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    adr = index.root_qpos_adr
    assert adr is not None
    assert abs(data.qpos[adr + 2] - z0) < 0.05 * z0
    assert abs(data.qpos[adr + 3]) > math.cos(math.radians(2.0) / 2)  # tilt below 2 deg
    assert np.max(np.abs(data.qvel)) < 0.02  # at rest [m/s, rad/s]
    feet = set(index.foot_geom_id.tolist())
    touching = {int(g) for c in data.contact[: data.ncon] for g in (c.geom1, c.geom2) if g in feet}
    assert touching == feet


@pytest.mark.parametrize("scale", [0.01, 1.0])
def test_actuator_is_a_clipped_pd_servo(scale: float) -> None:
    robot = paper_robot()
    options = MjcfOptions(fixed_base=True, floor=False, servo_kp=1500.0, servo_kd=25.0)
    model = load_model(robot, options)
    data = mujoco.MjData(model)
    index = ModelIndex.from_model(model)
    rng = np.random.default_rng(11)
    for _ in range(5):
        data.qpos[:] = rng.uniform(-0.5, 0.5, model.nq)
        data.qvel[:] = rng.normal(scale=2.0, size=model.nv)
        q_set = data.qpos[index.qpos_adr.ravel()] + rng.normal(scale=scale, size=12)
        data.ctrl[:] = 1500.0 * q_set  # the set-point torque kp q_set
        mujoco.mj_forward(model, data)
        for row, leg in enumerate(LEG_NAMES):
            for k in range(3):
                a = index.actuator_id[row, k]
                q = data.qpos[index.qpos_adr[row, k]]
                qd = data.qvel[index.dof_adr[row, k]]
                tau = data.ctrl[a] - 1500.0 * q - 25.0 * qd
                tau_max = robot.torque_limits[k]
                expected = min(max(tau, -tau_max), tau_max)
                assert data.actuator_force[a] == pytest.approx(expected, rel=1e-12, abs=1e-9), leg
                assert data.qfrc_actuator[index.dof_adr[row, k]] == pytest.approx(
                    expected, rel=1e-12, abs=1e-9
                )
    if scale == 1.0:  # the large offsets must have hit the limit somewhere
        assert np.any(np.abs(data.actuator_force) == robot.torque_limits[0])


def test_servo_ctrl_realises_pd_plus_feedforward() -> None:
    robot = paper_robot()
    options = MjcfOptions(fixed_base=True, floor=False)
    model = load_model(robot, options)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(5)
    data.qpos[:] = rng.uniform(-0.3, 0.3, 12)
    data.qvel[:] = rng.normal(size=12)
    q_des = data.qpos + rng.normal(scale=0.005, size=12)
    qd_des = rng.normal(size=12)
    tau_ff = rng.normal(scale=20.0, size=12)
    data.ctrl[:] = servo_ctrl(q_des, qd_des, tau_ff, options.servo_kp, options.servo_kd)
    mujoco.mj_forward(model, data)
    expected = (
        options.servo_kp * (q_des - data.qpos) + options.servo_kd * (qd_des - data.qvel) + tau_ff
    )
    assert np.all(np.abs(expected) < 200.0)
    np.testing.assert_allclose(data.actuator_force, expected, rtol=1e-10, atol=1e-9)


def test_options_reach_the_model() -> None:
    options = MjcfOptions(
        timestep=0.002,
        friction=0.8,
        solref=(0.01, 0.9),
        gravity=3.7,
        integrator="RK4",
        joint_armature=0.01,
        joint_damping=0.5,
        cone="pyramidal",
    )
    model = load_model(paper_robot(), options)
    assert model.opt.timestep == 0.002
    np.testing.assert_allclose(model.opt.gravity, [0, 0, -3.7])
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    foot = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "RF_foot")
    np.testing.assert_allclose(model.geom_friction[foot, 0], 0.8)
    np.testing.assert_allclose(model.geom_solref[foot], [0.01, 0.9])
    np.testing.assert_allclose(model.dof_armature[6:], 0.01)
    np.testing.assert_allclose(model.dof_damping[6:], 0.5)
    np.testing.assert_allclose(model.dof_armature[:6], 0.0)  # the free joint: none


def test_small_robot_builds_from_parameters_alone() -> None:
    a = build_mjcf(paper_robot())
    b = build_mjcf(small_robot())
    assert a != b
    model = mujoco.MjModel.from_xml_string(b)
    assert abs(float(np.sum(model.body_mass)) - small_robot().total_mass) < 1e-12
    assert build_mjcf(small_robot()) == b  # deterministic


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("timestep", 0.0),
        ("timestep", float("nan")),
        ("friction", -0.1),
        ("solref", (0.005,)),
        ("solref", (0.0015, 1.0)),  # below 2 * timestep
        ("solimp", (0.9, 0.95, 0.001)),
        ("solimp", (0.9, 1.5, 0.001, 0.5, 2.0)),
        ("cone", "round"),
        ("fixed_base", 1),
        ("floor", "yes"),
        ("gravity", -9.81),
        ("servo_kp", -1.0),
        ("servo_kd", -1.0),
        ("joint_armature", -0.1),
        ("joint_damping", float("inf")),
        ("integrator", "euler"),
        ("trunk_height", -0.5),
        ("impratio", 0.0),
    ],
)
def test_bad_options_raise_parameter_error(field: str, value: object) -> None:
    with pytest.raises(ParameterError) as err:
        MjcfOptions(**{field: value})  # type: ignore[arg-type]
    assert err.value.field == field
    assert field in str(err.value)


def test_bad_names_raise() -> None:
    with pytest.raises(ParameterError):
        joint_names("XX")
    with pytest.raises(ParameterError):
        build_mjcf("robot")  # type: ignore[arg-type]


def test_options_round_trip_through_plain_data() -> None:
    options = MjcfOptions(solref=[0.01, 0.8], friction=0.9, trunk_height=0.7)  # type: ignore[arg-type]
    assert options.solref == (0.01, 0.8)
    assert hash(options) == hash(MjcfOptions.from_dict(options.to_dict()))
    assert MjcfOptions.from_dict(options.to_dict()) == options
    assert options.replace(floor=False).floor is False
    with pytest.raises(ParameterError) as err:
        MjcfOptions.from_dict({"timestp": 0.001})
    assert err.value.field == "mjcf.timestp"
    with pytest.raises(ParameterError) as err:
        MjcfOptions.from_dict({"servo_kp": -1.0})
    assert err.value.field == "mjcf.servo_kp"
