"""Command line: parses arguments and calls library functions, nothing else."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from quadvmc.errors import ParameterError, QuadvmcError, RunInterrupted

if TYPE_CHECKING:
    from quadvmc.config import ExperimentConfig
    from quadvmc.viz.render import VideoOptions


def _info(args: argparse.Namespace) -> int:
    from quadvmc.config import ExperimentConfig
    from quadvmc.outputs.info import robot_info

    cfg = ExperimentConfig.from_toml(args.config) if args.config else ExperimentConfig()
    print(robot_info(cfg.robot, cfg.gait.stance_height))
    return 0


def _robots(args: argparse.Namespace) -> int:
    from quadvmc.model.robots import ROBOTS
    from quadvmc.sim.robot_file import load_robot

    print(f"{'name':10} {'mass [kg]':>9} {'thigh [m]':>9} {'shank [m]':>9} {'stand [m]':>9}  robot")
    for name, entry in ROBOTS.items():
        d = load_robot(name)
        thigh, shank = d.segment_lengths()
        print(
            f"{name:10} {d.total_mass:9.2f} {thigh:9.3f} {shank:9.3f} "
            f"{d.standing_height():9.3f}  {entry.text}"
        )
    return 0


def _clear_cache(args: argparse.Namespace) -> int:
    from quadvmc.jit import clear_caches

    print("dropped stale kernel caches" if clear_caches() else "kernel caches are current")
    return 0


def _out_path(given: str | None, default: Path) -> Path:
    """``--out`` as a path; an empty or blank one is refused (it would mean the
    working directory or the default, neither of which was asked for)."""
    if given is None:
        return default
    if not given.strip():
        raise ParameterError("--out", given, "expected a directory name (an empty one names none)")
    return Path(given)


def _warn_workers(workers: int | None) -> None:
    """A note on stderr when ``--workers`` asks for more processes than cores (they are
    taken, capped at the number of simulations, but share the cores)."""
    import os

    cores = os.cpu_count() or 1
    if workers is not None and workers > cores:
        print(
            f"quadvmc: warning: --workers {workers} is more than the {cores} CPU core(s); "
            "the extra processes share them (no faster, more memory)",
            file=sys.stderr,
        )


def _parse_push(text: str) -> tuple[float, float]:
    try:
        force, start = text.split("@")
        return float(force), float(start)
    except ValueError:
        raise ParameterError("--push", text, "expected FORCE@TIME, e.g. 100@5.0") from None


def _parse_command(text: str) -> dict[str, float]:
    """``vx=0.8,vy=0.2,yaw_rate=0.5`` as {field: value}; fields not given are 0."""
    from quadvmc.gait import COMMAND_FIELDS

    values: dict[str, float] = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or key not in COMMAND_FIELDS:
            raise ParameterError(
                "--command", text, "expected vx=V,vy=V,yaw_rate=V ([m/s], [m/s], [rad/s])"
            )
        if key in values:
            raise ParameterError("--command", text, f"{key} is given twice")
        try:
            values[key] = float(value)
        except ValueError:
            raise ParameterError(f"command.{key}", value, "expected a number") from None
    return values


def _with_gait_and_command(cfg: ExperimentConfig, args: argparse.Namespace) -> ExperimentConfig:
    """``--gait`` and ``--command`` over the file's (a command flag replaces the file's
    command, its schedule included)."""
    from quadvmc.gait import CommandSchedule, gait_spec

    gait_name = args.gait if args.gait is not None else cfg.gait_name
    gait = cfg.gait if gait_name == cfg.gait_name else gait_spec(gait_name).defaults
    command = cfg.command
    if args.command_values is not None:
        values = _parse_command(args.command_values)
        command = CommandSchedule(
            vx=values.get("vx", 0.0), vy=values.get("vy", 0.0), yaw_rate=values.get("yaw_rate", 0.0)
        )
    if (gait_name, command) == (cfg.gait_name, cfg.command):
        return cfg
    return cfg.replace(gait_name=gait_name, gait=gait, command=command)


def _simulate(args: argparse.Namespace) -> int:
    import dataclasses
    import time

    from quadvmc.config import ExperimentConfig, PushParams
    from quadvmc.experiments import run

    # the interpreter and the imports so far: the process's CPU time (start-up is CPU bound)
    t_import = time.process_time()

    cfg = ExperimentConfig.from_toml(args.config) if args.config else ExperimentConfig()
    if args.controller is not None:  # the flag overrides the file only when given
        cfg = cfg.replace(controller=cfg.controller.with_name(args.controller))
    cfg = _with_gait_and_command(cfg, args)
    if args.duration is not None:
        cfg = cfg.replace(sim=dataclasses.replace(cfg.sim, duration=args.duration))
    if args.seed is not None:
        cfg = cfg.replace(seed=args.seed)
    if args.push is not None:
        force, start = _parse_push(args.push)
        base = cfg.push if cfg.push is not None else PushParams()
        cfg = cfg.replace(push=dataclasses.replace(base, force=force, start=start))
    if cfg.push is not None and cfg.push.start >= cfg.sim.duration:
        raise ParameterError(
            "push.start",
            cfg.push.start,
            f"the push would start after the run ends at {cfg.sim.duration:g} s",
        )
    name = cfg.controller.name
    out = _out_path(args.out, Path("runs") / name)
    if args.video:  # fail before simulating: the size and the GL backend
        from quadvmc.viz.render import select_gl_backend

        _video_options(args)
        select_gl_backend()
    print(f"simulating {cfg.sim.duration:.1f} s with controller {name} -> {out}")
    result = run(cfg, out, force=args.force, progress=lambda m: print("  " + m, flush=True))
    m = result.metrics
    if m["fell"]:
        print(f"FELL at t = {m['fall_time_s']:.3f} s: {m['fall_reason']}")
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
    if m.get("loop_s") is not None:
        print(
            f"wall: start-up {t_import + m['startup_s']:.2f} s (interpreter and imports "
            f"{t_import:.2f}, model, controller and first tick {m['startup_s']:.2f}), loop "
            f"{m['loop_s']:.2f} s ({m['loop_real_time_factor']:.0f}x real time)"
        )
    names = ("config.toml", "log.csv", "metrics.json", "attitude.png", "com.png", "status.json")
    written = [n for n in names if (out / n).is_file()]
    print(f"wrote {out}/: {', '.join(written)}")
    if args.video:
        _film(out, args)
    return 0


def _video_options(args: argparse.Namespace) -> VideoOptions:
    from quadvmc.viz.render import VideoOptions

    return VideoOptions(width=args.width, height=args.height, fps=args.fps)


def _film(run_dir: Path, args: argparse.Namespace) -> Path:
    from quadvmc.viz.render import render_run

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
    from quadvmc.viz.viewer import run_viewer

    cfg = ExperimentConfig.from_toml(args.config) if args.config else ExperimentConfig()
    run_viewer(cfg, args.controller, force=args.push_force)
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from quadvmc.config import ExperimentConfig
    from quadvmc.experiments import reproduce

    cfg = ExperimentConfig.from_toml(args.config) if args.config else ExperimentConfig()
    out = _out_path(args.out, Path("results"))
    _warn_workers(args.workers)
    print(f"reproducing section 5 of the paper -> {out}", flush=True)
    summary = reproduce(
        out,
        cfg,
        force=args.force,
        resume=args.resume,
        workers=args.workers,
        progress=lambda m: print("  " + m, flush=True),
    )
    print(f"done in {summary['timing']['wall_s']:.1f} s")
    print(f"report:  {out / 'report.md'}")
    print(f"figures: {out / 'figures'}")
    print(f"runs:    {out}/<experiment>/<controller>/")
    if args.video:
        from quadvmc.viz.render import film_reproduction

        paths = film_reproduction(
            out, _video_options(args), progress=lambda m: print("  " + m, flush=True)
        )
        print(f"videos:  {', '.join(str(p) for p in paths)} (linked from report.md)")
    return 0


def _parse_controllers(text: str | None) -> tuple[str, ...]:
    from quadvmc.controllers import controller_spec

    if text is None:
        return ()
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise ParameterError("--controllers", text, "expected names separated by commas")
    for n in names:
        try:
            controller_spec(n)
        except ParameterError as exc:
            raise ParameterError("--controllers", n, exc.reason) from None
    return names


def _bench(args: argparse.Namespace) -> int:
    import dataclasses
    import time

    from tqdm import tqdm

    from quadvmc.experiments.bench import builtin_suite, run_bench

    suite = builtin_suite(args.suite)
    controllers = _parse_controllers(args.controllers)
    if controllers:
        suite = dataclasses.replace(suite, controllers=controllers)
    out = _out_path(args.out, Path("bench") / suite.name)
    _warn_workers(args.workers)
    print(
        f"bench {suite.name}: controllers {', '.join(suite.controller_list())}, "
        f"engine {args.engine} -> {out}",
        flush=True,
    )
    bar = tqdm(total=0, unit="ep", dynamic_ncols=True, smoothing=0.1, mininterval=1.0)

    def on_round(n: int) -> None:
        bar.total = (bar.total or 0) + n
        bar.refresh()

    def progress(done: int, total: int, survived: int) -> None:
        bar.update(done - bar.n)
        bar.set_postfix_str(f"survived {survived}/{done}")

    t0 = time.perf_counter()
    try:
        rows = run_bench(
            suite,
            out,
            engine=args.engine,
            workers=args.workers,
            address=args.address,
            resume=args.resume,
            force=args.force,
            on_round=on_round,
            progress=progress,
        )
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    summary = out / "summary.md"
    survived = sum(bool(r["survived"]) for r in rows.values())
    print(f"{len(rows)} episodes ({survived} survived) in {wall:.1f} s")
    print(f"table:   {out / 'episodes.parquet'}")
    print(f"summary: {summary}")
    return 0


def _video_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--fps", type=float, default=30.0, help="video frame rate (default 30)")
    p.add_argument("--width", type=int, default=640, help="video width [px] (default 640)")
    p.add_argument("--height", type=int, default=360, help="video height [px] (default 360)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``quadvmc`` command."""
    from quadvmc.controllers import controller_names
    from quadvmc.gait import gait_names

    p = argparse.ArgumentParser(
        prog="quadvmc",
        description="Quadruped trot with a virtual spring-damping body controller (MuJoCo).",
    )
    sub = p.add_subparsers(dest="command", required=True)
    pi = sub.add_parser("info", help="robot parameters, nominal stance, standing torques")
    pi.add_argument("--config", help="TOML configuration file")
    pi.set_defaults(func=_info)
    sub.add_parser(
        "robots", help="the registered robots: mass, leg segment lengths, standing height"
    ).set_defaults(func=_robots)
    pc = sub.add_parser(
        "clear-cache", help="drop the compiled kernels' caches if any source changed"
    )
    pc.set_defaults(func=_clear_cache)
    ps = sub.add_parser("simulate", help="one closed-loop run")
    ps.add_argument(
        "--controller",
        choices=controller_names(),
        help="a registered controller (default: the config's, else none)",
    )
    ps.add_argument(
        "--gait",
        choices=gait_names(),
        help="a registered gait (default: the config's [gait] name, else trot)",
    )
    ps.add_argument(
        "--command",
        dest="command_values",
        metavar="vx=V,vy=V,yaw_rate=V",
        help="constant velocity command in the heading frame [m/s, m/s, rad/s], ramped in "
        "after the stand (replaces the config's [command]); the paper's trot takes vx only",
    )
    ps.add_argument("--duration", type=float, help="simulated time [s]")
    ps.add_argument("--push", help="FORCE@TIME, e.g. 100@5.0 (direction from the seed)")
    ps.add_argument("--seed", type=int)
    ps.add_argument("--config", help="TOML configuration file")
    ps.add_argument("--out", help="run directory (default runs/<controller>)")
    ps.add_argument(
        "--force", action="store_true", help="replace an earlier run there (only its files)"
    )
    ps.add_argument("--video", action="store_true", help="also write video.mp4 of the run")
    _video_arguments(ps)
    ps.set_defaults(func=_simulate)
    pv = sub.add_parser("render", help="film a run directory again from its log (video.mp4)")
    pv.add_argument("run_dir", help="a run directory (config.toml and log.csv)")
    pv.add_argument("--video-out", help="video file (default RUN_DIR/video.mp4)")
    _video_arguments(pv)
    pv.set_defaults(func=_render)
    pw = sub.add_parser("view", help="MuJoCo's viewer, the controller in real time, push by keys")
    pw.add_argument(
        "--controller",
        choices=controller_names(),
        help="a registered controller (default: the config's, else none)",
    )
    pw.add_argument("--config", help="TOML configuration file")
    pw.add_argument("--push-force", type=float, default=100.0, help="push force [N] (default 100)")
    pw.set_defaults(func=_view)
    pr = sub.add_parser("reproduce", help="both experiments of section 5, both controllers")
    pr.add_argument("--out", help="output directory (default results)")
    pr.add_argument("--config", help="TOML configuration file (base set-up)")
    pr.add_argument("--workers", type=int, help="processes, >= 1 (default: CPU count)")
    group = pr.add_mutually_exclusive_group()
    group.add_argument(
        "--force", action="store_true", help="replace an earlier reproduce there (only its files)"
    )
    group.add_argument(
        "--resume",
        action="store_true",
        help="finish an interrupted reproduce: rerun what is missing",
    )
    pr.add_argument(
        "--video", action="store_true", help="also film the push runs side by side (videos/)"
    )
    _video_arguments(pr)
    pr.set_defaults(func=_reproduce)
    pb = sub.add_parser("bench", help="the disturbance bench: scenario suites x controllers")
    pb.add_argument(
        "suite", nargs="?", default="quick", help="quick (default), full, or a suite TOML file"
    )
    pb.add_argument("--controllers", help="a,b,... registered controllers (default: all)")
    pb.add_argument("--out", help="bench directory (default bench/<suite>)")
    pb.add_argument("--workers", type=int, help="processes, >= 1 (default: CPU count)")
    pb.add_argument("--engine", default="local", help="local (default) or ray")
    pb.add_argument("--address", help="Ray cluster address (--engine ray; default: local Ray)")
    bgroup = pb.add_mutually_exclusive_group()
    bgroup.add_argument(
        "--force", action="store_true", help="replace an earlier bench there (only its files)"
    )
    bgroup.add_argument(
        "--resume", action="store_true", help="run only the episodes missing from the table"
    )
    pb.set_defaults(func=_bench)
    return p


