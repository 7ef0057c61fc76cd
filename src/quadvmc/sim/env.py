"""MuJoCo behind the simulator interface (:class:`~quadvmc.sim.base.Simulator`).

:class:`MujocoSim` owns the MuJoCo model and data; controllers never see it. It is
stepped through MuJoCo's public Python API (``mujoco.mj_step``); the compiled helpers
here only read and write numpy views of MuJoCo's arrays.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadvmc.errors import ParameterError, SimulationError, check_nonnegative
from quadvmc.estimation import quat_to_matrix_into
from quadvmc.interface import (
    PACKED_STATE_SIZE,
    READINGS_LAYOUT,
    READINGS_SIZE,
    BodyState,
    JointCommand,
    Observation,
    matrix_rpy,
)
from quadvmc.jit import kernel
from quadvmc.model.params import RobotParams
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


_READING = {name: slice(start, stop) for name, start, stop, _ in READINGS_LAYOUT}
"""Each reading's slice of the readings (:data:`~quadvmc.interface.READINGS_LAYOUT`)."""

WATCHED_WARNINGS = (
    "mjWARN_BADCTRL",
    "mjWARN_BADQACC",
    "mjWARN_BADQVEL",
    "mjWARN_BADQPOS",
    "mjWARN_CONTACTFULL",
    "mjWARN_CNSTRFULL",
)
"""MuJoCo's warnings (``mujoco.mjtWarning`` names) that make a physics step a divergence."""


class SimIndex(enum.IntEnum):
    """Offsets into a simulator's one int64 index array, the addresses every kernel
    here reads by name (one array argument instead of one per kind of address)."""

    root_q = 0  # the free joint's qpos address
    root_v = 1  # the free joint's dof address
    nv_check = 2  # the dofs whose velocities the divergence check sums (the trunk's too)
    warnings = 3  # the watched warnings' ids (WATCHED_WARNINGS)
    readings = warnings + len(WATCHED_WARNINGS)  # sensordata addresses, READINGS_LAYOUT's order
    actuators = readings + READINGS_SIZE  # actuator ids, joints row-major
    qpos_adr = actuators + 12  # joint angle addresses
    dof_adr = qpos_adr + 12  # joint rate addresses
    size = dof_adr + 12


