"""The trot as a Gymnasium environment: a residual policy on top of a base controller.

One environment step holds an action for ``action_period`` (default 10 ms, ten
control ticks). Each control tick runs exactly as :func:`quadvmc.experiments.run`
does: the base controller (default ``paper-vmc``) turns the sensor readings into
joint servo set-points, the action adds its residual to the joint targets, and
MuJoCo advances one control period.

Observation (float32, :data:`OBS_DIM` = 37), only what the robot's own sensors
give plus the plan: IMU quaternion [w, x, y, z] (4), gyro [rad/s] (3),
accelerometer [m/s^2] (3), joint angles [rad] (12) and velocities [rad/s] (12) in
LEG_NAMES x JOINT_NAMES order, sin and cos of 2 pi (gait phase) (2), and the
commanded (planned) forward body velocity [m/s] (1); each clipped into
:data:`OBS_HIGH` (bounds far beyond a walking robot's readings).

Action (float32, 12, in [-1, 1]): residual joint targets, ``residual_scale`` [rad]
per unit, added to the base controller's q_des; zero is the base controller alone.

Reward per step (:class:`RewardWeights`, ground truth of the simulation, in the
heading frame)::

    r = alive - velocity ((v_x - v_cmd)^2 + v_y^2) - attitude (roll^2 + pitch^2)
        - height (z - z_des)^2 - action |a|^2   (- fall, once, on a fall)

Termination: a fall (trunk below ``sim.fall_height``, roll or pitch beyond
``sim.fall_tilt_deg``) or a diverged simulation. Truncation: the episode's
duration is reached (``sim.duration``; a push scenario's own duration).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from quadvmc.config import ExperimentConfig
from quadvmc.controllers import control_tick, controller_estimator
from quadvmc.errors import ParameterError, SimulationError, check_positive
from quadvmc.estimation import Observation
from quadvmc.experiments.reproduce import PushScenario, bench_push_scenarios
from quadvmc.experiments.scenarios import (
    build_controller,
    start_pose,
)
from quadvmc.gait import GaitSchedule
from quadvmc.interface import Controller
from quadvmc.sim.env import MujocoSim

__all__ = ["OBS_DIM", "PushScenario", "RewardWeights", "TrotEnv", "bench_push_scenarios"]

OBS_DIM = 4 + 3 + 3 + 12 + 12 + 2 + 1
"""Length of the observation vector."""

GYRO_BOUND = 100.0  # [rad/s]
ACC_BOUND = 1000.0  # [m/s^2]
JOINT_BOUND = 2.0 * math.pi  # [rad]
JOINT_VEL_BOUND = 200.0  # [rad/s]
VEL_CMD_BOUND = 10.0  # [m/s]
OBS_HIGH = np.array(
    [1.0] * 4
    + [GYRO_BOUND] * 3
    + [ACC_BOUND] * 3
    + [JOINT_BOUND] * 12
    + [JOINT_VEL_BOUND] * 12
    + [1.0, 1.0, VEL_CMD_BOUND],
    dtype=np.float32,
)
"""Observation bounds (symmetric); readings beyond them are clipped."""


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (see the module docstring).

    Attributes:
        alive: Reward per step for not having fallen [1].
        velocity: Weight of the squared velocity error [1/(m/s)^2].
        attitude: Weight of roll^2 + pitch^2 [1/rad^2].
        height: Weight of the squared CoM height error [1/m^2].
        action: Weight of the squared action norm [1].
        fall: Penalty, once, when the episode ends by a fall [1].
    """

    alive: float = 1.0
    velocity: float = 1.0
    attitude: float = 5.0
    height: float = 50.0
    action: float = 0.01
    fall: float = 10.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if not getattr(self, f.name) >= 0.0:
                raise ParameterError(f"reward.{f.name}", getattr(self, f.name), "expected >= 0")


