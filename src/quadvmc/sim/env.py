"""The simulator behind a small interface: reset, observe, command, step.

:class:`MujocoSim` owns the MuJoCo model and data; controllers never see it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadvmc.errors import ParameterError, SimulationError, check_nonnegative
from quadvmc.estimation import quat_to_matrix_into
from quadvmc.interface import (
    PACKED_STATE_SIZE,
    READINGS_SIZE,
    BodyState,
    JointCommand,
    Observation,
    matrix_rpy,
)
from quadvmc.jit import float_array_at, int32_array_at, kernel
from quadvmc.model.params import RobotParams
from quadvmc.sim import mujoco_c
from quadvmc.sim.mjcf import (
    MjcfOptions,
    ModelIndex,
    build_mjcf,
    servo_ctrl,
    touch_sensor_names,
)
from quadvmc.sim.mujoco_c import mj_step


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


MODEL_CACHE_SIZE = 8
"""Compiled models kept per process (a worker running many episodes compiles once)."""

_models: dict[str, object] = {}


def compiled_model(xml: str) -> Any:
    """A fresh ``MjModel`` of an MJCF string, compiled once per process and copied.

    Each simulator gets its own copy (it writes the servo gains into its model), so
    episodes and simulators never share state; the copy costs about a tenth of a
    compile.
    """
    import copy

    import mujoco

    model = _models.get(xml)
    if model is None:
        model = mujoco.MjModel.from_xml_string(xml)
        if len(_models) >= MODEL_CACHE_SIZE:
            _models.pop(next(iter(_models)))
        _models[xml] = model
    return copy.copy(model)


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
        self._noisy = self.noise.any
        self.xml = build_mjcf(robot, self.options)
        self.model = compiled_model(self.xml)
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
        self._s_touch = np.array([sa[n][0] for n in touch_sensor_names()])
        self._foot_geoms = {int(g): i for i, g in enumerate(ix.foot_geom_id)}
        self._foot_of_geom = np.full(self.model.ngeom, -1, dtype=np.int64)  # leg or -1
        for g, i in self._foot_geoms.items():
            self._foot_of_geom[g] = i
        self._floor = ix.floor_geom_id
        self._terrain = self.options.terrain
        self._kp = self.options.servo_kp
        self._kd = self.options.servo_kd
        # per-joint servo gains, written into the actuators' bias (see build_mjcf)
        self._biasprm = self.model.actuator_biasprm
        self._gains_default = True
        self.external_force = np.zeros(3)
        # views of MuJoCo's arrays, taken once (the buffers live as long as the data)
        d = self.data
        self._sd = d.sensordata
        self._qpos = d.qpos
        self._qvel = d.qvel
        self._ctrl = d.ctrl
        self._xfrc = d.xfrc_applied
        self._warning_number = d.warning.number
        self._ctrl_buf = np.empty(12)
        # observe's gather: quat (4), gyro (3), acc (3), joint angles (12), rates (12),
        # foot forces (4); then the trunk's state (BodyState.from_packed: p, v, omega, R)
        self._obs_index = np.concatenate(
            [
                np.arange(self._s_quat, self._s_quat + 4),
                np.arange(self._s_gyro, self._s_gyro + 3),
                np.arange(self._s_acc, self._s_acc + 3),
                self._s_qpos,
                self._s_qvel,
                self._s_touch,
            ]
        ).astype(np.int64)
        assert len(self._obs_index) == READINGS_SIZE  # READINGS_LAYOUT's order
        self._obs_size = READINGS_SIZE + PACKED_STATE_SIZE  # readings, the truth
        self._obs_args = (self._sd, self._obs_index, self._qpos, self._qvel, self._root_q,
                          self._root_v)  # fmt: skip
        self._kp_all = np.full((4, 3), float(self._kp))
        self._kd_all = np.full((4, 3), float(self._kd))
        self._aid_list = np.ascontiguousarray(self._aid, dtype=np.int64)
        self._servo_args = (self._kp_all, self._kd_all, self._aid_list, self._ctrl_buf, self._ctrl)
        self._log_buf = np.empty(LOG_STATE_SIZE)
        self._log_args = (
            self._qpos, self._qvel, self._root_q, self._root_v,
            np.ascontiguousarray(self._qadr, dtype=np.int64),
            np.ascontiguousarray(self._dadr, dtype=np.int64), d.actuator_force,
            self._aid_list, self._foot_of_geom,
        )  # fmt: skip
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
        self._warning_ids = np.array([k for k, _ in self._warnings], dtype=np.int64)
        self._nv_check = self._root_v + 6
        # the arguments of state_check, in order (the speed benchmark calls it as step does)
        self.check_arguments = (
            self._warning_number, self._warning_ids, self._qpos, self._root_q + 2, self._qvel,
            self._nv_check,
        )  # fmt: skip
        self._check_obs_args = (
            self._warning_number, self._warning_ids, self._root_q + 2, self._nv_check, self._sd,
            self._obs_index, self._qpos, self._qvel, self._root_q, self._root_v,
        )  # fmt: skip
        # advance's one compiled call (advance_into) reaches MuJoCo's arrays and mj_step
        # through the addresses of the model's and data's C memory (kept alive by them)
        self._c_step = mujoco_c.available()
        self._advance_ints = advance_layout(
            mujoco_c.model_address(self.model) if self._c_step else 0,
            mujoco_c.data_address(self.data) if self._c_step else 0,
            self._qpos, self._qvel, self._ctrl, self._sd, self._warning_number, self._biasprm,
            self._root_q + 2, self._nv_check, self._root_q, self._root_v, self._aid_list,
            self._warning_ids, self._obs_index,
        )  # fmt: skip

    @property
    def time(self) -> float:
        """Simulation time [s]."""
        return float(self.data.time)

    @property
    def one_call_step(self) -> bool:
        """Whether :meth:`advance` takes a one-step tick in one compiled call."""
        return self._c_step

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
        q_des, qd_des, tau_ff, kp, kd, mode = self._command(cmd)
        if mode == 0:  # the model's gains in force: the set-points only
            status = 0 if servo_ctrl_into(q_des, qd_des, tau_ff, *self._servo_args) else 2
        else:
            status = command_into(
                q_des, qd_des, tau_ff, kp, kd, self._aid_list, self._ctrl_buf, self._ctrl,
                self._biasprm,
            )  # fmt: skip
        self._commanded(status, mode, q_des, qd_des, tau_ff, kp, kd)

    def _command(
        self, cmd: JointCommand
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        """A command's arrays as the kernels take them (float (4, 3) each): q_des,
        qd_des, tau_ff, kp, kd and the mode: 0 the model's gains, in force already
        (only the set-points are written); 1 the command's own gains; 2 the model's
        gains again, after a command with its own (gains and set-points written)."""
        kp, kd = cmd.kp, cmd.kd
        q_des, qd_des, tau_ff = cmd.q_des, cmd.qd_des, cmd.tau_ff
        if not (
            q_des.__class__ is np.ndarray
            and qd_des.__class__ is np.ndarray
            and tau_ff.__class__ is np.ndarray
            and q_des.shape == _JOINTS
            and qd_des.shape == _JOINTS
            and tau_ff.shape == _JOINTS
            and q_des.dtype is _F64
            and qd_des.dtype is _F64
            and tau_ff.dtype is _F64
        ):
            q_des, qd_des, tau_ff = _joint_array(q_des), _joint_array(qd_des), _joint_array(tau_ff)
        if kp is None and kd is None:
            mode = 0 if self._gains_default else 2
            return q_des, qd_des, tau_ff, self._kp_all, self._kd_all, mode
        kp = self._kp_all if kp is None else _joint_array(kp)
        kd = self._kd_all if kd is None else _joint_array(kd)
        return q_des, qd_des, tau_ff, kp, kd, 1

    def _commanded(
        self, status: int, mode: int, q_des: np.ndarray, qd_des: np.ndarray,
        tau_ff: np.ndarray, kp: np.ndarray, kd: np.ndarray,
    ) -> None:  # fmt: skip
        """After a command was written (:meth:`_command`'s mode; the kernel's status: 0
        written; 1 a bad gain, nothing written; 2 a non-finite set-point, the gains
        written but no set-point): the gains in force noted, a failure raised."""
        if status == 1:
            raise _bad_gains(kp, kd)
        if mode != 0:
            self._gains_default = mode == 2
        if status == 2:
            self._bad_command(q_des, qd_des, tau_ff, kp, kd)

    def _bad_command(
        self, q_des: np.ndarray, qd_des: np.ndarray, tau_ff: np.ndarray, kp: np.ndarray,
        kd: np.ndarray,
    ) -> None:  # fmt: skip
        ctrl = servo_ctrl(q_des, qd_des, tau_ff, kp, kd)
        raise SimulationError(
            f"non-finite joint command at t = {self.data.time:.3f} s: {ctrl.tolist()}",
            float(self.data.time),
        )

    def _set_gains(self, kp: np.ndarray | float, kd: np.ndarray | float) -> None:
        kp_a, kd_a = _joint_array(kp), _joint_array(kd)
        # negative or non-finite gains are refused (NaN fails >= 0)
        if not gains_into(kp_a, kd_a, self._aid_list, self._biasprm):
            raise _bad_gains(kp_a, kd_a)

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
        mj_step, m, d = self._mj.mj_step, self.model, self.data
        wn, wid, qpos, z, qvel, nv = self.check_arguments
        for _ in range(n):
            t_before = d.time
            mj_step(m, d)
            if state_check(wn, wid, qpos, z, qvel, nv):
                self.check(t_before)  # raises, naming the cause

    def check(self, t_step: float | None = None) -> None:
        """Raise :class:`SimulationError` on NaN state or a MuJoCo instability warning.

        Args:
            t_step: Time [s] at the start of the step just taken (the time MuJoCo's
                warning names); default the data's time now.
        """
        bad = state_check(
            self._warning_number, self._warning_ids, self._qpos, self._root_q + 2, self._qvel,
            self._nv_check,
        )  # fmt: skip
        if bad == 0:
            return
        t = float(self.data.time) if t_step is None else t_step
        for kind, name in self._warnings:
            if self._warning_number[kind] > 0:
                raise SimulationError(f"MuJoCo warning {name} at t = {t:.3f} s (divergence)", t)
        raise SimulationError(f"non-finite state at t = {t:.3f} s", t)

    def observe(self) -> Observation:
        """Sensor readings (with noise if configured) and the ground truth.

        MuJoCo computes sensors at the start of a step, so after :meth:`step` the
        readings describe the state one physics step (1 ms) before ``truth`` and
        ``time``: a one-step sensor latency, as on a real robot. The ground truth
        is the state now.
        """
        # one gather of the readings (READINGS_LAYOUT) and the trunk's state, and R; the
        # observation's fields and the truth are views of it
        buf = np.empty(self._obs_size)
        ok, roll, pitch, yaw = observe_into(*self._obs_args, buf)
        return self._observation(buf, ok, roll, pitch, yaw)

    def step_observe(self, n: int = 1) -> Observation:
        """:meth:`step` (n >= 1), then :meth:`observe`: the same, with the last step's
        check and the observation's gather in one compiled call."""
        if n > 1:
            self.step(n - 1)
        d = self.data
        t_before = d.time
        self._mj.mj_step(self.model, d)
        return self.check_observe(t_before)

    def check_observe(self, t_step: float) -> Observation:
        """:meth:`check` (``t_step``: the time at the start of the step just taken),
        then :meth:`observe`, in one compiled call."""
        buf = np.empty(self._obs_size)
        bad, ok, roll, pitch, yaw = check_observe_into(*self._check_obs_args, buf)
        if bad:
            self.check(t_step)  # raises, naming the cause
        return self._observation(buf, ok, roll, pitch, yaw)

    def advance(self, cmd: JointCommand, n: int = 1) -> Observation:
        """:meth:`apply` ``cmd``, :meth:`step` n >= 1 times, then :meth:`observe`: the
        same, and for one step (the default control period) in one compiled call
        (:func:`advance_into`; see :mod:`quadvmc.sim.mujoco_c`) where it can be."""
        if n != 1 or not self._c_step:
            self.apply(cmd)
            return self.step_observe(n)
        q_des, qd_des, tau_ff, kp, kd = cmd.q_des, cmd.qd_des, cmd.tau_ff, cmd.kp, cmd.kd
        # the kernels' mode (see _command) where the arrays need no conversion: _command's
        # checks, written out here since this runs every tick (a call and a tuple fewer)
        mode = -1
        if (
            q_des.__class__ is np.ndarray
            and qd_des.__class__ is np.ndarray
            and tau_ff.__class__ is np.ndarray
            and q_des.shape == _JOINTS
            and qd_des.shape == _JOINTS
            and tau_ff.shape == _JOINTS
            and q_des.dtype is _F64
            and qd_des.dtype is _F64
            and tau_ff.dtype is _F64
        ):
            if kp is None and kd is None:
                if self._gains_default:  # the model's gains in force: set-points only
                    kp, kd, mode = self._kp_all, self._kd_all, 0
            elif (
                kp.__class__ is np.ndarray
                and kd.__class__ is np.ndarray
                and kp.shape == _JOINTS
                and kd.shape == _JOINTS
                and kp.dtype is _F64
                and kd.dtype is _F64
            ):  # the command's own gains
                mode = 1
        if mode < 0:
            q_des, qd_des, tau_ff, kp, kd, mode = self._command(cmd)
        assert kp is not None and kd is not None
        buf = np.empty(self._obs_size)
        t_before = self.data.time
        status, bad, ok, roll, pitch, yaw = advance_into(
            mode, q_des, qd_des, tau_ff, kp, kd, self._advance_ints, self._ctrl_buf, buf
        )
        if status != 0 or mode != 0:  # the gains in force noted, a failure raised
            self._commanded(status, mode, q_des, qd_des, tau_ff, kp, kd)
        if bad:
            self.check(t_before)  # raises, naming the cause
        return self._observation(buf, ok, roll, pitch, yaw)

    def _observation(
        self, buf: np.ndarray, ok: bool, roll: float, pitch: float, yaw: float
    ) -> Observation:
        """The observation of a gather into ``buf`` (:func:`observe_into`)."""
        if not ok:
            raise SimulationError(f"non-finite state at t = {self.time:.3f} s", self.time)
        truth = BodyState.from_packed(buf[READINGS_SIZE:], (roll, pitch, yaw))
        if self._noisy:  # into the fresh readings themselves (the truth lies after them)
            nz, r = self.noise, self.rng
            buf[4:7] += r.normal(0.0, nz.gyro, 3)
            buf[7:10] += r.normal(0.0, nz.acc, 3)
            buf[10:22] += r.normal(0.0, nz.joint_pos, (4, 3)).reshape(-1)
            buf[22:34] += r.normal(0.0, nz.joint_vel, (4, 3)).reshape(-1)
            if nz.foot_force > 0:
                np.maximum(0.0, buf[34:38] + r.normal(0.0, nz.foot_force, 4), out=buf[34:38])
            if nz.orientation > 0:
                half = r.normal(0.0, nz.orientation, 3) / 2.0
                dq = np.array((1.0, *half))
                buf[0:4] = _quat_mul(buf[0:4], dq / np.linalg.norm(dq))
        return Observation.from_readings(self.data.time, buf[:READINGS_SIZE], truth)

    def truth(self) -> BodyState:
        """Ground-truth trunk state from the free joint.

        MuJoCo's free joint: qvel[0:3] is the linear velocity in the world frame,
        qvel[3:6] the angular velocity in the body frame (checked in the tests).
        """
        a, v = self._root_q, self._root_v
        qp = self._qpos[a : a + 7].copy()
        qv = self._qvel[v : v + 6].copy()
        R = np.empty((3, 3))
        if not quat_to_matrix_into(qp[3:], R):
            raise SimulationError(f"non-finite state at t = {self.time:.3f} s", self.time)
        return BodyState(qp[:3], qv[:3], R, qv[3:])

    def contacts(self) -> np.ndarray:
        """(4,) bool: which feet touch the ground now (the floor, a height field or a
        friction patch: the feet collide with nothing else)."""
        out = np.zeros(4)
        foot_contacts_into(self.data.contact.geom, self._foot_of_geom, out)
        return out != 0.0

    def log_state(self) -> list[float]:
        """The simulator's part of a log row (:data:`LOG_STATE_SIZE` floats): the
        trunk's qpos (7) and qvel (6); the joints' angles, rates and actuator torques
        (12 each, as :meth:`joint_state`); the feet's contacts (4, 1.0 or 0.0, as
        :meth:`contacts`)."""
        out = self._log_buf
        log_state_into(*self._log_args, self.data.contact.geom, out)
        return out.tolist()

    @property
    def flat_ground(self) -> bool:
        """Whether the ground is the flat floor at height 0 (:meth:`ground_height`)."""
        return self._terrain is None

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


