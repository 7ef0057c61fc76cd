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

from pathlib import Path

import numpy as np

from quadvmc.params import JOINT_NAMES, LEG_NAMES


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
)
"""Column names of the CSV log that every run has, in order."""

COLUMN_INDEX: dict[str, int] = {name: i for i, name in enumerate(COLUMNS)}

CONTROLLER_PREFIX = "ctrl_"
"""Prefix of the controller's own columns."""


def log_columns(channels: tuple[str, ...] = ()) -> tuple[str, ...]:
    """All columns of a run whose controller logs ``channels``."""
    return COLUMNS + tuple(CONTROLLER_PREFIX + c for c in channels)


def write_csv(path: str | Path, rows: np.ndarray, columns: tuple[str, ...] = COLUMNS) -> None:
    """Write log rows (N, len(columns)) with a header; floats written exactly (repr)."""
    rows = np.asarray(rows, dtype=float)
    if rows.ndim != 2 or rows.shape[1] != len(columns):
        raise ValueError(f"rows: expected shape (N, {len(columns)}), received {rows.shape}")
    np.savetxt(path, rows, delimiter=",", header=",".join(columns), comments="", fmt="%.17g")


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a log written by :func:`write_csv` into a dict of columns."""
    with open(path) as fh:
        header = fh.readline().strip().split(",")
    extra = header[len(COLUMNS) :]
    if tuple(header[: len(COLUMNS)]) != COLUMNS or not all(
        c.startswith(CONTROLLER_PREFIX) for c in extra
    ):
        raise ValueError(f"{path}: not a quadvmc log (unexpected header)")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(header)}
