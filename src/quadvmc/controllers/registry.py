"""The controller registry: a name, a parameters dataclass and a factory.

Adding a controller is one module that defines its parameters dataclass and its
class, and one call to :func:`register_controller` (see ``example.py``). The CLI,
the configuration, the logs and the report find it by name; nothing outside this
package tests a controller's name.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from quadvmc.errors import ParameterError
from quadvmc.estimation import STATE_SOURCES, Estimator, EstimatorParams, make_estimator
from quadvmc.gait import Gait, make_gait
from quadvmc.interface import Controller, JointCommand, Observation
from quadvmc.model.params import RobotParams

Factory = Callable[[RobotParams, Gait, Any, "ControllerConfig"], Controller]
"""``factory(robot, gait, params, config) -> Controller``; ``gait`` is made by the gait
registry (:func:`quadvmc.gait.make_gait`), so the controller never builds one."""


@dataclass(frozen=True)
class ControllerSpec:
    """A registered controller.

    Attributes:
        name: Registered name (``--controller NAME``, ``[controller] name``).
        params_type: Its parameters dataclass (``[controller.NAME]`` in TOML).
        factory: ``factory(robot, gait, params, config) -> Controller`` (``gait`` a
            :class:`~quadvmc.gait.Gait` from the gait registry).
        summary: One line for ``--help`` and the report.
    """

    name: str
    params_type: type
    factory: Factory
    summary: str


_REGISTRY: dict[str, ControllerSpec] = {}


def register_controller(
    name: str, params_type: type, factory: Factory, summary: str
) -> ControllerSpec:
    """Register a controller under ``name`` (a second registration of a name is an error)."""
    if not dataclasses.is_dataclass(params_type):
        raise ParameterError("params_type", params_type, "expected a dataclass")
    if name in _REGISTRY and _REGISTRY[name].factory is not factory:
        raise ParameterError("controller", name, "a controller of this name is registered")
    spec = ControllerSpec(name, params_type, factory, summary)
    _REGISTRY[name] = spec
    return spec


def controller_names() -> tuple[str, ...]:
    """Names of the registered controllers, in registration order."""
    return tuple(_REGISTRY)


def controller_spec(name: str) -> ControllerSpec:
    """The registered controller ``name``; ParameterError naming the known ones otherwise."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ParameterError(
            "controller.name", name, f"expected one of {controller_names()}"
        ) from None


@dataclass(frozen=True)
class ControllerConfig:
    """The ``[controller]`` table: which controller, its parameters, the state source.

    Attributes:
        name: A registered controller name.
        state_source: ``"estimator"`` (IMU + leg odometry from the robot's own
            sensors) or ``"ground-truth"`` (the simulator's state; for studies).
        estimator: Estimator settings (:class:`~quadvmc.estimation.EstimatorParams`).
        settings: Parameters per controller name (``[controller.<name>]``); the
            selected controller's entry is filled with its defaults if absent.
    """

    name: str = "none"
    state_source: str = "estimator"
    estimator: EstimatorParams = dataclasses.field(default_factory=EstimatorParams)
    settings: dict[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        spec = controller_spec(self.name)
        if self.state_source not in STATE_SOURCES:
            raise ParameterError(
                "controller.state_source",
                self.state_source,
                "expected 'estimator' or 'ground-truth'",
            )
        if not isinstance(self.estimator, EstimatorParams):
            raise ParameterError("controller.estimator", self.estimator, "expected a table")
        settings = dict(self.settings)
        for key, value in settings.items():
            other = controller_spec(key)
            if not isinstance(value, other.params_type):
                raise ParameterError(
                    f"controller.{key}", value, f"expected {other.params_type.__name__}"
                )
        settings.setdefault(self.name, spec.params_type())
        object.__setattr__(self, "settings", settings)

    @property
    def params(self) -> Any:
        """The selected controller's parameters."""
        return self.settings[self.name]

    def with_name(self, name: str) -> ControllerConfig:
        """The same settings with another controller selected."""
        return dataclasses.replace(self, name=name)

    def to_dict(self) -> dict[str, Any]:
        """Plain data: ``name``, ``state_source``, ``estimator`` and one table per controller."""
        out: dict[str, Any] = {
            "name": self.name,
            "state_source": self.state_source,
            "estimator": dataclasses.asdict(self.estimator),
        }
        for key, value in self.settings.items():
            out[key] = dataclasses.asdict(value)
        return out


def make_controller(
    name: str | None,
    robot: RobotParams,
    gait: Gait | Any,
    config: ControllerConfig | None = None,
    gait_name: str = "trot",
) -> Controller:
    """Build a registered controller.

    Args:
        name: Controller name; None takes ``config.name``.
        robot: Robot parameters.
        gait: The gait (made by :func:`quadvmc.gait.make_gait`), or a registered gait's
            parameters, which ``make_gait(gait_name, robot, gait)`` makes.
        config: The ``[controller]`` settings (default: all defaults).
        gait_name: The registered gait of parameters given as ``gait``.
    """
    base = config if config is not None else ControllerConfig()
    if name is not None and name != base.name:
        base = base.with_name(name)
    spec = controller_spec(base.name)
    made = gait if isinstance(gait, Gait) else make_gait(gait_name, robot, gait)
    return spec.factory(robot, made, base.params, base)


def controller_estimator(
    ctrl: Controller, robot: RobotParams, config: ControllerConfig | None = None
) -> Estimator | None:
    """The estimator a controller acts on: the one it names (``estimator_name``) with
    the configuration's settings, the simulator's truth for ``state_source``
    "ground-truth", or None where it names none."""
    name = ctrl.estimator_name
    if name is None:
        return None
    cfg = config if config is not None else ControllerConfig()
    return make_estimator(name, robot, cfg.estimator, cfg.state_source)


def control_tick(estimator: Estimator | None, ctrl: Controller, obs: Observation) -> JointCommand:
    """One tick: observation -> estimator (over the controller's stance feet of the tick
    before) -> estimate -> controller; the run loop, the viewer and the environments
    step a controller so."""
    estimate = estimator.update(obs, ctrl.stance_feet) if estimator is not None else None
    return ctrl.step(obs, estimate)