def _bad_gains(kp: np.ndarray, kd: np.ndarray) -> ParameterError:
    """The error for servo gains (4, 3) refused: negative or not finite (NaN fails >= 0)."""
    return ParameterError(
        "command.kp/kd", (kp.reshape(-1).tolist(), kd.reshape(-1).tolist()), "expected >= 0"
    )


_JOINTS = (4, 3)
_F64 = np.dtype(np.float64)


def _joint_array(x: object) -> np.ndarray:
    """A per-joint value as a float (4, 3) array (no copy when it already is one)."""
    if isinstance(x, np.ndarray) and x.dtype == np.float64 and x.shape == (4, 3):
        return x
    return np.broadcast_to(np.asarray(x, dtype=float), (4, 3))


@kernel
def servo_ctrl_into(
    q_des: np.ndarray,
    qd_des: np.ndarray,
    tau_ff: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    actuator: np.ndarray,
    buf: np.ndarray,
    ctrl: np.ndarray,
) -> bool:
    """:func:`~quadvmc.sim.mjcf.servo_ctrl` for the (4, 3) joints, written to ``ctrl``.

    ``ctrl[actuator[k]] = kp q_des + kd qd_des + tau_ff`` of joint k (row-major), through
    ``buf`` (12,): nothing is written, and False returned, if any value is not finite.
    """
    total = 0.0
    for i in range(4):
        for j in range(3):
            v = kp[i, j] * q_des[i, j] + kd[i, j] * qd_des[i, j] + tau_ff[i, j]
            buf[3 * i + j] = v
            total += v
    if not math.isfinite(total):
        return False
    for k in range(12):
        ctrl[actuator[k]] = buf[k]
    return True


