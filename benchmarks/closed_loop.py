"""Closed-loop speed: where every microsecond of a simulated step goes, per controller.

Usage: python benchmarks/closed_loop.py [--duration S] [--controllers a,b] [--json]

For each controller the benchmark runs the loop of ``quadvmc simulate``
(:func:`quadvmc.experiments.run`) on the default configuration:

1. **as is**: ``run`` itself, untouched, into a run directory as ``quadvmc simulate``
   (the log streamed to log.csv), three times: its loop's wall time per physics step
   (from the end of the first tick to the end: everything ``simulate`` does per step,
   the mean over the run), the median run. This is the
   figure of the **ratio**, ``run() / bare``.
2. **instrumented**: a copy of that loop with a clock between its parts, the same
   calls in the same order (it checks that its log rows equal those of ``run``, so
   it does the same work). Parts, per physics step (medians; the first tick, which
   loads the kernels, left out): ``simulator`` (:meth:`MujocoSim.step`: the command
   written to MuJoCo, ``mujoco.mj_step``, the divergence check and the sensors'
   gather; the disturbances' ``observe``),
   ``estimator`` (the state estimate, where it is a call of its own), ``gait`` (the
   gait's calls from Python, where the tick makes them), ``controller`` (the rest of
   its tick), ``disturbance`` (the disturbances' ``apply``: the push), ``logging``
   (the per-tick series, the log rows, the CSV writer) and ``loop`` (the loop's own
   bookkeeping: time, flush, fall and stop checks, and the clocks' own cost). A part
   inside a one-call compiled tick is counted in ``controller`` (nan in its column).
3. **replayed**: the bare step, and :meth:`MujocoSim.step` on the same states with the
   same commands (:func:`bare_step`): their difference is the simulator's own fixed
   cost (the command's checks and write, the divergence check, the gather, the
   observation's objects); the rest of the ``simulator`` part over the bare step is
   MuJoCo's step slowed by the caches that the loop's Python used.

Step accounting (docs/speed.md): the controller ticks every ``n_sub`` physics steps
(``sim.control_period / sim.mjcf.timestep``; 1 with the defaults); per-tick parts are
divided by ``n_sub``, so every figure is *per physics step*. The **bare step** is
MuJoCo's step alone, timed on the same trajectory's states replayed in a tight loop
(:func:`bare_step`). The real-time factor is simulated time over the loop's wall time
of ``run``.

Also measured: the start-up of ``quadvmc simulate`` in a fresh process (imports, model
generation and compile, controller, first tick: numba's cache load) and a worker that
runs several episodes in one process (episodes 2..N against the loop's own rate).

Targets: ratio <= 2 for ``none`` and ``paper-vmc``, <= 3 for ``balance``; the
``paper-vmc`` tick <= 10 us, ``balance``'s (its force QP included) <= 60 us; a 20 s run
<= 1 s after start-up.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

RATIO_TARGETS = {"none": 2.0, "paper-vmc": 2.0, "balance": 3.0}
TICK_TARGETS_US = {"paper-vmc": 10.0, "balance": 60.0}
SIMULATE_20S_TARGET_S = 1.0
PARTS = ("simulator", "estimator", "gait", "controller", "disturbance", "logging", "loop")


def _config(controller: str, duration: float) -> Any:
    import dataclasses

    from quadvmc.config import ExperimentConfig

    base = ExperimentConfig()
    return base.replace(
        controller=base.controller.with_name(controller),
        sim=dataclasses.replace(base.sim, duration=duration),
    )


def instrumented(controller: str, duration: float) -> dict[str, Any]:
    """Run the loop of ``run`` with a clock between its parts (module docstring)."""
    from quadvmc.experiments.runner import log_row, set_up_episode
    from quadvmc.outputs.logs import CsvLogWriter, RowBuffer

    cfg = _config(controller, duration)
    sim_p = cfg.sim
    ep = set_up_episode(cfg)  # as run() builds it
    sim, ctrl, plan, z0, disturbances = ep.sim, ep.ctrl, ep.plan, ep.z0, ep.disturbances
    columns, n_sub, n_ticks, log_every = ep.columns, ep.n_sub, ep.n_ticks, ep.log_every

    est = [0.0]
    state = ep.estimator
    if state is not None:  # time the estimator inside the tick
        update = state.update
        clock_ = time.perf_counter

        def timed_update(*args: Any) -> Any:
            t0 = clock_()
            out = update(*args)
            est[0] += clock_() - t0
            return out

        state.update = timed_update

    gait_s = [0.0]
    gait = getattr(ctrl, "gait", None)
    if gait is not None and not getattr(ctrl, "fused", False):  # time the gait's calls
        ctrl.gait = _TimedCalls(gait, gait_s)

    marks: list[tuple[float, ...]] = []
    log_rows = RowBuffer(len(columns))
    series = RowBuffer(7)
    clock = time.perf_counter
    fall_tilt = math.radians(sim_p.fall_tilt_deg)
    next_flush = 1.0
    with tempfile.TemporaryDirectory() as tmp:
        writer = CsvLogWriter(Path(tmp) / "log.csv", columns)
        k_end = n_ticks
        # as run(): the observation comes with the step of the tick before (reset's for
        # the first)
        obs = ep.obs
        t_top = clock()
        for k in range(n_ticks):
            c0 = clock()
            t = obs.t
            for dist in disturbances:
                dist.apply(sim, t)
            c1 = clock()
            for dist in disturbances:
                obs = dist.observe(obs)
            c2 = clock()
            if t >= next_flush:
                writer.flush()
                next_flush += 1.0
            truth = obs.truth
            rpy = truth.rpy
            px, py, pz = truth.p.tolist()
            series.append((t, px, py, pz, rpy[0], rpy[1], rpy[2]))
            c3 = clock()
            e0, g0 = est[0], gait_s[0]
            cmd = ep.control(obs)
            c4 = clock()
            if k % log_every == 0:
                r = log_row(sim, ctrl, plan, rpy, z0, ep.estimator)
                log_rows.append(r)
                writer.write(r)
            c5 = clock()
            height = pz - sim.ground_height(px, py)
            stop = height < sim_p.fall_height or abs(rpy[0]) > fall_tilt or abs(rpy[1]) > fall_tilt
            if stop:
                k_end = k
                break
            c6 = clock()
            obs = sim.step(cmd)
            c7 = clock()
            # raw marks only in the loop (the parts are worked out after it)
            marks.append((t_top, c0, c1, c2, c3, c4, c5, c6, c7, est[0] - e0, gait_s[0] - g0))
            t_top = c7
        writer.close()
    # the first tick loads the kernels (start-up, measured apart)
    M = np.array(marks[1:k_end]).reshape(-1, 11)
    top, c0, c1, c2, c3, c4, c5, c6, c7, e, g = M.T
    T = np.column_stack(
        [
            (c7 - c6) + (c2 - c1),  # simulator: command, physics, check, sensing
            e,  # estimator
            g,  # gait
            (c4 - c3) - e - g,  # controller
            c1 - c0,  # disturbance
            (c3 - c2) + (c5 - c4),  # logging
            # everything else between two loop tops (time, flush, fall checks, clocks)
            (c0 - top) + (c6 - c5),
        ]
    )
    T = T / n_sub  # per physics step
    total = T.sum(axis=1)
    fused = bool(getattr(ctrl, "fused", False))  # estimator inside a one-call tick
    tick_us = (T[:, 1] + T[:, 2] + T[:, 3]) * n_sub * 1e6
    med = {n: float(np.median(T[:, i]) * 1e6) for i, n in enumerate(PARTS)}
    mean = {n: float(np.mean(T[:, i]) * 1e6) for i, n in enumerate(PARTS)}
    if fused or state is None:
        med["estimator"] = mean["estimator"] = math.nan  # counted in "controller"
    if fused or gait is None:
        med["gait"] = mean["gait"] = math.nan
    return {
        "n_sub": n_sub,
        "one_call_tick": fused,
        "steps": int(k_end * n_sub),
        "fell": k_end < n_ticks,
        "parts_median_us": med,
        "parts_mean_us": mean,
        "step_median_us": float(np.median(total) * 1e6),
        "step_mean_us": float(np.mean(total) * 1e6),
        "tick_median_us": float(np.median(tick_us)),
        "tick_p99_us": float(np.percentile(tick_us, 99)),
        "log": log_rows.array(),
    }


class _TimedCalls:
    """An object's stand-in that adds the time of each of its method calls to
    ``total[0]`` [s]; other attributes are the object's own."""

    def __init__(self, obj: Any, total: list[float]) -> None:
        self._obj, self._total = obj, total

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._obj, name)
        if not callable(value):
            return value
        total, clock = self._total, time.perf_counter

        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = clock()
            out = value(*args, **kwargs)
            total[0] += clock() - t0
            return out

        return timed


