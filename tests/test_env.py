"""The simulator interface (quadvmc.sim.env): reset, conventions, sensors, commands, errors."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quadvmc.errors import ParameterError, SimulationError
from quadvmc.interface import READINGS_LAYOUT, JointCommand, Observation
from quadvmc.model.params import RobotParams
from quadvmc.model.quadruped import Quadruped
from quadvmc.sim.env import MujocoSim, SensorNoise, SimIndex
from quadvmc.sim.mjcf import MjcfOptions

STANCE_HEIGHT = 0.62  # [m]


def stance(robot: RobotParams) -> tuple[np.ndarray, float]:
    """Nominal joint angles (4, 3) and the CoM height [m] at which the feet touch."""
    quad = Quadruped(robot)
    return quad.ik(quad.nominal_feet(STANCE_HEIGHT)), robot.h + STANCE_HEIGHT + robot.foot_radius


def warnings_of(data: mujoco.MjData) -> dict[str, int]:
    return {
        mujoco.mjtWarning(i).name: int(data.warning[i].number)
        for i in range(int(mujoco.mjtWarning.mjNWARNING))
        if data.warning[i].number
    }


def hold(q0: np.ndarray) -> JointCommand:
    """The command reset leaves in force: hold the joints at q0 (4, 3) [rad]."""
    return JointCommand(q0, np.zeros((4, 3)), np.zeros((4, 3)))


def run_for(sim: MujocoSim, cmd: JointCommand, n: int) -> Observation:
    """n control periods of ``cmd``; the last observation."""
    for _ in range(n):
        obs = sim.step(cmd)
    return obs


def floating(robot: RobotParams) -> MujocoSim:
    """No gravity, no floor: the robot floats as a free rigid body."""
    return MujocoSim(robot, MjcfOptions(gravity=0.0, floor=False))


def test_reset_puts_the_trunk_level_at_the_height(robot: RobotParams) -> None:
    sim = MujocoSim(robot)
    q0, z0 = stance(robot)
    obs = sim.reset(q0, z0 + 0.01)
    truth = sim.truth()
    assert obs.t == 0.0 and obs.truth is not None
    np.testing.assert_array_equal(obs.truth.p, truth.p)
    assert obs.q == pytest.approx(q0)
    assert truth.p == pytest.approx([0.0, 0.0, z0 + 0.01])
    assert truth.R == pytest.approx(np.eye(3))
    assert np.all(truth.v == 0.0) and np.all(truth.omega == 0.0)
    q, qd, _ = sim.joint_state()
    assert q == pytest.approx(q0.ravel())
    assert np.all(qd == 0.0)
    assert sim.time == 0.0 and sim.timestep == pytest.approx(0.001)


def test_standing_holds_all_four_feet_on_the_floor_without_warnings(
    robot: RobotParams,
) -> None:
    sim = MujocoSim(robot)
    q0, z0 = stance(robot)
    sim.reset(q0, z0)
    run_for(sim, hold(q0), 300)  # 0.3 s holding the stance
    assert sim.time == pytest.approx(0.3)
    assert sim.contacts().tolist() == [True, True, True, True]
    assert warnings_of(sim.data) == {}
    truth = sim.truth()
    assert truth.p[2] == pytest.approx(z0, abs=0.01)  # sags less than 1 cm
    assert abs(truth.rpy[0]) < 1e-3 and abs(truth.rpy[1]) < 1e-3


def test_log_state_is_mujocos_state_and_contacts(robot: RobotParams) -> None:
    """log_state (one kernel) against MuJoCo's arrays and contact structs read in Python."""
    sim = MujocoSim(robot)
    q0, z0 = stance(robot)
    sim.reset(q0, z0 + 0.004)
    for n in (1, 40, 200):
        run_for(sim, hold(q0), n)
        d = sim.data
        row = sim.log_state()
        a, v = sim.index.root_qpos_adr, sim.index.root_dof_adr
        q, qd, tau = sim.joint_state()
        feet = {int(g): i for i, g in enumerate(sim.index.foot_geom_id)}
        touching = [0.0] * 4
        for k in range(d.ncon):
            g1, g2 = int(d.contact[k].geom1), int(d.contact[k].geom2)
            for g, other in ((g1, g2), (g2, g1)):
                if g in feet and other not in feet:
                    touching[feet[g]] = 1.0
        expected = [*d.qpos[a : a + 7], *d.qvel[v : v + 6], *q, *qd, *tau, *touching]
        assert row == expected
        assert sim.contacts().tolist() == [c == 1.0 for c in touching]


