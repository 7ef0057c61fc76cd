"""The simulator behind a small interface: reset, observe, command, step.

:class:`MujocoSim` owns the MuJoCo model and data; controllers never see it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadvmc.errors import ParameterError, SimulationError, check_nonnegative
from quadvmc.estimation import quat_to_matrix
from quadvmc.interface import BodyState, JointCommand, Observation
from quadvmc.params import RobotParams
from quadvmc.sim.mjcf import (
    MjcfOptions,
    ModelIndex,
    build_mjcf,
    servo_ctrl,
    touch_sensor_names,
)


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of white sensor noise (0 = ideal sensors).

    Attributes:
        gyro: Gyro noise [rad/s].
        acc: Accelerometer noise [m/s^2].
        orientation: Attitude noise [rad] (a small random rotation of the IMU quaternion).
        joint_pos: Encoder noise [rad].
        joint_vel: Joint velocity noise [rad/s].
        foot_force: Foot contact sensor noise [N] (the reading stays >= 0).
    """

    gyro: float = 0.0
    acc: float = 0.0
    orientation: float = 0.0
    joint_pos: float = 0.0
    joint_vel: float = 0.0
    foot_force: float = 0.0

    def __post_init__(self) -> None:
        for name in ("gyro", "acc", "orientation", "joint_pos", "joint_vel", "foot_force"):
            check_nonnegative(f"noise.{name}", getattr(self, name))

    @property
    def any(self) -> bool:
        """Whether any noise is configured."""
        return any(
            v > 0
            for v in (
                self.gyro,
                self.acc,
                self.orientation,
                self.joint_pos,
                self.joint_vel,
                self.foot_force,
            )
        )


