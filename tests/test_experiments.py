"""Closed-loop runs: the run directory, overwrite protection, reproducibility, falls,
pushes, and the section 5 experiment set."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from quadvmc.config import ExperimentConfig, PushParams, SimParams
from quadvmc.controllers import controller_estimator, make_controller
from quadvmc.errors import ParameterError
from quadvmc.experiments import (
    FRICTION_SPREAD,
    LATERAL_DIRECTION_DEG,
    NOISE_SEEDS,
    PHASE_RUN_AFTER,
    PHASES,
    REALISTIC_NOISE,
    RECOVERY_TIME,
    VARIANTS,
    experiment_configs,
    perturbed_friction,
    prepare_out_dir,
    push_direction,
    run,
    variant_config,
)
from quadvmc.experiments.runner import tick_log_channels
from quadvmc.outputs.logs import log_columns, read_csv
from quadvmc.outputs.rundir import open_run_dir, read_status
from quadvmc.sim.env import SensorNoise

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
REQUIRED_METRICS = (
    "roll_range_deg",
    "pitch_range_deg",
    "lateral_range_mm",
    "vertical_range_mm",
    "distance_m",
    "recovery_lateral_s",
    "recovery_vertical_s",
    "fell",
    "fall_time_s",
    "fall_reason",
)
HAS_PLOTTING = importlib.util.find_spec("quadvmc.outputs.plotting") is not None


def short(base: ExperimentConfig | None = None, **sim: object) -> ExperimentConfig:
    """A short run: the metrics window starts at 1 s so that 2 s runs have ranges."""
    base = base if base is not None else ExperimentConfig()
    changes: dict[str, object] = {"metrics_start": 1.0}
    changes.update(sim)
    return base.replace(sim=dataclasses.replace(base.sim, **changes))


def with_controller(cfg: ExperimentConfig, name: str, **kw: object) -> ExperimentConfig:
    return cfg.replace(controller=dataclasses.replace(cfg.controller, name=name, **kw))


@pytest.mark.parametrize("controller", ["none", "paper-vmc", "balance"])
def test_a_short_run_writes_its_directory(tmp_path: Path, controller: str) -> None:
    cfg = with_controller(short(duration=2.0), controller)
    out = tmp_path / "run"
    result = run(cfg, out, figures=HAS_PLOTTING)
    assert result.out_dir == out
    # the configuration saved beside the results is the one that ran
    assert ExperimentConfig.from_toml(out / "config.toml") == cfg
    # the log: header and one row per log period, first at 0, last at the end
    header = (out / "log.csv").read_text().splitlines()[0]
    ctrl = make_controller(None, cfg.robot, cfg.gait, cfg.controller)
    est = controller_estimator(ctrl, cfg.robot, cfg.controller)
    channels = tick_log_channels(est, ctrl)
    columns = log_columns(channels)
    assert tuple(header.split(",")) == columns
    log = read_csv(out / "log.csv")
    n_rows = round(cfg.sim.duration / cfg.sim.log_period) + 1
    assert log["time"].size == n_rows == 201
    assert log["time"][0] == 0.0 and log["time"][-1] == pytest.approx(cfg.sim.duration)
    assert np.diff(log["time"]) == pytest.approx(np.full(n_rows - 1, cfg.sim.log_period))
    # written exactly: the file holds the run's numbers to the last bit
    assert np.array_equal(result.log, np.column_stack([log[c] for c in columns]), equal_nan=True)
    # metrics: the required keys, a run that stood and walked
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(REQUIRED_METRICS) <= set(metrics)
    assert metrics["fell"] is False
    assert metrics["fall_time_s"] is None and metrics["fall_reason"] is None
    assert metrics["controller"] == controller
    # walking started at 1 s (the ramp's first steps are short: 42 mm planned by 2 s)
    assert metrics["distance_m"] == pytest.approx(log["x"][-1] - log["x"][0], abs=1e-3)
    assert metrics["distance_m"] > 0.01
    assert log["x_plan"][-1] == pytest.approx(0.0415, abs=1e-3)
    for key in ("roll_range_deg", "pitch_range_deg", "lateral_range_mm", "vertical_range_mm"):
        lo, hi = metrics[key]
        assert lo <= hi
    assert metrics["recovery_lateral_s"] is None  # no push
    # the robot stands: four feet down in the first second (after touching down at
    # t = 0), on the planned height
    for leg in ("RF", "LF", "LH", "RH"):
        assert np.all(log[f"contact_{leg}"][1:100] == 1.0)
    assert np.all(np.abs(log["z"] - log["z_plan"]) < 0.05)
    # the estimator's and the controller's own columns are what they describe
    assert [c for c in log if c.startswith("ctrl_")] == [f"ctrl_{c}" for c in channels]
    if "body_fy" in channels:
        assert np.any(log["ctrl_body_fy"] != 0.0) and np.all(np.isfinite(log["ctrl_est_vx"][1:]))
    if HAS_PLOTTING:
        for name in ("attitude.png", "com.png"):
            assert (out / name).read_bytes()[:8] == PNG_SIGNATURE


def test_an_existing_run_directory_needs_force(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "old.txt").write_text("keep me")
    cfg = short(duration=0.1)
    with pytest.raises(ParameterError) as exc:
        run(cfg, out, figures=False)
    assert exc.value.field == "out" and str(out) in str(exc.value)
    assert (out / "old.txt").read_text() == "keep me"  # untouched
    # not a quadvmc run: even force does not touch it
    with pytest.raises(ParameterError, match="not a quadvmc run"):
        run(cfg, out, force=True, figures=False)
    assert {p.name for p in out.iterdir()} == {"old.txt"}
    # an earlier quadvmc run needs force, which replaces only the files quadvmc wrote
    quad = tmp_path / "quad"
    run(cfg, quad, figures=False)
    (quad / "old.txt").write_text("keep me")
    with pytest.raises(ParameterError, match="--force"):
        run(cfg, quad, figures=False)
    run(cfg, quad, force=True, figures=False)
    assert (quad / "old.txt").read_text() == "keep me"
    assert {p.name for p in quad.iterdir()} >= {"config.toml", "log.csv", "metrics.json"}


def test_an_empty_existing_directory_is_used(tmp_path: Path) -> None:
    out = tmp_path / "empty"
    out.mkdir()
    assert prepare_out_dir(out, force=False) == out
    nested = prepare_out_dir(tmp_path / "a" / "b", force=False)
    assert nested.is_dir()


NOISY = SensorNoise(gyro=0.01, acc=0.05, orientation=0.002, joint_pos=0.0005, joint_vel=0.01)


def test_a_seed_makes_the_run_bit_identical(tmp_path: Path) -> None:
    base = with_controller(short(duration=1.5, noise=NOISY), "paper-vmc")
    runs = {}
    for name, seed in (("a", 11), ("b", 11), ("c", 12)):
        run(base.replace(seed=seed), tmp_path / name, figures=False)
        runs[name] = (tmp_path / name / "log.csv").read_bytes()
    assert runs["a"] == runs["b"]
    assert runs["a"] != runs["c"]


def test_a_run_that_falls_still_writes_its_results(tmp_path: Path) -> None:
    # a 0.05 deg tilt limit: it 'falls' as soon as the trot tilts the body
    cfg = short(duration=2.0, fall_tilt_deg=0.05, metrics_start=1.9)
    out = tmp_path / "fall"
    result = run(cfg, out, figures=HAS_PLOTTING)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["fell"] is True
    assert 0.0 < metrics["fall_time_s"] < 2.0
    assert isinstance(metrics["fall_reason"], str) and "tilt" in metrics["fall_reason"]
    log = read_csv(out / "log.csv")
    assert 1 <= log["time"].size < 201
    assert log["time"][-1] <= metrics["fall_time_s"]
    assert result.metrics["fell"] is True
    assert metrics["roll_range_deg"] is None  # it fell before metrics_start


def test_a_huge_push_knocks_it_over_and_the_run_says_so(tmp_path: Path) -> None:
    push = PushParams(force=5000.0, start=0.5, duration=0.3, direction_deg=90.0)
    cfg = short(duration=2.0).replace(push=push)
    out = tmp_path / "push"
    run(cfg, out, figures=False)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["fell"] is True
    assert push.start < metrics["fall_time_s"] < 2.0
    assert "tilt" in metrics["fall_reason"] or "height" in metrics["fall_reason"]
    log = read_csv(out / "log.csv")
    assert log["y"][-1] > 0.05  # pushed to the left (+y)
    assert metrics["recovery_lateral_s"] is None


def test_the_push_direction_comes_from_the_seed(tmp_path: Path) -> None:
    push = PushParams(force=80.0, start=0.5, duration=0.2, direction_deg=None)
    cfg = short(duration=1.0).replace(push=push, seed=5)
    angle = push_direction(cfg)
    assert 0.0 <= angle < 360.0
    assert push_direction(cfg) == angle
    others = {push_direction(cfg.replace(seed=s)) for s in range(6, 12)}
    assert len(others) == 6 and angle not in others
    # a configured direction wins
    fixed = cfg.replace(push=dataclasses.replace(push, direction_deg=30.0))
    assert push_direction(fixed) == 30.0
    with pytest.raises(ParameterError):
        push_direction(cfg.replace(push=None))

    out = tmp_path / "push"
    run(cfg, out, figures=False)
    logged = json.loads((out / "metrics.json").read_text())["push"]
    assert logged["direction_deg"] == pytest.approx(angle)
    assert logged["impulse_Ns"] == pytest.approx(80.0 * 0.2)
    assert logged["force_N"] == 80.0 and logged["start_s"] == 0.5
    assert logged["duration_s"] == 0.2
    # the logged external force: that direction and magnitude, during the push only
    log = read_csv(out / "log.csv")
    t = log["time"]
    on = (t >= 0.5 + 1e-9) & (t < 0.7 - 1e-9)
    a = math.radians(angle)
    assert log["push_fx"][on] == pytest.approx(np.full(on.sum(), 80.0 * math.cos(a)))
    assert log["push_fy"][on] == pytest.approx(np.full(on.sum(), 80.0 * math.sin(a)))
    off = (t < 0.5 - 1e-9) | (t > 0.7 + 1e-9)
    assert np.all(log["push_fx"][off] == 0.0) and np.all(log["push_fz"] == 0.0)


def test_experiment_configs_cover_section_5(tmp_path: Path) -> None:
    base = ExperimentConfig(push=PushParams(force=100.0, start=5.0, duration=0.2), seed=3)
    configs = experiment_configs(base)
    expected = (
        {"trot", "push", "push_lateral"}
        | {f"push_phase_{k}" for k in range(PHASES)}
        | {f"trot_noise_{s}" for s in NOISE_SEEDS}
        | {f"push_noise_{s}" for s in NOISE_SEEDS}
    )
    assert set(configs) == expected and PHASES == 8 and len(NOISE_SEEDS) >= 5
    for name, by_ctrl in configs.items():
        assert set(by_ctrl) == set(VARIANTS)
        for ctrl, cfg in by_ctrl.items():
            assert cfg.controller.name == VARIANTS[ctrl][0]
            assert cfg.robot == base.robot and cfg.gait == base.gait
            if name.startswith(("trot_noise_", "push_noise_")):
                seed = int(name.split("_")[-1])
                assert cfg.seed == seed
                assert (cfg.push is None) == name.startswith("trot_")
                assert cfg.sim.noise == REALISTIC_NOISE
                # the floor friction is perturbed per seed, within +/-10 %
                f = cfg.sim.mjcf.friction
                assert f == perturbed_friction(base, seed) != base.sim.mjcf.friction
                assert abs(f / base.sim.mjcf.friction - 1.0) <= FRICTION_SPREAD
            else:
                assert cfg.seed == 3 and cfg.sim.noise == base.sim.noise
    assert configs["trot"]["none"].push is None
    assert configs["push"]["paper-vmc"].push == base.push
    assert configs["push_lateral"]["none"].push.direction_deg == LATERAL_DIRECTION_DEG == 90.0
    cycle = base.gait.cycle_time
    starts = [configs[f"push_phase_{k}"]["none"].push.start for k in range(PHASES)]
    assert np.diff(starts) == pytest.approx(np.full(PHASES - 1, cycle / PHASES))
    assert starts[0] == base.push.start
    for k in range(PHASES):
        for ctrl in VARIANTS:
            cfg = configs[f"push_phase_{k}"][ctrl]
            assert cfg.push.direction_deg == 90.0
            assert cfg.push.force == 100.0 and cfg.push.duration == 0.2
            # each phase run ends PHASE_RUN_AFTER after its push
            end = cfg.push.start + cfg.push.duration + PHASE_RUN_AFTER
            assert cfg.sim.duration == pytest.approx(end)
    # the push runs go on RECOVERY_TIME after the push starts
    for exp in ("push", "push_lateral"):
        dur = configs[exp]["none"].sim.duration
        assert dur == pytest.approx(max(base.sim.duration, base.push.start + RECOVERY_TIME))
    # the configs are valid: they round-trip through TOML
    path = tmp_path / "c.toml"
    path.write_text(configs["push_phase_3"]["paper-vmc"].to_toml())
    assert ExperimentConfig.from_toml(path) == configs["push_phase_3"]["paper-vmc"]


@pytest.mark.slow
def test_reproduce_writes_the_report_figures_and_run_directories(tmp_path: Path) -> None:
    """The whole pipeline on a short set-up (1.2 s runs, the push at 0.6 s)."""
    from quadvmc.experiments import reproduce

    base = ExperimentConfig(
        gait=dataclasses.replace(ExperimentConfig().gait, stand_time=0.3, ramp_time=0.5),
        sim=SimParams(duration=1.2),
        push=PushParams(force=100.0, start=0.6, duration=0.1),
    )
    messages: list[str] = []
    summary = reproduce(
        tmp_path / "out",
        base,
        workers=2,
        progress=messages.append,
        recovery_time=0.6,
        phase_run_after=0.3,
    )
    out = tmp_path / "out"
    n_runs = sum(len(by_ctrl) for by_ctrl in experiment_configs(base, 0.6, 0.3).values())
    assert [m for m in messages if m.startswith("running")] == [
        f"running {n_runs} simulations on 2 process(es)"
    ]
    assert len(list(out.rglob("metrics.json"))) == n_runs  # each in its run directory
    for exp in ("trot", "push", "push_lateral"):
        for ctrl in VARIANTS:
            d = out / exp / ctrl
            for name in ("config.toml", "log.csv", "metrics.json", "attitude.png", "com.png"):
                assert (d / name).is_file(), d / name
    assert len(list((out / "push" / "phases" / "none").iterdir())) == PHASES
    for fig in ("fig5_attitude_trot", "fig6_com_trot", "fig7_attitude_push", "fig8_com_push"):
        assert (out / "figures" / f"{fig}.png").stat().st_size > 10_000
    report = (out / "report.md").read_text()
    for heading in (
        "Experiment 1: trot",
        "Experiment 2: push",
        "Push timing",
        "sensor noise",
        "What differs and why",
    ):
        assert heading in report
    assert "-1.4 … 1.3" in report  # the paper's trot roll range beside ours
    saved = json.loads((out / "results.json").read_text())
    assert saved["push_phases"]["none"]["total"] == PHASES
    assert set(saved["trot_noise"]["paper-vmc"]) >= {"seeds", "runs", "friction"}
    assert summary["timing"]["wall_s"] > 0
    # an existing output directory is not overwritten without force
    with pytest.raises(ParameterError, match="--force"):
        reproduce(out, base, workers=1, recovery_time=0.6, phase_run_after=0.3)
    assert read_status(out)["state"] == "complete"  # type: ignore[index]

    # --resume reruns only what did not finish
    stopped = out / "push" / "phases" / "none" / "phase_3"
    (stopped / "status.json").write_text('{"state": "interrupted", "time_s": 0.5}')
    kept = out / "trot" / "none" / "log.csv"
    mtime = kept.stat().st_mtime_ns
    messages.clear()
    again = reproduce(
        out,
        base,
        resume=True,
        workers=1,
        progress=messages.append,
        recovery_time=0.6,
        phase_run_after=0.3,
    )
    done, total = (int(n) for n in messages[0].split(":")[1].split()[0:3:2])
    assert messages[0].startswith("resuming") and done == total - 1  # all but the stopped one
    assert "running 1 simulations on 1 process(es)" in messages
    assert kept.stat().st_mtime_ns == mtime  # not rerun
    assert read_status(stopped)["state"] in ("complete", "fell")  # type: ignore[index]
    assert again["push_phases"]["none"]["total"] == PHASES
    # --resume with another configuration is refused
    with pytest.raises(ParameterError, match="another configuration"):
        reproduce(out, base.replace(seed=9), resume=True, workers=1)

    # --force replaces only what quadvmc wrote, in the runs below too
    (out / "mine.txt").write_text("x")
    (out / "trot" / "none" / "mine.txt").write_text("x")
    with open_run_dir(out, force=True, kind="reproduce"):
        pass
    left = sorted(str(p.relative_to(out)) for p in out.rglob("*"))
    assert left == [
        ".quadvmc-run.json",
        "mine.txt",
        "trot",
        "trot/none",
        "trot/none/mine.txt",
    ]


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_every_controller_trots_into_the_steady_gait_without_falling(variant: str) -> None:
    """Through the stand, the 3 s ramp and two steady cycles: the robot walks forward,
    upright, at about the planned speed, with the state estimator in the loop."""
    cfg = variant_config(ExperimentConfig(sim=SimParams(duration=7.0)), variant)
    m = run(cfg, None, figures=False).metrics
    assert not m["fell"], m["fall_reason"]
    assert m["planned_distance_m"] > 1.5
    # forward within 30 % of the plan (the feet slip; see the report)
    assert 0.7 * m["planned_distance_m"] < m["distance_m"] < 1.3 * m["planned_distance_m"]
    for key in ("steady_roll_range_deg", "steady_pitch_range_deg"):
        lo, hi = m[key]
        assert -10.0 < lo <= hi < 10.0
    lo, hi = m["steady_vertical_range_mm"]
    assert -40.0 < lo <= hi < 40.0


def test_the_example_controller_stands_still() -> None:
    """``stand`` (docs/controllers.md) holds the robot up for 3 s: it does not walk,
    fall or sag more than a few millimetres."""
    cfg = ExperimentConfig(sim=SimParams(duration=3.0))
    cfg = cfg.replace(controller=cfg.controller.with_name("stand"))
    m = run(cfg, None, figures=False).metrics
    assert not m["fell"]
    assert abs(m["distance_m"]) < 1e-3
    lo, hi = m["vertical_range_mm"]
    assert -3.0 < lo <= hi < 3.0


def test_a_run_reports_its_start_up_apart_from_its_loop() -> None:
    import dataclasses

    from quadvmc.config import ExperimentConfig
    from quadvmc.experiments import run

    cfg = ExperimentConfig()
    res = run(cfg.replace(sim=dataclasses.replace(cfg.sim, duration=0.2)), None, figures=False)
    m = res.metrics
    assert 0 < m["startup_s"] < m["wall_s"] and 0 < m["loop_s"] < m["wall_s"]
    assert m["loop_real_time_factor"] > 0