def test_the_truths_precomputed_rpy_is_that_of_its_R(robot: RobotParams) -> None:
    from quadvmc.interface import rpy_from_matrix

    sim = MujocoSim(robot)
    q0, z0 = stance(robot)
    sim.reset(q0, z0 + 0.05)  # dropped from 5 cm: it tips and bounces a little
    sim.set_external_wrench(np.array([30.0, 60.0, 0.0]))
    for _ in range(50):
        truth = run_for(sim, hold(q0), 5).truth
        assert truth is not None and truth.rpy_of_R is not None
        assert truth.rpy == rpy_from_matrix(truth.R)
    assert abs(truth.rpy[0]) > 1e-4  # it did tilt


def test_no_contacts_when_lifted(robot: RobotParams) -> None:
    sim = MujocoSim(robot)
    q0, z0 = stance(robot)
    sim.reset(q0, z0 + 0.2)
    run_for(sim, hold(q0), 10)
    assert not sim.contacts().any()


def test_free_joint_velocity_convention(robot: RobotParams) -> None:
    """qvel[0:3] is the linear velocity in {w}, qvel[3:6] the angular velocity in {s}:
    checked against finite differences of qpos over one step of a floating robot."""
    sim = floating(robot)
    q0, _ = stance(robot)
    sim.reset(q0, 1.0)
    d = sim.data
    R0 = Rotation.from_euler("ZYX", [0.9, -0.4, 0.3])
    v_w = np.array([0.3, -0.2, 0.4])  # [m/s]
    w_s = np.array([0.5, 0.8, -0.6])  # [rad/s]
    a, v = sim._root_q, sim._root_v
    d.qpos[a + 3 : a + 7] = np.roll(R0.as_quat(), 1)
    d.qvel[v : v + 3] = v_w
    d.qvel[v + 3 : v + 6] = w_s
    mujoco.mj_forward(sim.model, d)
    truth0 = sim.truth()
    assert truth0.v == pytest.approx(v_w) and truth0.omega == pytest.approx(w_s)
    # MuJoCo's own object velocity in the trunk frame, [rot; lin]
    res = np.zeros(6)
    mujoco.mj_objectVelocity(sim.model, d, mujoco.mjtObj.mjOBJ_BODY, sim._trunk, res, 1)
    assert res[:3] == pytest.approx(w_s, abs=1e-9)
    assert res[3:] == pytest.approx(R0.as_matrix().T @ v_w, abs=1e-9)
    p0 = truth0.p.copy()
    dt = sim.timestep
    obs = sim.step(hold(q0))
    # the IMU's gyro reads the same body-frame rate (of the step's start: see step)
    assert obs.gyro == pytest.approx(w_s, abs=1e-9)
    truth1 = sim.truth()
    assert (truth1.p - p0) / dt == pytest.approx(v_w, abs=1e-3)
    rotvec = Rotation.from_matrix(truth0.R.T @ truth1.R).as_rotvec()  # R1 = R0 exp([w_s] dt)
    assert rotvec / dt == pytest.approx(w_s, abs=2e-3)
    # the world-frame reading would be far off
    assert np.linalg.norm(R0.as_matrix() @ w_s - w_s) > 0.5


def test_ideal_sensors_read_the_truth(robot: RobotParams) -> None:
    sim = floating(robot)
    q0, _ = stance(robot)
    sim.reset(q0 + 0.05, 1.0)
    d = sim.data
    d.qpos[sim._root_q + 3 : sim._root_q + 7] = np.roll(
        Rotation.from_euler("ZYX", [0.2, 0.1, -0.3]).as_quat(), 1
    )
    d.qvel[sim._root_v + 3 : sim._root_v + 6] = (0.2, -0.1, 0.3)
    d.qvel[sim._dadr] = np.linspace(-1.0, 1.0, 12)
    mujoco.mj_forward(sim.model, d)
    truth = sim.truth()  # the readings of a step are of its start (see step)
    quat = np.array(d.qpos[sim._root_q + 3 : sim._root_q + 7])
    q, qd, _ = sim.joint_state()
    obs = sim.step(hold(q0 + 0.05))
    assert obs.truth is not None
    assert obs.quat == pytest.approx(quat)
    assert obs.gyro == pytest.approx(truth.omega, abs=1e-12)
    assert obs.q.ravel() == pytest.approx(q, abs=1e-12)
    assert obs.qd.ravel() == pytest.approx(qd, abs=1e-12)
    # standing on the floor under gravity it reads +g up, in {s}
    sim = MujocoSim(robot)
    q0, z0 = stance(robot)
    sim.reset(q0, z0)
    assert run_for(sim, hold(q0), 300).acc == pytest.approx([0.0, 0.0, 9.81], abs=0.05)