def as_is(controller: str, duration: float, runs: int = 3) -> dict[str, Any]:
    """``run`` untouched, into a run directory (as ``quadvmc simulate``: the log
    streamed to log.csv, status.json), ``runs`` times: its loop's wall time per
    physics step (``metrics["loop_s"]``: from the end of the first tick to the end;
    everything ``simulate`` does per step, means over the run; the figures, made after
    the loop, are not asked for) and real-time factor, the median run."""
    from quadvmc.experiments import run

    cfg = _config(controller, duration)
    steps_us, rtf, res = [], [], None
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as tmp:  # as simulate: log.csv, status.json
            res = run(cfg, Path(tmp) / "run", figures=False)
        m = res.metrics
        steps = round((m["duration_s"] - cfg.sim.control_period) / cfg.sim.mjcf.timestep)
        steps_us.append(m["loop_s"] / max(steps, 1) * 1e6)
        rtf.append(m["loop_real_time_factor"])
    assert res is not None
    return {
        "step_us": float(np.median(steps_us)),
        "step_us_runs": steps_us,
        "real_time_factor": float(np.median(rtf)),
        "fell": bool(res.metrics["fell"]),
        "log": res.log,
    }


def bare_step(controller: str, duration: float, rounds: int = 3) -> dict[str, float]:
    """MuJoCo's bare ``mj_step`` [us] on the states of the same trajectory, and
    :meth:`MujocoSim.step` on the same states with the same commands.

    The episode is run once with its controller while its states are recorded
    (``mj_getState``, full physics with the warm start, the servo gains, each tick's
    command), then each state is set and stepped in a tight loop, nothing else between
    the steps: by ``mujoco.mj_step`` (``bare``, per physics step) and by the simulator's
    ``step`` (``sim``, per tick, divided by the physics steps of a tick). Each figure is
    the median over ``rounds`` rounds of the median (or mean) over the steps. In the
    closed loop the same call takes longer, since the Python around it evicts MuJoCo's
    data from the caches: that cost is the loop's, so the ratio's reference is ``bare``;
    ``sim - bare`` is the simulator's own fixed cost (the command's checks and write,
    the divergence check, the gather, the observation's objects)."""
    import mujoco

    from quadvmc.experiments.runner import set_up_episode
    from quadvmc.sim.env import MujocoSim

    ep = set_up_episode(_config(controller, duration))
    sim, n_sub = ep.sim, ep.n_sub
    assert isinstance(sim, MujocoSim)
    m, d = sim.model, sim.data
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    states, gains, ticks = [], [], []
    obs = ep.obs
    size = mujoco.mj_stateSize(m, spec)
    for _ in range(ep.n_ticks):
        cmd = ep.control(obs)
        start = np.empty(size)
        mujoco.mj_getState(m, d, start, spec)
        g0 = m.actuator_biasprm.copy()
        obs = sim.step(cmd)
        ticks.append((start, g0, cmd))
        # the tick again from its start with the command's set-points and gains, each
        # physics step's state kept (the same steps: MuJoCo is deterministic)
        ctrl_set, g = d.ctrl.copy(), m.actuator_biasprm.copy()
        mujoco.mj_setState(m, d, start, spec)
        d.ctrl[:] = ctrl_set
        for _ in range(n_sub):
            st = np.empty(size)
            mujoco.mj_getState(m, d, st, spec)
            states.append(st)
            gains.append(g)
            mujoco.mj_step(m, d)
        if obs.truth is not None and obs.truth.p[2] < ep.z0 * 0.5:  # fallen: stop there
            break
    clock = time.perf_counter
    bare_med, bare_mean, sim_med, sim_mean = [], [], [], []
    for _ in range(rounds):
        ts = np.empty(len(states))
        for j, (st, g) in enumerate(zip(states, gains, strict=True)):
            mujoco.mj_setState(m, d, st, spec)
            m.actuator_biasprm[:] = g
            t0 = clock()
            mujoco.mj_step(m, d)
            ts[j] = clock() - t0
        bare_med.append(float(np.median(ts)))
        bare_mean.append(float(np.mean(ts)))
        ts = np.empty(len(ticks))
        step = sim.step
        for j, (st, g, cmd) in enumerate(ticks):
            mujoco.mj_setState(m, d, st, spec)
            m.actuator_biasprm[:] = g
            t0 = clock()
            step(cmd)
            ts[j] = (clock() - t0) / n_sub
        sim_med.append(float(np.median(ts)))
        sim_mean.append(float(np.mean(ts)))
    return {
        "bare_median_us": float(np.median(bare_med) * 1e6),
        "bare_mean_us": float(np.median(bare_mean) * 1e6),
        "sim_median_us": float(np.median(sim_med) * 1e6),
        "sim_mean_us": float(np.median(sim_mean) * 1e6),
    }