LOG_STATE_SIZE = 7 + 6 + 36 + 4
"""Floats of :meth:`MujocoSim.log_state`."""


@kernel
def foot_contacts_into(geom: np.ndarray, foot_of_geom: np.ndarray, out: np.ndarray) -> None:
    """Mark in out (4,) with 1.0 the feet in a contact: ``geom`` (ncon, 2) the contacts'
    geom pairs, ``foot_of_geom`` each geom's leg index (-1: not a foot); a contact
    counts between a foot and anything that is not a foot."""
    for k in range(geom.shape[0]):
        f1, f2 = foot_of_geom[geom[k, 0]], foot_of_geom[geom[k, 1]]
        if f2 >= 0 and f1 < 0:
            out[f2] = 1.0
        elif f1 >= 0 and f2 < 0:
            out[f1] = 1.0


@kernel
def log_state_into(
    qpos: np.ndarray,
    qvel: np.ndarray,
    root_q: int,
    root_v: int,
    qadr: np.ndarray,
    dadr: np.ndarray,
    actuator_force: np.ndarray,
    actuator: np.ndarray,
    foot_of_geom: np.ndarray,
    geom: np.ndarray,
    out: np.ndarray,
) -> None:
    """:meth:`MujocoSim.log_state` into out (:data:`LOG_STATE_SIZE`,)."""
    for i in range(7):
        out[i] = qpos[root_q + i]
    for i in range(6):
        out[7 + i] = qvel[root_v + i]
    for k in range(12):
        out[13 + k] = qpos[qadr[k]]
        out[25 + k] = qvel[dadr[k]]
        out[37 + k] = actuator_force[actuator[k]]
    for i in range(4):
        out[49 + i] = 0.0
    foot_contacts_into(geom, foot_of_geom, out[49:53])