class MujocoSim:
    """MuJoCo simulation of a robot built from its parameters.

    Args:
        robot: Robot parameters.
        options: Model options (time step, contact, servo gains).
        noise: Sensor noise.
        seed: Seed of the noise generator.
    """

    def __init__(
        self,
        robot: RobotParams,
        options: MjcfOptions | None = None,
        noise: SensorNoise | None = None,
        seed: int = 0,
    ) -> None:
        import mujoco

        self._mj = mujoco
        self.robot = robot
        self.options = options if options is not None else MjcfOptions()
        self.noise = noise if noise is not None else SensorNoise()
        self.rng = np.random.default_rng(seed)
        self.xml = build_mjcf(robot, self.options)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.index = ModelIndex.from_model(self.model)
        ix = self.index
        if ix.root_qpos_adr is None or ix.root_dof_adr is None:
            raise ParameterError("options.fixed_base", True, "the simulation needs a free base")
        self._qadr = ix.qpos_adr.reshape(-1)
        self._dadr = ix.dof_adr.reshape(-1)
        self._aid = ix.actuator_id.reshape(-1)
        self._root_q = ix.root_qpos_adr
        self._root_v = ix.root_dof_adr
        self._trunk = ix.trunk_body_id
        sa = ix.sensor_adr
        self._s_quat = sa["imu_quat"][0]
        self._s_gyro = sa["imu_gyro"][0]
        self._s_acc = sa["imu_acc"][0]
        self._s_qpos = np.array([sa[f"{n}_pos"][0] for n in _joint_list()])
        self._s_qvel = np.array([sa[f"{n}_vel"][0] for n in _joint_list()])
        # contiguous sensor blocks read as slices (faster than fancy indexing)
        self._qsl = _as_slice(self._s_qpos)
        self._vsl = _as_slice(self._s_qvel)
        touch = np.array([sa[n][0] for n in touch_sensor_names()])
        self._tsl = _as_slice(touch)
        self._s_touch = touch
        self._foot_geoms = {int(g): i for i, g in enumerate(ix.foot_geom_id)}
        self._floor = ix.floor_geom_id
        self._terrain = self.options.terrain
        self._kp = self.options.servo_kp
        self._kd = self.options.servo_kd
        # per-joint servo gains, written into the actuators' bias (see build_mjcf)
        self._biasprm = self.model.actuator_biasprm
        self._gains_default = True
        self.external_force = np.zeros(3)
        W = mujoco.mjtWarning
        self._warnings = [
            (int(k), k.name)
            for k in (
                W.mjWARN_BADCTRL,
                W.mjWARN_BADQACC,
                W.mjWARN_BADQVEL,
                W.mjWARN_BADQPOS,
                W.mjWARN_CONTACTFULL,
                W.mjWARN_CNSTRFULL,
            )
        ]

    @property
    def time(self) -> float:
        """Simulation time [s]."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        """Physics time step [s]."""
        return float(self.model.opt.timestep)

    def reset(self, q: np.ndarray, trunk_height: float) -> None:
        """Trunk level at (0, 0, trunk_height), joints at q (4, 3), everything at rest."""
        mj = self._mj
        mj.mj_resetData(self.model, self.data)
        self._set_gains(self._kp, self._kd)
        self._gains_default = True
        d = self.data
        d.qpos[self._root_q : self._root_q + 7] = (0.0, 0.0, trunk_height, 1.0, 0.0, 0.0, 0.0)
        d.qpos[self._qadr] = np.asarray(q, dtype=float).reshape(-1)
        d.ctrl[self._aid] = self._kp * d.qpos[self._qadr]
        self.external_force = np.zeros(3)
        mj.mj_forward(self.model, d)

    def set_external_force(self, force_in_world: np.ndarray) -> None:
        """A force (3,) [N] on the trunk's CoM, in {w}, until changed."""
        f = np.asarray(force_in_world, dtype=float)
        self.external_force = f
        self.data.xfrc_applied[self._trunk, :3] = f

    def apply(self, cmd: JointCommand) -> None:
        """Write servo set-points ``ctrl = kp q_des + kd qd_des + tau_ff`` and the gains.

        A command with ``kp``/``kd`` sets those gains per joint (zero included)
        until a command without them restores the model's defaults.
        """
        if cmd.kp is not None or cmd.kd is not None:
            kp = self._kp if cmd.kp is None else cmd.kp
            kd = self._kd if cmd.kd is None else cmd.kd
            self._set_gains(kp, kd)
            self._gains_default = False
        else:
            kp, kd = self._kp, self._kd
            if not self._gains_default:
                self._set_gains(kp, kd)
                self._gains_default = True
        ctrl = servo_ctrl(cmd.q_des, cmd.qd_des, cmd.tau_ff, kp, kd)
        if not math.isfinite(float(ctrl.sum())):
            raise SimulationError(
                f"non-finite joint command at t = {self.data.time:.3f} s: {ctrl.tolist()}",
                float(self.data.time),
            )
        self.data.ctrl[self._aid] = ctrl.reshape(-1)

    def _set_gains(self, kp: np.ndarray | float, kd: np.ndarray | float) -> None:
        kp_a = kp.reshape(-1) if isinstance(kp, np.ndarray) else np.full(12, float(kp))
        kd_a = kd.reshape(-1) if isinstance(kd, np.ndarray) else np.full(12, float(kd))
        # one reduction each: negative or non-finite gains are refused (NaN fails >= 0)
        if not (float(kp_a.min()) >= 0.0 and float(kd_a.min()) >= 0.0) or not math.isfinite(
            float(kp_a.sum() + kd_a.sum())
        ):
            raise ParameterError("command.kp/kd", (kp_a.tolist(), kd_a.tolist()), "expected >= 0")
        self._biasprm[self._aid, 1] = -kp_a
        self._biasprm[self._aid, 2] = -kd_a

    def servo_gains(self) -> tuple[np.ndarray, np.ndarray]:
        """The servo gains (kp, kd) in force now, (4, 3) each."""
        b = self._biasprm[self._aid]
        return -b[:, 1].reshape(4, 3), -b[:, 2].reshape(4, 3)

    def step(self, n: int = 1) -> None:
        """Advance n physics steps; raise SimulationError on divergence.

        One step at a time, each checked: on a bad acceleration MuJoCo resets the
        data (time back to 0) inside the step, so the time of the failing step is
        read before it.
        """
        mj, m, d = self._mj, self.model, self.data
        for _ in range(n):
            t_before = float(d.time)
            mj.mj_step(m, d)
            self.check(t_before)

    def check(self, t_step: float | None = None) -> None:
        """Raise :class:`SimulationError` on NaN state or a MuJoCo instability warning.

        Args:
            t_step: Time [s] at the start of the step just taken (the time MuJoCo's
                warning names); default the data's time now.
        """
        d = self.data
        w = d.warning
        t = float(d.time) if t_step is None else t_step
        for kind, name in self._warnings:
            if w[kind].number > 0:
                raise SimulationError(f"MuJoCo warning {name} at t = {t:.3f} s (divergence)", t)
        if not math.isfinite(float(d.qpos[self._root_q + 2])) or not np.all(
            np.isfinite(d.qvel[: self._root_v + 6])
        ):
            raise SimulationError(f"non-finite state at t = {t:.3f} s", t)

    def observe(self) -> Observation:
        """Sensor readings (with noise if configured) and the ground truth.

        MuJoCo computes sensors at the start of a step, so after :meth:`step` the
        readings describe the state one physics step (1 ms) before ``truth`` and
        ``time``: a one-step sensor latency, as on a real robot. The ground truth
        is the state now.
        """
        sd = self.data.sensordata.copy()  # one copy; the readings below are views of it
        quat = sd[self._s_quat : self._s_quat + 4]
        gyro = sd[self._s_gyro : self._s_gyro + 3]
        acc = sd[self._s_acc : self._s_acc + 3]
        q = sd[self._qsl].reshape(4, 3) if self._qsl is not None else sd[self._s_qpos].reshape(4, 3)
        qd = (
            sd[self._vsl].reshape(4, 3) if self._vsl is not None else sd[self._s_qvel].reshape(4, 3)
        )
        touch = sd[self._tsl] if self._tsl is not None else sd[self._s_touch]
        nz = self.noise
        if nz.any:
            r = self.rng
            gyro = gyro + r.normal(0.0, nz.gyro, 3)
            acc = acc + r.normal(0.0, nz.acc, 3)
            q = q + r.normal(0.0, nz.joint_pos, (4, 3))
            qd = qd + r.normal(0.0, nz.joint_vel, (4, 3))
            if nz.foot_force > 0:
                touch = np.maximum(0.0, touch + r.normal(0.0, nz.foot_force, 4))
            if nz.orientation > 0:
                half = r.normal(0.0, nz.orientation, 3) / 2.0
                dq = np.array((1.0, *half))
                quat = _quat_mul(quat, dq / np.linalg.norm(dq))
        return Observation(self.time, quat, gyro, acc, q, qd, touch, self.truth())

    def truth(self) -> BodyState:
        """Ground-truth trunk state from the free joint.

        MuJoCo's free joint: qvel[0:3] is the linear velocity in the world frame,
        qvel[3:6] the angular velocity in the body frame (checked in the tests).
        """
        d = self.data
        a, v = self._root_q, self._root_v
        qp = d.qpos[a : a + 7].copy()
        qv = d.qvel[v : v + 6].copy()
        return BodyState(qp[:3], qv[:3], quat_to_matrix(qp[3:]), qv[3:])

    def contacts(self) -> np.ndarray:
        """(4,) bool: which feet touch the ground now (the floor, a height field or a
        friction patch: the feet collide with nothing else)."""
        out = np.zeros(4, dtype=bool)
        d = self.data
        for k in range(d.ncon):
            c = d.contact[k]
            g1, g2 = int(c.geom1), int(c.geom2)
            if g2 in self._foot_geoms and g1 not in self._foot_geoms:
                out[self._foot_geoms[g2]] = True
            elif g1 in self._foot_geoms and g2 not in self._foot_geoms:
                out[self._foot_geoms[g1]] = True
        return out

    def ground_height(self, x: float, y: float) -> float:
        """Height [m] of the ground at (x, y) [m] in {w}: 0 on the flat floor."""
        if self._terrain is None:
            return 0.0
        from quadvmc.sim.ground import terrain_height

        return float(terrain_height(self._terrain, x, y))

    def torque_limits(self) -> np.ndarray:
        """The actuators' torque limits (12,) [N m] in force now, legs in LEG_NAMES order."""
        return np.abs(self.model.actuator_forcerange[self._aid, 1])

    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """True joint angles, velocities and actuator torques, (12,) each."""
        d = self.data
        return (
            np.array(d.qpos[self._qadr]),
            np.array(d.qvel[self._dadr]),
            np.array(d.actuator_force[self._aid]),
        )


def _as_slice(idx: np.ndarray) -> slice | None:
    """A slice equal to a run of consecutive indices, else None."""
    if len(idx) and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return None


def _joint_list() -> list[str]:
    from quadvmc.sim.mjcf import all_joint_names

    return list(all_joint_names())


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        (
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        )
    )
