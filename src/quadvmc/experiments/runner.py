"""One closed-loop run: :func:`run` simulates one :class:`~quadvmc.config.ExperimentConfig`
and writes its directory (config.toml, log.csv, metrics.json, figures). A run that
falls or diverges still writes everything it has, and its metrics say when and why.
"""

from __future__ import annotations

import contextlib
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quadvmc.config import ExperimentConfig, PushParams
from quadvmc.controllers import control_tick, controller_estimator, make_controller
from quadvmc.errors import ParameterError, RunInterrupted, SimulationError
from quadvmc.estimation import Estimator
from quadvmc.gait import Gait
from quadvmc.interface import Controller, JointCommand, Observation
from quadvmc.model.quadruped import Quadruped
from quadvmc.outputs.logs import CONTROLLER_PREFIX, CsvLogWriter, RowBuffer, log_columns
from quadvmc.outputs.metrics import compute_metrics, tracking_errors
from quadvmc.outputs.rundir import RunDir, SignalStop, open_run_dir
from quadvmc.sim.base import Simulator
from quadvmc.sim.disturbance import Disturbance, Push
from quadvmc.sim.env import LOG_STATE_LAYOUT, MujocoSim

__all__ = [
    "BODY_FORCE_CHANNELS",
    "RUN_FIGURES",
    "STATUS_PERIOD_S",
    "Progress",
    "Episode",
    "RunResult",
    "config_push",
    "jsonable",
    "log_row",
    "prepare_out_dir",
    "push_direction",
    "run",
    "set_up_episode",
    "start_pose",
    "tick_log_channels",
    "tick_log_values",
]

Progress = Callable[[str], None]

STATUS_PERIOD_S = 0.2
"""Shortest wall time [s] between two rewrites of a running run's status.json (at
simulated-second boundaries, with the log's flush)."""

RUN_FIGURES = ("attitude.png", "com.png")
"""The figures of a run directory (written by :func:`quadvmc.outputs.plotting.save_run_figures`)."""


@dataclass
class RunResult:
    """What a run produced.

    Attributes:
        metrics: The metrics (also in metrics.json).
        log: The logged rows (N, len(COLUMNS)).
        series: Full-rate series used for the metrics.
        out_dir: Where it was written, or None.
        wall_s: Wall time [s].
    """

    metrics: dict[str, Any]
    log: np.ndarray
    series: dict[str, np.ndarray]
    out_dir: Path | None
    wall_s: float


def start_pose(config: ExperimentConfig) -> tuple[np.ndarray, float]:
    """Joint angles (4, 3) [rad] and trunk height [m] of a run's start: standing on
    the nominal feet at the planned CoM height, at rest."""
    gait = config.make_gait()
    quad = Quadruped(config.robot)
    q0 = quad.ik(quad.nominal_feet(gait.params.stance_height))
    return q0, gait.nominal_com_height


@dataclass
class Episode:
    """What :func:`run` builds before its loop (:func:`set_up_episode`): the
    simulator, estimator (None where the controller names none) and controller reset
    to the start pose, the plan, the disturbances (reset; ``push`` the
    configuration's, first among them), the log's columns and the loop's counts;
    ``obs``: the simulator's observation of the start pose."""

    sim: Simulator
    ctrl: Controller
    estimator: Estimator | None
    plan: Gait
    z0: float
    disturbances: tuple[Disturbance, ...]
    push: Push | None
    columns: tuple[str, ...]
    n_sub: int
    n_ticks: int
    log_every: int
    obs: Observation

    def control(self, obs: Observation) -> JointCommand:
        """One control tick: the estimate of ``obs`` (the controller's stance feet of the
        tick before), then the controller's command
        (:func:`~quadvmc.controllers.control_tick`)."""
        return control_tick(self.estimator, self.ctrl, obs)


def tick_log_channels(estimator: Estimator | None, ctrl: Controller) -> tuple[str, ...]:
    """The channels of a tick (``ctrl_<channel>`` columns): the estimator's, then the
    controller's."""
    return (*(estimator.log_channels if estimator is not None else ()), *ctrl.log_channels)