def measure(controller: str, duration: float) -> dict[str, Any]:
    """Both runs of one controller, the instrumented one checked against ``run``."""
    ins = instrumented(controller, duration)
    ref = as_is(controller, duration)
    a, b = ins.pop("log"), ref.pop("log")
    n = min(len(a), len(b))
    if n == 0 or not np.array_equal(a[:n], b[:n]):
        raise AssertionError(f"{controller}: the instrumented loop logs other rows than run()")
    replay = bare_step(controller, duration)
    bare, bare_mean = replay["bare_median_us"], replay["bare_mean_us"]
    ins["bare_mj_step_median_us"] = bare
    ins["bare_mj_step_mean_us"] = bare_mean
    ins["sim_step_replay_median_us"] = replay["sim_median_us"]
    ins["sim_step_replay_mean_us"] = replay["sim_mean_us"]
    # the simulator's fixed cost beside MuJoCo's step, caches alike (medians both)
    ins["sim_fixed_us"] = replay["sim_median_us"] - bare
    ins["run_step_us"] = ref["step_us"]
    ins["run_step_us_runs"] = ref["step_us_runs"]
    # the target's: run() itself, its mean step, over the bare step's mean (the same
    # statistic: a step with more contacts is slower in both)
    ins["ratio"] = ref["step_us"] / bare_mean
    ins["ratio_to_bare_median"] = ref["step_us"] / bare
    ins["ratio_median_step"] = ins["step_median_us"] / bare  # medians both
    ins["simulator_over_bare_us"] = ins["parts_median_us"]["simulator"] - bare
    ins["real_time_factor"] = ref["real_time_factor"]
    ins["bare_real_time_factor"] = 1e6 * 1e-3 / bare_mean  # mj_step alone (timestep 1 ms)
    return ins