NOISE = SensorNoise(gyro=0.02, acc=0.1, orientation=0.01, joint_pos=0.002, joint_vel=0.05)


def test_the_observation_s_fields_are_its_readings(robot: RobotParams) -> None:
    q0, z0 = stance(robot)
    obs = []
    for noise in (None, NOISE):
        sim = MujocoSim(robot, noise=noise, seed=3)
        sim.reset(q0, z0)
        obs.append(run_for(sim, hold(q0), 50))
    for o in obs:
        r = o.readings.copy()
        for name, start, stop, _ in READINGS_LAYOUT:
            np.testing.assert_array_equal(getattr(o, name).reshape(-1), r[start:stop])
    # the noise is in the readings themselves
    diff = obs[1].readings - obs[0].readings
    assert np.all(diff[4:34] != 0.0)
    assert np.abs(diff[10:22]).max() < 5 * NOISE.joint_pos


def test_noisy_sensors_are_seeded_and_have_the_configured_spread(robot: RobotParams) -> None:
    """Noisy simulators against an ideal one stepped alike (the noise does not touch the
    dynamics): the readings' errors are the noise alone."""
    q0, z0 = stance(robot)
    sims = [MujocoSim(robot, noise=NOISE, seed=s) for s in (7, 7, 8)]
    ideal = MujocoSim(robot)
    obs: list[list[Observation]] = [[], [], [], []]
    for s, o in zip((*sims, ideal), obs, strict=True):
        o.append(s.reset(q0, z0))
        o.extend(s.step(hold(q0)) for _ in range(1999))
    same = all(
        np.array_equal(a.gyro, b.gyro)
        and np.array_equal(a.q, b.q)
        and np.array_equal(a.quat, b.quat)
        for a, b in zip(obs[0], obs[1], strict=True)
    )
    assert same
    assert not np.array_equal(obs[0][0].gyro, obs[2][0].gyro)
    noisy, ref = obs[0], obs[3]
    for a, b in zip(noisy, ref, strict=True):  # the truth is the same
        assert a.truth is not None and b.truth is not None
        np.testing.assert_array_equal(a.truth.p, b.truth.p)

    def err(name: str) -> np.ndarray:
        pairs = zip(noisy, ref, strict=True)
        return np.array([getattr(a, name) - getattr(b, name) for a, b in pairs])

    gyro, acc = err("gyro"), err("acc")
    q, qd = err("q").reshape(-1, 12), err("qd").reshape(-1, 12)
    att = np.array(
        [
            (
                Rotation.from_quat(np.roll(a.quat, -1))
                * Rotation.from_quat(np.roll(b.quat, -1)).inv()
            ).as_rotvec()
            for a, b in zip(noisy, ref, strict=True)
        ]
    )
    n = len(noisy)
    for e, sigma in (
        (gyro, NOISE.gyro),
        (acc, NOISE.acc),
        (q, NOISE.joint_pos),
        (qd, NOISE.joint_vel),
        (att, NOISE.orientation),
    ):
        assert np.all(np.abs(e.mean(axis=0)) < 5 * sigma / math.sqrt(n))
        assert e.std(axis=0) == pytest.approx(np.full(e.shape[1], sigma), rel=0.1)
    for o in noisy[:10]:  # the noisy attitude is still a unit quaternion
        assert np.linalg.norm(o.quat) == pytest.approx(1.0)


def test_sensor_noise_rejects_negative_values() -> None:
    with pytest.raises(ParameterError) as exc:
        SensorNoise(gyro=-0.1)
    assert exc.value.field == "noise.gyro"
    assert not SensorNoise().any and SensorNoise(acc=0.1).any