def tick_log_values(estimator: Estimator | None, ctrl: Controller) -> list[float]:
    """The values of :func:`tick_log_channels`."""
    values = estimator.log_values() if estimator is not None else []
    return [*values, *ctrl.log_values()]


def set_up_episode(config: ExperimentConfig, extra: tuple[Disturbance, ...] = ()) -> Episode:
    """Build and reset everything one episode of ``config`` needs (the push of the
    configuration first, then ``extra``); shared by :func:`run` and the speed
    benchmark, which times the same loop."""
    robot, sim_p = config.robot, config.sim
    sim = MujocoSim(robot, sim_p.mjcf, sim_p.noise, config.seed, sim_p.control_period)
    plan = config.make_gait()
    ctrl = make_controller(None, robot, plan, config.controller)
    estimator = controller_estimator(ctrl, robot, config.controller)
    q0, z0 = start_pose(config)
    obs = sim.reset(q0, z0)
    push = config_push(config)
    disturbances = ((push,) if push is not None else ()) + extra
    for dist in disturbances:
        dist.reset(sim)
    p0 = np.array([0.0, 0.0, z0])
    if estimator is not None:
        estimator.reset(p0)
    ctrl.reset(p0)
    return Episode(
        sim,
        ctrl,
        estimator,
        plan,
        z0,
        disturbances,
        push,
        log_columns(tick_log_channels(estimator, ctrl)),
        sim.steps_per_tick,
        int(round(sim_p.duration / sim_p.control_period)),
        int(round(sim_p.log_period / sim_p.control_period)),
        obs,
    )


def config_push(config: ExperimentConfig) -> Push | None:
    """The configuration's push as a disturbance (None without one)."""
    if config.push is None:
        return None
    p: PushParams = config.push
    return Push(p.force, push_direction(config), p.start, p.duration)


def push_direction(config: ExperimentConfig) -> float:
    """The push direction [deg]: the configured one, else drawn from the seed."""
    if config.push is None:
        raise ParameterError("push", None, "no push configured")
    if config.push.direction_deg is not None:
        return float(config.push.direction_deg)
    rng = np.random.default_rng([config.seed, 7919])
    return float(rng.uniform(0.0, 360.0))


def prepare_out_dir(out_dir: str | Path, force: bool) -> Path:
    """Create a run directory (see :mod:`quadvmc.outputs.rundir`) and release it.

    An empty or new directory is used; an earlier quadvmc run needs ``force``
    (only the files quadvmc wrote are removed); any other non-empty directory is
    refused.
    """
    with open_run_dir(out_dir, force=force) as rd:
        return rd.path


def run(
    config: ExperimentConfig,
    out_dir: str | Path | None = None,
    *,
    force: bool = False,
    figures: bool = True,
    progress: Progress | None = None,
    disturbances: Sequence[Disturbance] = (),
) -> RunResult:
    """Simulate one run and (optionally) write its directory.

    The configuration's push (``config.push``) and the ``disturbances`` given act on
    the simulation through the :class:`~quadvmc.sim.disturbance.Disturbance` hooks;
    the loop knows nothing else about them.

    The directory is locked while the run goes (a second run into it is
    refused), ``log.csv`` grows as the run goes (flushed every simulated second),
    and ``status.json`` says how far it got (:mod:`quadvmc.outputs.rundir`; rewritten at those
    flushes, at most every :data:`STATUS_PERIOD_S` of wall time). SIGINT and
    SIGTERM stop the run cleanly at the next control tick: the log and metrics up
    to then (``"interrupted": true``) are written (no figures, so that it stops
    fast), status ``interrupted``, then :class:`RunInterrupted` is raised.

    Args:
        config: The experiment configuration (controller name inside).
        out_dir: Run directory; None keeps everything in memory.
        force: Replace an earlier quadvmc run in ``out_dir`` (only its files).
        figures: Write attitude.png and com.png.
        progress: Called with short progress messages.
        disturbances: Disturbances besides the configuration's push (a payload,
            sensor latency, weakened actuators; see :mod:`quadvmc.sim.disturbance`).

    Raises:
        ParameterError: The directory cannot be used (see :func:`open_run_dir`).
        RunInterrupted: SIGINT or SIGTERM arrived; the results up to then are written.
    """
    rd = open_run_dir(out_dir, force=force) if out_dir is not None else None
    try:
        with SignalStop() as stop:
            if rd is not None:
                rd.set_status("running", 0.0)
            result = _run_body(config, rd, figures, progress, stop, tuple(disturbances))
    except BaseException as exc:
        if rd is not None and not isinstance(exc, RunInterrupted):
            with contextlib.suppress(OSError):
                rd.set_status("failed", message=f"{type(exc).__name__}: {exc}")
        raise
    finally:
        if rd is not None:
            rd.close()
    if stop.signum is not None:
        t_end = float(result.series["t"][-1]) if len(result.series["t"]) else 0.0
        raise RunInterrupted(stop.signum, t_end, str(rd.path) if rd is not None else None)
    return result