class MujocoSim:
    """MuJoCo simulation of a robot built from its parameters.

    Args:
        robot: Robot parameters.
        options: Model options (time step, contact, servo gains).
        noise: Sensor noise.
        seed: Seed of the noise generator.
        control_period: Time [s] one :meth:`step` simulates, a multiple of the physics
            time step (default: one physics step).
    """

    def __init__(
        self,
        robot: RobotParams,
        options: MjcfOptions | None = None,
        noise: SensorNoise | None = None,
        seed: int = 0,
        control_period: float | None = None,
    ) -> None:
        import mujoco

        self._mj = mujoco
        self._mj_step = mujoco.mj_step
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
        dt = float(self.model.opt.timestep)
        period = dt if control_period is None else float(control_period)
        ratio = period / dt
        if not (abs(ratio - round(ratio)) <= 1e-9 and round(ratio) >= 1):
            raise ParameterError(
                "control_period", control_period, f"must be a multiple of the physics step {dt}"
            )
        self.steps_per_tick = int(round(ratio))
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
        m, b = self.model, self._trunk
        # the trunk as built, and the compiler's flag that skips body_ipos / body_iquat
        self._trunk_built = (
            float(m.body_mass[b]), m.body_ipos[b].copy(), m.body_inertia[b].copy(),
            m.body_iquat[b].copy(),
        )  # fmt: skip
        self._sameframe_built = int(m.body_sameframe[b])
        self.external_force = np.zeros(3)
        self.external_torque = np.zeros(3)
        # views of MuJoCo's arrays, taken once (the buffers live as long as the data)
        d = self.data
        self._sd = d.sensordata
        self._qpos = d.qpos
        self._qvel = d.qvel
        self._ctrl = d.ctrl
        self._xfrc = d.xfrc_applied
        self._warning_number = d.warning.number
        self._actuator_force = d.actuator_force
        W = mujoco.mjtWarning
        self._warnings = [(int(getattr(W, name)), name) for name in WATCHED_WARNINGS]
        # every address the kernels read, at the offsets named by SimIndex
        index = np.empty(SimIndex.size, dtype=np.int64)
        index[SimIndex.root_q] = self._root_q
        index[SimIndex.root_v] = self._root_v
        index[SimIndex.nv_check] = self._root_v + 6  # the trunk's and the dofs before it
        index[SimIndex.warnings : SimIndex.readings] = [k for k, _ in self._warnings]
        # the readings' sensor addresses in READINGS_LAYOUT's order
        index[SimIndex.readings : SimIndex.actuators] = np.concatenate(
            [
                np.arange(self._s_quat, self._s_quat + 4),
                np.arange(self._s_gyro, self._s_gyro + 3),
                np.arange(self._s_acc, self._s_acc + 3),
                self._s_qpos,
                self._s_qvel,
                self._s_touch,
            ]
        )
        index[SimIndex.actuators : SimIndex.qpos_adr] = self._aid
        index[SimIndex.qpos_adr : SimIndex.dof_adr] = self._qadr
        index[SimIndex.dof_adr : SimIndex.size] = self._dadr
        self._index = index
        self._obs_size = READINGS_SIZE + PACKED_STATE_SIZE  # readings, the truth
        self._kp_all = np.full((4, 3), float(self._kp))
        self._kd_all = np.full((4, 3), float(self._kd))
        self._log_buf = np.empty(LOG_STATE_SIZE)

    @property
    def time(self) -> float:
        """Simulation time [s]."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        """Physics time step [s]."""
        return float(self.model.opt.timestep)

    def reset(self, q: np.ndarray, trunk_height: float) -> Observation:
        """Trunk level at (0, 0, trunk_height) [m], joints at q (4, 3) [rad], everything
        at rest, no external wrench; returns the observation there."""
        mj = self._mj
        mj.mj_resetData(self.model, self.data)
        self._set_gains(self._kp, self._kd)
        self._gains_default = True
        d = self.data
        d.qpos[self._root_q : self._root_q + 7] = (0.0, 0.0, trunk_height, 1.0, 0.0, 0.0, 0.0)
        d.qpos[self._qadr] = np.asarray(q, dtype=float).reshape(-1)
        d.ctrl[self._aid] = self._kp * d.qpos[self._qadr]
        self.external_force = np.zeros(3)
        self.external_torque = np.zeros(3)
        mj.mj_forward(self.model, d)
        buf = np.empty(self._obs_size)
        ok, roll, pitch, yaw = observe_into(self._sd, self._qpos, self._qvel, self._index, buf)
        return self._observation(buf, ok, roll, pitch, yaw)

    def set_external_wrench(
        self, force: np.ndarray, torque: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 0.0)
    ) -> None:
        """A force (3,) [N] at the trunk's CoM and a torque (3,) [N m], world axes, until
        changed."""
        f = np.asarray(force, dtype=float)
        tq = np.asarray(torque, dtype=float)
        if f.shape != (3,) or tq.shape != (3,):
            raise ValueError(f"wrench: force and torque of shape (3,), got {f.shape}, {tq.shape}")
        self.external_force, self.external_torque = f, tq
        self._xfrc[self._trunk, :3] = f
        self._xfrc[self._trunk, 3:] = tq

    def step(self, command: JointCommand) -> Observation:
        """One control period: ``command`` written (servo set-points ``ctrl = kp q_des +
        kd qd_des + tau_ff``, and the gains), :attr:`steps_per_tick` physics steps, each
        checked for divergence; returns the observation after them.

        A command with ``kp``/``kd`` sets those gains per joint (zero included) until a
        command without them restores the model's defaults. MuJoCo computes sensors at
        the start of a physics step, so the readings describe the state one physics step
        before ``truth`` and ``t``: a one-step sensor latency, as on a real robot.

        Raises:
            SimulationError: A non-finite command or state, or a MuJoCo instability
                warning, with the time [s] of the failing step.
            ParameterError: A negative or non-finite gain.
        """
        q_des, qd_des, tau_ff = command.q_des, command.qd_des, command.tau_ff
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
        if command.kp is None and command.kd is None and self._gains_default:
            # the model's gains in force already: the set-points only
            kp, kd = self._kp_all, self._kd_all
            if not servo_ctrl_into(q_des, qd_des, tau_ff, kp, kd, self._index, self._ctrl):
                self._commanded(2, 0, q_des, qd_des, tau_ff, kp, kd)
        else:
            self._command_with_gains(command, q_des, qd_des, tau_ff)
        d = self.data
        if self.steps_per_tick > 1:
            self._physics_steps(self.steps_per_tick - 1)
        t_before = d.time  # on a bad acceleration MuJoCo resets the data, time included
        self._mj_step(self.model, d)
        buf = np.empty(self._obs_size)
        status, roll, pitch, yaw = check_observe_into(
            self._warning_number, self._sd, self._qpos, self._qvel, self._index, buf
        )
        if status:
            raise self._divergence(t_before) if status == 1 else self._non_finite()
        truth = BodyState.from_packed(buf[READINGS_SIZE:], (roll, pitch, yaw))
        if self._noisy:
            self._add_noise(buf)
        return Observation.from_readings(d.time, buf[:READINGS_SIZE], truth)

    def close(self) -> None:
        """Nothing to release: the model and data are freed with the simulator."""

    def _physics_steps(self, n: int) -> None:
        """``n`` physics steps, each checked (:func:`state_check`).

        One ``mj_step`` each, not one with ``nstep``: a warning that does not reset the
        data (a full contact or constraint buffer, a bad control) leaves no trace of the
        step it came from.
        """
        mj_step, m, d = self._mj_step, self.model, self.data
        for _ in range(n):
            t_before = d.time
            mj_step(m, d)
            if state_check(self._warning_number, self._qpos, self._qvel, self._index):
                raise self._divergence(t_before)

    def _command_with_gains(
        self, cmd: JointCommand, q_des: np.ndarray, qd_des: np.ndarray, tau_ff: np.ndarray
    ) -> None:
        """A command that changes the gains in force written: its own gains (mode 1),
        or the model's again after a command with its own (mode 2); then the set-points."""
        kp, kd = cmd.kp, cmd.kd
        if kp is None and kd is None:
            mode, kp_a, kd_a = 2, self._kp_all, self._kd_all
        else:
            mode = 1
            kp_a = self._kp_all if kp is None else _joint_array(kp)
            kd_a = self._kd_all if kd is None else _joint_array(kd)
        status = command_into(
            q_des, qd_des, tau_ff, kp_a, kd_a, self._index, self._ctrl, self._biasprm
        )
        self._commanded(status, mode, q_des, qd_des, tau_ff, kp_a, kd_a)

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
            ctrl = servo_ctrl(q_des, qd_des, tau_ff, kp, kd)
            raise SimulationError(
                f"non-finite joint command at t = {self.data.time:.3f} s: {ctrl.tolist()}",
                float(self.data.time),
            )

    def _divergence(self, t: float) -> SimulationError:
        """The error for a failed :func:`state_check` of the step that started at t [s]
        (the time MuJoCo's warning names), naming the cause."""
        for kind, name in self._warnings:
            if self._warning_number[kind] > 0:
                return SimulationError(f"MuJoCo warning {name} at t = {t:.3f} s (divergence)", t)
        return SimulationError(f"non-finite state at t = {t:.3f} s", t)

    def _set_gains(self, kp: np.ndarray | float, kd: np.ndarray | float) -> None:
        kp_a, kd_a = _joint_array(kp), _joint_array(kd)
        # negative or non-finite gains are refused (NaN fails >= 0)
        if not gains_into(kp_a, kd_a, self._index, self._biasprm):
            raise _bad_gains(kp_a, kd_a)

    def servo_gains(self) -> tuple[np.ndarray, np.ndarray]:
        """The servo gains (kp [N m/rad], kd [N m s/rad]) in force now, (4, 3) each."""
        b = self._biasprm[self._aid]
        return -b[:, 1].reshape(4, 3), -b[:, 2].reshape(4, 3)

    def _observation(
        self, buf: np.ndarray, ok: bool, roll: float, pitch: float, yaw: float
    ) -> Observation:
        """The observation of a gather into ``buf`` (:func:`observe_into`)."""
        if not ok:
            raise self._non_finite()
        truth = BodyState.from_packed(buf[READINGS_SIZE:], (roll, pitch, yaw))
        if self._noisy:
            self._add_noise(buf)
        return Observation.from_readings(self.data.time, buf[:READINGS_SIZE], truth)

    def _non_finite(self) -> SimulationError:
        """The error for a zero or non-finite trunk quaternion, at the time now."""
        return SimulationError(f"non-finite state at t = {self.time:.3f} s", self.time)

    def _add_noise(self, buf: np.ndarray) -> None:
        """Sensor noise into the fresh readings of a gather (the truth lies after them)."""
        nz, r, at = self.noise, self.rng, _READING
        buf[at["gyro"]] += r.normal(0.0, nz.gyro, 3)
        buf[at["acc"]] += r.normal(0.0, nz.acc, 3)
        buf[at["q"]] += r.normal(0.0, nz.joint_pos, (4, 3)).reshape(-1)
        buf[at["qd"]] += r.normal(0.0, nz.joint_vel, (4, 3)).reshape(-1)
        if nz.foot_force > 0:
            f = buf[at["foot_force"]]
            np.maximum(0.0, f + r.normal(0.0, nz.foot_force, 4), out=f)
        if nz.orientation > 0:
            half = r.normal(0.0, nz.orientation, 3) / 2.0
            dq = np.array((1.0, *half))
            buf[at["quat"]] = _quat_mul(buf[at["quat"]], dq / np.linalg.norm(dq))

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
        """The simulator's part of a log row (:data:`LOG_STATE_SIZE` floats, laid out as
        :data:`LOG_STATE_LAYOUT`): the trunk's qpos (7) and qvel (6); the joints' angles,
        rates and actuator torques (12 each, as :meth:`joint_state`); the feet's
        contacts (4, 1.0 or 0.0, as :meth:`contacts`)."""
        out = self._log_buf
        log_state_into(
            self._qpos, self._qvel, self._actuator_force, self._index, self._foot_of_geom,
            self.data.contact.geom, out,
        )  # fmt: skip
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

    def set_torque_limits(self, limits: np.ndarray) -> None:
        """The actuators' torque limits (12,) or (4, 3) [N m], legs in LEG_NAMES order."""
        lim = np.asarray(limits, dtype=float).reshape(-1)
        if lim.shape != (12,) or not np.all(lim >= 0.0):
            raise ValueError(f"torque limits: 12 values >= 0 expected, got {limits!r}")
        self.model.actuator_forcerange[self._aid, 0] = -lim
        self.model.actuator_forcerange[self._aid, 1] = lim

    def trunk_inertia(self) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """The trunk's mass [kg], CoM (3,) [m] and principal moments (3,) [kg m^2] and
        axes (quaternion [w, x, y, z]) in the trunk frame, as MuJoCo uses them now."""
        m, b = self.model, self._trunk
        return (
            float(m.body_mass[b]), m.body_ipos[b].copy(), m.body_inertia[b].copy(),
            m.body_iquat[b].copy(),
        )  # fmt: skip

    def set_trunk_inertia(
        self, mass: float, com: np.ndarray, moments: np.ndarray, axes: np.ndarray
    ) -> None:
        """Set the trunk's mass properties (as :meth:`trunk_inertia` gives them), read by
        MuJoCo at every step from the next one on."""
        m, b = self.model, self._trunk
        m.body_mass[b], m.body_ipos[b] = mass, com
        m.body_inertia[b], m.body_iquat[b] = moments, axes
        built = self._trunk_built
        as_built = mass == built[0] and all(
            np.array_equal(a, c) for a, c in zip((com, moments, axes), built[1:], strict=True)
        )
        # the compiler's "sameframe" shortcut ignores body_ipos / body_iquat: only as built
        m.body_sameframe[b] = self._sameframe_built if as_built else 0

    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """True joint angles [rad], velocities [rad/s] and actuator torques [N m], (12,) each."""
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
    index: np.ndarray,
    ctrl: np.ndarray,
) -> bool:
    """:func:`~quadvmc.sim.mjcf.servo_ctrl` for the (4, 3) joints, written to ``ctrl``.

    ``ctrl[a_k] = kp q_des + kd qd_des + tau_ff`` of joint k (row-major), ``a_k`` its
    actuator (``index``: :class:`SimIndex`). Nothing is written, and False returned, if
    any value is not finite (the values are computed twice: cheaper than a buffer).
    """
    total = 0.0
    for i in range(4):
        for j in range(3):
            total += kp[i, j] * q_des[i, j] + kd[i, j] * qd_des[i, j] + tau_ff[i, j]
    if not math.isfinite(total):
        return False
    for i in range(4):
        for j in range(3):
            v = kp[i, j] * q_des[i, j] + kd[i, j] * qd_des[i, j] + tau_ff[i, j]
            ctrl[index[SimIndex.actuators + 3 * i + j]] = v
    return True


