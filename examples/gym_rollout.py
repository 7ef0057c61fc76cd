"""A random and a zero-residual rollout of quadvmc's Gymnasium environment (no training).

Usage: python examples/gym_rollout.py [--env quadvmc/TrotPush-v0] [--duration S] [--seed N]

The zero residual is the base controller (paper-vmc) alone; the random policy adds
uniform residual joint targets (up to 0.1 rad) to it. Prints each rollout's
return, length and whether it fell. Needs ``pip install 'quadvmc[gym]'``.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import quadvmc.envs  # noqa: F401  (registers quadvmc/Trot-v0 and quadvmc/TrotPush-v0)
from quadvmc.config import ExperimentConfig, SimParams


def rollout(env: gym.Env, policy: str, seed: int) -> dict[str, object]:
    """One episode with the zero or a random residual; returns its totals."""
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    total, steps = 0.0, 0
    while True:
        if policy == "zero":
            action = np.zeros(env.action_space.shape, dtype=np.float32)
        else:
            action = env.action_space.sample()
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        steps += 1
        if terminated or truncated:
            break
    return {
        "policy": policy,
        "return": total,
        "steps": steps,
        "t_end_s": info["t"],
        "scenario": info["scenario"],
        "fell": info["fell"],
    }


def main(argv: list[str] | None = None) -> list[dict[str, object]]:
    p = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    p.add_argument("--env", default="quadvmc/Trot-v0", help="environment id")
    p.add_argument("--duration", type=float, default=12.0, help="episode length [s] (Trot-v0)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    config = ExperimentConfig(sim=SimParams(duration=args.duration))
    env = gym.make(args.env, config=config)
    results = []
    for policy in ("zero", "random"):
        r = rollout(env, policy, args.seed)
        results.append(r)
        print(
            f"{policy:>6} residual: return {r['return']:8.1f} over {r['steps']} steps "
            f"({r['t_end_s']:.2f} s, scenario {r['scenario']}){'  FELL' if r['fell'] else ''}"
        )
    env.close()
    return results


if __name__ == "__main__":
    main()