def _run_body(
    config: ExperimentConfig,
    rd: RunDir | None,
    figures: bool,
    progress: Progress | None,
    stop: SignalStop,
    extra: tuple[Disturbance, ...] = (),
) -> RunResult:
    """The simulation loop of :func:`run` (``rd``: the open run directory or None)."""
    path = rd.path if rd is not None else None
    if rd is not None:
        rd.write_text("config.toml", config.to_toml())
    t_wall = time.perf_counter()
    sim_p = config.sim
    ep = set_up_episode(config, extra)
    sim: Simulator = ep.sim
    ctrl, plan, z0, disturbances, push = ep.ctrl, ep.plan, ep.z0, ep.disturbances, ep.push
    columns, n_ticks, log_every = ep.columns, ep.n_ticks, ep.log_every
    ncol = len(columns)
    # rows grow as the run goes (nothing allocated from the duration); the log streams
    # to disk
    log_rows = RowBuffer(ncol)
    series_rows = RowBuffer(7)  # t, x, y, z, roll, pitch, yaw (the plan from t afterwards)
    writer = CsvLogWriter(rd.file("log.csv"), columns) if rd is not None else None
    interrupted = False
    next_flush = 1.0  # [s] simulated: the log flushed (and the status updated) every second

    fall_tilt = math.radians(sim_p.fall_tilt_deg)
    fell, fall_time, fall_reason = False, None, None
    next_report = 1.0
    t_first = t_loop_end = None  # wall clock after the first tick and at the end
    t_status = -math.inf  # wall clock of the last "running" status
    # the loop's per-tick lookups, bound once
    estimator = ep.estimator
    step = sim.step
    ground_height, flat = sim.ground_height, sim.flat_ground
    series = series_rows.append
    fall_height = sim_p.fall_height
    obs = ep.obs
    try:
        for k in range(n_ticks + 1):
            t = obs.t
            for dist in disturbances:
                dist.apply(sim, t)
            for dist in disturbances:
                obs = dist.observe(obs)
            if t >= next_flush:  # the log on disk at most 1 s behind
                if writer is not None and rd is not None:
                    writer.flush()
                    # the progress, at most every STATUS_PERIOD_S of wall time (a
                    # rewrite costs milliseconds: its rename flushes on ext4)
                    now = time.perf_counter()
                    if now - t_status >= STATUS_PERIOD_S:
                        rd.set_status("running", t)
                        t_status = now
                next_flush += 1.0
            truth = obs.truth
            assert truth is not None
            roll, pitch, yaw = truth.rpy
            px, py, pz = truth.p.tolist()
            series((t, px, py, pz, roll, pitch, yaw))
            cmd = control_tick(estimator, ctrl, obs)
            if k % log_every == 0:
                row = log_row(sim, ctrl, plan, (roll, pitch, yaw), z0, estimator)
                log_rows.append(row)
                if writer is not None:
                    writer.write(row)
            height = pz if flat else pz - ground_height(px, py)
            if height < fall_height:
                fell, fall_time = True, t
                fall_reason = f"trunk height {height:.4f} m below {sim_p.fall_height:.4f} m"
                break
            if abs(roll) > fall_tilt or abs(pitch) > fall_tilt:
                fell, fall_time = True, t
                fall_reason = (
                    f"tilt roll {math.degrees(roll):.1f} deg, pitch "
                    f"{math.degrees(pitch):.1f} deg beyond {sim_p.fall_tilt_deg} deg"
                )
                break
            if stop.signum is not None:  # SIGINT / SIGTERM: stop cleanly
                interrupted = True
                break
            if k == n_ticks:
                break
            obs = step(cmd)
            if k == 0:
                t_first = time.perf_counter()
            if progress is not None and t >= next_report:
                progress(f"t = {t:.0f} / {sim_p.duration:.0f} s")
                next_report += 1.0
    except SimulationError as exc:
        # the time of the failing step: MuJoCo's automatic reset has zeroed sim.time
        t_fail = exc.time if exc.time is not None else sim.time
        fell, fall_time, fall_reason = True, t_fail, f"divergence: {exc}"
    finally:
        t_loop_end = time.perf_counter()
        # Whatever happened, keep what was recorded.
        log = log_rows.array()
        ser = series_rows.array()
        n_ser = len(ser)
        s = {
            "t": ser[:, 0],
            "x": ser[:, 1],
            "y": ser[:, 2],
            "z": ser[:, 3],
            "roll": ser[:, 4],
            "pitch": ser[:, 5],
            "x_plan": plan.body_positions(ser[:, 0]),
            "yaw": ser[:, 6],
            "y_plan": plan.lateral_positions(ser[:, 0]),
            "z_plan": np.full(n_ser, z0),
        }
        if writer is not None:
            writer.close()
    # how much of the push the run reached: none when it ends first
    t_reached = float(s["t"][-1]) + sim_p.control_period if n_ser else 0.0
    push_info = push.summary(t_reached) if push is not None else None
    if push is not None and push_info is not None and not push_info["applied"] and progress:
        progress(f"warning: the push at {push.t0:g} s was not applied (the run ended first)")
    metrics = compute_metrics(
        s,
        metrics_start=sim_p.metrics_start,
        cycle_time=plan.cycle_time,
        steady_start=plan.stand_time + plan.params.ramp_time + plan.cycle_time,
        push=push_info,
        fell=fell,
        fall_time=fall_time,
        fall_reason=fall_reason,
    )
    metrics.update(_tracking(config, plan, s))
    metrics.update(
        _log_statistics(log, columns, sim.torque_limits(), metrics.get("steady_start_s"))
    )
    if extra:
        metrics["disturbances"] = [dist.summary(t_reached) for dist in extra]
    metrics["controller"] = config.controller.name
    metrics["controller_statistics"] = ctrl.statistics()
    metrics["seed"] = config.seed
    wall = time.perf_counter() - t_wall
    metrics["wall_s"] = wall
    metrics["real_time_factor"] = (float(s["t"][-1]) / wall) if wall > 0 and n_ser else None
    # start-up (model, controller, first tick: the kernels' load) apart from the loop
    if t_first is not None and t_loop_end is not None and t_loop_end > t_first:
        metrics["startup_s"] = t_first - t_wall
        metrics["loop_s"] = t_loop_end - t_first
        metrics["loop_real_time_factor"] = (float(s["t"][-1]) - sim_p.control_period) / (
            t_loop_end - t_first
        )
    metrics["interrupted"] = interrupted
    if path is not None and rd is not None:
        rd.write_text("metrics.json", json.dumps(jsonable(metrics), indent=2) + "\n")
        if figures and len(log) > 1 and not interrupted:  # a stopped run stops quickly
            try:
                from quadvmc.outputs.plotting import save_run_figures

                cols = {name: log[:, i] for i, name in enumerate(columns)}
                for name in RUN_FIGURES:
                    rd.file(name)
                save_run_figures(cols, path, config.controller.name)
            except ImportError:  # pragma: no cover - matplotlib is a dependency
                pass
        t_end = float(s["t"][-1]) if n_ser else 0.0
        state = "interrupted" if interrupted else "fell" if fell else "complete"
        rd.set_status(state, t_end, message=fall_reason)
    return RunResult(metrics, log, s, path, wall)


