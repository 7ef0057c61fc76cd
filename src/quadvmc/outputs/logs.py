"""The time-series log of a run: column names, CSV writing and reading.

One row per logged control tick. Units are SI (m, rad, s, N, N m); the plots
convert to degrees and millimetres. Columns, in order:

* ``time``;
* base pose: ``x y z`` (CoM in {w}), ``qw qx qy qz`` (MuJoCo order), ``roll pitch yaw``;
* base velocity: ``vx vy vz`` (in {w}), ``wx wy wz`` (in {s});
* plan: ``x_plan y_plan z_plan vx_plan`` (the planned CoM path);
* external force on the trunk: ``push_fx push_fy push_fz`` [N] in {w};
* per joint ``<leg>_<joint>`` in LEG_NAMES x JOINT_NAMES order: ``q_...``,
  ``qd_...``, ``tau_...`` (actuator torque [N m], after the torque limit);
* ``contact_<leg>`` (1 = foot touches the floor), ``stance_<leg>`` (1 = planned stance);
* then the controller's own signals, ``ctrl_<channel>`` for each of its
  ``log_channels`` (e.g. ``ctrl_est_vx`` the estimated velocity, ``ctrl_body_fx``
  the body force it asks for [N] in {w}); which ones depends on the controller.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np

from quadvmc.errors import LogError
from quadvmc.model.params import JOINT_NAMES, LEG_NAMES


def _joint_columns() -> list[str]:
    joints = [f"{leg}_{j}" for leg in LEG_NAMES for j in JOINT_NAMES]
    return [f"q_{n}" for n in joints] + [f"qd_{n}" for n in joints] + [f"tau_{n}" for n in joints]


COLUMNS: tuple[str, ...] = tuple(
    [
        "time",
        "x",
        "y",
        "z",
        "qw",
        "qx",
        "qy",
        "qz",
        "roll",
        "pitch",
        "yaw",
        "vx",
        "vy",
        "vz",
        "wx",
        "wy",
        "wz",
        "x_plan",
        "y_plan",
        "z_plan",
        "vx_plan",
        "push_fx",
        "push_fy",
        "push_fz",
    ]
    + _joint_columns()
    + [f"contact_{leg}" for leg in LEG_NAMES]
    + [f"stance_{leg}" for leg in LEG_NAMES]
    + ["cmd_vx", "cmd_vy", "cmd_yaw_rate"]  # COMMAND_COLUMNS
)
"""Column names of the CSV log that every run has, in order."""

COLUMN_INDEX: dict[str, int] = {name: i for i, name in enumerate(COLUMNS)}

COMMAND_COLUMNS: tuple[str, ...] = ("cmd_vx", "cmd_vy", "cmd_yaw_rate")
"""The commanded velocity's columns, the last of :data:`COLUMNS`."""

_COLUMNS_BEFORE_COMMAND = COLUMNS[: -len(COMMAND_COLUMNS)]

CONTROLLER_PREFIX = "ctrl_"
"""Prefix of the controller's own columns."""


def log_columns(channels: tuple[str, ...] = ()) -> tuple[str, ...]:
    """All columns of a run whose controller logs ``channels``."""
    return COLUMNS + tuple(CONTROLLER_PREFIX + c for c in channels)


def write_csv(path: str | Path, rows: np.ndarray, columns: tuple[str, ...] = COLUMNS) -> None:
    """Write log rows (N, len(columns)) with a header; every number exactly
    (:func:`csv_lines`)."""
    rows = np.asarray(rows, dtype=float)
    if rows.ndim != 2 or rows.shape[1] != len(columns):
        raise ValueError(f"rows: expected shape (N, {len(columns)}), received {rows.shape}")
    with open(path, "w") as fh:
        fh.write(",".join(columns) + "\n")
        fh.write(csv_lines(rows))


def csv_lines(rows: np.ndarray) -> str:
    """The CSV lines of rows (N, M) of floats, no header: each number as the shortest
    text that reads back as the same float (so a log read back is the run's numbers,
    bit for bit; ``nan``, ``inf``, ``-inf`` as such).

    The text is made by pyarrow's CSV writer (C++), about twice as fast as Python's
    ``%.17g``, which matters: a log row is ~110 numbers, written every 10 ms of
    simulated time.
    """
    import pyarrow as pa
    import pyarrow.csv as pa_csv

    rows = np.asarray(rows, dtype=np.float64)
    if rows.ndim != 2:
        raise ValueError(f"rows: expected shape (N, M), received {rows.shape}")
    if rows.shape[0] == 0:
        return ""
    columns = np.ascontiguousarray(rows.T)
    batch = pa.RecordBatch.from_arrays(
        [pa.array(c) for c in columns], names=[str(i) for i in range(len(columns))]
    )
    sink = pa.BufferOutputStream()
    pa_csv.write_csv(batch, sink, pa_csv.WriteOptions(include_header=False))
    text: str = sink.getvalue().to_pybytes().decode("ascii")
    return text


