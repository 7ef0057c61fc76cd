"""Error hierarchy of quadvmc.

Every error keeps the data that caused it, so a caller can inspect the bad
value instead of parsing a message.
"""

from __future__ import annotations

import math

import numpy as np


class QuadvmcError(Exception):
    """Base class of all quadvmc errors."""


class ParameterError(QuadvmcError, ValueError):
    """A parameter or input field has an invalid value.

    Attributes:
        field: Name of the offending field (dotted for nested configs).
        value: The value that was received.
    """

    def __init__(self, field: str, value: object, reason: str) -> None:
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field} = {value!r}: {reason}")

    def __reduce__(self) -> tuple[object, ...]:
        # rebuilt from its fields in a parent process (a pool's worker)
        return (type(self), (self.field, self.value, self.reason))


class ShapeError(QuadvmcError, ValueError):
    """An array argument has the wrong shape or contains NaN/inf."""

    def __init__(self, name: str, expected: str, received: object) -> None:
        self.name = name
        self.expected = expected
        self.received = received
        super().__init__(f"{name}: expected {expected}, received {received}")

    def __reduce__(self) -> tuple[object, ...]:
        # rebuilt from its fields in a parent process (a pool's worker)
        return (type(self), (self.name, self.expected, self.received))


class FootUnreachable(QuadvmcError, ValueError):
    """An IK target lies outside the leg's workspace.

    Attributes:
        leg: Leg name (RF, LF, LH, RH).
        distance: Distance [m] from the thigh joint to the target, in the leg plane.
        reach: The reachable interval [min, max] of that distance [m].
    """

    def __init__(self, leg: str, distance: float, reach: tuple[float, float]) -> None:
        self.leg = leg
        self.distance = float(distance)
        self.reach = (float(reach[0]), float(reach[1]))
        super().__init__(
            f"leg {leg}: target at distance {self.distance:.4f} m from the thigh joint is out "
            f"of reach [{self.reach[0]:.4f}, {self.reach[1]:.4f}] m"
        )

    def __reduce__(self) -> tuple[object, ...]:
        # rebuilt from its fields in a parent process (a pool's worker)
        return (type(self), (self.leg, self.distance, self.reach))


class JointLimitError(QuadvmcError, ValueError):
    """An IK solution exists but violates a joint position limit."""

    def __init__(self, leg: str, joint: str, angle: float, limits: tuple[float, float]) -> None:
        self.leg = leg
        self.joint = joint
        self.angle = float(angle)
        self.limits = (float(limits[0]), float(limits[1]))
        super().__init__(
            f"leg {leg}: target needs {joint} = {self.angle:.4f} rad, outside the joint "
            f"limits [{self.limits[0]:.4f}, {self.limits[1]:.4f}] rad"
        )

    def __reduce__(self) -> tuple[object, ...]:
        # rebuilt from its fields in a parent process (a pool's worker)
        return (type(self), (self.leg, self.joint, self.angle, self.limits))


class LogError(QuadvmcError, ValueError):
    """A run's ``log.csv`` is damaged or inconsistent.

    Attributes:
        path: The log file.
        row: The 1-based line of the file (1 = the header), or None for the whole file.
        column: The column's name, or None.
        reason: What is wrong there.
    """

    def __init__(self, path: str, row: int | None, column: str | None, reason: str) -> None:
        self.path = str(path)
        self.row = row
        self.column = column
        self.reason = reason
        where = "".join(
            [f", line {row}" if row is not None else "", f", column {column}" if column else ""]
        )
        super().__init__(f"{self.path}{where}: {reason}")

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.path, self.row, self.column, self.reason))


class SetupError(QuadvmcError, RuntimeError):
    """The environment cannot do what was asked (display, GL, ffmpeg, a cluster, a disk).

    Attributes:
        cause: What failed, as the system reported it.
        fix: What the user can do about it.
    """

    def __init__(self, cause: str, fix: str) -> None:
        self.cause = cause
        self.fix = fix
        super().__init__(f"{cause}; {fix}")

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.cause, self.fix))


def readable(value: float) -> str:
    """A number as a person reads it: ``1e+300`` rather than its 301 digits."""
    return f"{float(value):.4g}"


