"""Scenarios as data: what happens to the robot in one episode, registered by kind.

A scenario is a small frozen dataclass (:class:`Scenario`) with its parameters [SI
units], a seeded :meth:`~Scenario.draw` and two ways to act: :meth:`~Scenario.configure`
(the episode's :class:`~quadvmc.config.ExperimentConfig`: the push, the duration,
the model's terrain or friction patch, the sensor noise) and
:meth:`~Scenario.disturbances` (run-time hooks, :mod:`quadvmc.sim.disturbance`: a
payload, sensor latency, weakened actuators). :func:`run_scenario` runs one; the
paper's experiments (:func:`quadvmc.experiments.experiment_configs`) and the bench
(:mod:`quadvmc.experiments.bench`) build their runs from the same kinds.

Kinds (:func:`scenario_kinds`): ``trot``, ``push``, ``payload``, ``friction_patch``,
``slope``, ``step``, ``rough``, ``sensors``, ``weak_actuators``. A new kind is a
dataclass and one :func:`register_scenario` call.

Timing: the steady trot starts at ``t_trot = stand_time + ramp_time`` (the ramp's
end); a disturbance at ``phase`` after ``cycles`` gait cycles starts at
``t_trot + (cycles + phase) * cycle_time``.

This module also holds what the viewer and the Gymnasium environment share with
:func:`quadvmc.experiments.run`: :func:`build_controller`, the one place outside
``run()`` that builds a controller, and the start pose.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from quadvmc.config import ExperimentConfig, PushParams
from quadvmc.errors import ParameterError, check_finite, check_nonnegative, check_positive
from quadvmc.experiments.runner import start_pose
from quadvmc.interface import Controller
from quadvmc.sim.disturbance import Disturbance, Payload, SensorLatency, WeakActuators
from quadvmc.sim.env import SensorNoise
from quadvmc.sim.ground import FrictionPatch, TerrainParams

__all__ = [
    "REALISTIC_NOISE",
    "Composite",
    "FrictionPatchCase",
    "PayloadCase",
    "PushCase",
    "RoughCase",
    "Scenario",
    "SensorsCase",
    "SlopeCase",
    "StepCase",
    "TrotCase",
    "WeakActuatorsCase",
    "build_controller",
    "make_scenario",
    "register_scenario",
    "run_scenario",
    "scenario_kinds",
    "scenario_type",
    "start_pose",
    "trot_start",
]


def build_controller(config: ExperimentConfig, name: str | None = None) -> Controller:
    """A controller by name (None: the configuration's), as ``run()`` builds it.

    Raises:
        ParameterError: No controller of that name.
    """
    from quadvmc.controllers import make_controller

    chosen = name if name is not None else config.controller.name
    return make_controller(chosen, config.robot, config.make_gait(), config.controller)


# ------------------------------------------------------------------ the registry
REALISTIC_NOISE = SensorNoise(
    gyro=0.002,  # [rad/s]  MEMS gyro white noise at 1 kHz
    acc=0.02,  # [m/s^2]
    orientation=0.001,  # [rad] attitude filter output
    joint_pos=1e-4,  # [rad]  a 16-bit encoder
    joint_vel=0.005,  # [rad/s] differentiated encoder
)
"""Sensor noise of the repeated trot: the order of a good MEMS IMU and joint encoders."""


def trot_start(config: ExperimentConfig) -> float:
    """Time [s] the steady trot starts: the end of the ramp (stand + ramp)."""
    return config.gait.stand_time + config.gait.ramp_time


def _with_duration(config: ExperimentConfig, duration: float) -> ExperimentConfig:
    return config.replace(sim=dataclasses.replace(config.sim, duration=duration))


def _with_mjcf(config: ExperimentConfig, **changes: Any) -> ExperimentConfig:
    mjcf = dataclasses.replace(config.sim.mjcf, **changes)
    return config.replace(sim=dataclasses.replace(config.sim, mjcf=mjcf))


@dataclass(frozen=True)
class Scenario:
    """Base of the scenario kinds: no disturbance, the configuration as it is.

    Class attributes of a kind: ``kind`` (its registered name), ``ranges`` (field ->
    (low, high): :meth:`draw` takes it uniformly) and ``choices`` (field -> values:
    :meth:`draw` picks one).
    """

    kind: ClassVar[str] = ""
    ranges: ClassVar[Mapping[str, tuple[float, float]]] = {}
    choices: ClassVar[Mapping[str, tuple[Any, ...]]] = {}

    def configure(self, base: ExperimentConfig) -> ExperimentConfig:
        """The episode's configuration, from the base one."""
        return base

    def disturbances(self, config: ExperimentConfig) -> tuple[Disturbance, ...]:
        """Run-time disturbances of the episode (``config``: from :meth:`configure`)."""
        return ()

    def onset(self, config: ExperimentConfig) -> float:
        """When [s] the disturbance begins (the bench measures peaks from then on)."""
        return trot_start(config)

    def params(self) -> dict[str, Any]:
        """The parameters as plain data (the bench table's ``params`` column)."""
        return dataclasses.asdict(self)

    @classmethod
    def draw(cls, rng: np.random.Generator, fixed: Mapping[str, Any] | None = None) -> Scenario:
        """A seeded draw: ``ranges`` uniformly, ``choices`` one of, ``fixed`` as given
        (fields in sorted order, so a seed gives the same scenario on every machine)."""
        fixed = dict(fixed or {})
        values: dict[str, Any] = {}
        for name in sorted(set(cls.ranges) | set(cls.choices)):
            if name in fixed:
                continue
            if name in cls.ranges:
                lo, hi = cls.ranges[name]
                values[name] = float(rng.uniform(lo, hi))
            else:
                options = cls.choices[name]
                values[name] = options[int(rng.integers(len(options)))]
        return make_scenario(cls.kind, {**values, **fixed})


_SCENARIOS: dict[str, type[Scenario]] = {}


def register_scenario(cls: type[Scenario]) -> type[Scenario]:
    """Register a scenario kind under ``cls.kind`` (a class decorator)."""
    if not cls.kind or not dataclasses.is_dataclass(cls):
        raise ParameterError("scenario", cls, "expected a dataclass with a kind")
    if cls.kind in _SCENARIOS and _SCENARIOS[cls.kind] is not cls:
        raise ParameterError("scenario.kind", cls.kind, "a scenario of this kind is registered")
    _SCENARIOS[cls.kind] = cls
    return cls


def scenario_kinds() -> tuple[str, ...]:
    """The registered scenario kinds, in registration order."""
    return tuple(_SCENARIOS)


def scenario_type(kind: str) -> type[Scenario]:
    """The scenario class of a kind; ParameterError naming the known kinds otherwise."""
    try:
        return _SCENARIOS[kind]
    except (KeyError, TypeError):
        raise ParameterError("scenario.kind", kind, f"expected one of {scenario_kinds()}") from None


def make_scenario(kind: str, params: Mapping[str, Any] | None = None) -> Scenario:
    """A scenario of a registered kind; unknown fields and bad values raise ParameterError
    naming ``<kind>.<field>``."""
    cls = scenario_type(kind)
    params = dict(params or {})
    names = {f.name for f in dataclasses.fields(cls)}
    for key, value in params.items():
        if key not in names:
            raise ParameterError(
                f"{kind}.{key}", value, f"unknown field (known: {', '.join(sorted(names))})"
            )
    try:
        return cls(**params)
    except ParameterError as exc:
        name = exc.field if exc.field.startswith(f"{kind}.") else f"{kind}.{exc.field}"
        raise ParameterError(name, exc.value, exc.reason) from None
    except TypeError as exc:
        raise ParameterError(kind, params, f"bad value type: {exc}") from None


def run_scenario(
    scenario: Scenario, base: ExperimentConfig, out_dir: Any = None, **kwargs: Any
) -> Any:
    """Run one episode of ``scenario`` on ``base`` (:func:`quadvmc.experiments.run`)."""
    from quadvmc.experiments.runner import run

    config = scenario.configure(base)
    return run(config, out_dir, disturbances=scenario.disturbances(config), **kwargs)


def _check_phase(name: str, value: float) -> None:
    v = check_finite(name, value)
    if not 0.0 <= v < 1.0:
        raise ParameterError(name, value, "expected a gait phase in [0, 1)")


@dataclass(frozen=True)
class Composite(Scenario):
    """Scenarios applied one after another (configure in order, disturbances joined)."""

    parts: tuple[Scenario, ...] = ()

    def configure(self, base: ExperimentConfig) -> ExperimentConfig:
        for part in self.parts:
            base = part.configure(base)
        return base

    def disturbances(self, config: ExperimentConfig) -> tuple[Disturbance, ...]:
        return tuple(d for part in self.parts for d in part.disturbances(config))

    def onset(self, config: ExperimentConfig) -> float:
        return max(part.onset(config) for part in self.parts) if self.parts else 0.0


@register_scenario
@dataclass(frozen=True)
class TrotCase(Scenario):
    """The trot, optionally with sensor noise, latency and another floor friction.

    Attributes:
        duration: Episode length [s]; None keeps the base configuration's.
        noise_scale: Sensor noise as a multiple of :data:`REALISTIC_NOISE` [-]
            (0 keeps the base configuration's noise).
        latency_s: Sensor latency [s] (:class:`~quadvmc.sim.disturbance.SensorLatency`).
        friction_scale: Floor friction as a multiple of the base's [-].
    """

    kind: ClassVar[str] = "trot"
    duration: float | None = None
    noise_scale: float = 0.0
    latency_s: float = 0.0
    friction_scale: float = 1.0

    def __post_init__(self) -> None:
        if self.duration is not None:
            check_positive("duration", self.duration)
        check_nonnegative("noise_scale", self.noise_scale)
        check_nonnegative("latency_s", self.latency_s)
        if self.latency_s > 0.1:
            raise ParameterError("latency_s", self.latency_s, "expected at most 0.1 s")
        check_positive("friction_scale", self.friction_scale)

    def configure(self, base: ExperimentConfig) -> ExperimentConfig:
        cfg = base
        if self.friction_scale != 1.0:
            cfg = _with_mjcf(cfg, friction=base.sim.mjcf.friction * self.friction_scale)
        if self.noise_scale > 0.0:
            k = self.noise_scale
            noise = SensorNoise(
                **{f.name: getattr(REALISTIC_NOISE, f.name) * k for f in _noise_fields()}
            )
            cfg = cfg.replace(sim=dataclasses.replace(cfg.sim, noise=noise))
        if self.duration is not None:
            cfg = _with_duration(cfg, self.duration)
        return cfg

    def disturbances(self, config: ExperimentConfig) -> tuple[Disturbance, ...]:
        if self.latency_s > 0.0:
            return (SensorLatency(self.latency_s, config.sim.control_period),)
        return ()


def _noise_fields() -> tuple[dataclasses.Field[Any], ...]:
    return dataclasses.fields(SensorNoise)


@register_scenario
@dataclass(frozen=True)
class SensorsCase(TrotCase):
    """The trot with sensor noise and latency drawn (``noise_scale``, ``latency_s``)."""

    kind: ClassVar[str] = "sensors"
    ranges: ClassVar[Mapping[str, tuple[float, float]]] = {
        "noise_scale": (1.0, 5.0),
        "latency_s": (0.0, 0.01),
    }
    duration: float | None = 7.0
    noise_scale: float = 1.0
    latency_s: float = 0.005


@register_scenario
@dataclass(frozen=True)
class PushCase(Scenario):
    """A horizontal push on the trunk, while trotting or while standing.

    Attributes:
        force: Magnitude [N].
        duration: Duration [s] (impulse force * duration [N s]).
        direction_deg: Direction [deg] from +x toward +y; None draws it from the
            configuration's seed.
        phase: Gait phase [-] in [0, 1) at which it starts (trotting).
        cycles: Whole gait cycles [-] of steady trot before the push's cycle.
        standing: Push the robot while it stands (the trot never starts): the push
            starts ``stand_settle`` seconds after the start.
        stand_settle: Standing time [s] before a standing push.
        after: The episode goes on this long [s] after the push ends ...
        run_for: ... or, if given, this long [s] after the push starts.
        min_duration: The episode lasts at least this long [s].
        start: If given, the push's start time [s] (in place of ``cycles`` and ``phase``).
    """

    kind: ClassVar[str] = "push"
    ranges: ClassVar[Mapping[str, tuple[float, float]]] = {
        "direction_deg": (0.0, 360.0),
        "phase": (0.0, 1.0),
        "force": (50.0, 300.0),
    }
    force: float = 100.0
    duration: float = 0.2
    direction_deg: float | None = None
    phase: float = 0.0
    cycles: float = 1.0
    standing: bool = False
    stand_settle: float = 1.0
    after: float = 1.5
    run_for: float | None = None
    min_duration: float = 0.0
    start: float | None = None

    def __post_init__(self) -> None:
        if self.start is not None:
            check_nonnegative("start", self.start)
        check_nonnegative("force", self.force)
        check_positive("duration", self.duration)
        if self.direction_deg is not None:
            check_finite("direction_deg", self.direction_deg)
        _check_phase("phase", self.phase)
        check_finite("cycles", self.cycles)
        if not isinstance(self.standing, bool):
            raise ParameterError("standing", self.standing, "expected true or false")
        check_nonnegative("stand_settle", self.stand_settle)
        check_positive("after", self.after)
        if self.run_for is not None:
            check_positive("run_for", self.run_for)
        check_nonnegative("min_duration", self.min_duration)

    def onset(self, config: ExperimentConfig) -> float:
        if self.start is not None:
            return self.start
        if self.standing:
            return self.stand_settle
        return trot_start(config) + (self.cycles + self.phase) * config.gait.cycle_time

    def configure(self, base: ExperimentConfig) -> ExperimentConfig:
        start = self.onset(base)
        if self.run_for is not None:
            end = start + self.run_for
        else:
            end = start + self.duration + self.after
        cfg = base
        if self.standing:  # the trot starts after the episode's end
            gait = dataclasses.replace(base.gait, stand_time=end + 1.0)
            cfg = cfg.replace(gait=gait)
        push = PushParams(self.force, start, self.duration, self.direction_deg)
        return _with_duration(cfg.replace(push=push), max(self.min_duration, end))


@register_scenario
@dataclass(frozen=True)
class PayloadCase(Scenario):
    """A payload set onto the trunk while trotting (:class:`~quadvmc.sim.disturbance.Payload`).

    Attributes:
        mass: Payload mass [kg] (drawn in 10 ... 30 kg).
        offset_x: Its CoM's offset forward of the trunk's CoM [m].
        offset_y: ... to the left [m].
        offset_z: ... up [m]; None: on top of the trunk (h + the box's half height).
        phase: Gait phase [-] at which it is set down.
        cycles: Whole gait cycles [-] of steady trot before that.
        after: The episode goes on this long [s] after the drop.
    """

    kind: ClassVar[str] = "payload"
    ranges: ClassVar[Mapping[str, tuple[float, float]]] = {
        "mass": (10.0, 30.0),
        "offset_x": (-0.3, 0.3),
        "offset_y": (-0.1, 0.1),
        "phase": (0.0, 1.0),
    }
    mass: float = 20.0
    offset_x: float = 0.0
    offset_y: float = 0.0
    offset_z: float | None = None
    phase: float = 0.0
    cycles: float = 1.0
    after: float = 2.5

    HALF_SIZE: ClassVar[tuple[float, float, float]] = (0.15, 0.15, 0.05)
    """Half sizes [m] of the payload box."""

    def __post_init__(self) -> None:
        check_positive("mass", self.mass)
        check_finite("offset_x", self.offset_x)
        check_finite("offset_y", self.offset_y)
        if self.offset_z is not None:
            check_finite("offset_z", self.offset_z)
        _check_phase("phase", self.phase)
        check_finite("cycles", self.cycles)
        check_positive("after", self.after)

    def onset(self, config: ExperimentConfig) -> float:
        return trot_start(config) + (self.cycles + self.phase) * config.gait.cycle_time

    def configure(self, base: ExperimentConfig) -> ExperimentConfig:
        return _with_duration(base, self.onset(base) + self.after)

    def disturbances(self, config: ExperimentConfig) -> tuple[Disturbance, ...]:
        z = self.offset_z if self.offset_z is not None else config.robot.h + self.HALF_SIZE[2]
        offset = np.array([self.offset_x, self.offset_y, z])
        return (Payload(self.mass, offset, self.onset(config), self.HALF_SIZE),)


@dataclass(frozen=True)
class _GroundCase(Scenario):
    """A trot onto a ground feature that begins ``start_x`` metres ahead [m]; the
    episode lasts ``duration`` [s]. With the bench's gait (0.5 s stand, 3 s ramp,
    0.5 m/s) the front feet reach x = 1.6 m at about 4.1 s and the hind feet at
    about 6.3 s."""

    start_x: float = 1.6
    duration: float = 7.0

    def _check(self) -> None:
        check_nonnegative("start_x", self.start_x)
        check_positive("duration", self.duration)


@register_scenario
@dataclass(frozen=True)
class FrictionPatchCase(_GroundCase):
    """A slippery floor region (:class:`~quadvmc.sim.ground.FrictionPatch`).

    Attributes:
        friction: The patch's friction coefficient [-] (drawn in 0.1 ... 0.3).
        length: Its length [m] along x.
    """

    kind: ClassVar[str] = "friction_patch"
    ranges: ClassVar[Mapping[str, tuple[float, float]]] = {"friction": (0.1, 0.3)}
    friction: float = 0.2
    length: float = 3.0

    def __post_init__(self) -> None:
        self._check()
        check_positive("friction", self.friction)
        check_positive("length", self.length)

    def configure(self, base: ExperimentConfig) -> ExperimentConfig:
        patch = FrictionPatch(self.friction, self.start_x, self.length)
        return _with_duration(_with_mjcf(base, friction_patch=patch), self.duration)


@register_scenario
@dataclass(frozen=True)
class SlopeCase(_GroundCase):
    """A ramp (height-field terrain, ``slope`` profile).

    Attributes:
        slope_deg: Ramp angle [deg], positive uphill (drawn from +-5, +-10).
    """

    kind: ClassVar[str] = "slope"
    choices: ClassVar[Mapping[str, tuple[Any, ...]]] = {"slope_deg": (-10.0, -5.0, 5.0, 10.0)}
    slope_deg: float = 5.0

    def __post_init__(self) -> None:
        self._check()
        check_finite("slope_deg", self.slope_deg)

    def configure(self, base: ExperimentConfig) -> ExperimentConfig:
        t = TerrainParams("slope", self.start_x, slope_deg=self.slope_deg)
        return _with_duration(_with_mjcf(base, terrain=t), self.duration)


@register_scenario
@dataclass(frozen=True)
class StepCase(_GroundCase):
    """A step up or down (height-field terrain, ``step`` profile).

    Attributes:
        height: Step height [m], positive up (drawn from +-3, 4, 5 cm).
    """

    kind: ClassVar[str] = "step"
    choices: ClassVar[Mapping[str, tuple[Any, ...]]] = {
        "height": (-0.05, -0.04, -0.03, 0.03, 0.04, 0.05)
    }
    height: float = 0.04

    def __post_init__(self) -> None:
        self._check()
        check_finite("height", self.height)

    def configure(self, base: ExperimentConfig) -> ExperimentConfig:
        t = TerrainParams("step", self.start_x, step_height=self.height)
        return _with_duration(_with_mjcf(base, terrain=t), self.duration)


@register_scenario
@dataclass(frozen=True)
class RoughCase(_GroundCase):
    """Seeded rough ground (height-field terrain, ``rough`` profile).

    Attributes:
        height: Peak-to-peak height [m] (drawn in 1 ... 3 cm).
        seed: Seed of the ground's shape.
    """

    kind: ClassVar[str] = "rough"
    ranges: ClassVar[Mapping[str, tuple[float, float]]] = {"height": (0.01, 0.03)}
    choices: ClassVar[Mapping[str, tuple[Any, ...]]] = {"seed": tuple(range(1000))}
    start_x: float = 1.0
    height: float = 0.02
    seed: int = 0

    def __post_init__(self) -> None:
        self._check()
        check_nonnegative("height", self.height)

    def configure(self, base: ExperimentConfig) -> ExperimentConfig:
        t = TerrainParams("rough", self.start_x, rough_height=self.height, seed=int(self.seed))
        return _with_duration(_with_mjcf(base, terrain=t), self.duration)


@register_scenario
@dataclass(frozen=True)
class WeakActuatorsCase(Scenario):
    """The trot with every torque limit scaled (:class:`~quadvmc.sim.disturbance.WeakActuators`).

    Attributes:
        torque_scale: Factor on the torque limits [-] (0.7: 30 % weaker).
        duration: Episode length [s].
    """

    kind: ClassVar[str] = "weak_actuators"
    torque_scale: float = 0.7
    duration: float = 7.0

    def __post_init__(self) -> None:
        s = check_finite("torque_scale", self.torque_scale)
        if not 0.0 < s <= 1.0:
            raise ParameterError("torque_scale", self.torque_scale, "expected 0 < scale <= 1")
        check_positive("duration", self.duration)

    def configure(self, base: ExperimentConfig) -> ExperimentConfig:
        return _with_duration(base, self.duration)

    def disturbances(self, config: ExperimentConfig) -> tuple[Disturbance, ...]:
        return (WeakActuators(self.torque_scale),)