def _tracking(
    config: ExperimentConfig, plan: Gait, series: dict[str, np.ndarray]
) -> dict[str, float | None]:
    """The tracking errors of a run (:func:`~quadvmc.outputs.metrics.tracking_errors`)
    against the plan's commanded velocity (with no command: the gait's own speed),
    counted from the end of the stand and each step of the command schedule."""
    t = series["t"]
    cmd = plan.commanded_velocities(t) if len(t) else np.zeros((0, 3))
    stand = plan.stand_time
    steps = config.command.change_times if config.command is not None else ()
    changes = tuple(sorted({stand, *(max(stand, ts) for ts in steps)}))
    data = {**series, "cmd_vx": cmd[:, 0], "cmd_vy": cmd[:, 1], "cmd_yaw_rate": cmd[:, 2]}
    return tracking_errors(data, changes, plan.cycle_time)


BODY_FORCE_CHANNELS = ("body_fx", "body_fy", "body_fz")
"""Controller channels of the body force a controller asks for [N] in {w}."""


def _log_statistics(
    log: np.ndarray,
    columns: tuple[str, ...],
    torque_limits: np.ndarray,
    t_from: float | None,
) -> dict[str, Any]:
    """Torque saturation and body-force size from the logged rows (steady trot on);
    ``torque_limits`` (12,) [N m] are the actuators' (legs in LEG_NAMES order)."""
    C = {name: i for i, name in enumerate(columns)}
    rows = log[log[:, C["time"]] >= t_from] if t_from is not None and len(log) else log
    if len(rows) == 0:
        return {}
    tau = np.column_stack([rows[:, i] for name, i in C.items() if name.startswith("tau_")])
    limits = np.asarray(torque_limits, dtype=float).reshape(-1)
    out: dict[str, Any] = {
        "torque_saturation_fraction": float(np.mean(np.abs(tau) >= 0.999 * limits)),
        "joint_torque_rms_Nm": float(np.sqrt(np.mean(tau**2))),
    }
    force = [C.get(CONTROLLER_PREFIX + c) for c in BODY_FORCE_CHANNELS]
    if all(i is not None for i in force):
        f = rows[:, force]  # type: ignore[index]
        out["body_force_rms_N"] = np.sqrt(np.mean(f**2, axis=0)).tolist()
    return out


