"""Closed-loop speed: MuJoCo's bare step, the controller's tick, the real-time factor.

Usage: python benchmarks/closed_loop.py [--duration S] [--json]

Prints, for each controller, the median MuJoCo step time on our model (timed
inside the same loop, so the same states), the median controller tick
(observation in, command out), and the closed-loop real-time factor of a
whole run (:func:`quadvmc.experiments.run`, in memory, no files). Targets on
the reference 2-core machine: tick <= 50 us (balance, QP included, <= 60 us),
real-time factor >= 20.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import numpy as np

TICK_TARGET_US = 50.0
TICK_TARGETS_US = {"balance": 60.0}  # the balance tick includes the force QP
RTF_TARGET = 20.0


def measure(controller: str, duration: float) -> dict[str, float]:
    """Median step and tick times [us] over one run of ``duration`` seconds."""
    import mujoco

    from quadvmc.config import ExperimentConfig, SimParams
    from quadvmc.controllers import make_controller
    from quadvmc.experiments import run
    from quadvmc.quadruped import Quadruped
    from quadvmc.sim.env import MujocoSim

    base = ExperimentConfig()
    cfg = base.replace(controller=base.controller.with_name(controller))
    sim = MujocoSim(cfg.robot, cfg.sim.mjcf)
    ctrl = make_controller(None, cfg.robot, cfg.gait, cfg.controller)
    quad = Quadruped(cfg.robot)
    z0 = cfg.gait.nominal_com_height(cfg.robot)
    sim.reset(quad.ik(quad.nominal_feet(cfg.gait.stance_height)), z0)
    ctrl.reset(np.array([0.0, 0.0, z0]))
    n = int(duration / sim.timestep)
    step_t = np.empty(n)
    tick_t = np.empty(n)
    obs_t = np.empty(n)
    clock = time.perf_counter
    for k in range(n):
        t0 = clock()
        obs = sim.observe()
        t1 = clock()
        cmd = ctrl.step(obs)
        t2 = clock()
        sim.apply(cmd)
        t3 = clock()
        mujoco.mj_step(sim.model, sim.data)
        t4 = clock()
        obs_t[k], tick_t[k], step_t[k] = t1 - t0, t2 - t1, t4 - t3
    wall = clock()
    res = run(cfg.replace(sim=SimParams(duration=duration)), None, figures=False)
    stats = res.metrics.get("controller_statistics") or {}
    wall = clock() - wall
    return {
        "mj_step_us": float(np.median(step_t) * 1e6),
        "observe_us": float(np.median(obs_t) * 1e6),
        "tick_us": float(np.median(tick_t) * 1e6),
        "tick_p99_us": float(np.percentile(tick_t, 99) * 1e6),
        "real_time_factor": float(res.metrics["duration_s"] / wall),
        "fell": bool(res.metrics["fell"]),
        "qp_fallbacks": stats.get("qp_fallbacks"),
    }


def main(argv: list[str] | None = None) -> dict[str, object]:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=6.0, help="simulated seconds per run")
    p.add_argument("--json", action="store_true", help="last line: the figures as JSON")
    args = p.parse_args(argv)
    out: dict[str, object] = {
        "machine": {
            "platform": platform.platform(),
            "python": sys.version.split()[0],
            "cpu_count": os.cpu_count(),
        },
        "duration_s": args.duration,
    }
    print(
        f"closed loop, {args.duration:.1f} s per controller; targets: tick <= "
        f"{TICK_TARGET_US:.0f} us, real-time factor >= {RTF_TARGET:.0f}"
    )
    print(
        f"{'controller':<12}{'mj_step [us]':>14}{'observe [us]':>14}{'tick [us]':>11}"
        f"{'tick p99':>10}{'RTF':>8}  targets"
    )
    for name in ("none", "paper-vmc", "balance"):
        m = measure(name, args.duration)
        out[name] = m
        target = TICK_TARGETS_US.get(name, TICK_TARGET_US)
        ok_tick = "PASS" if m["tick_us"] <= target else "MISS"
        ok_rtf = "PASS" if m["real_time_factor"] >= RTF_TARGET else "MISS"
        print(
            f"{name:<12}{m['mj_step_us']:>14.1f}{m['observe_us']:>14.1f}{m['tick_us']:>11.1f}"
            f"{m['tick_p99_us']:>10.1f}{m['real_time_factor']:>8.1f}  tick {ok_tick}, "
            f"RTF {ok_rtf}"
        )
    if args.json:
        print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