def _join_negative_values(argv: list[str]) -> list[str]:
    """``--push -100@2`` as ``--push=-100@2`` (argparse takes ``-100@2`` for an option)."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a == "--push" and i + 1 < len(argv) and argv[i + 1].startswith("-"):
            nxt = argv[i + 1]
            if nxt[1:2].isdigit() or nxt[1:2] == ".":
                out.append(f"--push={nxt}")
                i += 2
                continue
        out.append(a)
        i += 1
    return out


class _Terminated(Exception):
    """SIGTERM outside a run (a run handles it itself)."""


def _on_sigterm(signum: int, frame: object) -> None:
    from quadvmc.outputs.rundir import absorb_signal

    if not absorb_signal(signum):  # a run's final status is being sealed: it waits
        raise _Terminated


def _on_sigint(signum: int, frame: object) -> None:
    from quadvmc.outputs.rundir import absorb_signal

    if not absorb_signal(signum):
        raise KeyboardInterrupt


def _status_note(out_dir: str) -> str:
    """What ``status.json`` in ``out_dir`` says, in a few words."""
    from quadvmc.outputs.rundir import read_status

    state = (read_status(out_dir) or {}).get("state", "nothing")
    return f"status.json there says {state}"


EXIT_ERROR = 2
"""Exit status of a refused input or a failed run."""


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``quadvmc`` command.

    Exit status: 0 done (a run that fell is done too: its metrics say so), 2 an
    error (``quadvmc: error: ...``), 128 + the signal number when stopped by a
    signal (130 SIGINT, 143 SIGTERM), after writing what the run had.
    """
    import signal
    import threading

    raw = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(_join_negative_values(raw))
    old_term = old_int = None
    if threading.current_thread() is threading.main_thread():
        old_term = signal.signal(signal.SIGTERM, _on_sigterm)
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            old_int = signal.signal(signal.SIGINT, _on_sigint)
    try:
        code = int(args.func(args))
        from quadvmc.outputs.rundir import late_signal

        late = late_signal()
        if late is not None:
            name = signal.Signals(late).name
            print(
                f"quadvmc: {name} arrived as the run finished; its results are whole "
                "and its status true",
                file=sys.stderr,
            )
        return code
    except RunInterrupted as exc:
        print(f"quadvmc: {exc}", file=sys.stderr)
        if exc.out_dir:
            hint = (
                f"quadvmc {args.command} --resume finishes it"
                if args.command in ("reproduce", "bench")
                else "rerun with --force to start it again"
            )
            print(f"quadvmc: {_status_note(exc.out_dir)}; {hint}", file=sys.stderr)
        return exc.exit_code
    except QuadvmcError as exc:
        print(f"quadvmc: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except OSError as exc:
        where = f": {exc.filename}" if exc.filename else ""
        print(f"quadvmc: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print("quadvmc: interrupted by SIGINT", file=sys.stderr)
        return 128 + signal.SIGINT
    except _Terminated:
        print("quadvmc: interrupted by SIGTERM", file=sys.stderr)
        return 128 + signal.SIGTERM
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
        if old_int is not None:
            signal.signal(signal.SIGINT, old_int)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
