"""The command in the configuration (TOML [command], [[command.schedule]]) and the CLI."""

from __future__ import annotations

from pathlib import Path

import pytest

from quadvmc.cli import main
from quadvmc.config import ExperimentConfig
from quadvmc.errors import ParameterError
from quadvmc.gait import CommandSchedule, CommandStep

SCHEDULE_TOML = """
[gait]
name = "periodic"

[command]
vx = 0.2

[[command.schedule]]
t = 3.0
vx = 0.5
yaw_rate = 0.3

[[command.schedule]]
t = 6.0
vy = -0.2
gait = "walk"
"""


def test_no_command_writes_no_table() -> None:
    cfg = ExperimentConfig()
    assert cfg.command is None
    assert "command" not in cfg.to_toml()


def test_constant_command_round_trips(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text("[command]\nvx = 0.8\n")
    cfg = ExperimentConfig.from_toml(path)
    assert cfg.command == CommandSchedule(vx=0.8)
    assert cfg.make_gait().params.step_length == pytest.approx(0.4)  # the trot, S = vx T_m
    again = tmp_path / "again.toml"
    again.write_text(cfg.to_toml())
    assert ExperimentConfig.from_toml(again) == cfg


def test_schedule_round_trips(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(SCHEDULE_TOML)
    cfg = ExperimentConfig.from_toml(path)
    assert cfg.command is not None
    assert cfg.command.schedule == (
        CommandStep(3.0, vx=0.5, yaw_rate=0.3),
        CommandStep(6.0, vy=-0.2, gait="walk"),
    )
    text = cfg.to_toml()
    assert "[[command.schedule]]" in text
    again = tmp_path / "again.toml"
    again.write_text(text)
    assert ExperimentConfig.from_toml(again) == cfg


@pytest.mark.parametrize(
    ("toml", "field", "value"),
    [
        ("[command]\nvx = 'fast'\n", "command.vx", "fast"),
        ("[command]\nspeed = 1.0\n", "command.speed", 1.0),
        ("[[command.schedule]]\nt = 1.0\n[[command.schedule]]\nt = 0.5\n",
         "command.schedule[1].t", 0.5),
        ("[[command.schedule]]\nt = 1.0\ngait = 'gallopp'\n", "command.schedule[0].gait",
         "gallopp"),
        ("[[command.schedule]]\nvx = 1.0\n", "command.schedule[0].t", None),
        ("[[command.schedule]]\nt = 1.0\nvy = nan\n", "command.schedule[0].vy", None),
    ],
)  # fmt: skip
def test_bad_commands_name_the_field(tmp_path: Path, toml: str, field: str, value: object) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[gait]\nname = 'periodic'\n" + toml)
    with pytest.raises(ParameterError) as err:
        ExperimentConfig.from_toml(path)
    assert err.value.field == field
    if value is not None:
        assert err.value.value == value


def test_trot_refuses_a_lateral_command() -> None:
    with pytest.raises(ParameterError) as err:
        ExperimentConfig(command=CommandSchedule(vx=0.5, vy=0.1))
    assert err.value.field == "command.vy"


@pytest.mark.parametrize(
    ("arg", "message"),
    [
        ("vx=abc", "quadvmc: error: command.vx = 'abc': expected a number"),
        ("speed=1", "quadvmc: error: --command = 'speed=1'"),
        ("vx=0.5,yaw_rate=0.3", "quadvmc: error: command.yaw_rate = 0.3"),
    ],
)
def test_cli_command_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], arg: str, message: str
) -> None:
    code = main(["simulate", "--command", arg, "--duration", "0.1", "--out", str(tmp_path / "r")])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
