"""Engine overhead of ``quadvmc bench``: episodes per second, measured in one run.

Usage: python benchmarks/bench_engine.py [--workers N] [--episodes M] [--repeat R]
       [--no-ray] [--json]

The same M short push episodes (``none`` and ``paper-vmc``, 8 directions, 0.2 s stand,
0.5 s ramp, 1 s after the push: about 2 s simulated each) run three ways:

* ``plain``: N plain processes (``multiprocessing``, spawn), each running its share
  back to back (:func:`quadvmc.experiments.bench.run_episodes`), nothing else;
* ``local``: :func:`quadvmc.experiments.bench.run_bench` with the local engine and
  ``workers=N`` (process pool, one episode per task, a Parquet part file per finished
  episode, compaction at the end);
* ``ray``: the same with ``engine="ray"`` (skipped without Ray): ``ray_cold`` starts
  its local Ray instance inside the timing, ``ray_warm`` finds one running.

Targets (issue 9): local >= 0.9 x plain; ray_warm within 20 % of local. Wall times
include starting the processes in every case. On a shared machine other people's load
moves a single measurement by tens of per cent, so the ways run interleaved ``R``
times (plain, local, ray, plain, local, ray, ...) and the best wall time of each is
compared; the CPU time [s] of plain and local (the processes' own, from
``getrusage``, insensitive to other load) is reported beside it. ``--json`` prints the
result as JSON on the last line.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import platform
import resource
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

TARGET_LOCAL = 0.9
TARGET_RAY = 0.8

SUITE = """
name = "engine"
controllers = ["none", "paper-vmc"]
[base.gait]
stand_time = 0.2
ramp_time = 0.5
[[entry]]
kind = "push"
[entry.grid]
direction_deg = {directions}
phase = [0.0, 0.25, 0.5, 0.75]
[entry.fixed]
force = 150.0
cycles = 0.0
after = 1.0
"""


def _suite(episodes: int) -> Any:
    import tomllib

    from quadvmc.experiments.bench import suite_from_dict

    n_dir = max(1, episodes // 8)  # 2 controllers x 4 phases per direction
    dirs = [round(360.0 * i / n_dir, 6) for i in range(n_dir)]
    return suite_from_dict(tomllib.loads(SUITE.format(directions=dirs)), "engine")


def _plain_worker(batch: list[Any]) -> None:
    from quadvmc.experiments.bench import run_episodes

    run_episodes(batch)


def _cpu() -> float:
    """CPU time [s] of this process and its finished children."""
    me, kids = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def time_plain(episodes: list[Any], n: int) -> tuple[float, float]:
    """(wall, CPU) time [s] of n spawned processes running their shares back to back."""
    ctx = multiprocessing.get_context("spawn")
    shares = [episodes[i::n] for i in range(n)]
    c0, t0 = _cpu(), time.perf_counter()
    procs = [ctx.Process(target=_plain_worker, args=(s,)) for s in shares]
    for p in procs:
        p.start()
    for p in procs:
        p.join()
    return time.perf_counter() - t0, _cpu() - c0


def time_bench(suite: Any, n: int, engine: str) -> tuple[float, float]:
    """(wall, CPU) time [s] of run_bench on a fresh directory (CPU: local engine only)."""
    from quadvmc.experiments.bench import run_bench

    with tempfile.TemporaryDirectory(prefix="quadvmc-engine-") as d:
        c0, t0 = _cpu(), time.perf_counter()
        run_bench(suite, Path(d) / "out", engine=engine, workers=n)
        return time.perf_counter() - t0, _cpu() - c0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--episodes", type=int, default=48)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-ray", action="store_true")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    from quadvmc.experiments.bench import suite_episodes

    suite = _suite(args.episodes)
    episodes = suite_episodes(suite)
    n = args.workers
    res: dict[str, Any] = {
        "workers": n,
        "episodes": len(episodes),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
    }
    ray: Any = None
    if not args.no_ray:
        try:
            import ray
        except ImportError:
            print("ray is not installed: the Ray comparison is skipped", file=sys.stderr)
    runs: dict[str, list[tuple[float, float]]] = {"plain": [], "local": []}
    if ray is not None:
        runs["ray_cold"] = [time_bench(suite, n, "ray")]  # starts and stops its instance
        runs["ray_warm"] = []
    for _ in range(max(1, args.repeat)):
        runs["plain"].append(time_plain(episodes, n))
        runs["local"].append(time_bench(suite, n, "local"))
        if ray is not None:
            ray.init(num_cpus=n, include_dashboard=False, log_to_driver=False)
            try:
                runs["ray_warm"].append(time_bench(suite, n, "ray"))
            finally:
                ray.shutdown()
    ray_ok = ray is not None
    walls = {k: min(w for w, _ in v) for k, v in runs.items()}
    res["all_wall_s"] = {k: [w for w, _ in v] for k, v in runs.items()}
    res["cpu_s"] = {k: min(c for _, c in runs[k]) for k in ("plain", "local")}
    res["local_cpu_over_plain_cpu"] = res["cpu_s"]["local"] / res["cpu_s"]["plain"]
    rates = {k: len(episodes) / w for k, w in walls.items()}
    res["wall_s"] = walls
    res["episodes_per_s"] = rates
    res["local_over_plain"] = rates["local"] / rates["plain"]
    res["targets"] = {"local_over_plain": TARGET_LOCAL}
    checks = {"local_over_plain": res["local_over_plain"] >= TARGET_LOCAL}
    if ray_ok:
        res["ray_warm_over_local"] = rates["ray_warm"] / rates["local"]
        res["ray_cold_over_local"] = rates["ray_cold"] / rates["local"]
        res["targets"]["ray_warm_over_local"] = TARGET_RAY
        checks["ray_warm_over_local"] = res["ray_warm_over_local"] >= TARGET_RAY
    res["checks"] = checks
    print(f"{len(episodes)} episodes, {n} workers:")
    for k, w in walls.items():
        print(f"  {k:<9} {w:7.1f} s  {rates[k]:6.2f} episodes/s")
    print(
        f"  local / plain = {res['local_over_plain']:.2f} (target >= {TARGET_LOCAL}): "
        f"{'PASS' if checks['local_over_plain'] else 'MISS'}; CPU time local / plain = "
        f"{res['local_cpu_over_plain_cpu']:.2f}"
    )
    if ray_ok:
        print(
            f"  ray (warm) / local = {res['ray_warm_over_local']:.2f} (target >= {TARGET_RAY}): "
            f"{'PASS' if checks['ray_warm_over_local'] else 'MISS'}; cold "
            f"{res['ray_cold_over_local']:.2f}"
        )
    if args.json:
        print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