LOG_STATE_LAYOUT: tuple[tuple[str, int, int], ...] = (
    ("qpos", 0, 7),
    ("qvel", 7, 13),
    ("q", 13, 25),
    ("qd", 25, 37),
    ("tau", 37, 49),
    ("contact", 49, 53),
)
"""Where each part of :meth:`MujocoSim.log_state` lies: (name, start, stop): the trunk's
qpos and qvel, the joints' angles, rates and torques, the feet's contacts."""

LOG_STATE_SIZE = LOG_STATE_LAYOUT[-1][2]
"""Floats of :meth:`MujocoSim.log_state`."""

_LOG_QPOS, _LOG_QVEL, _LOG_Q, _LOG_QD, _LOG_TAU, _LOG_CONTACT = (
    start for _, start, _ in LOG_STATE_LAYOUT
)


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
    actuator_force: np.ndarray,
    index: np.ndarray,
    foot_of_geom: np.ndarray,
    geom: np.ndarray,
    out: np.ndarray,
) -> None:
    """:meth:`MujocoSim.log_state` into out (:data:`LOG_STATE_SIZE`,); ``index`` as
    :class:`SimIndex` lays it out, ``geom`` the contacts' geom pairs."""
    root_q, root_v = index[SimIndex.root_q], index[SimIndex.root_v]
    for i in range(7):
        out[_LOG_QPOS + i] = qpos[root_q + i]
    for i in range(6):
        out[_LOG_QVEL + i] = qvel[root_v + i]
    for k in range(12):
        out[_LOG_Q + k] = qpos[index[SimIndex.qpos_adr + k]]
        out[_LOG_QD + k] = qvel[index[SimIndex.dof_adr + k]]
        out[_LOG_TAU + k] = actuator_force[index[SimIndex.actuators + k]]
    contact = out[_LOG_CONTACT : _LOG_CONTACT + 4]
    for i in range(4):
        contact[i] = 0.0
    foot_contacts_into(geom, foot_of_geom, contact)