_STARTUP = r"""
import json, time
t0 = time.perf_counter()
import quadvmc.cli, quadvmc.experiments, mujoco, numpy as np
t1 = time.perf_counter()
from quadvmc.config import ExperimentConfig
from quadvmc.controllers import make_controller
from quadvmc.sim.env import MujocoSim
cfg = ExperimentConfig()
cfg = cfg.replace(controller=cfg.controller.with_name(CONTROLLER))
sim = MujocoSim(cfg.robot, cfg.sim.mjcf, control_period=cfg.sim.control_period)
t2 = time.perf_counter()
ctrl = make_controller(None, cfg.robot, cfg.gait, cfg.controller)
from quadvmc.model.quadruped import Quadruped
quad = Quadruped(cfg.robot)
z0 = cfg.gait.nominal_com_height(cfg.robot)
obs = sim.reset(quad.ik(quad.nominal_feet(cfg.gait.stance_height)), z0)
from quadvmc.controllers import control_tick, controller_estimator
est = controller_estimator(ctrl, cfg.robot, cfg.controller)
est is None or est.reset(np.array([0.0, 0.0, z0]))
ctrl.reset(np.array([0.0, 0.0, z0]))
t3 = time.perf_counter()
sim.step(control_tick(est, ctrl, obs))  # first tick: kernels compiled or loaded
t4 = time.perf_counter()
import dataclasses
from quadvmc.experiments import run
import tempfile
with tempfile.TemporaryDirectory() as tmp:
    res = run(cfg.replace(sim=dataclasses.replace(cfg.sim, duration=DURATION)), tmp + "/run",
              figures=False)
t5 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "model_s": t2 - t1, "controller_s": t3 - t2,
                  "first_tick_s": t4 - t3, "run_s": t5 - t4, "fell": res.metrics["fell"]}))
"""


