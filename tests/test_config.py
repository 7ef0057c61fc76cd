"""Experiment configuration: TOML round trip, and errors that name the dotted field."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import pytest

from quadvmc.config import ExperimentConfig, PushParams, SimParams, default_gait
from quadvmc.controllers import ControllerConfig
from quadvmc.controllers.balance import BalanceParams, BodyGains
from quadvmc.controllers.paper_vmc import PaperVmcParams, VmcGains
from quadvmc.errors import ParameterError
from quadvmc.estimation import EstimatorParams
from quadvmc.gait import GaitParams
from quadvmc.model.params import small_robot
from quadvmc.sim.env import SensorNoise
from quadvmc.sim.mjcf import MjcfOptions


def load(tmp_path: Path, text: str) -> ExperimentConfig:
    path = tmp_path / "config.toml"
    path.write_text(text)
    return ExperimentConfig.from_toml(path)


def field_error(tmp_path: Path, text: str) -> ParameterError:
    with pytest.raises(ParameterError) as exc:
        load(tmp_path, text)
    return exc.value


def test_default_config_round_trips(tmp_path: Path) -> None:
    cfg = ExperimentConfig()
    assert load(tmp_path, cfg.to_toml()) == cfg


def test_changed_config_round_trips(tmp_path: Path) -> None:
    cfg = ExperimentConfig(
        robot=small_robot().replace(knee_sign=(1, -1, 1, -1)),
        gait=GaitParams(step_length=0.1, stance_height=0.3, stand_time=0.5, ramp_time=2.0),
        controller=ControllerConfig(
            name="paper-vmc",
            state_source="ground-truth",
            estimator=EstimatorParams(velocity_time_constant=0.2, stance_window=(0.1, 0.9)),
            settings={
                "paper-vmc": PaperVmcParams(
                    gains=VmcGains(
                        kd_x=100.0, kd_y=200.0, kp_z=3000.0, kd_z=400.0, max_force=250.0
                    ),
                    foot_frame="measured-attitude",
                    desired_speed="planned",
                ),
                "balance": BalanceParams(gains=BodyGains(kp_rp=500.0), use_qp=False),
            },
        ),
        sim=SimParams(
            duration=3.5,
            control_period=0.002,
            log_period=0.02,
            mjcf=MjcfOptions(friction=0.8, solref=(0.01, 0.9), trunk_height=0.5),
            noise=SensorNoise(gyro=0.01, joint_pos=0.001),
        ),
        push=PushParams(force=150.0, start=2.0, duration=0.1, direction_deg=45.0),
        seed=42,
    )
    back = load(tmp_path, cfg.to_toml())
    assert back == cfg
    assert back.to_toml() == cfg.to_toml()


def test_push_without_direction_round_trips(tmp_path: Path) -> None:
    cfg = ExperimentConfig(push=PushParams(direction_deg=None), seed=3)
    back = load(tmp_path, cfg.to_toml())
    assert back.push is not None and back.push.direction_deg is None
    assert back == cfg


def test_toml_text_is_valid_toml_with_the_values(tmp_path: Path) -> None:
    cfg = ExperimentConfig(seed=5)
    data = tomllib.loads(cfg.to_toml())
    assert data["seed"] == 5
    assert data["gait"]["step_length"] == cfg.gait.step_length
    assert data["sim"]["mjcf"]["timestep"] == cfg.sim.mjcf.timestep
    assert "push" not in data  # None is left out


def test_fields_not_given_keep_their_defaults(tmp_path: Path) -> None:
    cfg = load(tmp_path, "seed = 9\n[sim]\nduration = 4.0\n[sim.noise]\ngyro = 0.01\n")
    assert cfg.seed == 9
    assert cfg.sim == SimParams(duration=4.0, noise=SensorNoise(gyro=0.01))
    assert cfg.robot == ExperimentConfig().robot
    assert cfg.gait == ExperimentConfig().gait
    assert cfg.controller == ControllerConfig()
    assert cfg.push is None


def test_a_partial_gait_table_keeps_the_experiment_defaults(tmp_path: Path) -> None:
    cfg = load(tmp_path, "[gait]\nstep_length = 0.2\n")
    assert cfg.gait == dataclasses.replace(default_gait(), step_length=0.2)


def test_a_partial_link_table_keeps_the_other_link_fields(tmp_path: Path) -> None:
    cfg = load(tmp_path, "[robot.trunk]\nmass = 50.0\n")
    assert cfg.robot.trunk.mass == 50.0
    assert cfg.robot.trunk.inertia == ExperimentConfig().robot.trunk.inertia


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("[gait]\nstep_lenght = 0.3\n", "gait.step_lenght"),
        ("sede = 1\n", "sede"),
        ("[sim.mjcf]\ntime_step = 0.001\n", "sim.mjcf.time_step"),
        ("[controller.paper-vmc.gains]\nkdx = 1.0\n", "controller.paper-vmc.gains.kdx"),
        ("[robot]\nlength = 1.0\n", "robot.length"),
        ("[robot.trunk]\nmas = 1.0\n", "robot.trunk.mas"),
        ("[simulation]\nduration = 1.0\n", "simulation"),
    ],
)
def test_unknown_field_is_named(tmp_path: Path, text: str, field: str) -> None:
    err = field_error(tmp_path, text)
    assert err.field == field
    assert field in str(err)
    assert "unknown" in str(err)


@pytest.mark.parametrize(
    ("text", "field", "value"),
    [
        ("[gait]\nstep_length = -1\n", "gait.step_length", -1),
        ("[gait]\nstep_length = 'long'\n", "gait.step_length", "long"),
        ("[sim]\ncontrol_period = 0.0015\n", "sim.control_period", 0.0015),
        ("[sim]\nlog_period = 0.0025\n", "sim.log_period", 0.0025),
        ("[sim.mjcf]\ntimestep = -0.001\n", "sim.mjcf.timestep", -0.001),
        ("[robot]\nl2 = 0\n", "robot.l2", 0),
        ("[controller]\nfoot_frame = 'hip'\n", "controller.foot_frame", "hip"),
        ("[push]\nforce = -100.0\n", "push.force", -100.0),
        ("seed = -1\n", "seed", -1),
    ],
)
def test_bad_value_names_the_dotted_field_and_the_value(
    tmp_path: Path, text: str, field: str, value: object
) -> None:
    err = field_error(tmp_path, text)
    assert err.field == field
    assert err.value == value
    assert field in str(err) and repr(value) in str(err)


@pytest.mark.parametrize(
    ("text", "field", "value"),
    [
        ("[controller]\nname = 'foo'\n", "controller.name", "foo"),
        ("[controller.paper-vmc.gains]\nkd_x = -1.0\n", "controller.paper-vmc.gains.kd_x", -1.0),
        ("[sim.noise]\ngyro = -1.0\n", "sim.noise.gyro", -1.0),
        ("[controller.estimator]\ngravity = -1.0\n", "controller.estimator.gravity", -1.0),
    ],
)
def test_bad_value_in_a_nested_section_names_the_full_path(
    tmp_path: Path, text: str, field: str, value: object
) -> None:
    err = field_error(tmp_path, text)
    assert err.field == field
    assert err.value == value


def test_bad_controller_name_names_the_value(tmp_path: Path) -> None:
    err = field_error(tmp_path, "[controller]\nname = 'foo'\n")
    assert "'foo'" in str(err)
    assert "controller" in err.field


def test_missing_file_is_a_parameter_error(tmp_path: Path) -> None:
    missing = tmp_path / "nope.toml"
    with pytest.raises(ParameterError) as exc:
        ExperimentConfig.from_toml(missing)
    assert exc.value.field == "config"
    assert str(missing) in str(exc.value) and "not found" in str(exc.value)


def test_invalid_toml_is_a_parameter_error(tmp_path: Path) -> None:
    err = field_error(tmp_path, "[gait\nstep_length = = 1\n")
    assert err.field == "config"
    assert "TOML" in str(err)


def test_a_section_that_is_not_a_table_is_refused(tmp_path: Path) -> None:
    err = field_error(tmp_path, "gait = 3\n")
    assert err.field == "gait"


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"duration": 0.0}, "sim.duration"),
        ({"fall_height": -0.1}, "sim.fall_height"),
        ({"metrics_start": -1.0}, "sim.metrics_start"),
        ({"control_period": 0.0005}, "sim.control_period"),
    ],
)
def test_sim_params_validate(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError) as exc:
        SimParams(**kwargs)
    assert exc.value.field == field


def test_push_impulse_and_validation() -> None:
    assert PushParams(force=100.0, duration=0.2).impulse == pytest.approx(20.0)
    with pytest.raises(ParameterError) as exc:
        PushParams(duration=0.0)
    assert exc.value.field == "push.duration"


def test_a_gait_the_robot_cannot_reach_is_refused_before_any_run(tmp_path: Path) -> None:
    """A 2 m step puts the feet out of the legs' reach: the config itself is refused."""
    err = field_error(tmp_path, "[gait]\nstep_length = 2.0\n")
    assert err.field.startswith("gait.")
    assert "reach" in str(err)
    # the same gait on a robot with long enough legs is accepted
    cfg = load(tmp_path, "[gait]\nstep_length = 0.4\n[robot]\nl2 = 0.5\nl3 = 0.5\n")
    assert cfg.gait.step_length == 0.4


