"""Disturbance rejection of every controller: the targets of the controllers issue.

Usage: python benchmarks/controllers.py [--suite quick|full] [--workers N] [--json]
       [--out FILE] [--parts trot,push,envelope,robust,commands] [--seeds 1,2]

Each part runs whole closed-loop simulations (:func:`quadvmc.experiments.run`, in
memory) on all cores and prints what it measured beside the target, PASS or MISS:

* ``trot``: the 12 s trot repeated over seeds 1-5 (sensor noise as in ``reproduce``,
  floor friction drawn within +/-10 %): steady roll, pitch and height widths, the
  lateral drift (mean offset over the last gait cycle) and heading after 12 s, the
  distance against the plan; mean (min ... max) over the seeds, per controller.
* ``push``: the paper's push (100 N for 0.2 s at t = 8 s) in 16 directions at 8 gait
  phases (``full``; ``quick``: 8 x 4): survivals, and the roll and pitch range widths
  from the push on, averaged over the pushes, against ``none``.
* ``envelope``: lateral 0.2 s pushes on a 25 N force grid up to 450 N at 8 phases
  (``quick``: 50 N steps, 4 phases). Survival is not monotonic in force, so the
  envelope is the largest force below which every grid force survived at every phase.
* ``robust``: floor friction 0.3 ... 1.2, the trunk 30 % heavier, and (``none``) servo
  stiffness 1000 / 2000 / 4000 N m/rad, each a 12 s trot, with the paper's cycloid
  stance profile and with the linear one.

* ``commands`` (not in the default parts): ``balance`` under velocity commands,
  20 s each with sensor noise (the seeds of ``--seeds``, friction within +/-10 %):
  vx -0.5 ... 1.5 m/s, vy +/-0.5 m/s, yaw rate +/-1 rad/s and combinations in the
  periodic trot, and walk / trot / pace / bound / pronk at 0.5 m/s (walk and pronk
  0.3 m/s): the tracking errors (RMS of the one-cycle mean velocity against the
  command from 2 s after each change, :func:`quadvmc.outputs.metrics.tracking_errors`)
  against 0.1 m/s and 0.1 rad/s (0.15 m/s for the gaits), and falls.

``--json`` prints the whole result as JSON on the last line; ``--out`` writes it to a
file as the parts finish. Wall time on the 2-core reference machine: see the README.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

CONTROLLERS = ("none", "paper-vmc", "paper-vmc-planned", "balance")
SEEDS = (1, 2, 3, 4, 5)
PUSH_FORCE, PUSH_DURATION, PUSH_START = 100.0, 0.2, 8.0
AFTER_PUSH = 3.0  # [s] a push run goes on this long after its push
TARGETS = {
    "roll_width_deg": 1.5,
    "pitch_width_deg": 1.0,
    "height_width_mm": 5.0,
    "lateral_drift_mm": 30.0,
    "yaw_deg": 0.5,
    "distance_error": 0.05,
    "push_roll_reduction": 0.60,
    "push_pitch_reduction": 0.40,
    "envelope_N": 450.0,
}


def _config(variant: str, changes: dict[str, Any]) -> Any:
    from quadvmc.config import ExperimentConfig
    from quadvmc.experiments import variant_config

    return variant_config(ExperimentConfig.from_dict(changes), variant)


def _episode(task: tuple[str, dict[str, Any]]) -> dict[str, Any]:
    """One run; returns the metrics that the parts use."""
    from quadvmc.experiments import run

    variant, changes = task
    m = run(_config(variant, changes), None, figures=False).metrics

    def width(key: str) -> float | None:
        r = m.get(key)
        return None if r is None else float(r[1] - r[0])

    return {
        "fell": bool(m["fell"]),
        "fall_time_s": m["fall_time_s"],
        "roll_width_deg": width("steady_roll_range_deg"),
        "pitch_width_deg": width("steady_pitch_range_deg"),
        "height_width_mm": width("steady_vertical_range_mm"),
        "lateral_drift_mm": m.get("lateral_drift_mm"),
        "yaw_deg": m.get("yaw_final_deg"),
        "distance_ratio": (
            m["distance_m"] / m["planned_distance_m"] if m.get("planned_distance_m") else None
        ),
        "push_roll_width_deg": width("push_roll_range_deg"),
        "push_pitch_width_deg": width("push_pitch_range_deg"),
        "qp_fallbacks": (m.get("controller_statistics") or {}).get("qp_fallbacks"),
        "tracking_vx_rms": m.get("tracking_vx_rms"),
        "tracking_vy_rms": m.get("tracking_vy_rms"),
        "tracking_yaw_rate_rms": m.get("tracking_yaw_rate_rms"),
    }


def _map(pool: ProcessPoolExecutor, tasks: list[tuple[str, dict[str, Any]]]) -> list[dict]:
    return list(pool.map(_episode, tasks, chunksize=1))


def _spread(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    return {"mean": sum(values) / len(values), "min": min(values), "max": max(values)}


def _verdict(ok: bool) -> str:
    return "PASS" if ok else "MISS"


# ------------------------------------------------------------------ parts
def part_trot(pool: ProcessPoolExecutor, suite: str) -> dict[str, Any]:
    from quadvmc.config import ExperimentConfig
    from quadvmc.experiments import REALISTIC_NOISE, perturbed_friction

    base = ExperimentConfig()
    noise = {k: getattr(REALISTIC_NOISE, k) for k in REALISTIC_NOISE.__dataclass_fields__}
    tasks, keys = [], []
    for c in CONTROLLERS:
        for s in SEEDS:
            mjcf = {"friction": perturbed_friction(base, s)}
            tasks.append((c, {"seed": s, "sim": {"noise": noise, "mjcf": mjcf}}))
            keys.append(c)
    res = _map(pool, tasks)
    out: dict[str, Any] = {}
    for c in CONTROLLERS:
        runs = [r for k, r in zip(keys, res, strict=True) if k == c]
        row: dict[str, Any] = {"fell": sum(r["fell"] for r in runs), "runs": len(runs)}
        for key in ("roll_width_deg", "pitch_width_deg", "height_width_mm", "distance_ratio"):
            row[key] = _spread([r[key] for r in runs if r[key] is not None])
        row["lateral_drift_abs_mm"] = _spread(
            [abs(r["lateral_drift_mm"]) for r in runs if r["lateral_drift_mm"] is not None]
        )
        row["yaw_abs_deg"] = _spread([abs(r["yaw_deg"]) for r in runs if r["yaw_deg"] is not None])
        out[c] = row
    print("\ntrot, 12 s, seeds 1-5 (noise, friction +/-10 %): mean (min ... max)")
    for c, row in out.items():
        print(f"  {c:<18} fell {row['fell']}/{row['runs']}")
        for key, label in (
            ("roll_width_deg", "roll width [deg]"),
            ("pitch_width_deg", "pitch width [deg]"),
            ("height_width_mm", "height width [mm]"),
            ("lateral_drift_abs_mm", "|lateral drift| [mm]"),
            ("yaw_abs_deg", "|yaw| at 12 s [deg]"),
            ("distance_ratio", "distance / plan"),
        ):
            v = row.get(key)
            if v:
                print(f"      {label:<22}{v['mean']:8.3f} ({v['min']:.3f} ... {v['max']:.3f})")
    b = out["balance"]
    checks = {
        "roll_width_deg": b["roll_width_deg"]["max"] <= TARGETS["roll_width_deg"],
        "pitch_width_deg": b["pitch_width_deg"]["max"] <= TARGETS["pitch_width_deg"],
        "height_width_mm": b["height_width_mm"]["max"] <= TARGETS["height_width_mm"],
        "lateral_drift_mm": b["lateral_drift_abs_mm"]["max"] <= TARGETS["lateral_drift_mm"],
        "yaw_deg": b["yaw_abs_deg"]["max"] <= TARGETS["yaw_deg"],
        "distance": abs(b["distance_ratio"]["max"] - 1) <= TARGETS["distance_error"]
        and abs(b["distance_ratio"]["min"] - 1) <= TARGETS["distance_error"],
        "no_fall": b["fell"] == 0,
    }
    n, v = out["none"], out["paper-vmc"]
    checks["paper_vmc_narrower_than_none"] = all(
        v[k]["mean"] < n[k]["mean"]
        for k in ("roll_width_deg", "pitch_width_deg", "height_width_mm")
    )
    print(
        "  targets (balance, every seed): "
        + ", ".join(f"{k} {_verdict(ok)}" for k, ok in checks.items())
    )
    out["checks"] = checks
    return out


def part_push(pool: ProcessPoolExecutor, suite: str) -> dict[str, Any]:
    n_dir, n_phase = (16, 8) if suite == "full" else (8, 4)
    cycle = 1.0
    tasks, keys = [], []
    for c in ("none", "paper-vmc", "balance"):
        for i in range(n_dir):
            for k in range(n_phase):
                start = PUSH_START + k * cycle / n_phase
                push = {
                    "force": PUSH_FORCE,
                    "start": start,
                    "duration": PUSH_DURATION,
                    "direction_deg": 360.0 * i / n_dir,
                }
                sim = {"duration": start + PUSH_DURATION + AFTER_PUSH}
                tasks.append((c, {"push": push, "sim": sim}))
                keys.append(c)
    res = _map(pool, tasks)
    out: dict[str, Any] = {"directions": n_dir, "phases": n_phase}
    for c in ("none", "paper-vmc", "balance"):
        runs = [r for k, r in zip(keys, res, strict=True) if k == c]
        ok = [r for r in runs if not r["fell"]]
        out[c] = {
            "survived": len(ok),
            "total": len(runs),
            "push_roll_width_deg": _spread([r["push_roll_width_deg"] for r in ok]),
            "push_pitch_width_deg": _spread([r["push_pitch_width_deg"] for r in ok]),
        }
    print(f"\npush 100 N x 0.2 s, {n_dir} directions x {n_phase} phases:")
    for c in ("none", "paper-vmc", "balance"):
        r = out[c]
        roll, pitch = r["push_roll_width_deg"], r["push_pitch_width_deg"]
        print(
            f"  {c:<12} survived {r['survived']}/{r['total']}, mean roll width "
            f"{roll['mean'] if roll else math.nan:.2f} deg, pitch "
            f"{pitch['mean'] if pitch else math.nan:.2f} deg"
        )
    nb, bb = out["none"], out["balance"]
    red_r = red_p = None
    if nb["push_roll_width_deg"] and bb["push_roll_width_deg"]:
        red_r = 1 - bb["push_roll_width_deg"]["mean"] / nb["push_roll_width_deg"]["mean"]
        red_p = 1 - bb["push_pitch_width_deg"]["mean"] / nb["push_pitch_width_deg"]["mean"]
    out["balance_reduction"] = {"roll": red_r, "pitch": red_p}
    checks = {
        "all_survived": bb["survived"] == bb["total"],
        "roll_reduction": red_r is not None and red_r >= TARGETS["push_roll_reduction"],
        "pitch_reduction": red_p is not None and red_p >= TARGETS["push_pitch_reduction"],
    }
    print(
        f"  balance against none: roll {100 * (red_r or math.nan):.0f} % smaller, pitch "
        f"{100 * (red_p or math.nan):.0f} % smaller (over the pushes each survived); "
        + ", ".join(f"{k} {_verdict(ok)}" for k, ok in checks.items())
    )
    out["checks"] = checks
    return out


def part_envelope(pool: ProcessPoolExecutor, suite: str) -> dict[str, Any]:
    step, n_phase = (25.0, 8) if suite == "full" else (50.0, 4)
    forces = [step * (i + 1) for i in range(int(450.0 // step))]
    tasks, keys = [], []
    for c in ("none", "paper-vmc", "balance"):
        for f in forces:
            for k in range(n_phase):
                start = PUSH_START + k / n_phase
                push = {
                    "force": f,
                    "start": start,
                    "duration": PUSH_DURATION,
                    "direction_deg": 90.0,
                }
                sim = {"duration": start + PUSH_DURATION + AFTER_PUSH}
                tasks.append((c, {"push": push, "sim": sim}))
                keys.append((c, f))
    res = _map(pool, tasks)
    out: dict[str, Any] = {"forces_N": forces, "phases": n_phase}
    print(f"\nlateral 0.2 s pushes, {step:.0f} N grid to 450 N, {n_phase} phases:")
    for c in ("none", "paper-vmc", "balance"):
        surv = {
            f: sum(not r["fell"] for k, r in zip(keys, res, strict=True) if k == (c, f))
            for f in forces
        }
        env = 0.0
        for f in forces:
            if surv[f] < n_phase:
                break
            env = f
        out[c] = {"survived_per_force": surv, "envelope_N": env, "envelope_Ns": env * PUSH_DURATION}
        grid = " ".join(f"{int(f)}:{surv[f]}" for f in forces)
        print(
            f"  {c:<12} envelope {env:.0f} N ({env * PUSH_DURATION:.0f} N s); "
            f"survived per force: {grid}"
        )
    out["checks"] = {"balance_450N": out["balance"]["envelope_N"] >= TARGETS["envelope_N"]}
    print(f"  balance up to 450 N at every phase: {_verdict(out['checks']['balance_450N'])}")
    return out


def part_robust(pool: ProcessPoolExecutor, suite: str) -> dict[str, Any]:
    from quadvmc.model.params import paper_robot

    trunk = paper_robot().trunk
    heavy = {
        "mass": 1.3 * trunk.mass,
        "com": list(trunk.com),
        "inertia": [1.3 * i for i in trunk.inertia],
    }
    cases: list[tuple[str, str, dict[str, Any]]] = []
    for profile in ("cycloid", "linear"):
        g = {"stance_profile": profile}
        for c in ("none", "balance"):
            for mu in (0.3, 0.45, 0.6, 0.8, 1.0, 1.2):
                cases.append(
                    (c, f"{profile} friction {mu}", {"gait": g, "sim": {"mjcf": {"friction": mu}}})
                )
            cases.append((c, f"{profile} trunk +30 %", {"gait": g, "robot": {"trunk": heavy}}))
        for kp in (1000.0, 2000.0, 4000.0):
            cases.append(
                (
                    "none",
                    f"{profile} servo kp {kp:.0f}",
                    {"gait": g, "sim": {"mjcf": {"servo_kp": kp}}},
                )
            )
    res = _map(pool, [(c, ch) for c, _, ch in cases])
    out: dict[str, Any] = {}
    print("\nrobustness, 12 s trot each:")
    for (c, label, _), r in zip(cases, res, strict=True):
        out.setdefault(c, {})[label] = {"fell": r["fell"], "fall_time_s": r["fall_time_s"]}
        state = f"FELL at {r['fall_time_s']:.2f} s" if r["fell"] else "walked"
        print(f"  {c:<8} {label:<28} {state}")
    b = out["balance"]
    out["checks"] = {
        "balance_cycloid_all": not any(v["fell"] for k, v in b.items() if k.startswith("cycloid"))
    }
    print(
        "  balance, friction 0.3-1.2 and +30 % trunk: "
        + _verdict(out["checks"]["balance_cycloid_all"])
    )
    return out


COMMAND_CASES: tuple[tuple[str, str, tuple[float, float, float]], ...] = (
    ("vx -0.5", "periodic", (-0.5, 0.0, 0.0)),
    ("vx 0", "periodic", (0.0, 0.0, 0.0)),
    ("vx 0.5", "periodic", (0.5, 0.0, 0.0)),
    ("vx 1.0", "periodic", (1.0, 0.0, 0.0)),
    ("vx 1.5", "periodic", (1.5, 0.0, 0.0)),
    ("vy -0.5", "periodic", (0.0, -0.5, 0.0)),
    ("vy 0.5", "periodic", (0.0, 0.5, 0.0)),
    ("yaw -1", "periodic", (0.0, 0.0, -1.0)),
    ("yaw 1", "periodic", (0.0, 0.0, 1.0)),
    ("vx 0.5 yaw 0.5", "periodic", (0.5, 0.0, 0.5)),
    ("vx 1.0 vy 0.3", "periodic", (1.0, 0.3, 0.0)),
    ("vx 0.5 vy -0.3 yaw -0.5", "periodic", (0.5, -0.3, -0.5)),
    ("walk 0.3", "walk", (0.3, 0.0, 0.0)),
    ("trot 0.5", "periodic", (0.5, 0.0, 0.0)),
    ("pace 0.5", "pace", (0.5, 0.0, 0.0)),
    ("bound 0.5", "bound", (0.5, 0.0, 0.0)),
    ("pronk 0.3", "pronk", (0.3, 0.0, 0.0)),
)
"""The ``commands`` part's runs: (label, gait, (vx [m/s], vy [m/s], yaw rate [rad/s]))."""