@kernel
def command_into(
    q_des: np.ndarray,
    qd_des: np.ndarray,
    tau_ff: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    actuator: np.ndarray,
    buf: np.ndarray,
    ctrl: np.ndarray,
    biasprm: np.ndarray,
) -> int:
    """A joint command with its servo gains into MuJoCo (:meth:`MujocoSim.apply`): the
    gains first (:func:`gains_into`), then the set-points (:func:`servo_ctrl_into`).
    Returns 0; 1 (nothing written) for a negative or non-finite gain; 2 (the gains
    written, no set-point) for a non-finite set-point."""
    if not gains_into(kp, kd, actuator, biasprm):
        return 1
    return 0 if servo_ctrl_into(q_des, qd_des, tau_ff, kp, kd, actuator, buf, ctrl) else 2


@kernel
def observe_into(
    sensordata: np.ndarray,
    index: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    root_q: int,
    root_v: int,
    out: np.ndarray,
) -> tuple[bool, float, float, float]:
    """Gather the readings ``sensordata[index]``, then the trunk's state packed as
    :meth:`~quadvmc.interface.BodyState.from_packed` takes it: position, linear and
    angular velocity (the free joint's qpos[0:3], qvel[0:6]) and R_ws (9, row by row,
    from the free joint's quaternion), into out. Returns (False, 0, 0, 0) for a zero
    or non-finite quaternion, else True and R's roll, pitch, yaw [rad]
    (:func:`~quadvmc.interface.matrix_rpy`)."""
    n = index.shape[0]
    for i in range(n):
        out[i] = sensordata[index[i]]
    for i in range(3):
        out[n + i] = qpos[root_q + i]
    for i in range(6):
        out[n + 3 + i] = qvel[root_v + i]
    R = out[n + 9 : n + 18].reshape(3, 3)
    if not quat_to_matrix_into(qpos[root_q + 3 : root_q + 7], R):
        return False, 0.0, 0.0, 0.0
    roll, pitch, yaw = matrix_rpy(R)
    return True, roll, pitch, yaw


