"""Video rendering speed: film a 12 s run from its log (target <= 30 s wall on 2 cores).

Usage: python benchmarks/render.py [--duration S] [--run-dir DIR] [--json]

Simulates a ``paper-vmc`` run with a push (or uses ``--run-dir``), then times
:func:`quadvmc.viz.render.render_run` at the default 640x360, 30 fps: the GL backend
choice, the model build, the log replay, rendering, overlay and H.264 encoding.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

WALL_TARGET_S = 30.0  # [s] for a 12 s run
TARGET_DURATION_S = 12.0  # [s] the duration the target is stated for


def main(argv: list[str] | None = None) -> dict[str, object]:
    p = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    p.add_argument("--duration", type=float, default=TARGET_DURATION_S, help="run length [s]")
    p.add_argument("--run-dir", help="film this run directory instead of simulating one")
    p.add_argument("--json", action="store_true", help="last line: the figures as JSON")
    args = p.parse_args(argv)

    from quadvmc.config import ExperimentConfig, PushParams, SimParams
    from quadvmc.experiments import run
    from quadvmc.outputs.logs import read_csv
    from quadvmc.viz.render import VideoOptions, frame_times, render_run, select_gl_backend

    with tempfile.TemporaryDirectory() as tmp:
        if args.run_dir:
            run_dir = Path(args.run_dir)
        else:
            run_dir = Path(tmp) / "run"
            cfg = ExperimentConfig.from_dict({"controller": {"name": "paper-vmc"}}).replace(
                sim=SimParams(duration=args.duration),
                push=PushParams(force=100.0, start=min(5.0, args.duration / 2)),
            )
            run(cfg, run_dir, figures=False)
        t_log = read_csv(run_dir / "log.csv")["time"]
        t_sim = float(t_log[-1] - t_log[0])
        opt = VideoOptions()
        frames = len(frame_times(float(t_log[0]), float(t_log[-1]), opt.fps))
        t0 = time.perf_counter()
        backend = select_gl_backend()
        path = render_run(run_dir, Path(tmp) / "video.mp4", opt)
        wall = time.perf_counter() - t0
        size = path.stat().st_size
    scaled = wall * TARGET_DURATION_S / t_sim if t_sim > 0 else float("nan")
    out: dict[str, object] = {
        "simulated_s": t_sim,
        "frames": frames,
        "width": opt.width,
        "height": opt.height,
        "fps": opt.fps,
        "render_wall_s": wall,
        "ms_per_frame": 1000.0 * wall / frames,
        "wall_s_per_12s_run": scaled,
        "video_bytes": size,
        "gl_backend": backend,
        "targets": {
            "render_12s_run_s": {
                "value": scaled,
                "target": WALL_TARGET_S,
                "pass": scaled <= WALL_TARGET_S,
            }
        },
        "machine": {
            "platform": platform.platform(),
            "python": sys.version.split()[0],
            "cpu_count": os.cpu_count(),
        },
    }
    print(
        f"rendered {t_sim:.2f} s ({frames} frames, {opt.width}x{opt.height} at {opt.fps:g} fps, "
        f"MUJOCO_GL={backend}) in {wall:.1f} s, {out['ms_per_frame']:.1f} ms a frame"
    )
    verdict = "PASS" if scaled <= WALL_TARGET_S else "MISS"
    print(f"Targets: 12 s run in {scaled:.1f} s (target <= {WALL_TARGET_S:.0f} s) {verdict}")
    if args.json:
        print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