def test_gait_table_names_a_registered_gait_and_reloads_the_same(tmp_path: Path) -> None:
    from quadvmc.gait import GaitParams, PeriodicParams

    cfg = ExperimentConfig.from_dict({"gait": {"name": "walk", "duty": 0.7}})
    assert cfg.gait_name == "walk"
    assert isinstance(cfg.gait, PeriodicParams) and cfg.gait.duty == 0.7
    assert cfg.gait.cycle_time == 1.2  # the walk's registered default, not the trot's
    path = tmp_path / "c.toml"
    path.write_text(cfg.to_toml())
    assert 'name = "walk"' in path.read_text()
    assert ExperimentConfig.from_toml(path) == cfg
    default = ExperimentConfig.from_dict({"gait": {"step_length": 0.2}})
    assert default.gait_name == "trot" and isinstance(default.gait, GaitParams)
    assert ExperimentConfig().to_dict()["gait"]["name"] == "trot"


def test_gait_table_errors_name_the_field() -> None:
    with pytest.raises(ParameterError) as err:
        ExperimentConfig.from_dict({"gait": {"name": "gallop-x"}})
    assert err.value.field == "gait.name"
    with pytest.raises(ParameterError) as err:
        ExperimentConfig.from_dict({"gait": {"name": "walk", "step_length": 0.2}})
    assert err.value.field == "gait.step_length"
    with pytest.raises(ParameterError):
        ExperimentConfig.from_dict({"gait_name": "walk"})
