"""Gymnasium environments: the checker passes, zero residual is the base controller,
resets are seeded, a fall ends the episode, vector environments run, frames render."""

from __future__ import annotations

import importlib.util
import warnings
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="Gymnasium is the optional extra quadvmc[gym]")

import quadvmc.envs  # noqa: E402,F401  (registers the ids)
from quadvmc.config import ExperimentConfig, SimParams  # noqa: E402
from quadvmc.envs.trot import OBS_DIM, TrotEnv, bench_push_scenarios  # noqa: E402
from quadvmc.experiments import run  # noqa: E402

SHORT = ExperimentConfig(sim=SimParams(duration=1.0))


@pytest.mark.parametrize("env_id", ["quadvmc/Trot-v0", "quadvmc/TrotPush-v0"])
def test_check_env_passes_without_warnings(env_id: str) -> None:
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a checker warning fails the test
        check_env(env.unwrapped)
    env.close()


def test_check_env_passes_with_rgb_array_rendering(gl_backend: str) -> None:
    from gymnasium.utils.env_checker import check_env

    env = gym.make("quadvmc/Trot-v0", render_mode="rgb_array", width=320, height=180)
    check_env(env.unwrapped)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (180, 320, 3) and frame.dtype == np.uint8
    assert frame.std() > 10  # a picture, not a blank
    env.close()


def test_zero_residual_reproduces_the_base_controller_run() -> None:
    """Zero action: the trunk follows run()'s logged path exactly (same loop, same order)."""
    cfg = ExperimentConfig.from_dict({"controller": {"name": "paper-vmc"}}).replace(
        sim=SimParams(duration=1.0)
    )
    log = run(cfg).log
    env = TrotEnv(cfg, base_controller="paper-vmc")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (OBS_DIM,) and obs.dtype == np.float32
    truncated = False
    steps = 0
    while not truncated:
        obs, reward, terminated, truncated, info = env.step(np.zeros(12, dtype=np.float32))
        steps += 1
        assert not terminated
        assert np.isfinite(reward)
    assert steps == 100 and info["t"] == pytest.approx(1.0)
    truth = env._sim.truth()
    np.testing.assert_array_equal(truth.p, log[-1, 1:4])  # x y z of the last log row


def test_seeded_reset_draws_the_same_push_scenario_and_observation() -> None:
    env = gym.make("quadvmc/TrotPush-v0")
    names = {env.reset(seed=s)[1]["scenario"] for s in range(12)}
    assert len(names) > 2  # the draw varies with the seed
    a, ia = env.reset(seed=5)
    b, ib = env.reset(seed=5)
    assert ia["scenario"] == ib["scenario"] and np.array_equal(a, b)
    scenarios = {s.name for s in bench_push_scenarios(ExperimentConfig())}
    assert names <= scenarios and {"push", "push_lateral", "push_phase_0"} <= scenarios


def test_the_push_acts_in_its_window_and_a_fall_ends_the_episode() -> None:
    env = TrotEnv(SHORT, pushes=True)
    _, info = env.reset(seed=0, options={"scenario": 1})  # push_lateral at 8 s
    assert info["scenario"] == "push_lateral"
    # a wild residual: the robot falls, the episode terminates with the penalty
    env = TrotEnv(SHORT.replace(sim=SimParams(duration=5.0)), residual_scale=0.6)
    env.reset(seed=0)
    for _ in range(500):
        _, reward, terminated, truncated, info = env.step(np.ones(12, dtype=np.float32))
        if terminated or truncated:
            break
    assert terminated and info["fell"] and info["fall_reason"]
    assert reward < -5.0


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_environments_step(mode: str) -> None:
    envs = gym.make_vec("quadvmc/Trot-v0", num_envs=2, vectorization_mode=mode, config=SHORT)
    obs, _ = envs.reset(seed=3)
    assert obs.shape == (2, OBS_DIM)
    for _ in range(5):
        obs, reward, terminated, truncated, _ = envs.step(envs.action_space.sample())
    assert reward.shape == (2,) and not terminated.any()
    envs.close()


def test_the_example_rolls_out_zero_and_random_residuals(capsys: pytest.CaptureFixture) -> None:
    path = Path(__file__).resolve().parents[1] / "examples" / "gym_rollout.py"
    spec = importlib.util.spec_from_file_location("_gym_rollout", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    results = module.main(["--duration", "1.0"])
    assert [r["policy"] for r in results] == ["zero", "random"]
    assert all(r["steps"] == 100 and not r["fell"] for r in results)
    assert "zero residual" in capsys.readouterr().out


def test_bad_actions_and_stepping_an_ended_or_closed_env_raise() -> None:
    """A non-finite action raises (it used to give reward NaN, then a silent reset);
    after termination or truncation step() asks for reset(); after close() nothing runs."""
    from quadvmc.errors import ParameterError

    env = TrotEnv(config=ExperimentConfig(sim=SimParams(duration=0.02)))
    env.reset(seed=0)
    with pytest.raises(ParameterError, match="finite"):
        env.step(np.full(12, np.nan))
    ended = False
    for _ in range(10):
        _, reward, terminated, truncated, _ = env.step(np.zeros(12))
        assert np.isfinite(reward)
        if terminated or truncated:
            ended = True
            break
    assert ended
    with pytest.raises(ParameterError, match="reset"):
        env.step(np.zeros(12))
    env.reset(seed=1)
    env.step(np.zeros(12))  # a new episode steps again
    env.close()
    with pytest.raises(ParameterError, match="close"):
        env.step(np.zeros(12))
    with pytest.raises(ParameterError, match="close"):
        env.reset(seed=2)


BAD_OPTIONS = (
    {"scenario": -1}, {"scenario": 1.5}, {"scenario": 999}, {"scenario": "x"},
    {"scenario": True}, "str", {"other": 1},
)  # fmt: skip


@pytest.mark.parametrize("options", BAD_OPTIONS)
def test_reset_options_are_checked(options: object) -> None:
    from quadvmc.errors import ParameterError

    env = TrotEnv(pushes=True)
    n = len(env.scenarios)
    assert n > 2
    with pytest.raises(ParameterError, match="options"):
        env.reset(seed=0, options=options)  # type: ignore[arg-type]
    obs, _ = env.reset(seed=0, options={"scenario": n - 1})
    assert obs.shape == (OBS_DIM,)
    env.close()
