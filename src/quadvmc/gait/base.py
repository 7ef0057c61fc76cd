"""The gait interface: a command in, per leg a contact schedule and a foot trajectory out.

A gait turns a :class:`GaitCommand` (speed and yaw rate in the heading frame) into,
at every time t [s]:

* per leg (LEG_NAMES order RF, LF, LH, RH): planned stance or swing, the phase in
  [0, 1) within the current stance or swing, the time that phase started and its
  length;
* the planned feet relative to the planned CoM in the heading frame {h} (position,
  velocity, acceleration), a swing foot on :func:`swing_foot_into` between its
  lift-off and touchdown points;
* the body's planned planar motion (x, y, yaw and their rates) and the commanded
  (ramped) velocity of this tick.

Compiled controller kernels read one tick's schedule from a :class:`GaitSchedule`:
two preallocated arrays, ``planned_stance`` (4,) bool and ``values`` (float64), whose
named fields (``phase``, ``feet``, ...) are views given by :func:`schedule_views`,
the one place their layout lives. A gait writes them with its compiled
``schedule_kernel(params, table, hips, t, planned_stance, values)`` (one call a
tick, :meth:`Gait.schedule_into`); the controller's kernel takes the two arrays.

Adding a gait
-------------
One module and one registration (see ``examples/custom_gait.py``):

1. a frozen parameters dataclass that checks itself (units in its docstring);
2. a :class:`Gait` subclass whose ``__init__`` fills ``kernel_params`` (1-D, named
   by index constants from a dataclass, :func:`field_indices`), ``kernel_table``
   (2-D) and ``kernel_hips`` (4, 3), and whose ``schedule_kernel`` is a
   :func:`quadvmc.jit.kernel` of the signature above that fills every field;
3. ``register_gait(name, ParamsType, factory, description)`` from
   :mod:`quadvmc.gait.registry`, with ``factory(robot, params, command) -> Gait``.

Every query (:meth:`Gait.in_stance`, :meth:`Gait.foot_targets`, ...) follows from
the schedule kernel, so the interpreted and the compiled plan are the same source.
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from quadvmc.errors import ParameterError, as_array, check_finite, check_positive
from quadvmc.gait.swing import swing_foot_into
from quadvmc.jit import kernel, python_version
from quadvmc.model.params import RobotParams

N_LEGS = 4
"""Legs of a gait, in LEG_NAMES order."""


def field_indices(cls: type) -> tuple[int, ...]:
    """Indices 0, 1, ... of a dataclass's fields, in their order, for module constants.

    A kernel's parameter vector is named by unpacking this into one constant per field
    (``A, B = field_indices(Layout)``); :func:`as_kernel_vector` fills it in that order.
    """
    if not dataclasses.is_dataclass(cls):
        raise ParameterError("cls", cls, "expected a dataclass")
    return tuple(range(len(dataclasses.fields(cls))))


def as_kernel_vector(layout: object) -> np.ndarray:
    """A dataclass instance's fields as a float64 vector, in :func:`field_indices` order."""
    if not dataclasses.is_dataclass(layout) or isinstance(layout, type):
        raise ParameterError("layout", layout, "expected a dataclass instance")
    return np.array(dataclasses.astuple(layout), dtype=float)


# ---------------------------------------------------------------------- command
@dataclass(frozen=True)
class GaitCommand:
    """The commanded body velocity in the heading frame (x forward, y left, z up).

    Attributes:
        vx: Forward speed [m/s].
        vy: Lateral speed [m/s], positive to the left.
        yaw_rate: Turning rate [rad/s], positive counter-clockwise seen from above.
    """

    vx: float = 0.0
    vy: float = 0.0
    yaw_rate: float = 0.0

    def __post_init__(self) -> None:
        for name in ("vx", "vy", "yaw_rate"):
            object.__setattr__(self, name, check_finite(f"command.{name}", getattr(self, name)))

    def as_array(self) -> np.ndarray:
        """(vx [m/s], vy [m/s], yaw_rate [rad/s])."""
        return np.array((self.vx, self.vy, self.yaw_rate))


# --------------------------------------------------------------------- schedule
SCHEDULE_FIELDS: tuple[tuple[str, tuple[int, ...]], ...] = (
    ("phase", (N_LEGS,)),
    ("phase_start", (N_LEGS,)),
    ("phase_length", (N_LEGS,)),
    ("clock", (2,)),
    ("body_ref", (3, 3)),
    ("velocity", (3,)),
    ("feet", (3, N_LEGS, 3)),
)
"""The float fields of a :class:`GaitSchedule`'s ``values``, in layout order."""


def _offsets(fields: tuple[tuple[str, tuple[int, ...]], ...]) -> tuple[int, ...]:
    out, at = [], 0
    for _, shape in fields:
        out.append(at)
        at += math.prod(shape)
    return (*out, at)


(_PHASE, _PHASE_START, _PHASE_LENGTH, _CLOCK, _BODY_REF, _VELOCITY, _FEET, SCHEDULE_SIZE) = (
    _offsets(SCHEDULE_FIELDS)
)