@kernel
def gains_into(kp: np.ndarray, kd: np.ndarray, actuator: np.ndarray, biasprm: np.ndarray) -> bool:
    """Servo gains kp [N m/rad], kd [N m s/rad] (4, 3) into the actuators' bias
    (biasprm[a, 1] = -kp, biasprm[a, 2] = -kd, see build_mjcf). Returns False, writing
    nothing, unless every gain is finite and >= 0."""
    for i in range(4):
        for j in range(3):
            a, b = kp[i, j], kd[i, j]
            if not (a >= 0.0 and b >= 0.0 and math.isfinite(a + b)):
                return False
    for i in range(4):
        for j in range(3):
            k = actuator[3 * i + j]
            biasprm[k, 1] = -kp[i, j]
            biasprm[k, 2] = -kd[i, j]
    return True


@kernel
def state_check(
    warning_number: np.ndarray,
    warning_ids: np.ndarray,
    qpos: np.ndarray,
    z_adr: int,
    qvel: np.ndarray,
    nv: int,
) -> int:
    """0 if the state is sound: none of the watched MuJoCo warnings has fired and the
    trunk height ``qpos[z_adr]`` and ``qvel[:nv]`` are finite; 1 otherwise."""
    for k in warning_ids:
        if warning_number[k] > 0:
            return 1
    total = qpos[z_adr]
    for i in range(nv):
        total += qvel[i]
    return 0 if math.isfinite(total) else 1


