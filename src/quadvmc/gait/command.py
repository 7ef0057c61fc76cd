"""Velocity commands over time: a constant command or a piecewise-constant schedule.

A :class:`CommandSchedule` holds the command of a run: forward and lateral speed in
the heading frame [m/s] and yaw rate [rad/s], constant (its ``vx``, ``vy``,
``yaw_rate``) or changed at the times of its ``schedule`` steps (each may also name
the gait to switch to). The constant values hold from t = 0 until the first step.

The command takes effect after the gait's stand and is ramped in over its ramp time
R: from the value reached when a change takes effect, a to the new command b, as
a + sigma(tau / R) (b - a), sigma the smoothstep 3x^2 - 2x^3 and tau the time since
the change took effect (:meth:`CommandSchedule.segments`). A change during a ramp
starts from the value reached, so the ramped command is continuous.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from quadvmc.errors import ParameterError, check_finite, check_nonnegative
from quadvmc.gait.base import GaitCommand

COMMAND_FIELDS: tuple[str, ...] = ("vx", "vy", "yaw_rate")
"""The commanded quantities: vx, vy [m/s] in the heading frame, yaw rate [rad/s]."""


@dataclass(frozen=True)
class CommandStep:
    """One step of a schedule: from time ``t`` on, this command (and gait).

    Attributes:
        t: Time [s] from which it holds, >= 0.
        vx: Forward speed [m/s].
        vy: Lateral speed [m/s], positive to the left.
        yaw_rate: Turning rate [rad/s], counter-clockwise seen from above.
        gait: A registered gait to switch to at ``t`` (checked against the registry
            when the gait is made, :func:`quadvmc.gait.make_gait`); None keeps the
            current one.

    Raises:
        ParameterError: For a negative or non-finite time, a non-finite speed, or a
            gait that is not a name.
    """

    t: float
    vx: float = 0.0
    vy: float = 0.0
    yaw_rate: float = 0.0
    gait: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_nonnegative("t", self.t))
        for name in COMMAND_FIELDS:
            object.__setattr__(self, name, check_finite(name, getattr(self, name)))
        if self.gait is not None and (not isinstance(self.gait, str) or not self.gait):
            raise ParameterError("gait", self.gait, "expected a gait name")

    @property
    def command(self) -> GaitCommand:
        """The step's command."""
        return GaitCommand(self.vx, self.vy, self.yaw_rate)


@dataclass(frozen=True)
class CommandSegment:
    """One ramp of the ramped command (:meth:`CommandSchedule.segments`).

    Attributes:
        start: Time [s] the ramp begins (the change, or the end of the stand).
        initial: (3,) the ramped command reached at ``start``: vx, vy [m/s], yaw rate
            [rad/s].
        target: (3,) the command ramped to.
    """

    start: float
    initial: tuple[float, float, float]
    target: tuple[float, float, float]


