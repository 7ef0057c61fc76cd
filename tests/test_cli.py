"""The command line: exit codes, messages, and the files it writes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from quadvmc import cli
from quadvmc.config import ExperimentConfig
from quadvmc.model.params import LEG_NAMES, paper_robot
from quadvmc.model.quadruped import Quadruped
from quadvmc.outputs.logs import read_csv


def test_info_prints_parameters_and_standing_torques(capsys: pytest.CaptureFixture) -> None:
    assert cli.main(["info"]) == 0
    out = capsys.readouterr().out
    robot = paper_robot()
    assert "1.100 x 0.400 x 0.200 m" in out  # 2a x 2b x 2h
    assert f"total {robot.total_mass:.1f} kg" in out
    assert "torques holding the weight" in out
    # the printed torques are the model's standing torques at the nominal stance
    quad = Quadruped(robot)
    stance = ExperimentConfig().gait.stance_height
    tau = quad.standing_torques(quad.ik(quad.nominal_feet(stance)))
    lines = out.splitlines()
    start = next(i for i, line in enumerate(lines) if "torques holding" in line)
    rows = {ln.split()[0]: ln.split()[1:] for ln in lines[start + 2 : start + 6]}
    assert list(rows) == list(LEG_NAMES)
    for i, leg in enumerate(LEG_NAMES):
        assert [float(v) for v in rows[leg]] == pytest.approx(tau[i], abs=0.006)
    assert np.abs(tau).max() > 10.0  # they hold real weight


def test_info_reads_a_config(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "c.toml"
    path.write_text("[robot]\na = 0.5\n")
    assert cli.main(["info", "--config", str(path)]) == 0
    assert "1.000 x 0.400 x 0.200 m" in capsys.readouterr().out


def test_simulate_writes_a_run_and_refuses_to_overwrite_it(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "run"
    args = ["simulate", "--duration", "1.0", "--controller", "none", "--seed", "4"]
    assert cli.main([*args, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert str(out) in printed and "roll_range_deg" in printed
    assert {"config.toml", "log.csv", "metrics.json"} <= {p.name for p in out.iterdir()}
    cfg = ExperimentConfig.from_toml(out / "config.toml")
    assert cfg.sim.duration == 1.0 and cfg.controller.name == "none" and cfg.seed == 4
    assert read_csv(out / "log.csv")["time"][-1] == pytest.approx(1.0)
    assert json.loads((out / "metrics.json").read_text())["fell"] is False
    before = (out / "log.csv").read_bytes()

    assert cli.main([*args, "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert str(out) in captured.err and "--force" in captured.err
    assert "Traceback" not in captured.err + captured.out
    assert (out / "log.csv").read_bytes() == before


def test_simulate_with_force_overwrites(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["simulate", "--duration", "0.2", "--out", str(out)]
    assert cli.main([*args, "--controller", "none"]) == 0
    (out / "notes.txt").write_text("mine")  # a user's file beside the run
    assert cli.main([*args, "--force"]) == 0
    assert (out / "notes.txt").read_text() == "mine"  # --force removes only quadvmc's files
    # without --controller the configuration's controller runs (the default: none)
    assert ExperimentConfig.from_toml(out / "config.toml").controller.name == "none"


def test_simulate_reports_an_unknown_config_field(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    path = tmp_path / "c.toml"
    path.write_text("[gait]\nstep_lenght = 0.3\n")
    out = tmp_path / "run"
    assert cli.main(["simulate", "--config", str(path), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert "gait.step_lenght" in captured.err
    assert "Traceback" not in captured.err
    assert not out.exists()  # nothing was simulated


def test_a_missing_config_file_is_reported(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    missing = tmp_path / "none.toml"
    assert cli.main(["info", "--config", str(missing)]) == 2
    assert str(missing) in capsys.readouterr().err


@pytest.mark.parametrize("push", ["garbage", "100", "a@b", "100@5@6"])
def test_simulate_rejects_a_malformed_push(
    tmp_path: Path, capsys: pytest.CaptureFixture, push: str
) -> None:
    out = tmp_path / "run"
    assert cli.main(["simulate", "--push", push, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--push" in err and repr(push) in err
    assert not out.exists()


def test_simulate_applies_a_push(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert cli.main(["simulate", "--duration", "0.6", "--push", "60@0.3", "--out", str(out)]) == 0
    push = json.loads((out / "metrics.json").read_text())["push"]
    assert push["force_N"] == 60.0 and push["start_s"] == 0.3
    assert push["impulse_Ns"] == pytest.approx(60.0 * push["duration_s"])


def test_bad_arguments_exit_through_argparse(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["simulate", "--controller", "mpc"])
    assert exc.value.code == 2
    assert "mpc" in capsys.readouterr().err
