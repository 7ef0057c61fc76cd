"""Experiment configuration: one object, saved beside its results as TOML.

An unknown field or a bad value raises :class:`~quadvmc.errors.ParameterError`
naming the dotted field (``gait.step_length``) and the value.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from quadvmc.controllers import ControllerConfig, controller_names, controller_spec
from quadvmc.errors import ParameterError, check_finite, check_nonnegative, check_positive
from quadvmc.estimation import EstimatorParams
from quadvmc.gait import CommandSchedule, CommandStep, Gait, GaitParams, gait_spec, make_gait
from quadvmc.model.params import RobotParams, paper_robot
from quadvmc.sim.env import SensorNoise
from quadvmc.sim.ground import FrictionPatch, TerrainParams
from quadvmc.sim.mjcf import MjcfOptions


@dataclass(frozen=True)
class PushParams:
    """An external horizontal force on the trunk's CoM.

    Attributes:
        force: Magnitude [N] (the paper: 100 N).
        start: Start time [s]; the default is four gait cycles after the trot has
            ramped up (stand 1 s + ramp 3 s + 4 cycles), the paper's "after the robot
            trot gait runs stably for about 4 cycles".
        duration: Duration [s]; the impulse is force * duration [N s].
        direction_deg: Direction [deg] in the horizontal plane from +x toward +y
            (90 = pushed to the left); None draws it from the run's seed.
    """

    force: float = 100.0
    start: float = 8.0
    duration: float = 0.2
    direction_deg: float | None = None

    def __post_init__(self) -> None:
        check_nonnegative("push.force", self.force)
        check_nonnegative("push.start", self.start)
        check_positive("push.duration", self.duration)
        if self.direction_deg is not None:
            check_finite("push.direction_deg", self.direction_deg)

    @property
    def impulse(self) -> float:
        """Impulse [N s]."""
        return self.force * self.duration


MAX_DURATION = 3600.0
"""Longest simulated run [s]: one hour, about 0.6 GB of series in memory at 1 kHz."""


@dataclass(frozen=True)
class SimParams:
    """Simulation settings.

    Attributes:
        duration: Simulated time [s].
        control_period: Controller period [s] (a multiple of the physics step).
        log_period: Period [s] of the CSV log rows (a multiple of the control period);
            metrics use every control tick.
        fall_height: The run ends as a fall when the CoM is lower [m].
        fall_tilt_deg: ... or when |roll| or |pitch| exceeds this [deg].
        metrics_start: Ranges of roll, pitch and CoM are taken after this time [s]
            (the paper: 2.3 s).
        mjcf: MuJoCo model options (physics time step, contact, servo gains).
        noise: Sensor noise.
    """

    duration: float = 12.0
    control_period: float = 0.001
    log_period: float = 0.01
    fall_height: float = 0.45
    fall_tilt_deg: float = 45.0
    metrics_start: float = 2.3
    mjcf: MjcfOptions = field(default_factory=MjcfOptions)
    noise: SensorNoise = field(default_factory=SensorNoise)

    def __post_init__(self) -> None:
        for name in ("duration", "control_period", "log_period", "fall_height", "fall_tilt_deg"):
            check_positive(f"sim.{name}", getattr(self, name))
        if self.duration > MAX_DURATION:
            raise ParameterError(
                "sim.duration",
                self.duration,
                f"expected at most {MAX_DURATION:g} s (the run's series are kept in memory)",
            )
        check_nonnegative("sim.metrics_start", self.metrics_start)
        ratio = self.control_period / self.mjcf.timestep
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ParameterError(
                "sim.control_period",
                self.control_period,
                f"must be a multiple of the physics step {self.mjcf.timestep}",
            )
        ratio = self.log_period / self.control_period
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ParameterError(
                "sim.log_period",
                self.log_period,
                f"must be a multiple of the control period {self.control_period}",
            )


def default_gait() -> GaitParams:
    """Section 5's gait (GaitParams' defaults; the ramp into the trot lasts 3 s)."""
    return GaitParams()


@dataclass(frozen=True)
class ExperimentConfig:
    """Everything one run needs; saved as ``config.toml`` in the run directory.

    Attributes:
        robot: Robot parameters.
        gait: The gait's parameters: an instance of the registered gait ``gait_name``'s
            parameters dataclass (TOML: the ``[gait]`` table, whose ``name`` picks the
            gait and whose other fields are those parameters).
        gait_name: A registered gait (:func:`quadvmc.gait.gait_names`); the default
            ``"trot"`` is the paper's.
        controller: Controller settings (its ``name`` picks a registered controller,
            ``[controller.<name>]`` holds that controller's parameters).
        sim: Simulation settings.
        push: External push, or None.
        seed: Seed of the push direction and the sensor noise.
        command: The velocity command (TOML: ``[command]`` with ``vx``, ``vy``,
            ``yaw_rate``, and ``[[command.schedule]]`` steps with ``t`` and optionally
            ``gait``), given to the gait; None: the gait's own (the paper's trot walks
            at its S / T_m).
    """

    robot: RobotParams = field(default_factory=paper_robot)
    gait: Any = field(default_factory=default_gait)
    gait_name: str = "trot"
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    sim: SimParams = field(default_factory=SimParams)
    push: PushParams | None = None
    seed: int = 0
    command: CommandSchedule | None = None

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError("seed", self.seed, "expected a non-negative integer")
        if self.command is not None and not isinstance(self.command, CommandSchedule):
            raise ParameterError("command", self.command, "expected a CommandSchedule")
        spec = gait_spec(self.gait_name)
        if not isinstance(self.gait, spec.params_type):
            raise ParameterError(
                "gait", self.gait, f"gait {self.gait_name!r} expects {spec.params_type.__name__}"
            )
        # The gait must fit the robot (every planned foot within reach): check it
        # here, before a run directory is made.
        try:
            self.make_gait()
        except ParameterError as exc:
            named = exc.field.startswith(("gait.", "command."))
            name = exc.field if named else f"gait.{exc.field}"
            raise ParameterError(name, exc.value, exc.reason) from None

    def make_gait(self) -> Gait:
        """The configured gait, made by the gait registry's factory, driven by the
        configured command."""
        return make_gait(self.gait_name, self.robot, self.gait, self.command)

    def replace(self, **changes: Any) -> ExperimentConfig:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (None values dropped) for TOML."""
        data = dataclasses.asdict(self)
        data["controller"] = self.controller.to_dict()
        # the tagged [gait] table: its name first, then that gait's parameters
        data["gait"] = {"name": data.pop("gait_name"), **data["gait"]}
        if data.get("command") is not None and not data["command"]["schedule"]:
            del data["command"]["schedule"]
        return _drop_none(data)

    def to_toml(self) -> str:
        """The configuration as TOML text."""
        return dumps_toml(self.to_dict())

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ExperimentConfig:
        """Build from plain data; unknown fields and bad values raise ParameterError."""
        return _build(cls, data, "")

    @classmethod
    def from_toml(cls, path: str | Path) -> ExperimentConfig:
        """Read a TOML file (fields not given keep their defaults)."""
        try:
            with open(path, "rb") as fh:
                data = tomllib.load(fh)
        except FileNotFoundError:
            raise ParameterError("config", str(path), "file not found") from None
        except IsADirectoryError:
            raise ParameterError("config", str(path), "is a directory, not a TOML file") from None
        except UnicodeDecodeError:
            raise ParameterError("config", str(path), "not a text (UTF-8) TOML file") from None
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError("config", str(path), f"not valid TOML: {exc}") from None
        except OSError as exc:
            raise ParameterError("config", str(path), f"cannot read: {exc.strerror}") from None
        return cls.from_dict(data)


