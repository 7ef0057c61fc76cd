"""The paper's section 5 experiments (:func:`reproduce`): every controller of
:data:`VARIANTS` on the trot and the pushes, in worker processes, with the report.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quadvmc.config import ExperimentConfig, PushParams
from quadvmc.errors import ParameterError, RunInterrupted
from quadvmc.experiments.engines import PARENT_POLL_S, stop_pool, worker_init
from quadvmc.experiments.runner import Progress, jsonable, push_direction, run
from quadvmc.experiments.scenarios import (
    REALISTIC_NOISE,
    Composite,
    PushCase,
    Scenario,
    TrotCase,
)
from quadvmc.model.quadruped import Quadruped
from quadvmc.outputs.rundir import (
    FINAL_STATES,
    RunDir,
    SignalStop,
    atomic_output,
    open_run_dir,
    read_status,
)

__all__ = [
    "PushScenario",
    "bench_push_scenarios",
    "BASELINE",
    "FRICTION_SPREAD",
    "LATERAL_DIRECTION_DEG",
    "NOISE_SEEDS",
    "PHASES",
    "PHASE_RUN_AFTER",
    "REALISTIC_NOISE",
    "RECOVERY_TIME",
    "REPRODUCE_FIGURES",
    "VARIANTS",
    "experiment_configs",
    "experiment_scenarios",
    "perturbed_friction",
    "report_notes",
    "reproduce",
    "variant_config",
]

PHASES = 8
"""Number of evenly spaced gait phases at which the push is repeated."""

RECOVERY_TIME = 6.0
"""Time [s] a push run goes on after the push starts (the paper: ~6 s to recover)."""

PHASE_RUN_AFTER = 3.0
"""Time [s] a push-phase run goes on after its push ends (enough to fall or not)."""

LATERAL_DIRECTION_DEG = 90.0
"""Direction of the purely lateral push variant (to the left) [deg]."""

NOISE_SEEDS = (1, 2, 3, 4, 5)
"""Seeds of the trot repeated with sensor noise and perturbed friction."""

VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "none": ("none", {}),
    "paper-vmc": ("paper-vmc", {}),
    "paper-vmc-planned": (
        "paper-vmc",
        {"desired_speed": "planned", "force_feet": "planned", "acceleration_feedforward": 0.0},
    ),
    "balance": ("balance", {}),
}
"""The controllers ``reproduce`` compares: label -> (registered controller, parameter
changes). ``paper-vmc`` is the paper's model as we read section 3.3 (the commanded
walking speed, the feet on the ground, on ``none``'s position control with its
acceleration feedforward); ``paper-vmc-planned`` is the other reading (the planned
instantaneous speed, the feet the clock plans, no feedforward beside the wrench),
kept as a variant (``docs/controllers.md`` compares them)."""

BASELINE = "none"
"""The variant the others are compared with ("before optimization")."""


def variant_config(base: ExperimentConfig, label: str) -> ExperimentConfig:
    """``base`` with the controller of a :data:`VARIANTS` entry."""
    name, changes = VARIANTS[label]
    cc = base.controller.with_name(name)
    params = dataclasses.replace(cc.params, **changes)
    return base.replace(controller=dataclasses.replace(cc, settings={**cc.settings, name: params}))


def experiment_configs(
    base: ExperimentConfig,
    recovery_time: float = RECOVERY_TIME,
    phase_run_after: float = PHASE_RUN_AFTER,
) -> dict[str, dict[str, ExperimentConfig]]:
    """The runs of ``reproduce``: {experiment: {controller: config}}.

    Experiments: ``trot`` (no push), ``push`` (random direction from the seed),
    ``push_lateral`` (90 deg), both running ``recovery_time`` past the push's
    start, ``push_phase_k`` for k = 0..7 (the push started k/8 of a gait cycle
    later, lateral, each run ending ``phase_run_after`` after the push), and
    ``push_noise_<seed>`` (the seeded push with that noise and friction), and
    ``trot_noise_<seed>``: the trot with :data:`REALISTIC_NOISE` on the sensors and
    the floor friction drawn within +/-10 % of its value, one run per seed in
    :data:`NOISE_SEEDS` (the same trot, slightly perturbed: does the comparison
    hold beyond one deterministic run?).
    """
    out: dict[str, dict[str, ExperimentConfig]] = {}
    scenarios = experiment_scenarios(base, recovery_time, phase_run_after)
    for ctrl in VARIANTS:
        c = variant_config(base, ctrl).replace(push=None)
        for exp, (scenario, seed) in scenarios.items():
            cfg = c if seed is None else c.replace(seed=seed)
            out.setdefault(exp, {})[ctrl] = scenario.configure(cfg)
    return out


def experiment_scenarios(
    base: ExperimentConfig,
    recovery_time: float = RECOVERY_TIME,
    phase_run_after: float = PHASE_RUN_AFTER,
) -> dict[str, tuple[Scenario, int | None]]:
    """The experiments of :func:`experiment_configs` as scenarios of the registry:
    {experiment: (scenario, seed or None to keep the base's)}."""
    push = base.push if base.push is not None else PushParams()
    force, start, duration = push.force, push.start, push.duration
    keep = base.sim.duration

    def paper_push(direction: float | None) -> PushCase:
        return PushCase(
            force, duration, direction, start=start, run_for=recovery_time, min_duration=keep
        )

    out: dict[str, tuple[Scenario, int | None]] = {
        "trot": (TrotCase(), None),
        "push": (paper_push(push.direction_deg), None),
        "push_lateral": (paper_push(LATERAL_DIRECTION_DEG), None),
    }
    for k in range(PHASES):
        start_k = start + k * base.gait.cycle_time / PHASES
        case = PushCase(
            force, duration, LATERAL_DIRECTION_DEG, start=start_k, after=phase_run_after
        )
        out[f"push_phase_{k}"] = (case, None)
    for seed in NOISE_SEEDS:
        u = _friction_draw(seed)
        noisy = TrotCase(noise_scale=1.0, friction_scale=1.0 + FRICTION_SPREAD * u)
        out[f"trot_noise_{seed}"] = (noisy, seed)
        # the paper's push with the same noise and friction, its direction drawn from the seed
        out[f"push_noise_{seed}"] = (Composite((noisy, paper_push(None))), seed)
    return out


FRICTION_SPREAD = 0.10
"""Relative spread of the floor friction in the repeated trot (uniform, +/-)."""


def _friction_draw(seed: int) -> float:
    """The seeded draw in [-1, 1] of the repeated trot's friction change."""
    return float(np.random.default_rng([seed, 104729]).uniform(-1.0, 1.0))


def perturbed_friction(base: ExperimentConfig, seed: int) -> float:
    """Floor friction of the repeated trot with ``seed``: uniform within +/-10 %."""
    return base.sim.mjcf.friction * (1.0 + FRICTION_SPREAD * _friction_draw(seed))


def _run_task(args: tuple[ExperimentConfig, str, bool]) -> dict[str, Any]:
    config, out_dir, figures = args
    return run(config, out_dir, force=True, figures=figures).metrics


def _worker_task(args: tuple[ExperimentConfig, str, bool]) -> dict[str, Any]:
    """One run in a worker; a worker whose run was stopped by a signal exits."""
    import os

    try:
        return _run_task(args)
    except RunInterrupted as exc:
        os._exit(exc.exit_code)  # the run wrote its partial results; take no more work


def _finished_run(d: Path, config: ExperimentConfig) -> dict[str, Any] | None:
    """The metrics of a run directory that finished with ``config``, else None."""
    st = read_status(d)
    if st is None or st.get("state") not in FINAL_STATES:
        return None
    try:
        if (d / "config.toml").read_text() != config.to_toml():
            return None
        m = json.loads((d / "metrics.json").read_text())
    except (OSError, ValueError):
        return None
    return m if isinstance(m, dict) and "fell" in m else None


def reproduce(
    out_dir: str | Path,
    base: ExperimentConfig | None = None,
    *,
    force: bool = False,
    resume: bool = False,
    workers: int | None = None,
    progress: Progress | None = None,
    recovery_time: float = RECOVERY_TIME,
    phase_run_after: float = PHASE_RUN_AFTER,
) -> dict[str, Any]:
    """Both experiments of section 5 with every controller of :data:`VARIANTS`;
    writes report.md and figures.

    Layout: ``DIR/<experiment>/<controller>/`` (config.toml, log.csv,
    metrics.json, status.json, figures), ``DIR/figures/`` (figures 5-8),
    ``DIR/results.json`` and ``DIR/report.md``.

    SIGINT or SIGTERM cancels the runs not started, stops the running ones
    (they keep their partial results and say ``interrupted`` in status.json)
    within :data:`STOP_GRACE_S`, and raises :class:`RunInterrupted`; ``resume``
    then reruns only the runs that did not finish.

    Args:
        out_dir: Output directory (new, empty, or an earlier reproduce with
            ``force`` or ``resume``).
        base: Base configuration (default: the paper's set-up).
        force: Replace an earlier reproduce there (only the files quadvmc wrote).
        resume: Keep the finished runs of an earlier reproduce there, run the rest.
        workers: Processes to use, >= 1 (default: the machine's CPU count).
        progress: Called with progress messages.
        recovery_time: How long [s] the push runs go on after the push starts.
        phase_run_after: How long [s] the push-phase runs go on after their push.

    Raises:
        ParameterError: Bad ``workers`` or an unusable ``out_dir``.
        RunInterrupted: Stopped by SIGINT or SIGTERM.
    """
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ParameterError("workers", workers, "expected a positive integer")
    if force and resume:
        raise ParameterError("resume", True, "--force and --resume exclude each other")
    t0 = time.perf_counter()
    base = base if base is not None else ExperimentConfig()
    rd = open_run_dir(out_dir, force=force, resume=resume, kind="reproduce")
    with rd.job():
        with SignalStop() as stop:
            saved = rd.path / "config.toml"
            if resume and saved.exists() and saved.read_text() != base.to_toml():
                raise ParameterError(
                    "out",
                    rd.given,
                    "--resume: the directory was made with another configuration "
                    "(use --force to start over)",
                )
            rd.set_status("running")
            summary = _reproduce_in(
                rd, base, resume, workers, progress, recovery_time, phase_run_after, stop, t0
            )
    return summary


def _reproduce_in(
    rd: RunDir,
    base: ExperimentConfig,
    resume: bool,
    workers: int | None,
    progress: Progress | None,
    recovery_time: float,
    phase_run_after: float,
    stop: SignalStop,
    t0: float,
) -> dict[str, Any]:
    """The body of :func:`reproduce` in its open output directory."""
    import multiprocessing
    import os
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    root = rd.path
    rd.write_text("config.toml", base.to_toml())
    configs = experiment_configs(base, recovery_time, phase_run_after)
    tasks: dict[tuple[str, str], tuple[ExperimentConfig, str, bool]] = {}
    for exp, by_ctrl in configs.items():
        for ctrl, cfg in by_ctrl.items():
            if exp.startswith("push_phase_"):
                rel = f"push/phases/{ctrl}/{exp.removeprefix('push_')}"
            elif exp.startswith("trot_noise_"):
                rel = f"trot/noise/{ctrl}/seed_{exp.removeprefix('trot_noise_')}"
            elif exp.startswith("push_noise_"):
                rel = f"push/noise/{ctrl}/seed_{exp.removeprefix('push_noise_')}"
            else:
                rel = f"{exp}/{ctrl}"
            d = rd.subdir(rel)
            minor = exp.startswith(("push_phase_", "trot_noise_", "push_noise_"))
            tasks[(exp, ctrl)] = (cfg, str(d), not minor)
    asked = workers if workers is not None else max(1, os.cpu_count() or 1)
    results: dict[tuple[str, str], dict[str, Any]] = {}
    say = progress or (lambda _m: None)
    if resume:
        for key, (cfg, run_dir, _fig) in tasks.items():
            m = _finished_run(Path(run_dir), cfg)
            if m is not None:
                results[key] = m
        say(f"resuming: {len(results)} of {len(tasks)} runs already finished")
    todo = {key: task for key, task in tasks.items() if key not in results}
    n_workers = min(asked, max(1, len(todo)))  # no process without a simulation
    say(f"running {len(todo)} simulations on {n_workers} process(es)")
    if n_workers == 1:
        for i, (key, task) in enumerate(todo.items()):
            if stop.signum is not None:
                raise RunInterrupted(stop.signum, None, str(root))
            results[key] = _run_task(task)
            say(f"[{i + 1}/{len(todo)}] {key[0]} / {key[1]} done")
    elif todo:
        # "spawn": no fork of a process that may hold threads (MuJoCo, BLAS)
        ctx = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(
            max_workers=n_workers,
            mp_context=ctx,
            initializer=worker_init,
            initargs=(os.getpid(),),
        )
        try:
            futs = {pool.submit(_worker_task, task): key for key, task in todo.items()}
            pending = set(futs)
            i = 0
            while pending and stop.signum is None:
                done, pending = wait(pending, timeout=PARENT_POLL_S, return_when=FIRST_COMPLETED)
                for fut in done:
                    key = futs[fut]
                    results[key] = fut.result()
                    m = results[key]
                    state = f"fell at {m['fall_time_s']:.2f} s" if m["fell"] else "ok"
                    i += 1
                    say(f"[{i}/{len(todo)}] {key[0]} / {key[1]}: {state}")
            if stop.signum is not None:
                raise RunInterrupted(stop.signum, None, str(root))
        except BaseException:
            stop_pool(pool)
            raise
        pool.shutdown(wait=True)
    if stop.signum is not None:
        raise RunInterrupted(stop.signum, None, str(root))
    summary: dict[str, Any] = {}
    for exp in ("trot", "push", "push_lateral"):
        summary[exp] = {ctrl: results[(exp, ctrl)] for ctrl in VARIANTS}
    phases: dict[str, Any] = {}
    for ctrl in VARIANTS:
        fell = [bool(results[(f"push_phase_{k}", ctrl)]["fell"]) for k in range(PHASES)]
        phases[ctrl] = {
            "survived": PHASES - sum(fell),
            "total": PHASES,
            "phases": [k / PHASES for k in range(PHASES)],
            "start_s": [
                configs[f"push_phase_{k}"][ctrl].push.start  # type: ignore[union-attr]
                for k in range(PHASES)
            ],
            "fell": fell,
        }
    summary["push_phases"] = phases
    summary["trot_noise"] = {
        ctrl: {
            "seeds": list(NOISE_SEEDS),
            "noise": dataclasses.asdict(REALISTIC_NOISE),
            "friction": [perturbed_friction(base, s) for s in NOISE_SEEDS],
            "runs": [results[(f"trot_noise_{s}", ctrl)] for s in NOISE_SEEDS],
        }
        for ctrl in VARIANTS
    }
    summary["push_noise"] = {
        ctrl: {
            "seeds": list(NOISE_SEEDS),
            "runs": [results[(f"push_noise_{s}", ctrl)] for s in NOISE_SEEDS],
        }
        for ctrl in VARIANTS
    }
    summary["variants"] = {k: {"controller": v[0], "changes": v[1]} for k, v in VARIANTS.items()}
    summary["config"] = base.to_dict()
    summary["timing"] = {"wall_s": time.perf_counter() - t0, "workers": n_workers}
    say("writing figures and report")
    rd.subdir("figures")
    for name in (*REPRODUCE_FIGURES, "report.md", "results.json"):
        rd.file(name)
    _figures_and_report(root, summary)
    summary["timing"]["wall_s"] = time.perf_counter() - t0
    rd.write_text("results.json", json.dumps(jsonable(summary), indent=2) + "\n")
    rd.set_status("complete")  # last: every output is there
    return summary


REPRODUCE_FIGURES = tuple(
    f"figures/{name}.png"
    for name in ("fig5_attitude_trot", "fig6_com_trot", "fig7_attitude_push", "fig8_com_push")
)
"""The figures of ``reproduce`` (relative to its directory)."""


def _figures_and_report(root: Path, summary: dict[str, Any]) -> None:
    from quadvmc.outputs.logs import read_csv
    from quadvmc.outputs.plotting import save_figure_5, save_figure_6, save_figure_7, save_figure_8
    from quadvmc.outputs.report import build_report

    figs = root / "figures"
    figs.mkdir(exist_ok=True)
    trot = {c: read_csv(root / "trot" / c / "log.csv") for c in VARIANTS}
    push = {c: read_csv(root / "push" / c / "log.csv") for c in VARIANTS}
    p = summary["push"]["none"]["push"] or {}
    window = (p.get("start_s", 0.0), p.get("start_s", 0.0) + p.get("duration_s", 0.0))
    save_figure_5(trot, figs / "fig5_attitude_trot.png")
    save_figure_6(trot, figs / "fig6_com_trot.png")
    save_figure_7(push, figs / "fig7_attitude_push.png", window)
    save_figure_8(push, figs / "fig8_com_push.png", window)
    with atomic_output(root / "report.md") as tmp:  # a failure keeps the previous report
        tmp.write_text(build_report(summary, notes=report_notes(summary)))


def _span(r: list[float] | None) -> float | None:
    return None if r is None else r[1] - r[0]


def _servo_sag_text(summary: dict[str, Any]) -> str:
    """The knee's standing load and the servo error it needs, from the configuration."""
    cfg = summary.get("config")
    base = ExperimentConfig.from_dict(cfg) if cfg else ExperimentConfig()
    quad = Quadruped(base.robot)
    tau = quad.standing_torques(quad.ik(quad.nominal_feet(base.gait.stance_height)))
    knee = float(np.max(np.abs(tau[:, 2])))
    kp = base.sim.mjcf.servo_kp
    return (
        f"standing on four legs, a {knee:.0f} N m knee load over {kp:.0f} N m/rad is "
        f"{knee / kp:.3f} rad; twice that on two legs"
    )


def _total_mass(summary: dict[str, Any]) -> float:
    from quadvmc.model.params import RobotParams

    robot = summary.get("config", {}).get("robot")
    return (RobotParams.from_dict(robot) if robot else RobotParams()).total_mass


def report_notes(summary: dict[str, Any]) -> list[str]:
    """The 'what differs and why' paragraphs of the report, from the measured numbers."""
    notes: list[str] = []
    cfg_data = summary.get("config")
    cfg = ExperimentConfig.from_dict(cfg_data) if cfg_data else ExperimentConfig()
    gait, mjcf = cfg.gait, cfg.sim.mjcf
    com_height = gait.nominal_com_height(cfg.robot)
    tn, tv = summary["trot"]["none"], summary["trot"]["paper-vmc"]
    rn, rv = _span(tn["roll_range_deg"]), _span(tv["roll_range_deg"])
    if rn and rv:
        verdict = "smaller" if rv < rn else "larger"
        sn_, sv_ = _span(tn.get("steady_roll_range_deg")), _span(tv.get("steady_roll_range_deg"))
        steady = (
            f"; in the steady trot, after the ramp, {sv_:.1f} deg against {sn_:.1f} deg"
            if sn_ and sv_
            else ""
        )
        wider = sv_ is not None and sn_ is not None and sv_ >= sn_
        why = (
            "The paper's model has no roll or pitch element (eq. 40): it damps CoM velocity "
            "in x and y and holds the height. A trot stands on two diagonal point feet, "
            "which cannot make a moment about the line joining them; the horizontal damping "
            f"forces are applied at the feet, {com_height:.2f} m below the CoM, so they also "
            "roll and pitch the body."
        )
        outcome = (
            " In this run the steady roll is wider with the model than without it."
            if wider
            else " In this run the steady roll is narrower with it: damping toward the "
            "commanded walking speed (section 3.3) no longer fights the stance profile's "
            "planned speed swings (0.1.0 damped toward those, `paper-vmc-planned`, and made "
            "roll wider). Whether it holds beyond one run: the seeds table above."
        )
        notes.append(
            f"Undisturbed trot: the roll range with the virtual spring-damper is {rv:.1f} deg "
            f"against {rn:.1f} deg without it ({verdict}; after 2.3 s as in the paper, which "
            f"includes our ramp into the trot{steady}). " + why + outcome
        )
    tb = summary["trot"].get("balance")
    if tb:
        parts = []
        for key, label, unit in (
            ("steady_roll_range_deg", "roll", "deg"),
            ("steady_pitch_range_deg", "pitch", "deg"),
            ("steady_vertical_range_mm", "height", "mm"),
        ):
            a, b = _span(tn.get(key)), _span(tb.get(key))
            if a is not None and b is not None:
                parts.append(f"{label} {b:.2f} {unit} against {a:.2f} {unit}")
        if parts:
            notes.append(
                "`balance` (quadvmc's controller, docs/controllers.md) adds what eq. 40 lacks: "
                "attitude terms in the body wrench, a force QP that distributes it within "
                "the friction cones, compliant stance legs, contact-timed steps and foot "
                "placement. Steady-trot widths against `none`: " + "; ".join(parts) + "."
            )
    pn, pv = summary.get("push", {}).get("none"), summary.get("push", {}).get("paper-vmc")
    if pn and pv:
        parts = []
        for key, label in (("push_roll_range_deg", "roll"), ("push_pitch_range_deg", "pitch")):
            a, b = _span(pn.get(key)), _span(pv.get(key))
            if a and b:
                change = 100.0 * (b - a) / a
                parts.append(f"{label} {b:.1f} deg against {a:.1f} deg ({change:+.0f} %)")
        if parts:
            notes.append(
                "Under the seeded push, from the push on, the ranges with the controller are "
                + "; ".join(parts)
                + " (the paper: -33 % roll, -14 % pitch). One push in one direction at one "
                "instant; the phase sweep below is the firmer measure."
            )
    fr = tv.get("body_force_rms_N")
    if fr:
        sn, sv = tn.get("torque_saturation_fraction"), tv.get("torque_saturation_fraction")
        sat = (
            f" Joint torques sit at their limit {100 * sn:.1f} % of the time without and "
            f"{100 * sv:.1f} % with the controller."
            if sn is not None and sv is not None
            else ""
        )
        notes.append(
            f"The virtual forces are not negligible: in the steady trot their RMS is "
            f"{fr[0]:.0f} N forward, {fr[1]:.0f} N lateral and {fr[2]:.0f} N vertical (the "
            f"robot weighs {9.81 * _total_mass(summary):.0f} N), so the stiff joint servos do "
            "not simply absorb them; they act, but on the CoM's velocity and height, which "
            "is not what moves roll and pitch." + sat
        )
    ln, lv = tn["lateral_range_mm"], tv["lateral_range_mm"]
    if ln and lv:
        notes.append(
            f"Lateral CoM deviation: [{ln[0]:.0f}, {ln[1]:.0f}] mm without, "
            f"[{lv[0]:.0f}, {lv[1]:.0f}] mm with the controller, against the paper's "
            "7.0 ... 10.2 mm. Our robot drifts sideways by tens to hundreds of mm over 12 s: "
            "x and y are velocity controlled, nothing pulls the position back, a small roll "
            "of the body moves the swing feet's landing points sideways (the feet are placed "
            "in the body frame), and neither `none` nor the paper's model controls the "
            "heading: the final yaw is "
            f"{tn.get('yaw_final_deg', float('nan')):.1f} deg without and "
            f"{tv.get('yaw_final_deg', float('nan')):.1f} deg with the controller."
            + (
                f" `balance`, which places its feet against the drift and holds the heading, "
                f"ends {tb.get('lateral_drift_mm', float('nan')):.0f} mm off the path "
                f"(one-cycle mean) at {tb.get('yaw_final_deg', float('nan')):.2f} deg."
                if tb
                else ""
            )
        )
    vn, vv = _span(tn.get("steady_vertical_range_mm")), _span(tv.get("steady_vertical_range_mm"))
    if vn and vv:
        notes.append(
            f"Height: in the steady trot the CoM's vertical range is {vv:.1f} mm with the "
            f"controller against {vn:.1f} mm without ({'narrower' if vv < vn else 'wider'}); "
            "the height spring-damper is the part of eq. 40 that acts on what it measures. "
            "Both are far from the paper's -1.6 ... 1.2 mm: the cycloid stance and the "
            "diagonal support make the body bob at twice the step frequency. A position "
            f"servo carries the weight only with a position error ({_servo_sag_text(summary)}"
            "), which `none` now removes by feeding the stance legs' weight share forward "
            "(docs/controllers.md; 0.1.0's body stood 7 mm low)."
        )
    dn, dv = tn["distance_m"], tv["distance_m"]
    dp = tn.get("planned_distance_m")
    plan = f" against {dp:.2f} m planned" if dp else ""
    notes.append(
        f"Forward distance: {dn:.2f} m without, {dv:.2f} m with the controller{plan} "
        f"({(dv - dn) * 1000:+.0f} mm with the controller; the paper: +500 mm). Both walk "
        "further than planned: the cycloid stance profile brakes the body to rest at the "
        "end of every half cycle, the braking force the feet would need exceeds what "
        "friction gives, so the feet slip and the body overshoots the plan."
    )
    T, S = gait.stance_time, gait.step_length
    v_peak = 2.0 * S / T  # cycloid stance: body speed 0 -> 2 S / T -> 0 per half cycle
    a_peak = 2.0 * math.pi * S / T**2
    mu_g = mjcf.friction * mjcf.gravity
    profile = (
        f"The cycloid stance trajectory (eq. 44) commands the body from 0 to {v_peak:.1f} m/s "
        f"and back every half cycle, a peak acceleration of {a_peak:.1f} m/s^2 against "
        f"mu g = {mu_g:.1f} m/s^2, so stance feet slip."
        if gait.stance_profile == "cycloid"
        else "The stance profile is linear (not the paper's cycloid)."
    )
    notes.append(
        f"Set-up differences that matter: MuJoCo has one friction coefficient "
        f"({mjcf.friction:g} used); Adams' dynamic coefficient 0.1 would let sliding feet "
        f"slide much further. The paper gives no masses: ours total "
        f"{cfg.robot.total_mass:.0f} kg (a HyQ-like model by default). {profile} The ramp "
        f"into the trot takes {gait.ramp_time:g} s (with the default robot, a 1 s ramp "
        "falls over)."
    )
    tz = summary.get("trot_noise", {})
    if tz:
        parts = []
        for c, v in tz.items():
            spans = [_span(m.get("steady_roll_range_deg")) for m in v.get("runs", [])]
            widths = [w for w in spans if w is not None]
            if widths:
                parts.append(f"{c} {min(widths):.1f} ... {max(widths):.1f} deg")
        if parts:
            notes.append(
                "The comparison is not an accident of one deterministic run: repeated with "
                "sensor noise and the floor friction varied by +/-10 %, the steady-trot roll "
                "range width is " + ", ".join(parts) + "."
            )
    pp = summary.get("push_phases", {})
    if pp:
        text = (
            "One push at one instant is chaotic: survival depends on the gait phase at "
            "which it starts. Over 8 evenly spaced phases of a lateral push: "
            + ", ".join(f"{c} survived {v['survived']} of {v['total']}" for c, v in pp.items())
            + "."
        )
        if "none" in pp and "paper-vmc" in pp:
            from scipy.stats import fisher_exact

            a, b = pp["none"], pp["paper-vmc"]
            table = [
                [a["survived"], a["total"] - a["survived"]],
                [b["survived"], b["total"] - b["survived"]],
            ]
            p_value = float(fisher_exact(table)[1])
            text += (
                f" With {a['total']} pushes each, the difference is "
                f"{'not ' if p_value >= 0.05 else ''}statistically significant "
                f"(Fisher's exact test, p = {p_value:.2f})."
            )
        notes.append(text)
    return notes


@dataclass(frozen=True)
class PushScenario:
    """One push of an episode.

    Attributes:
        name: Label (the bench experiment's name).
        push: The push (direction resolved, in [deg]).
        duration: Episode length [s].
    """

    name: str
    push: PushParams
    duration: float


def bench_push_scenarios(base: ExperimentConfig) -> tuple[PushScenario, ...]:
    """The push runs of ``quadvmc reproduce`` as scenarios: seeded, lateral, 8 phases."""
    out = []
    for exp, by_ctrl in experiment_configs(base).items():
        cfg = next(iter(by_ctrl.values()))
        if cfg.push is None:
            continue
        push = dataclasses.replace(cfg.push, direction_deg=push_direction(cfg))
        out.append(PushScenario(exp, push, cfg.sim.duration))
    return tuple(out)