def test_step_realises_the_servo_law(robot: RobotParams, rng: np.random.Generator) -> None:
    """actuator torque = kp (q_des - q) + kd (qd_des - qd) + tau_ff below the limit (of
    the state the step starts from, where MuJoCo evaluates it)."""
    sim = floating(robot)
    q0, _ = stance(robot)
    sim.reset(q0, 1.0)
    qd = rng.uniform(-0.5, 0.5, 12)
    sim.data.qvel[sim._dadr] = qd
    q_des = q0 + rng.uniform(-0.02, 0.02, (4, 3))
    qd_des = rng.uniform(-0.5, 0.5, (4, 3))
    tau_ff = rng.uniform(-40.0, 40.0, (4, 3))
    sim.step(JointCommand(q_des, qd_des, tau_ff))
    _, _, tau = sim.joint_state()
    kp, kd = sim.options.servo_kp, sim.options.servo_kd
    expected = kp * (q_des.ravel() - q0.ravel()) + kd * (qd_des.ravel() - qd) + tau_ff.ravel()
    assert np.abs(expected).max() < min(robot.torque_limits)  # not saturated
    assert tau == pytest.approx(expected, abs=1e-6)


def test_servo_torque_saturates_at_the_limit(robot: RobotParams) -> None:
    sim = floating(robot)
    q0, _ = stance(robot)
    sim.reset(q0, 1.0)
    sim.step(JointCommand(q0, np.zeros((4, 3)), np.full((4, 3), 1e4)))
    _, _, tau = sim.joint_state()
    assert tau == pytest.approx(np.tile(robot.torque_limits, 4))


def test_external_force_acts_on_the_trunk_in_the_world_frame(robot: RobotParams) -> None:
    sim = floating(robot)
    q0, _ = stance(robot)
    sim.reset(q0, 1.0)
    d = sim.data
    d.qpos[sim._root_q + 3 : sim._root_q + 7] = np.roll(
        Rotation.from_euler("z", 90, degrees=True).as_quat(), 1
    )  # yawed: a body-frame force would go along world y
    mujoco.mj_forward(sim.model, d)
    F = np.array([90.0, 0.0, 45.0])  # [N] in {w}
    tau = np.array([0.0, 0.0, 3.0])  # [N m] in {w}
    sim.set_external_wrench(F, tau)
    assert np.array_equal(d.xfrc_applied[sim._trunk], [*F, *tau])
    assert np.array_equal(sim.external_force, F)
    steps = 100
    run_for(sim, hold(q0), steps)
    # momentum of the whole floating robot grows by F t, its angular momentum's vertical
    # part by tau_z t (F, at the trunk's CoM, has no vertical moment about the robot's)
    mujoco.mj_forward(sim.model, d)
    mujoco.mj_subtreeVel(sim.model, d)
    momentum = sim.model.body_subtreemass[0] * d.subtree_linvel[0]
    assert momentum == pytest.approx(F * steps * sim.timestep, rel=0.01, abs=0.01)
    angular = d.subtree_angmom[sim._trunk][2]
    assert angular == pytest.approx(tau[2] * steps * sim.timestep, rel=0.02)
    sim.set_external_wrench(np.zeros(3))
    assert np.all(d.xfrc_applied[sim._trunk] == 0.0)
    with pytest.raises(ValueError, match="wrench"):
        sim.set_external_wrench(np.zeros(2))


def test_a_diverging_state_raises_simulation_error(robot: RobotParams) -> None:
    sim = MujocoSim(robot)
    q0, z0 = stance(robot)
    sim.reset(q0, z0)
    sim.data.qvel[sim._root_v] = 1e12
    with pytest.raises(SimulationError, match="t = "):
        sim.step(hold(q0))


