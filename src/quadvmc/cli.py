"""Command line: parses arguments and calls library functions, nothing else."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from quadvmc.errors import ParameterError, QuadvmcError

if TYPE_CHECKING:
    from quadvmc.render import VideoOptions


def _info(args: argparse.Namespace) -> int:
    from quadvmc.config import ExperimentConfig
    from quadvmc.info import robot_info

    cfg = ExperimentConfig.from_toml(args.config) if args.config else ExperimentConfig()
    print(robot_info(cfg.robot, cfg.gait.stance_height))
    return 0


def _parse_push(text: str) -> tuple[float, float]:
    try:
        force, start = text.split("@")
        return float(force), float(start)
    except ValueError:
        raise ParameterError("--push", text, "expected FORCE@TIME, e.g. 100@5.0") from None


def _simulate(args: argparse.Namespace) -> int:
    import dataclasses

    from quadvmc.config import ExperimentConfig, PushParams
    from quadvmc.experiments import run

    cfg = ExperimentConfig.from_toml(args.config) if args.config else ExperimentConfig()
    ctrl = dataclasses.replace(cfg.controller, name=args.controller)
    cfg = cfg.replace(controller=ctrl)
    if args.duration is not None:
        cfg = cfg.replace(sim=dataclasses.replace(cfg.sim, duration=args.duration))
    if args.seed is not None:
        cfg = cfg.replace(seed=args.seed)
    if args.push is not None:
        force, start = _parse_push(args.push)
        base = cfg.push if cfg.push is not None else PushParams()
        cfg = cfg.replace(push=dataclasses.replace(base, force=force, start=start))
    out = Path(args.out) if args.out else Path("runs") / args.controller
    if args.video:  # fail before simulating: the size and the GL backend
        from quadvmc.render import select_gl_backend

        _video_options(args)
        select_gl_backend()
    print(f"simulating {cfg.sim.duration:.1f} s with controller {args.controller} -> {out}")
    result = run(cfg, out, force=args.force, progress=lambda m: print("  " + m, flush=True))
    m = result.metrics
    if m["fell"]:
        print(f"FELL at t = {m['fall_time_s']:.2f} s: {m['fall_reason']}")
    keys = (
        "roll_range_deg",
        "pitch_range_deg",
        "lateral_range_mm",
        "vertical_range_mm",
        "distance_m",
        "recovery_lateral_s",
        "recovery_vertical_s",
        "real_time_factor",
    )
    print(json.dumps({k: m[k] for k in keys}, indent=2))
    print(f"wrote {out}/config.toml, log.csv, metrics.json and figures")
    if args.video:
        _film(out, args)
    return 0


def _video_options(args: argparse.Namespace) -> VideoOptions:
    from quadvmc.render import VideoOptions

    return VideoOptions(width=args.width, height=args.height, fps=args.fps)


def _film(run_dir: Path, args: argparse.Namespace) -> Path:
    from quadvmc.render import render_run

    opt = _video_options(args)
    out = Path(args.video_out) if getattr(args, "video_out", None) else None
    every = max(1, int(round(opt.fps)))

    def progress(done: int, total: int) -> None:
        if done % every == 0 or done == total:
            print(f"  frame {done} / {total}", flush=True)

    print(f"filming {run_dir} ({opt.width}x{opt.height}, {opt.fps:g} fps)", flush=True)
    path = render_run(run_dir, out, opt, progress=progress)
    print(f"wrote {path}")
    return path


def _render(args: argparse.Namespace) -> int:
    _film(Path(args.run_dir), args)
    return 0


def _view(args: argparse.Namespace) -> int:
    from quadvmc.config import ExperimentConfig
    from quadvmc.viewer import run_viewer

    cfg = ExperimentConfig.from_toml(args.config) if args.config else ExperimentConfig()
    run_viewer(cfg, args.controller, force=args.push_force)
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from quadvmc.config import ExperimentConfig
    from quadvmc.experiments import reproduce

    cfg = ExperimentConfig.from_toml(args.config) if args.config else ExperimentConfig()
    out = Path(args.out)
    print(f"reproducing section 5 of the paper -> {out}", flush=True)
    summary = reproduce(
        out,
        cfg,
        force=args.force,
        workers=args.workers,
        progress=lambda m: print("  " + m, flush=True),
    )
    print(f"done in {summary['timing']['wall_s']:.1f} s")
    print(f"report:  {out / 'report.md'}")
    print(f"figures: {out / 'figures'}")
    print(f"runs:    {out}/<experiment>/<controller>/")
    if args.video:
        from quadvmc.render import film_reproduction

        paths = film_reproduction(
            out, _video_options(args), progress=lambda m: print("  " + m, flush=True)
        )
        print(f"videos:  {', '.join(str(p) for p in paths)} (linked from report.md)")
    return 0


def _video_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--fps", type=float, default=30.0, help="video frame rate (default 30)")
    p.add_argument("--width", type=int, default=640, help="video width [px] (default 640)")
    p.add_argument("--height", type=int, default=360, help="video height [px] (default 360)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``quadvmc`` command."""
    p = argparse.ArgumentParser(
        prog="quadvmc",
        description="Quadruped trot with a virtual spring-damping body controller (MuJoCo).",
    )
    sub = p.add_subparsers(dest="command", required=True)
    pi = sub.add_parser("info", help="robot parameters, nominal stance, standing torques")
    pi.add_argument("--config", help="TOML configuration file")
    pi.set_defaults(func=_info)
    ps = sub.add_parser("simulate", help="one closed-loop run")
    ps.add_argument("--controller", choices=("none", "paper-vmc"), default="paper-vmc")
    ps.add_argument("--duration", type=float, help="simulated time [s]")
    ps.add_argument("--push", help="FORCE@TIME, e.g. 100@5.0 (direction from the seed)")
    ps.add_argument("--seed", type=int)
    ps.add_argument("--config", help="TOML configuration file")
    ps.add_argument("--out", help="run directory (default runs/<controller>)")
    ps.add_argument("--force", action="store_true", help="overwrite an existing run directory")
    ps.add_argument("--video", action="store_true", help="also write video.mp4 of the run")
    _video_arguments(ps)
    ps.set_defaults(func=_simulate)
    pv = sub.add_parser("render", help="film a run directory again from its log (video.mp4)")
    pv.add_argument("run_dir", help="a run directory (config.toml and log.csv)")
    pv.add_argument("--video-out", help="video file (default RUN_DIR/video.mp4)")
    _video_arguments(pv)
    pv.set_defaults(func=_render)
    pw = sub.add_parser("view", help="MuJoCo's viewer, the controller in real time, push by keys")
    pw.add_argument("--controller", default="paper-vmc", help="controller name (default paper-vmc)")
    pw.add_argument("--config", help="TOML configuration file")
    pw.add_argument("--push-force", type=float, default=100.0, help="push force [N] (default 100)")
    pw.set_defaults(func=_view)
    pr = sub.add_parser("reproduce", help="both experiments of section 5, both controllers")
    pr.add_argument("--out", default="results", help="output directory (default results)")
    pr.add_argument("--config", help="TOML configuration file (base set-up)")
    pr.add_argument("--workers", type=int, help="processes (default: CPU count)")
    pr.add_argument("--force", action="store_true", help="overwrite an existing directory")
    pr.add_argument(
        "--video", action="store_true", help="also film the push runs side by side (videos/)"
    )
    _video_arguments(pr)
    pr.set_defaults(func=_reproduce)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``quadvmc`` command."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except QuadvmcError as exc:
        print(f"quadvmc: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