class TrotEnv(gym.Env[np.ndarray, np.ndarray]):
    """quadvmc's trot with a residual joint-target policy (see the module docstring).

    Args:
        config: Robot, gait, controller settings, simulation (default: the paper's set-up).
        base_controller: Name of the base controller ("none" or "paper-vmc").
        pushes: Draw one of the bench's push scenarios at every reset.
        scenarios: Push scenarios to draw from instead (overrides ``pushes``).
        residual_scale: Joint target change per unit of action [rad].
        action_period: Time an action is held [s] (a multiple of the control period).
        reward: Reward weights.
        render_mode: None or "rgb_array".
        width: Rendered frame width [px].
        height: Rendered frame height [px].
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(
        self,
        config: ExperimentConfig | None = None,
        *,
        base_controller: str = "paper-vmc",
        pushes: bool = False,
        scenarios: tuple[PushScenario, ...] | None = None,
        residual_scale: float = 0.1,
        action_period: float = 0.01,
        reward: RewardWeights | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 360,
    ) -> None:
        base = config if config is not None else ExperimentConfig()
        check_positive("residual_scale", residual_scale)
        check_positive("action_period", action_period)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ParameterError("render_mode", render_mode, "expected None or 'rgb_array'")
        self.config = base.replace(push=None)
        self.base_controller = base_controller
        if scenarios is None:
            scenarios = bench_push_scenarios(self.config) if pushes else ()
        self.scenarios = tuple(scenarios)
        self.residual_scale = float(residual_scale)
        self.reward_weights = reward if reward is not None else RewardWeights()
        self.render_mode = render_mode
        self._size = (int(width), int(height))
        sim_p = self.config.sim
        self._sim = MujocoSim(
            self.config.robot, sim_p.mjcf, sim_p.noise, self.config.seed, sim_p.control_period
        )
        ticks = action_period / sim_p.control_period
        if abs(ticks - round(ticks)) > 1e-9 or round(ticks) < 1:
            raise ParameterError(
                "action_period", action_period, f"must be a multiple of {sim_p.control_period}"
            )
        self._ticks = int(round(ticks))
        self.dt = self._ticks * sim_p.control_period
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.dt}
        self._plan = self.config.make_gait()
        self._schedule = GaitSchedule()
        self._q0, self._z0 = start_pose(self.config)
        self._fall_tilt = math.radians(sim_p.fall_tilt_deg)
        self.action_space = spaces.Box(-1.0, 1.0, (12,), dtype=np.float32)
        self.observation_space = spaces.Box(-OBS_HIGH, OBS_HIGH, dtype=np.float32)
        self._ctrl = self._new_controller()
        self._estimator = controller_estimator(
            self._ctrl, self.config.robot, self.config.controller
        )
        self._scenario: PushScenario | None = None
        self._duration = sim_p.duration
        self._f_push = np.zeros(3)
        self._obs: Observation | None = None
        self._ended = False  # the episode terminated or was truncated: reset() next
        self._closed = False
        self._renderer: Any = None

    # ------------------------------------------------------------------ episode

    def _new_controller(self) -> Controller:
        return build_controller(self.config, self.base_controller)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode: the robot standing, at rest; a push scenario drawn if any.

        Args:
            seed: Seeds the scenario draw and the sensor noise.
            options: ``{"scenario": k}`` picks scenario k instead of drawing one.
        """
        if self._closed:
            raise ParameterError("env", "closed", "make a new environment after close()")
        k = _scenario_option(options, len(self.scenarios))
        super().reset(seed=seed)
        rng = self.np_random
        self._scenario = None
        self._duration = self.config.sim.duration
        if self.scenarios:
            if k is None:
                k = int(rng.integers(len(self.scenarios)))
            self._scenario = self.scenarios[k]
            self._duration = self._scenario.duration
        self._f_push = np.zeros(3)
        if self._scenario is not None:
            p = self._scenario.push
            ang = math.radians(float(p.direction_deg or 0.0))
            self._f_push = p.force * np.array((math.cos(ang), math.sin(ang), 0.0))
        self._sim.rng = np.random.default_rng(int(rng.integers(2**63)))
        self._ctrl = self._new_controller()
        self._estimator = controller_estimator(
            self._ctrl, self.config.robot, self.config.controller
        )
        self._obs = self._sim.reset(self._q0, self._z0)
        p0 = np.array([0.0, 0.0, self._z0])
        if self._estimator is not None:
            self._estimator.reset(p0)
        self._ctrl.reset(p0)
        self._ended = False
        return self._observation(self._obs), self._info(False, None)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold the action for one action period; see the module docstring."""
        if self._closed:
            raise ParameterError("env", "closed", "make a new environment after close()")
        if self._obs is None:
            raise ParameterError("env", "not reset", "call reset() before step()")
        if self._ended:
            raise ParameterError(
                "env", "episode ended", "the episode terminated or was truncated: call reset()"
            )
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (12,):
            raise ParameterError("action", a.shape, "expected 12 values")
        if not np.all(np.isfinite(a)):
            raise ParameterError("action", a.tolist(), "expected finite values")
        a = np.clip(a, -1.0, 1.0)  # the action space's bounds (documented)
        residual = self.residual_scale * a.reshape(4, 3)
        sim, ctrl = self._sim, self._ctrl
        fall_reason: str | None = None
        for _ in range(self._ticks):
            t = sim.time
            sim.set_external_wrench(self._f_push if self._pushing(t) else np.zeros(3))
            cmd = control_tick(self._estimator, ctrl, self._obs)
            try:
                self._obs = sim.step(dataclasses.replace(cmd, q_des=cmd.q_des + residual))
            except SimulationError as exc:
                fall_reason = f"divergence: {exc}"
                break
            fall_reason = self._fall_reason()
            if fall_reason is not None:
                break
        obs = self._obs
        assert obs is not None and obs.truth is not None
        w = self.reward_weights
        roll, pitch, yaw = obs.truth.rpy
        cy, sy = math.cos(yaw), math.sin(yaw)
        vx, vy, _ = obs.truth.v.tolist()
        v_cmd = float(self._plan.schedule_into(obs.t, self._schedule).body_ref[1, 0])
        err_v = (cy * vx + sy * vy - v_cmd) ** 2 + (-sy * vx + cy * vy) ** 2
        err_z = (float(obs.truth.p[2]) - self._z0) ** 2
        reward = (
            w.alive
            - w.velocity * err_v
            - w.attitude * (roll**2 + pitch**2)
            - w.height * err_z
            - w.action * float(a @ a)
        )
        terminated = fall_reason is not None
        if terminated:
            reward -= w.fall
        truncated = not terminated and sim.time >= self._duration - 1e-9
        self._ended = terminated or truncated
        info = self._info(terminated, fall_reason)
        return self._observation(obs), float(reward), terminated, truncated, info

    def _pushing(self, t: float) -> bool:
        s = self._scenario
        return s is not None and s.push.start <= t < s.push.start + s.push.duration

    def _fall_reason(self) -> str | None:
        truth = self._sim.truth()
        sim_p = self.config.sim
        roll, pitch, _ = truth.rpy
        if truth.p[2] < sim_p.fall_height:
            return f"trunk height {truth.p[2]:.4f} m below {sim_p.fall_height:.4f} m"
        if abs(roll) > self._fall_tilt or abs(pitch) > self._fall_tilt:
            return f"tilt beyond {sim_p.fall_tilt_deg} deg"
        return None

    def _observation(self, obs: Observation) -> np.ndarray:
        sched = self._plan.schedule_into(obs.t, self._schedule)
        phi = 2.0 * math.pi * float(sched.clock[1])
        vec = np.concatenate(
            (
                obs.quat,
                obs.gyro,
                obs.acc,
                obs.q.reshape(-1),
                obs.qd.reshape(-1),
                (math.sin(phi), math.cos(phi), float(sched.body_ref[1, 0])),
            )
        ).astype(np.float32)
        return np.clip(vec, -OBS_HIGH, OBS_HIGH)

    def _info(self, fell: bool, reason: str | None) -> dict[str, Any]:
        return {
            "t": self._sim.time,
            "scenario": self._scenario.name if self._scenario is not None else None,
            "push_N": self._sim.external_force.tolist(),
            "fell": fell,
            "fall_reason": reason,
        }

    # ------------------------------------------------------------------ rendering

    def render(self) -> np.ndarray | None:
        """The current frame (height, width, 3) uint8 in ``rgb_array`` mode, else None."""
        if self.render_mode != "rgb_array":
            return None
        from quadvmc.viz.render import SceneMarks, SimFrames, VideoOptions, overlay_text

        sim = self._sim
        if self._renderer is None:
            w, h = self._size
            self._renderer = SimFrames(sim, VideoOptions(width=w, height=h))
        t = sim.time
        contact = sim.contacts()
        f = sim.external_force
        text = overlay_text(
            t,
            float(self._plan.schedule_into(t, self._schedule).clock[1]),
            self.base_controller,
            contact,
            float(np.linalg.norm(f)),
        )
        frame: np.ndarray = self._renderer.render(SceneMarks(t, f.copy(), contact, text))
        return frame

    def close(self) -> None:
        """Free the renderer and the simulator; the environment cannot be used after."""
        self._closed = True
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._sim.close()


def _scenario_option(options: object, n: int) -> int | None:
    """``reset``'s ``options["scenario"]``: None to draw one, else an index 0 <= k < n."""
    if options is None:
        return None
    if not isinstance(options, dict):
        raise ParameterError("options", options, "expected a dict such as {'scenario': 0}")
    unknown = sorted(set(options) - {"scenario"})
    if unknown:
        raise ParameterError(f"options.{unknown[0]}", options[unknown[0]], "unknown option")
    k = options.get("scenario")
    if k is None:
        return None
    if isinstance(k, bool) or not isinstance(k, int | np.integer):
        raise ParameterError("options.scenario", k, f"expected an integer 0 ... {n - 1}")
    if n == 0:
        raise ParameterError("options.scenario", k, "this environment has no push scenarios")
    if not 0 <= int(k) < n:
        raise ParameterError("options.scenario", k, f"expected an integer 0 ... {n - 1}")
    return int(k)