COMMAND_DURATION = 20.0  # [s] each command run
COMMAND_TARGET, GAIT_TARGET = 0.1, 0.15  # [m/s] (and [rad/s]) RMS


def part_commands(
    pool: ProcessPoolExecutor, suite: str, seeds: tuple[int, ...] = (1,)
) -> dict[str, Any]:
    from quadvmc.config import ExperimentConfig
    from quadvmc.experiments import REALISTIC_NOISE, perturbed_friction

    base = ExperimentConfig()
    noise = {k: getattr(REALISTIC_NOISE, k) for k in REALISTIC_NOISE.__dataclass_fields__}
    tasks, keys = [], []
    for label, gait, (vx, vy, wz) in COMMAND_CASES:
        for seed in seeds:
            friction = perturbed_friction(base, seed)
            changes = {
                "seed": seed,
                "gait": {"name": gait},
                "command": {"vx": vx, "vy": vy, "yaw_rate": wz},
                "sim": {"duration": COMMAND_DURATION, "noise": noise,
                        "mjcf": {"friction": friction}},
            }  # fmt: skip
            tasks.append(("balance", changes))
            keys.append((label, seed))
    results = _map(pool, tasks)
    rows: dict[str, Any] = {}
    print(f"  commands (balance, {COMMAND_DURATION:g} s, seeds {list(seeds)}): "
          "vx / vy [m/s], yaw rate [rad/s] RMS, worst seed; falls")  # fmt: skip
    for label, gait, _ in COMMAND_CASES:
        runs = [r for (lab, _), r in zip(keys, results, strict=True) if lab == label]
        target = (
            COMMAND_TARGET if gait == "periodic" and not label.startswith("trot") else GAIT_TARGET
        )
        worst = {
            k: max((r[k] for r in runs if r[k] is not None), default=None)
            for k in ("tracking_vx_rms", "tracking_vy_rms", "tracking_yaw_rate_rms")
        }
        falls = sum(r["fell"] for r in runs)
        ok = falls == 0 and all(v is not None and v <= target for v in worst.values())
        rows[label] = {"gait": gait, "target": target, "falls": falls, **worst, "runs": runs}
        cells = " ".join("  -  " if v is None else f"{v:5.3f}" for v in worst.values())
        print(f"    {label:24s} {gait:8s} {cells}  falls {falls}/{len(runs)}  {_verdict(ok)}")
    return {"seeds": list(seeds), "cases": rows}


