"""The gait registry: a name, a parameters dataclass, a factory and its defaults.

Adding a gait is one module that defines its parameters dataclass and its
:class:`~quadvmc.gait.base.Gait`, and one call to :func:`register_gait` (see
``examples/custom_gait.py``). Code outside the gait tests no gait's name.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from quadvmc.errors import ParameterError
from quadvmc.gait.base import Gait, GaitCommand
from quadvmc.gait.command import CommandSchedule
from quadvmc.gait.scheduled import ScheduledGait
from quadvmc.model.params import RobotParams

GaitFactory = Callable[[RobotParams, Any, GaitCommand | None], Gait]
"""``factory(robot, params, command) -> Gait`` (command None: the gait's own)."""


@dataclass(frozen=True)
class GaitSpec:
    """A registered gait.

    Attributes:
        name: Registered name (``--gait NAME``, ``[gait] name``).
        params_type: Its parameters dataclass.
        factory: ``factory(robot, params, command) -> Gait``.
        description: One line for ``--help`` and the report.
        defaults: Its default parameters (``params_type()`` unless given: a preset).
    """

    name: str
    params_type: type
    factory: GaitFactory
    description: str
    defaults: Any


_REGISTRY: dict[str, GaitSpec] = {}


def register_gait(
    name: str,
    params_type: type,
    factory: GaitFactory,
    description: str,
    defaults: Any = None,
) -> GaitSpec:
    """Register a gait under ``name``; registering a name again with another factory
    or other defaults is an error.

    Args:
        name: The gait's name, a non-empty string.
        params_type: A dataclass of its parameters.
        factory: ``factory(robot, params, command) -> Gait``.
        description: One line.
        defaults: An instance of ``params_type`` (None: ``params_type()``).
    """
    if not isinstance(name, str) or not name:
        raise ParameterError("gait.name", name, "expected a non-empty string")
    if not dataclasses.is_dataclass(params_type) or not isinstance(params_type, type):
        raise ParameterError("params_type", params_type, "expected a dataclass")
    if not callable(factory):
        raise ParameterError("factory", factory, "expected a callable")
    params = params_type() if defaults is None else defaults
    if not isinstance(params, params_type):
        raise ParameterError("defaults", defaults, f"expected a {params_type.__name__}")
    old = _REGISTRY.get(name)
    if old is not None and (old.factory is not factory or old.defaults != params):
        raise ParameterError("gait.name", name, "a gait of this name is registered")
    spec = GaitSpec(name, params_type, factory, description, params)
    _REGISTRY[name] = spec
    return spec


def gait_names() -> tuple[str, ...]:
    """Names of the registered gaits, in registration order."""
    return tuple(_REGISTRY)


def gait_spec(name: str) -> GaitSpec:
    """The registered gait ``name``; ParameterError naming the known ones otherwise."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ParameterError("gait.name", name, f"expected one of {gait_names()}") from None


def make_gait(
    name: str,
    robot: RobotParams,
    params: Any = None,
    command: GaitCommand | CommandSchedule | None = None,
) -> Gait:
    """Build a registered gait.

    Args:
        name: A registered gait name.
        robot: Robot parameters.
        params: Its parameters (None: the registered defaults).
        command: The commanded velocity, constant (a GaitCommand, or a CommandSchedule
            without steps) or a schedule; None: the gait's own default.

    Raises:
        ParameterError: For an unknown name (naming the known ones), parameters of
            another type, a command that is neither, or a schedule's unknown gait
            (``command.schedule[i].gait``).
    """
    spec = gait_spec(name)
    chosen = spec.defaults if params is None else params
    if not isinstance(chosen, spec.params_type):
        raise ParameterError(f"gait.{name}", params, f"expected a {spec.params_type.__name__}")
    if command is not None and not isinstance(command, (GaitCommand, CommandSchedule)):
        raise ParameterError("command", command, "expected a GaitCommand or a CommandSchedule")
    if isinstance(command, CommandSchedule):
        for i, step in enumerate(command.schedule):
            if step.gait is not None and step.gait not in _REGISTRY:
                raise ParameterError(
                    f"command.schedule[{i}].gait", step.gait, f"expected one of {gait_names()}"
                )
        if not command.is_constant:
            base = spec.factory(robot, chosen, None)
            switches = [
                (t, base if g == name else make_gait(g, robot)) for t, g in command.gait_changes
            ]
            return ScheduledGait(robot, base, command, switches)
        command = command.initial
    return spec.factory(robot, chosen, command)