@kernel
def command_into(
    q_des: np.ndarray,
    qd_des: np.ndarray,
    tau_ff: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    index: np.ndarray,
    ctrl: np.ndarray,
    biasprm: np.ndarray,
) -> int:
    """A joint command with its servo gains into MuJoCo (:meth:`MujocoSim.step`): the
    gains first (:func:`gains_into`), then the set-points (:func:`servo_ctrl_into`).
    Returns 0; 1 (nothing written) for a negative or non-finite gain; 2 (the gains
    written, no set-point) for a non-finite set-point."""
    if not gains_into(kp, kd, index, biasprm):
        return 1
    return 0 if servo_ctrl_into(q_des, qd_des, tau_ff, kp, kd, index, ctrl) else 2


_TRUTH_P, _TRUTH_V, _TRUTH_R = 0, 3, 9
"""Where p, then v and omega, then R lie in a packed body state (PACKED_STATE_SIZE)."""


@kernel
def observe_into(
    sensordata: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    index: np.ndarray,
    out: np.ndarray,
) -> tuple[bool, float, float, float]:
    """Gather the readings (``sensordata`` at the addresses of ``index``'s readings,
    :class:`SimIndex`), then the trunk's state packed as
    :meth:`~quadvmc.interface.BodyState.from_packed` takes it: position, linear and
    angular velocity (the free joint's qpos[0:3], qvel[0:6]) and R_ws (9, row by row,
    from the free joint's quaternion), into out. Returns (False, 0, 0, 0) for a zero
    or non-finite quaternion, else True and R's roll, pitch, yaw [rad]
    (:func:`~quadvmc.interface.matrix_rpy`)."""
    for i in range(READINGS_SIZE):
        out[i] = sensordata[index[SimIndex.readings + i]]
    root_q, root_v = index[SimIndex.root_q], index[SimIndex.root_v]
    truth = out[READINGS_SIZE:]
    for i in range(3):
        truth[_TRUTH_P + i] = qpos[root_q + i]
    for i in range(6):  # the linear velocity, then the angular: the free joint's qvel
        truth[_TRUTH_V + i] = qvel[root_v + i]
    R = truth[_TRUTH_R : _TRUTH_R + 9].reshape(3, 3)
    if not quat_to_matrix_into(qpos[root_q + 3 : root_q + 7], R):
        return False, 0.0, 0.0, 0.0
    roll, pitch, yaw = matrix_rpy(R)
    return True, roll, pitch, yaw