@kernel
def schedule_views(
    values: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The named fields of a schedule's ``values`` (SCHEDULE_SIZE,), as views.

    Returns:
        (phase (4,) in [0, 1) within each leg's current stance or swing,
        phase_start (4,) [s] when it began, phase_length (4,) [s] its duration,
        clock (2,): whole gait cycles since walking began (-1 while standing) and the
        phase in [0, 1) of the cycle,
        body_ref (3, 3): the planned body in {w}, rows position / velocity /
        acceleration, columns x [m], y [m], yaw [rad] (and their rates),
        velocity (3,): the commanded (ramped) vx, vy [m/s], yaw rate [rad/s] of this
        tick in the heading frame,
        feet (3, 4, 3): planned feet relative to the planned CoM in {h}: positions
        [m], velocities [m/s], accelerations [m/s^2]).
    """
    return (
        values[_PHASE:_PHASE_START],
        values[_PHASE_START:_PHASE_LENGTH],
        values[_PHASE_LENGTH:_CLOCK],
        values[_CLOCK:_BODY_REF],
        values[_BODY_REF:_VELOCITY].reshape(3, 3),
        values[_VELOCITY:_FEET],
        values[_FEET:SCHEDULE_SIZE].reshape(3, N_LEGS, 3),
    )


class GaitSchedule:
    """One tick's schedule in preallocated arrays (see :func:`schedule_views`).

    Attributes:
        planned_stance: (4,) bool, planned contact per leg.
        values: (SCHEDULE_SIZE,) float64 holding every other field; ``phase``,
            ``phase_start``, ``phase_length``, ``clock``, ``body_ref``, ``velocity``
            and ``feet`` are views of it.
    """

    def __init__(self) -> None:
        self.planned_stance = np.ones(N_LEGS, dtype=bool)
        self.values = np.zeros(SCHEDULE_SIZE)
        (
            self.phase,
            self.phase_start,
            self.phase_length,
            self.clock,
            self.body_ref,
            self.velocity,
            self.feet,
        ) = python_version(schedule_views)(self.values)


ScheduleKernel = Callable[[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray, np.ndarray], int]
"""``(params, table, hips, t, planned_stance, values) -> status`` (0)."""


def check_time(t: object) -> float:
    """t as a float; ParameterError unless finite and >= 0 [s]."""
    if not isinstance(t, (int, float, np.integer, np.floating)) or isinstance(t, bool):
        raise ParameterError("t", t, "expected a finite time >= 0 [s]")
    if not (0.0 <= float(t) < math.inf):
        raise ParameterError("t", t, "expected a finite time >= 0 [s]")
    return float(t)


@dataclass(frozen=True)
class GaitPattern:
    """A gait as a periodic pattern (what a command schedule switches between).

    Attributes:
        offsets: Phase offset per leg in [0, 1), LEG_NAMES order: leg i stands for
            frac(theta + offset_i) in [0, duty), theta the cycles since walking began.
        duty: Each leg's stance share of the cycle, in (0, 1] (1: standing).
        cycle_time: Gait cycle T [s].
        lift_height: Swing lift H [m].
        stance_height: S0 [m], hip joint to foot centre in stance.
    """

    offsets: tuple[float, float, float, float]
    duty: float
    cycle_time: float
    lift_height: float
    stance_height: float


# ------------------------------------------------------------------------ gait
class Gait(ABC):
    """A gait: contact schedule, foot trajectories and body plan, driven by a command.

    Subclasses set ``params``, ``robot``, ``command``, ``kernel_params``,
    ``kernel_table`` and ``kernel_hips`` in ``__init__`` and give the compiled
    :attr:`schedule_kernel`; every query below follows from it.
    """

    params: Any
    robot: RobotParams
    command: GaitCommand
    kernel_params: np.ndarray
    kernel_table: np.ndarray
    kernel_hips: np.ndarray

    @property
    @abstractmethod
    def schedule_kernel(self) -> ScheduleKernel:
        """The compiled writer of one tick's schedule (module docstring)."""

    @property
    @abstractmethod
    def cycle_time(self) -> float:
        """Duration of one gait cycle [s]."""

    @property
    @abstractmethod
    def stand_time(self) -> float:
        """Time [s] standing on four feet before the gait starts."""

    @property
    @abstractmethod
    def nominal_com_height(self) -> float:
        """Planned (constant) CoM height above the ground [m]."""

    @property
    def ramp_time(self) -> float:
        """Time [s] over which a command is ramped in (the params' ``ramp_time``)."""
        return float(getattr(self.params, "ramp_time", 0.0))

    @property
    def pattern(self) -> GaitPattern:
        """The gait as a periodic pattern, for command schedules; a gait without one
        cannot be switched to (ParameterError)."""
        raise ParameterError("gait", type(self).__name__, "has no periodic pattern")

    @property
    def kernel_args(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(params, table, hips): the schedule kernel's leading arguments."""
        return self.kernel_params, self.kernel_table, self.kernel_hips

    def schedule_into(self, t: float, out: GaitSchedule) -> GaitSchedule:
        """Write the schedule at time t [s] (>= 0) into ``out``; returns ``out``."""
        t = check_time(t)
        self.schedule_kernel(
            self.kernel_params, self.kernel_table, self.kernel_hips, t,
            out.planned_stance, out.values,
        )  # fmt: skip
        return out

    def schedule(self, t: float) -> GaitSchedule:
        """The schedule at time t [s] in new arrays."""
        return self.schedule_into(t, GaitSchedule())

    def in_stance(self, t: float) -> np.ndarray:
        """Planned contact (4,) bool in LEG_NAMES order."""
        return self.schedule(t).planned_stance

    def swing_progress(self, t: float) -> np.ndarray:
        """Swing progress (4,) in [0, 1] of swinging legs; NaN for legs in stance."""
        s = self.schedule(t)
        return np.where(s.planned_stance, math.nan, s.phase)

    def foot_targets(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Planned feet in {h} relative to the planned CoM: (p [m], v [m/s],
        a [m/s^2]), each (4, 3) in LEG_NAMES order."""
        feet = self.schedule(t).feet
        return feet[0], feet[1], feet[2]

    def body_reference(self, t: float) -> np.ndarray:
        """The planned body (3, 3) in {w}: rows position / velocity / acceleration,
        columns x [m], y [m], yaw [rad] (and their rates)."""
        return self.schedule(t).body_ref

    def commanded_velocity(self, t: float) -> np.ndarray:
        """The commanded (ramped) (vx [m/s], vy [m/s], yaw rate [rad/s]) at t [s]."""
        return self.schedule(t).velocity

    def phase(self, t: float) -> float:
        """Phase in [0, 1) of the gait cycle at t [s] (0 while standing)."""
        clock = self.schedule(t).clock
        return float(clock[1]) if clock[0] >= 0.0 else 0.0

    def log_plan(self, t: float) -> tuple[float, float, tuple[float, ...]]:
        """The plan's part of a log row at t [s]: the planned CoM's x [m] and x velocity
        [m/s] in {w} and the planned contact (4,) as 1.0 / 0.0, from one schedule."""
        s = self.schedule(t)
        return (
            float(s.body_ref[0, 0]),
            float(s.body_ref[1, 0]),
            tuple(1.0 if c else 0.0 for c in s.planned_stance.tolist()),
        )

    def body_positions(self, t: npt.ArrayLike) -> np.ndarray:
        """The planned CoM's x [m] in {w} at every time of ``t`` [s] (any shape)."""
        ts = np.asarray(t, dtype=float)
        out = np.empty(ts.size)
        s = GaitSchedule()
        for i, ti in enumerate(ts.ravel().tolist()):
            out[i] = self.schedule_into(ti, s).body_ref[0, 0]
        return out.reshape(ts.shape)

    def lateral_positions(self, t: npt.ArrayLike) -> np.ndarray:
        """The planned CoM's y [m] in {w} at every time of ``t`` [s] (any shape)."""
        ts = np.asarray(t, dtype=float)
        out = np.empty(ts.size)
        s = GaitSchedule()
        for i, ti in enumerate(ts.ravel().tolist()):
            out[i] = self.schedule_into(ti, s).body_ref[0, 1]
        return out.reshape(ts.shape)

    def commanded_velocities(self, t: npt.ArrayLike) -> np.ndarray:
        """The commanded (ramped) (vx [m/s], vy [m/s], yaw rate [rad/s]) at every time
        of ``t`` [s]: shape ``t.shape + (3,)`` (:meth:`commanded_velocity`)."""
        ts = np.asarray(t, dtype=float)
        out = np.empty((ts.size, 3))
        s = GaitSchedule()
        for i, ti in enumerate(ts.ravel().tolist()):
            out[i] = self.schedule_into(ti, s).velocity
        return out.reshape((*ts.shape, 3))

    def swing_trajectory(
        self,
        lift_off: npt.ArrayLike,
        touchdown: npt.ArrayLike,
        u: float,
        duration: float,
        lift_height: float,
        body_velocity: npt.ArrayLike = (0.0, 0.0, 0.0),
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A swing foot relative to the hip (:func:`swing_foot_into`).

        Args:
            lift_off, touchdown: (3,) points relative to the hip [m].
            u: Time since lift-off [s], within [0, duration].
            duration: Swing duration [s], > 0.
            lift_height: Lift H [m], >= 0.
            body_velocity: (3,) the hip's velocity during the swing [m/s].

        Returns:
            (p [m], v [m/s], a [m/s^2]), each (3,).
        """
        p_lo = as_array(lift_off, (3,), "lift_off")
        p_td = as_array(touchdown, (3,), "touchdown")
        v = as_array(body_velocity, (3,), "body_velocity")
        T = check_positive("duration", duration)
        H = check_finite("lift_height", lift_height)
        if H < 0.0:
            raise ParameterError("lift_height", lift_height, "expected >= 0 [m]")
        u = check_finite("u", u)
        if not 0.0 <= u <= T:
            raise ParameterError("u", u, f"expected a time within [0, {T}] s")
        out = np.empty((3, 3))
        swing_foot_into(p_lo, p_td, v, H, u, T, out)
        return out[0], out[1], out[2]