def _commands(q0: np.ndarray, rng: np.random.Generator, n: int) -> list[JointCommand]:
    """Commands near the stance with each gains mode of MujocoSim.step in turn: the
    model's gains, the command's own (stiff, soft, zero), the model's again."""
    out = []
    for k in range(n):
        q = q0 + rng.normal(0.0, 0.02, (4, 3))
        qd, tau = rng.normal(0.0, 0.1, (4, 3)), rng.normal(0.0, 5.0, (4, 3))
        phase = (k // 5) % 4
        if phase == 1:
            out.append(JointCommand(q, qd, tau, kp=np.full((4, 3), 800.0), kd=np.full((4, 3), 9.0)))
        elif phase == 2:
            kp = rng.uniform(0.0, 2000.0, (4, 3))
            kp[0] = 0.0
            out.append(JointCommand(q, qd, tau, kp=kp))
        else:
            out.append(JointCommand(q, qd, tau))
    return out


@pytest.mark.parametrize("n", [1, 3])
def test_step_is_the_servo_law_written_then_mj_step(robot: RobotParams, n: int) -> None:
    """step against MuJoCo driven by hand (set-points and gains written in Python, then
    n mj_step): the same state, set-points, gains and readings to the last bit, through
    every gains mode; n physics steps per control period."""
    from quadvmc.sim.mjcf import servo_ctrl

    q0, z0 = stance(robot)
    a = MujocoSim(robot, control_period=n * MjcfOptions().timestep)
    b = MujocoSim(robot)
    assert a.steps_per_tick == n and b.steps_per_tick == 1
    a.reset(q0, z0)
    b.reset(q0, z0)
    m, d, aid = b.model, b.data, b._aid
    kp0, kd0 = np.full((4, 3), b.options.servo_kp), np.full((4, 3), b.options.servo_kd)
    for cmd in _commands(q0, np.random.default_rng(5), 60):
        obs = a.step(cmd)
        kp = kp0 if cmd.kp is None else np.broadcast_to(cmd.kp, (4, 3))
        kd = kd0 if cmd.kd is None else np.broadcast_to(cmd.kd, (4, 3))
        m.actuator_biasprm[aid, 1] = -kp.reshape(-1)
        m.actuator_biasprm[aid, 2] = -kd.reshape(-1)
        d.ctrl[aid] = servo_ctrl(cmd.q_des, cmd.qd_des, cmd.tau_ff, kp, kd).reshape(-1)
        mujoco.mj_step(m, d, nstep=n)
        assert obs.t == d.time
        readings = a._index[SimIndex.readings : SimIndex.actuators]
        np.testing.assert_array_equal(obs.readings, d.sensordata[readings])
        assert obs.truth is not None
        np.testing.assert_array_equal(obs.truth.p, d.qpos[b._root_q : b._root_q + 3])
        np.testing.assert_array_equal(a.data.qpos, d.qpos)
        np.testing.assert_array_equal(a.data.ctrl, d.ctrl)
        np.testing.assert_array_equal(a.model.actuator_biasprm, m.actuator_biasprm)
    a.data.qvel[a._root_v] = 1e12
    t = a.time
    with pytest.raises(SimulationError, match=f"t = {t:.3f} s") as exc:
        a.step(hold(q0))
    assert exc.value.time == pytest.approx(t)


def test_mujoco_sim_is_a_simulator(robot: RobotParams) -> None:
    from quadvmc.sim.base import Simulator

    sim = MujocoSim(robot)
    assert isinstance(sim, Simulator)
    sim.close()


def test_a_control_period_off_the_physics_step_is_refused(robot: RobotParams) -> None:
    with pytest.raises(ParameterError) as exc:
        MujocoSim(robot, control_period=0.0015)
    assert exc.value.field == "control_period"


def test_step_refuses_bad_commands(robot: RobotParams) -> None:
    q0, z0 = stance(robot)
    sim = MujocoSim(robot)
    sim.reset(q0, z0)
    zero = np.zeros((4, 3))
    kp = np.full((4, 3), 100.0)
    kp[1, 2] = -1.0
    t0 = sim.time
    with pytest.raises(ParameterError, match="kp"):
        sim.step(JointCommand(q0, zero, zero, kp=kp))
    assert sim.time == t0  # nothing stepped
    assert np.all(sim.servo_gains()[0] == MjcfOptions().servo_kp)  # nothing written
    bad = q0.copy()
    bad[2, 1] = math.nan
    with pytest.raises(SimulationError, match="non-finite joint command"):
        sim.step(JointCommand(bad, zero, zero))
    assert sim.time == t0
    sim.data.qvel[sim._root_v] = 1e12
    with pytest.raises(SimulationError, match="t = "):
        sim.step(JointCommand(q0, zero, zero))


def test_a_nan_command_raises_simulation_error(robot: RobotParams) -> None:
    sim = MujocoSim(robot)
    q0, z0 = stance(robot)
    sim.reset(q0, z0)
    bad = q0.copy()
    bad[0, 0] = math.nan
    with pytest.raises(SimulationError, match="non-finite joint command"):
        sim.step(JointCommand(bad, np.zeros((4, 3)), np.zeros((4, 3))))


def test_a_fixed_base_model_is_refused(robot: RobotParams) -> None:
    with pytest.raises(ParameterError) as exc:
        MujocoSim(robot, MjcfOptions(fixed_base=True))
    assert exc.value.field == "options.fixed_base"


def test_the_command_s_joint_torques_are_what_mujoco_applies(robot: RobotParams) -> None:
    """JointCommand.joint_torques (the plain-object view: observation in, torques out)
    equals MuJoCo's actuator forces for the same command, saturated or not."""
    sim = MujocoSim(robot)
    q0, z0 = stance(robot)
    sim.reset(q0, z0)
    rng = np.random.default_rng(5)
    q_des = q0 + rng.normal(0.0, 0.05, (4, 3))
    q_des[0, 2] += 0.3  # one joint far enough to saturate (2000 N m/rad x 0.3 rad)
    cmd = JointCommand(q_des, rng.normal(0.0, 0.5, (4, 3)), rng.normal(0.0, 10.0, (4, 3)))
    q, qd, _ = sim.joint_state()  # the state the step starts from, where MuJoCo evaluates it
    sim.step(cmd)
    _, _, tau_mj = sim.joint_state()
    opts = sim.options
    tau = cmd.joint_torques(
        q.reshape(4, 3), qd.reshape(4, 3), opts.servo_kp, opts.servo_kd, robot.torque_limits
    )
    assert np.allclose(tau.reshape(-1), tau_mj, atol=1e-9)
    assert np.isclose(abs(tau[0, 2]), robot.torque_limits[2])


def test_simulators_built_from_one_cached_model_do_not_share_state(robot: RobotParams) -> None:
    """The compiled model is cached per process; each simulator has its own copy."""
    a, b = MujocoSim(robot), MujocoSim(robot)
    assert a.model is not b.model
    q = Quadruped(robot).ik(Quadruped(robot).nominal_feet(0.62))
    for s in (a, b):
        s.reset(q, 0.75)
    kp = np.full((4, 3), 123.0)
    a.step(JointCommand(q, np.zeros((4, 3)), np.zeros((4, 3)), kp=kp, kd=np.zeros((4, 3))))
    assert np.all(a.servo_gains()[0] == 123.0)
    assert np.all(b.servo_gains()[0] == MjcfOptions().servo_kp)


_STEP_SCRIPT = """
import numpy as np
from quadvmc.interface import JointCommand
from quadvmc.model.params import RobotParams
from quadvmc.model.quadruped import Quadruped
from quadvmc.sim.env import MujocoSim
robot = RobotParams()
quad = Quadruped(robot)
q0 = quad.ik(quad.nominal_feet(0.62))
sim = MujocoSim(robot)
sim.reset(q0, robot.h + 0.62 + robot.foot_radius)
for k in range(50):
    obs = sim.step(JointCommand(q0 + 0.001 * k, np.zeros((4, 3)), np.zeros((4, 3))))
print(repr(sim.data.qpos.tolist()), repr(obs.readings.tolist()))
"""


@pytest.mark.slow
def test_step_interpreted_and_compiled_in_fresh_processes_is_the_same(
    robot: RobotParams,
) -> None:
    """Fresh processes, with the kernels compiled (or loaded from numba's cache) and
    interpreted (QUADVMC_NO_JIT=1), step as this one does, to the last bit."""
    import os
    import subprocess
    import sys

    q0, z0 = stance(robot)
    sim = MujocoSim(robot)
    sim.reset(q0, z0)
    for k in range(50):
        obs = sim.step(JointCommand(q0 + 0.001 * k, np.zeros((4, 3)), np.zeros((4, 3))))
    want = f"{sim.data.qpos.tolist()!r} {obs.readings.tolist()!r}"
    for no_jit in ("0", "1"):
        env = {**os.environ, "QUADVMC_NO_JIT": no_jit}
        out = subprocess.run(
            [sys.executable, "-c", _STEP_SCRIPT], capture_output=True, text=True, check=True,
            env=env,
        )  # fmt: skip
        assert out.stdout.strip() == want