@dataclass(frozen=True)
class CommandSchedule:
    """The command of a run: constant, or piecewise constant (module docstring).

    Attributes:
        vx: Forward speed [m/s] until the first step (all along without steps).
        vy: Lateral speed [m/s], positive to the left, likewise.
        yaw_rate: Turning rate [rad/s], likewise.
        schedule: Steps at strictly increasing times ``t`` [s].

    Raises:
        ParameterError: Naming the field (``command.schedule[2].t``) and its value for
            a non-finite speed, times not increasing or an unknown gait.
    """

    vx: float = 0.0
    vy: float = 0.0
    yaw_rate: float = 0.0
    schedule: tuple[CommandStep, ...] = ()

    def __post_init__(self) -> None:
        for name in COMMAND_FIELDS:
            value = check_finite(f"command.{name}", getattr(self, name))
            object.__setattr__(self, name, value)
        if not isinstance(self.schedule, (tuple, list)):
            raise ParameterError("command.schedule", self.schedule, "expected a list of steps")
        steps = tuple(self.schedule)
        object.__setattr__(self, "schedule", steps)
        last = -math.inf
        for i, step in enumerate(steps):
            if not isinstance(step, CommandStep):
                raise ParameterError(f"command.schedule[{i}]", step, "expected a CommandStep")
            if not step.t > last:
                raise ParameterError(
                    f"command.schedule[{i}].t",
                    step.t,
                    f"expected a time after the previous step's {last:g} s (increasing)",
                )
            last = step.t

    @classmethod
    def constant(cls, command: GaitCommand) -> CommandSchedule:
        """A schedule holding ``command`` all along."""
        if not isinstance(command, GaitCommand):
            raise ParameterError("command", command, "expected a GaitCommand")
        return cls(command.vx, command.vy, command.yaw_rate)

    @property
    def initial(self) -> GaitCommand:
        """The command before the first step (the constant command without steps)."""
        return GaitCommand(self.vx, self.vy, self.yaw_rate)

    @property
    def is_constant(self) -> bool:
        """Whether the command never changes (no steps)."""
        return not self.schedule

    @property
    def change_times(self) -> tuple[float, ...]:
        """The steps' times [s], increasing."""
        return tuple(s.t for s in self.schedule)

    @property
    def gait_changes(self) -> tuple[tuple[float, str], ...]:
        """(t [s], gait name) of the steps that name a gait."""
        return tuple((s.t, s.gait) for s in self.schedule if s.gait is not None)

    def at(self, t: float) -> GaitCommand:
        """The command (not ramped) in effect at time t [s]: the last step with
        step.t <= t, else the initial one."""
        t = check_finite("t", t)
        current = self.initial
        for step in self.schedule:
            if step.t > t:
                break
            current = step.command
        return current

    def gait_at(self, t: float, default: str) -> str:
        """The gait named by the last step at or before t [s] that names one, else
        ``default``."""
        t = check_finite("t", t)
        name = default
        for step in self.schedule:
            if step.t > t:
                break
            if step.gait is not None:
                name = step.gait
        return name

    def segments(self, stand_time: float, ramp_time: float) -> tuple[CommandSegment, ...]:
        """The ramped command's ramps (module docstring), in time order.

        Args:
            stand_time: The gait's stand [s]; a change before it takes effect at its end.
            ramp_time: The gait's ramp R [s] (0: a change takes effect at once).

        Returns:
            The first from ``stand_time`` (from zero to the initial command), then one
            per step; steps at or before the stand merge into the first.
        """
        stand = check_nonnegative("stand_time", stand_time)
        R = check_nonnegative("ramp_time", ramp_time)
        zero = (0.0, 0.0, 0.0)
        target = self.initial.as_array()
        for step in self.schedule:
            if step.t <= stand:
                target = step.command.as_array()
        out = [CommandSegment(stand, zero, _triple(target))]
        for step in self.schedule:
            if step.t <= stand:
                continue
            reached = ramped_value(out[-1], step.t, R)
            out.append(CommandSegment(step.t, _triple(reached), _triple(step.command.as_array())))
        return tuple(out)

    def ramped(self, t: float, stand_time: float, ramp_time: float) -> np.ndarray:
        """The ramped command (vx [m/s], vy [m/s], yaw rate [rad/s]) at t [s]."""
        t = check_finite("t", t)
        segs = self.segments(stand_time, ramp_time)
        if t < segs[0].start:
            return np.zeros(3)
        seg = segs[0]
        for s in segs:
            if s.start > t:
                break
            seg = s
        return ramped_value(seg, t, float(ramp_time))


def smoothstep(x: float) -> float:
    """3x^2 - 2x^3 of x clipped to [0, 1]."""
    x = min(1.0, max(0.0, x))
    return x * x * (3.0 - 2.0 * x)


def ramped_value(segment: CommandSegment, t: float, ramp_time: float) -> np.ndarray:
    """A segment's ramped command (3,) at t >= segment.start [s] over ramp_time [s]."""
    a = np.asarray(segment.initial, dtype=float)
    b = np.asarray(segment.target, dtype=float)
    sigma = 1.0 if ramp_time <= 0.0 else smoothstep((t - segment.start) / ramp_time)
    return a + sigma * (b - a)


def command_columns(
    command: CommandSchedule | None, t: npt.ArrayLike, stand_time: float, ramp_time: float
) -> dict[str, np.ndarray]:
    """The log columns ``cmd_vx``, ``cmd_vy``, ``cmd_yaw_rate`` at the times ``t``.

    Args:
        command: The run's command (None: zero all along).
        t: (N,) times [s].
        stand_time: The gait's stand [s].
        ramp_time: The gait's ramp [s].

    Returns:
        Each column (N,): the ramped command [m/s], [m/s], [rad/s].
    """
    ts = np.asarray(t, dtype=float).ravel()
    out = np.zeros((ts.size, 3))
    if command is not None:
        segs = command.segments(stand_time, ramp_time)
        starts = np.array([s.start for s in segs])
        idx = np.searchsorted(starts, ts, side="right") - 1
        for k, seg in enumerate(segs):
            sel = idx == k
            if not sel.any():
                continue
            a = np.asarray(seg.initial)
            b = np.asarray(seg.target)
            if ramp_time <= 0.0:
                sigma = np.ones(int(sel.sum()))
            else:
                x = np.clip((ts[sel] - seg.start) / ramp_time, 0.0, 1.0)
                sigma = x * x * (3.0 - 2.0 * x)
            out[sel] = a + sigma[:, None] * (b - a)
    return {f"cmd_{name}": out[:, j].copy() for j, name in enumerate(COMMAND_FIELDS)}


def _triple(v: np.ndarray) -> tuple[float, float, float]:
    return float(v[0]), float(v[1]), float(v[2])