_NESTED: dict[type, dict[str, type]] = {
    ExperimentConfig: {"push": PushParams, "command": CommandSchedule},
    MjcfOptions: {"terrain": TerrainParams, "friction_patch": FrictionPatch},
}
"""Nested tables whose default is None, so their type cannot be read off the default
(every other nested table is built as the type of its default value)."""


def _build_controller(data: object, prefix: str, default: ControllerConfig | None) -> Any:
    """The ``[controller]`` table: name, state_source, estimator and one table per
    registered controller (``[controller.<name>]``), each built from that
    controller's parameters dataclass."""
    where = prefix.rstrip(".")
    if not isinstance(data, dict):
        raise ParameterError(where, data, "expected a table")
    base = default if default is not None else ControllerConfig()
    known = ("name", "state_source", "estimator", *controller_names())
    kwargs: dict[str, Any] = {}
    # only the tables given (the selected controller's is filled with its defaults)
    settings: dict[str, Any] = {}
    for key, value in data.items():
        if key in ("name", "state_source"):
            kwargs[key] = value
        elif key == "estimator":
            kwargs[key] = _build(EstimatorParams, value, f"{prefix}estimator.", base.estimator)
        elif key in controller_names():
            spec = controller_spec(key)
            child = base.settings.get(key) or spec.params_type()
            settings[key] = _build(spec.params_type, value, f"{prefix}{key}.", child)
        else:
            raise ParameterError(
                f"{prefix}{key}", value, f"unknown field (known: {', '.join(known)})"
            )
    if "name" in kwargs and not isinstance(kwargs["name"], str):
        raise ParameterError(f"{prefix}name", kwargs["name"], "expected a controller name")
    try:
        return dataclasses.replace(base, settings=settings, **kwargs)
    except ParameterError as exc:
        field_ = exc.field if exc.field.startswith(prefix) else f"{prefix}{exc.field}"
        field_ = field_.replace(f"{prefix}controller.", prefix)
        raise ParameterError(field_, exc.value, exc.reason) from None