@kernel
def gains_into(kp: np.ndarray, kd: np.ndarray, index: np.ndarray, biasprm: np.ndarray) -> bool:
    """Servo gains kp [N m/rad], kd [N m s/rad] (4, 3) into the actuators' bias
    (biasprm[a, 1] = -kp, biasprm[a, 2] = -kd, see build_mjcf; the actuators from
    ``index``, :class:`SimIndex`). Returns False, writing nothing, unless every gain is
    finite and >= 0."""
    for i in range(4):
        for j in range(3):
            a, b = kp[i, j], kd[i, j]
            if not (a >= 0.0 and b >= 0.0 and math.isfinite(a + b)):
                return False
    for i in range(4):
        for j in range(3):
            k = index[SimIndex.actuators + 3 * i + j]
            biasprm[k, 1] = -kp[i, j]
            biasprm[k, 2] = -kd[i, j]
    return True


@kernel
def state_check(
    warning_number: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, index: np.ndarray
) -> int:
    """0 if the state is sound: none of the watched MuJoCo warnings (``index``,
    :class:`SimIndex`) has fired and the trunk height and the first ``nv_check`` dofs'
    velocities are finite; 1 otherwise."""
    for k in range(SimIndex.readings - SimIndex.warnings):
        if warning_number[index[SimIndex.warnings + k]] > 0:
            return 1
    total = qpos[index[SimIndex.root_q] + 2]
    for i in range(index[SimIndex.nv_check]):
        total += qvel[i]
    return 0 if math.isfinite(total) else 1


@kernel
def check_observe_into(
    warning_number: np.ndarray,
    sensordata: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    index: np.ndarray,
    out: np.ndarray,
) -> tuple[int, float, float, float]:
    """:func:`state_check`, then (if sound) :func:`observe_into`: the kernel after a
    tick's last physics step. Returns (status, roll, pitch, yaw): status 0 sound, 1 the
    check failed, 2 a zero or non-finite quaternion (the angles then 0)."""
    if state_check(warning_number, qpos, qvel, index):
        return 1, 0.0, 0.0, 0.0
    ok, roll, pitch, yaw = observe_into(sensordata, qpos, qvel, index, out)
    return (0 if ok else 2), roll, pitch, yaw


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