def startup(controller: str, duration: float) -> dict[str, Any]:
    """Start-up and a ``duration`` s run in a fresh process (what ``simulate`` does)."""
    code = _STARTUP.replace("CONTROLLER", repr(controller)).replace("DURATION", repr(duration))
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True, env=os.environ
    )
    wall = time.perf_counter() - t0
    res: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    res["startup_s"] = res["import_s"] + res["model_s"] + res["controller_s"] + res["first_tick_s"]
    res["process_wall_s"] = wall  # interpreter start and exit included
    return res


def worker(controller: str, episodes: int, duration: float) -> dict[str, Any]:
    """Episodes of ``run`` in one process: each episode's wall time against its loop's
    own (``metrics["loop_s"]``: from the end of the first tick to the end)."""
    from quadvmc.experiments import run

    cfg = _config(controller, duration)
    walls, loops = [], []
    for _ in range(episodes):
        t0 = time.perf_counter()
        res = run(cfg, None, figures=False)
        walls.append(time.perf_counter() - t0)
        loops.append(float(res.metrics.get("loop_s", math.nan)))
    later = float(np.median(walls[1:])) if len(walls) > 1 else math.nan
    loop = float(np.median(loops[1:])) if len(loops) > 1 else math.nan
    return {
        "episodes": episodes,
        "episode_s": walls,
        "loop_s": loops,
        "episode_2_to_n_median_s": later,
        "loop_only_s": loop,
        "episode_over_loop": later / loop,
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    p = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    p.add_argument("--duration", type=float, default=6.0, help="simulated seconds per run")
    p.add_argument("--controllers", default="none,paper-vmc,balance")
    p.add_argument("--episodes", type=int, default=4, help="episodes of the worker test")
    p.add_argument("--json", action="store_true", help="last line: the figures as JSON")
    args = p.parse_args(argv)
    from quadvmc import jit

    names = [n for n in args.controllers.split(",") if n]
    out: dict[str, Any] = {
        "machine": {
            "platform": platform.platform(),
            "python": sys.version.split()[0],
            "cpu_count": os.cpu_count(),
            "load_average": list(os.getloadavg()),
            "jit": jit.ENABLED,
        },
        "duration_s": args.duration,
        "controllers": {},
    }
    print(f"closed loop, {args.duration:.1f} s per controller, per physics step [us]")
    head = "".join(f"{n[:9]:>10}" for n in PARTS)
    print(
        f"{'controller':<11}{head}{'sum':>8}{'bare':>7}{'(med)':>7}{'run()':>8}{'bare':>7}"
        f"{'ratio':>7}{'tick':>7}{'RTF':>6}  targets"
    )
    for name in names:
        m = measure(name, args.duration)
        out["controllers"][name] = m
        parts = "".join(f"{m['parts_median_us'][n]:>10.2f}" for n in PARTS)
        ok = "PASS" if m["ratio"] <= RATIO_TARGETS.get(name, math.inf) else "MISS"
        line = f"ratio {ok}"
        if name in TICK_TARGETS_US:
            tick_ok = m["tick_median_us"] <= TICK_TARGETS_US[name]
            line += f", tick {'PASS' if tick_ok else 'MISS'}"
        print(
            f"{name:<11}{parts}{m['step_median_us']:>8.2f}{m['bare_mj_step_median_us']:>7.2f}"
            f"{m['ratio_median_step']:>7.2f}{m['run_step_us']:>8.2f}"
            f"{m['bare_mj_step_mean_us']:>7.2f}{m['ratio']:>7.2f}"
            f"{m['tick_median_us']:>7.1f}{m['real_time_factor']:>6.0f}  {line}"
        )
    print(
        "  (medians: the parts, their sum, the bare step, (med) = sum / bare; means: run(), run()"
        " itself, its loop's mean per step (median of 3 runs),\n   the bare step's mean, ratio ="
        " run() / bare mean, the target's; bare: mj_step alone on the same states, replayed in"
        " a tight loop)"
    )
    print(
        "  (simulator: MujocoSim.step: the command, mujoco.mj_step, the divergence check and"
        " the sensors' gather; estimator, gait nan: not run, or inside the one-call tick)"
    )
    for name in names:
        m = out["controllers"][name]
        print(
            f"  {name}: simulator {m['parts_median_us']['simulator']:.2f} = bare step "
            f"{m['bare_mj_step_median_us']:.2f} + {m['simulator_over_bare_us']:.2f}; on the"
            f" bare step's states MujocoSim.step takes {m['sim_step_replay_median_us']:.2f}"
            f" (+{m['sim_fixed_us']:.2f}: command, check, gather, observation), the rest is"
            " MuJoCo's step slowed by the loop's use of the caches"
        )
    print("  means per step [us]:")
    for name in names:
        m = out["controllers"][name]
        parts = "".join(f"{m['parts_mean_us'][n]:>10.2f}" for n in PARTS)
        print(f"{name:<11}{parts}{m['step_mean_us']:>8.2f}")
    ref = names[1] if len(names) > 1 else names[0]
    st = startup(ref, 20.0)
    out["simulate_20s"] = st
    ok = "PASS" if st["run_s"] <= SIMULATE_20S_TARGET_S else "MISS"
    print(
        f"start-up ({ref}, fresh process): {st['startup_s']:.2f} s = import {st['import_s']:.2f}"
        f" + model {st['model_s']:.3f} + controller {st['controller_s']:.3f} + first tick "
        f"(kernels) {st['first_tick_s']:.2f}; then 20 s simulated in {st['run_s']:.2f} s "
        f"({20.0 / st['run_s']:.0f}x real time)  {ok}"
    )
    w = worker(ref, args.episodes, 2.0)
    out["worker"] = w
    print(
        f"worker ({ref}, {args.episodes} episodes of 2 s in one process): episode 1 "
        f"{w['episode_s'][0]:.3f} s, episodes 2..N {w['episode_2_to_n_median_s']:.3f} s "
        f"= {w['episode_over_loop']:.3f}x its loop alone ({w['loop_only_s']:.3f} s)"
    )
    if args.json:
        print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