class CsvLogWriter:
    """A log written as the run goes: header first, then rows appended.

    The bytes are those :func:`write_csv` writes for the same rows, so
    :func:`read_csv` reads it and the same seed gives the same file. Rows are
    held until :meth:`flush` (the run loop flushes every simulated second); then
    they are formatted (:func:`csv_lines`) and written whole by one writer thread,
    in order, while the run goes on: the formatting (about 2 ms a simulated second
    of a default log) runs outside the loop's thread, in C++ without the GIL. A
    killed run loses at most its last two seconds, and its file never ends in half a
    row. An error of the writer thread (a full disk) is raised by the next
    :meth:`flush` or by :meth:`close`, which waits for every row to be written.

    Args:
        path: The CSV file (created or truncated).
        columns: Column names (default :data:`COLUMNS`).
    """

    def __init__(self, path: str | Path, columns: Sequence[str] = COLUMNS) -> None:
        self.path = Path(path)
        self.columns = tuple(columns)
        self._fh: IO[str] | None = open(self.path, "w")
        self._fh.write(",".join(self.columns) + "\n")
        self._fh.flush()
        self._pending: list[Sequence[float]] = []  # whole rows, formatted at the flush
        self._thread: Any = None  # the writer (a one-thread executor), made at the first flush
        self._jobs: list[Any] = []  # its futures not yet checked
        self.rows = 0

    def write(self, row: Sequence[float]) -> None:
        """Append one row (len(columns) numbers)."""
        if self._fh is None:
            raise ValueError(f"{self.path}: log already closed")
        if len(row) != len(self.columns):
            raise ValueError(f"row: expected {len(self.columns)} values, received {len(row)}")
        self._pending.append(tuple(row))  # a copy: the caller may reuse its row
        self.rows += 1

    def flush(self) -> None:
        """Hand the rows written so far to the writer thread (which writes them to the
        operating system); raise an error the thread met since the last flush."""
        if self._fh is not None and self._pending:
            rows = np.array(self._pending, dtype=float).reshape(-1, len(self.columns))
            self._pending = []
            if self._thread is None:
                from concurrent.futures import ThreadPoolExecutor

                self._thread = ThreadPoolExecutor(max_workers=1, thread_name_prefix="quadvmc-log")
            self._jobs.append(self._thread.submit(_write_rows, self._fh, rows))
        self._check_jobs(wait=False)

    def _check_jobs(self, wait: bool) -> None:
        """Drop the finished jobs (all, after waiting, with ``wait``), raising the first
        error among them."""
        while self._jobs and (wait or self._jobs[0].done()):
            job = self._jobs.pop(0)  # in order; an error raised once
            job.result()  # raises the thread's error

    def close(self) -> None:
        """Flush, wait for every row to be written, and close (again: nothing)."""
        if self._fh is None:
            return
        try:
            self.flush()
        finally:
            try:
                self._check_jobs(wait=True)
            finally:
                if self._thread is not None:
                    self._thread.shutdown(wait=True)
                    self._thread = None
                self._fh.close()
                self._fh = None

    def __enter__(self) -> CsvLogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _write_rows(fh: IO[str], rows: np.ndarray) -> None:
    """The writer thread's job: rows formatted and written, handed to the OS."""
    fh.write(csv_lines(rows))
    fh.flush()


class RowBuffer:
    """Rows of floats that grow as a run goes, in fixed-size numpy chunks.

    Memory follows the rows actually recorded (8 bytes a number), not the
    configured duration.

    Args:
        width: Numbers per row.
        chunk: Rows per chunk.
    """

    def __init__(self, width: int, chunk: int = 4096) -> None:
        self.width = int(width)
        self._chunk = int(chunk)
        self._full: list[np.ndarray] = []
        self._rows: list[tuple[float, ...]] = []  # the current chunk, as tuples

    def append(self, row: Sequence[float]) -> None:
        """Add one row (a list append; a full chunk becomes one numpy block)."""
        if len(row) != self.width:
            raise ValueError(f"row: expected {self.width} values, received {len(row)}")
        rows = self._rows
        rows.append(tuple(row))  # a copy (no copy of a tuple), as numpy would keep
        if len(rows) == self._chunk:
            self._full.append(_rows_array(rows, self.width))
            rows.clear()

    def __len__(self) -> int:
        return len(self._full) * self._chunk + len(self._rows)

    def array(self) -> np.ndarray:
        """All rows as one (N, width) array (a copy)."""
        cur = _rows_array(self._rows, self.width)
        return np.concatenate([*self._full, cur], axis=0)