@kernel
def check_observe_into(
    warning_number: np.ndarray,
    warning_ids: np.ndarray,
    z_adr: int,
    nv: int,
    sensordata: np.ndarray,
    index: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    root_q: int,
    root_v: int,
    out: np.ndarray,
) -> tuple[int, bool, float, float, float]:
    """:func:`state_check`, then (if sound) :func:`observe_into`: (the check, then
    observe_into's four values; False and zeros after a failed check)."""
    if state_check(warning_number, warning_ids, qpos, z_adr, qvel, nv):
        return 1, False, 0.0, 0.0, 0.0
    ok, roll, pitch, yaw = observe_into(sensordata, index, qpos, qvel, root_q, root_v, out)
    return 0, ok, roll, pitch, yaw


ADVANCE_FIXED = 20
"""Entries of :func:`advance_layout` before its three index lists."""


def advance_layout(
    model: int, data: int, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray,
    sensordata: np.ndarray, warning_number: np.ndarray, biasprm: np.ndarray, z_adr: int,
    nv: int, root_q: int, root_v: int, actuator: np.ndarray, warning_ids: np.ndarray,
    index: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """The int64 array :func:`advance_into` takes: the model's and data's addresses
    (``mjModel*``, ``mjData*``); the addresses and sizes of MuJoCo's arrays qpos, qvel,
    ctrl, sensordata, warning numbers (int32, with their stride in int32s) and the
    actuators' biasprm (rows, columns); the state check's trunk-height address and
    velocity count, the free joint's qpos and qvel addresses; then the 12 actuators,
    the watched warnings and the readings' sensor indices (as :func:`servo_ctrl_into`,
    :func:`state_check` and :func:`observe_into` take them). The arrays must live as
    long as it is used."""
    for a in (qpos, qvel, ctrl, sensordata, biasprm):
        assert a.dtype == np.float64 and a.flags.c_contiguous
    # the warnings' counts are a field of MuJoCo's warning structures: strided
    w_stride, rem = divmod(warning_number.strides[0], 4)
    assert warning_number.dtype == np.int32 and rem == 0 and w_stride >= 1
    head = [
        model, data,
        qpos.ctypes.data, qpos.size, qvel.ctypes.data, qvel.size, ctrl.ctypes.data, ctrl.size,
        sensordata.ctypes.data, sensordata.size, warning_number.ctypes.data,
        warning_number.size, w_stride, biasprm.ctypes.data, biasprm.shape[0],
        biasprm.shape[1], z_adr, nv, root_q, root_v,
    ]  # fmt: skip
    assert len(head) == ADVANCE_FIXED and len(actuator) == 12
    return np.array([*head, len(warning_ids), *actuator, *warning_ids, *index], dtype=np.int64)


@kernel
def advance_into(
    mode: int, q_des: np.ndarray, qd_des: np.ndarray, tau_ff: np.ndarray, kp: np.ndarray,
    kd: np.ndarray, ints: np.ndarray, buf: np.ndarray, out: np.ndarray,
) -> tuple[int, int, bool, float, float, float]:  # fmt: skip
    """:meth:`MujocoSim.advance`'s one call: the command written to MuJoCo (mode 0:
    :func:`servo_ctrl_into`; else :func:`command_into`, gains first), one ``mj_step``,
    then :func:`check_observe_into` into ``out``; MuJoCo's memory is reached through
    ``ints`` (:func:`advance_layout`), ``buf`` (12,) is the set-points' scratch.

    Returns (the command's status: 0, or command_into's 1 / 2, nothing stepped; then
    check_observe_into's (check, ok, roll, pitch, yaw)).
    """
    qpos = float_array_at(ints[2], ints[3])
    qvel = float_array_at(ints[4], ints[5])
    ctrl = float_array_at(ints[6], ints[7])
    n_w = ints[ADVANCE_FIXED]
    a0 = ADVANCE_FIXED + 1
    actuator = ints[a0 : a0 + 12]
    if mode == 0:
        if not servo_ctrl_into(q_des, qd_des, tau_ff, kp, kd, actuator, buf, ctrl):
            return 2, 0, False, 0.0, 0.0, 0.0
    else:
        rows, cols = ints[14], ints[15]
        biasprm = float_array_at(ints[13], rows * cols).reshape((rows, cols))
        status = command_into(q_des, qd_des, tau_ff, kp, kd, actuator, buf, ctrl, biasprm)
        if status != 0:
            return status, 0, False, 0.0, 0.0, 0.0
    mj_step(ints[0], ints[1])
    n_warn, w_stride = ints[11], ints[12]
    warning_number = int32_array_at(ints[10], (n_warn - 1) * w_stride + 1)[::w_stride]
    sensordata = float_array_at(ints[8], ints[9])
    warning_ids = ints[a0 + 12 : a0 + 12 + n_w]
    index = ints[a0 + 12 + n_w :]
    bad, ok, roll, pitch, yaw = check_observe_into(
        warning_number, warning_ids, ints[16], ints[17], sensordata, index, qpos, qvel,
        ints[18], ints[19], out,
    )  # fmt: skip
    return 0, bad, ok, roll, pitch, yaw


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