PARTS = {
    "trot": part_trot,
    "push": part_push,
    "envelope": part_envelope,
    "robust": part_robust,
    "commands": part_commands,
}
DEFAULT_PARTS = ("trot", "push", "envelope", "robust")


def _commit() -> str | None:
    """The checkout's commit (with "+dirty" for uncommitted changes), or None."""
    import subprocess

    here = os.path.dirname(os.path.abspath(__file__))
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=here, capture_output=True,
            text=True, check=True,
        ).stdout.strip()  # fmt: skip
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
            capture_output=True, text=True, check=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        return None
    return rev + ("+dirty" if dirty else "")


def main(argv: list[str] | None = None) -> dict[str, Any]:
    import multiprocessing

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suite", choices=("quick", "full"), default="quick")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument(
        "--parts", default=",".join(DEFAULT_PARTS), help="comma-separated: " + ",".join(PARTS)
    )
    p.add_argument("--seeds", default="1", help="the commands part's noise seeds, e.g. 2,3")
    p.add_argument("--json", action="store_true", help="last line: the results as JSON")
    p.add_argument("--out", help="also write the results to this JSON file")
    args = p.parse_args(argv)
    parts = [s.strip() for s in args.parts.split(",") if s.strip()]
    for name in parts:
        if name not in PARTS:
            p.error(f"--parts: unknown part {name!r} (known: {', '.join(PARTS)})")
    if args.workers < 1:
        p.error(f"--workers {args.workers}: expected at least 1")
    out: dict[str, Any] = {
        "commit": _commit(),
        "date": time.strftime("%Y-%m-%d"),
        "machine": {
            "platform": platform.platform(),
            "python": sys.version.split()[0],
            "cpu_count": os.cpu_count(),
        },
        "suite": args.suite,
        "workers": args.workers,
        "targets": TARGETS,
    }
    print(f"controllers benchmark, suite {args.suite}, {args.workers} worker(s)")
    from quadvmc.experiments import worker_init

    ctx = multiprocessing.get_context("spawn")
    # workers stop when this process dies (killed benchmark runs left them running)
    with ProcessPoolExecutor(
        max_workers=args.workers,
        mp_context=ctx,
        initializer=worker_init,
        initargs=(os.getpid(),),
    ) as pool:
        for name in parts:
            t0 = time.perf_counter()
            if name == "commands":
                seeds = tuple(int(v) for v in args.seeds.split(",") if v.strip())
                out[name] = part_commands(pool, args.suite, seeds)
            else:
                out[name] = PARTS[name](pool, args.suite)
            out[name]["wall_s"] = time.perf_counter() - t0
            print(f"  ({name}: {out[name]['wall_s']:.0f} s)")
            if args.out:
                with open(args.out, "w") as fh:
                    json.dump(out, fh, indent=2, default=str)
    if args.json:
        print(json.dumps(out, default=str))
    return out


if __name__ == "__main__":
    main()