def _build_gait(data: object, prefix: str, base: ExperimentConfig) -> tuple[str, Any]:
    """The tagged ``[gait]`` table: ``name`` picks a registered gait (default: the
    enclosing configuration's), the other fields are its parameters dataclass's
    (those not given keep the configuration's if the gait is the same, else the
    registered gait's defaults)."""
    where = prefix.rstrip(".")
    if not isinstance(data, dict):
        raise ParameterError(where, data, "expected a table")
    fields = dict(data)
    name = fields.pop("name", base.gait_name)
    if not isinstance(name, str):
        raise ParameterError(f"{prefix}name", name, "expected a gait name")
    spec = gait_spec(name)
    default = base.gait if name == base.gait_name else spec.defaults
    return name, _build(spec.params_type, fields, prefix, default)


def _build_steps(data: object, where: str) -> tuple[CommandStep, ...]:
    """The ``[[command.schedule]]`` steps, each a table with ``t`` [s] and optionally
    ``vx``, ``vy``, ``yaw_rate``, ``gait``; errors name ``command.schedule[i].field``."""
    if not isinstance(data, (list, tuple)):
        raise ParameterError(where, data, "expected an array of tables ([[command.schedule]])")
    steps = []
    for i, entry in enumerate(data):
        if isinstance(entry, dict) and "t" not in entry:
            raise ParameterError(f"{where}[{i}].t", None, "missing: the step's time [s]")
        steps.append(_build(CommandStep, entry, f"{where}[{i}]."))
    return tuple(steps)


def _build(cls: type, data: object, prefix: str, default: Any = None) -> Any:
    """Build ``cls`` from a table; fields not given keep those of ``default``
    (the enclosing configuration's default), else the class defaults."""
    where = prefix.rstrip(".") or "config"
    if not isinstance(data, dict):
        raise ParameterError(where, data, "expected a table")
    if cls is RobotParams:
        return RobotParams.from_dict(data)
    if cls is ControllerConfig:
        return _build_controller(data, prefix, default)
    names = {f.name: f for f in dataclasses.fields(cls)}
    if cls is ExperimentConfig:
        names.pop("gait_name")  # given as [gait] name
    nested = _NESTED.get(cls, {})
    base = default if default is not None else _default_of(cls)
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if cls is ExperimentConfig and key == "gait":
            kwargs["gait_name"], kwargs["gait"] = _build_gait(value, f"{prefix}gait.", base)
            continue
        if key not in names:
            raise ParameterError(
                f"{prefix}{key}", value, f"unknown field (known: {', '.join(sorted(names))})"
            )
        if cls is CommandSchedule and key == "schedule":
            kwargs[key] = _build_steps(value, f"{prefix}{key}")
            continue
        child_default = getattr(base, key) if base is not None else None
        child_type = nested.get(key)
        if child_type is None and dataclasses.is_dataclass(child_default):
            child_type = type(child_default)  # a nested parameters dataclass
        if child_type is not None:
            kwargs[key] = _build(child_type, value, f"{prefix}{key}.", child_default)
        else:
            kwargs[key] = tuple(value) if isinstance(value, list) else value
    try:
        if base is not None:
            return dataclasses.replace(base, **kwargs)
        return cls(**kwargs)
    except ParameterError as exc:
        last = exc.field.rsplit(".", 1)[-1]
        if last in names and not exc.field.startswith("command."):
            fieldname = f"{prefix}{last}"
        elif exc.field.startswith(prefix) and prefix:
            fieldname = exc.field
        else:
            fieldname = f"{prefix}{exc.field}"
        raise ParameterError(fieldname, exc.value, exc.reason) from None
    except TypeError as exc:
        raise ParameterError(where, data, f"bad value type: {exc}") from None


def _default_of(cls: type) -> Any:
    """The default instance of a configuration class (None if it needs arguments)."""
    try:
        return cls()
    except TypeError:
        return None


def _drop_none(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _drop_none(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, (list, tuple)):
        return [_drop_none(v) for v in obj]
    return obj


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf") if v == v else "nan"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def dumps_toml(data: dict[str, Any], prefix: str = "") -> str:
    """A small TOML writer for nested tables of numbers, strings, booleans and lists."""
    lines: list[str] = []
    tables: list[tuple[str, dict[str, Any]]] = []
    arrays: list[tuple[str, list[dict[str, Any]]]] = []
    for k, v in data.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, (list, tuple)) and v and all(isinstance(x, dict) for x in v):
            arrays.append((k, list(v)))  # an array of tables of scalars
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    out = ""
    if prefix and lines:
        out += f"[{prefix}]\n"
    if lines:
        out += "\n".join(lines) + "\n\n"
    for k, entries in arrays:
        name = f"{prefix}.{k}" if prefix else k
        for entry in entries:
            out += f"[[{name}]]\n"
            out += "".join(f"{ek} = {_toml_value(ev)}\n" for ek, ev in entry.items()) + "\n"
    for k, v in tables:
        out += dumps_toml(v, f"{prefix}.{k}" if prefix else k)
    return out