def log_row(
    sim: Simulator,
    ctrl: Controller,
    plan: Gait,
    rpy: tuple[float, float, float],
    z_plan: float,
    estimator: Estimator | None = None,
) -> list[float]:
    """One row of a run's log (:func:`quadvmc.outputs.logs.log_columns`): the simulator's state
    now (:meth:`MujocoSim.log_state`), the truth's roll, pitch, yaw [rad], the plan
    (its x now, z_plan [m]), the push, the contacts and planned stance, the commanded
    velocity (:meth:`~quadvmc.gait.Gait.commanded_velocity`), and the estimator's and
    controller's channels
    (:func:`tick_log_values`)."""
    s = sim.log_state()
    t = sim.time
    x_plan, v_plan, stance = plan.log_plan(t)
    cmd = plan.commanded_velocity(t)
    return [
        t,
        *s[_QPOS],
        *rpy,
        *s[_QVEL],
        x_plan,
        0.0,
        z_plan,
        v_plan,
        *sim.external_force.tolist(),
        *s[_JOINTS_CONTACTS],
        *stance,
        float(cmd[0]),
        float(cmd[1]),
        float(cmd[2]),
        *tick_log_values(estimator, ctrl),
    ]


_PART = {name: (start, stop) for name, start, stop in LOG_STATE_LAYOUT}
_QPOS, _QVEL = slice(*_PART["qpos"]), slice(*_PART["qvel"])
_JOINTS_CONTACTS = slice(_PART["q"][0], _PART["contact"][1])  # q, qd, tau, contact


def jsonable(obj: Any) -> Any:
    """``obj`` as plain JSON data: numpy scalars as Python numbers, non-finite as None."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