class SimulationError(QuadvmcError, RuntimeError):
    """A simulation diverged (NaN, MuJoCo warning).

    Attributes:
        time: Simulation time [s] at which it diverged (the start of the failing
            physics step, before MuJoCo's automatic reset), or None if unknown.
    """

    def __init__(self, message: str, time: float | None = None) -> None:
        self.time = time
        super().__init__(message)

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (str(self), self.time))


class RunInterrupted(QuadvmcError):
    """A run was stopped by a signal (SIGINT, SIGTERM) after writing what it had.

    Attributes:
        signum: The signal number (2 = SIGINT, 15 = SIGTERM).
        time: Simulation time [s] reached, or None (e.g. a whole ``reproduce``).
        out_dir: The run directory that holds the partial results, or None.
    """

    def __init__(self, signum: int, time: float | None = None, out_dir: str | None = None) -> None:
        self.signum = int(signum)
        self.time = time
        self.out_dir = out_dir
        import signal

        try:
            name = signal.Signals(self.signum).name
        except ValueError:
            name = f"signal {self.signum}"
        self.signal_name = name
        at = f" at t = {time:.3f} s" if time is not None else ""
        where = f"; {out_dir} holds the results up to then" if out_dir else ""
        super().__init__(f"interrupted by {name}{at}{where}")

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.signum, self.time, self.out_dir))

    @property
    def exit_code(self) -> int:
        """The shell's convention for a process ended by a signal: 128 + signum."""
        return 128 + self.signum


REAL_KINDS = "biuf"
_FLOAT64 = np.dtype(np.float64)
_SMALL = 16  # arrays up to this size are summed in Python (faster than numpy for them)
"""numpy dtype kinds accepted as real numbers (bool, signed, unsigned, float)."""


def as_array(x: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    """Convert to a float array of a given shape, rejecting NaN and inf.

    Args:
        x: Array-like input.
        shape: Expected shape; ``-1`` in a position accepts any length there.
        name: Argument name used in the error message.

    Raises:
        ShapeError: When the shape differs or a value is not finite.
    """
    if type(x) is np.ndarray and x.dtype == _FLOAT64 and x.shape == shape:
        # fast path for the common case; a non-finite or overflowing sum falls through
        if math.isfinite(sum(x.ravel().tolist()) if x.size <= _SMALL else float(x.sum())):
            return x
    raw = x if isinstance(x, np.ndarray) else None
    if raw is None:
        try:
            raw = np.asarray(x)
        except (TypeError, ValueError):  # ragged nesting
            raw = None
    if raw is not None and raw.dtype.kind not in REAL_KINDS + "O":
        raise ShapeError(
            name, f"a real array of shape {shape}", f"dtype {raw.dtype}, shape {raw.shape}"
        )
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(name, f"a real array of shape {shape}", repr(x)) from exc
    if arr.ndim != len(shape) or any(
        s != -1 and s != a for s, a in zip(shape, arr.shape, strict=False)
    ):
        raise ShapeError(name, f"shape {shape}", f"shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ShapeError(name, "finite values", f"non-finite values in {arr!r}")
    return arr


_HUGE_INT = 10**300  # larger ints have no float (the largest float is 1.8e308)


def check_finite(name: str, value: object) -> float:
    """``value`` as a float; :class:`ParameterError` unless it is a finite real number.

    Booleans are refused (``True`` is not a gain).
    """
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > _HUGE_INT:
        # float() would overflow; the message says its size, not its digits
        raise ParameterError(
            name, f"an integer of {len(str(abs(value)))} digits", "expected a finite number"
        )
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.integer, np.floating))
        or not math.isfinite(float(value))
    ):
        raise ParameterError(name, value, "expected a finite number")
    return float(value)


def check_positive(name: str, value: object) -> float:
    """``value`` as a float; :class:`ParameterError` unless finite and > 0."""
    v = check_finite(name, value)
    if v <= 0.0:
        raise ParameterError(name, value, "expected a positive finite number")
    return v


def check_nonnegative(name: str, value: object) -> float:
    """``value`` as a float; :class:`ParameterError` unless finite and >= 0."""
    v = check_finite(name, value)
    if v < 0.0:
        raise ParameterError(name, value, "expected a non-negative finite number")
    return v