def _rows_array(rows: list[tuple[float, ...]], width: int) -> np.ndarray:
    """Rows of ``width`` floats as one (N, width) array (numpy's fastest way from
    Python floats: one flat iteration)."""
    flat = itertools.chain.from_iterable(rows)
    return np.fromiter(flat, dtype=float, count=len(rows) * width).reshape(-1, width)


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a log written by :func:`write_csv` into a dict of columns.

    The one reader of run logs: it refuses a damaged or inconsistent file rather
    than return columns that would mislead (a video, a figure).

    Raises:
        LogError: Not UTF-8 text, an unexpected header, no rows, a row with another
            number of fields or a field that is not a finite number (naming its line
            and column), or times that do not increase.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise LogError(
            str(path),
            None,
            None,
            f"not a text file ({exc.reason} at byte "
            f"{exc.start}); the log is damaged: rerun the simulation",
        ) from None
    lines = text.splitlines()
    if not lines or not lines[0].strip():
        raise LogError(str(path), None, None, "empty file; rerun the simulation")
    header = lines[0].strip().split(",")
    # a log from before the command columns existed reads as it was written
    expected = COLUMNS if tuple(header[: len(COLUMNS)]) == COLUMNS else _COLUMNS_BEFORE_COMMAND
    extra = header[len(expected) :]
    if tuple(header[: len(expected)]) != expected or not all(
        c.startswith(CONTROLLER_PREFIX) for c in extra
    ):
        bad = next(
            (i for i, (a, b) in enumerate(zip(header, COLUMNS, strict=False)) if a != b),
            min(len(header), len(COLUMNS)),
        )
        got = header[bad] if bad < len(header) else "(missing)"
        want = COLUMNS[bad] if bad < len(COLUMNS) else f"a {CONTROLLER_PREFIX}... column"
        raise LogError(
            str(path),
            1,
            got,
            f"not a quadvmc log (header field {bad + 1} is {got!r}, expected {want!r})",
        )
    if len(set(header)) != len(header):
        raise LogError(str(path), 1, None, "a column name appears twice in the header")
    width = len(header)
    body = [(n, line) for n, line in enumerate(lines[1:], start=2) if line.strip()]
    if not body:
        raise LogError(str(path), None, None, "a header and no rows; rerun the simulation")
    try:  # numpy's parser for a sound file; the slow scan below only names a fault
        data = np.loadtxt([line for _, line in body], delimiter=",", ndmin=2)
    except ValueError:
        data = None
    if data is None or data.shape[1] != width:
        _find_bad_row(str(path), header, body)
        raise LogError(str(path), None, None, "unreadable rows")  # pragma: no cover
    finite = np.isfinite(data)
    if not finite.all():
        k, i = (int(v[0]) for v in np.nonzero(~finite))
        raise LogError(str(path), body[k][0], header[i], "not a finite number (NaN or inf)")
    dt = np.diff(data[:, 0])
    if np.any(dt <= 0.0):
        k = int(np.argmax(dt <= 0.0))
        raise LogError(
            str(path),
            body[k + 1][0],
            "time",
            f"time {data[k + 1, 0]:g} s does not follow {data[k, 0]:g} s (rows out of order)",
        )
    return {name: data[:, i] for i, name in enumerate(header)}


def _find_bad_row(path: str, header: list[str], body: list[tuple[int, str]]) -> None:
    """Raise :class:`LogError` for the first row with a wrong field count or a field
    that is not a number."""
    width = len(header)
    for n, line in body:
        fields = line.split(",")
        if len(fields) != width:
            raise LogError(
                path, n, None, f"{len(fields)} fields, expected {width} (a cut or damaged row)"
            )
        for name, f in zip(header, fields, strict=True):
            try:
                float(f)
            except ValueError:
                raise LogError(path, n, name, f"{f.strip()!r} is not a number") from None
