"""Metrics of a run (the quantities the paper reports), from its time series.

Definitions (also in docs/experiments.md):

* ``roll_range_deg``, ``pitch_range_deg``: [min, max] of roll and pitch after
  ``metrics_start`` (the paper: 2.3 s), up to the end or the fall.
* ``lateral_range_mm``, ``vertical_range_mm``: [min, max] of the CoM's deviation
  from its planned path (y - y_plan, z - z_plan) over the same window.
* ``push_*_range_*`` (push runs): the same four ranges from the push's start on.
* ``steady_*_range_*``: the same four ranges from ``steady_start`` (the end of
  the ramp plus one gait cycle) on: the steady trot, without the start-up transient.
* ``yaw_final_deg``: heading at the end; ``lateral_offset_end_mm`` the lateral
  CoM deviation from the planned path at the end, ``lateral_drift_mm`` its mean
  over the last gait cycle (the drift, without the sway within a step).
* ``distance_m``: forward CoM displacement x(end) - x(0); ``planned_distance_m``
  the plan's over the same time.
* ``recovery_lateral_s``, ``recovery_vertical_s`` (push runs): each signal is
  averaged over one gait cycle (a centred moving mean, which removes the gait's
  own oscillation); the band is the mean of that average over two cycles
  ending half a cycle before the push (so the centred mean has not yet seen it),
  +/- max(a floor, 3 standard deviations); the recovery time is the time from
  the push's start until the average enters the band for good (0 if it never
  left it; None if it is still outside at the end of the run).
  The lateral signal is the lateral CoM *velocity* (floor 0.02 m/s): x and y
  are velocity controlled (eq. 40), so after a push the body keeps a lateral
  offset that nothing pulls back, and a position band would never be re-entered.
  The position-based figure is reported too, as ``recovery_lateral_position_s``
  (floor 5 mm), with the final offset ``lateral_offset_mm``. The vertical signal
  is z - z_plan (floor 2 mm): height is position controlled.
* ``tracking_vx_rms``, ``tracking_vy_rms`` [m/s], ``tracking_yaw_rate_rms`` [rad/s]:
  the RMS of the one-cycle centred moving mean of the body's velocity in the heading
  frame (vx, vy: the CoM velocity turned by -yaw; the yaw rate) against the command
  (``cmd_vx``, ``cmd_vy``, ``cmd_yaw_rate``), over the samples at least
  ``TRACKING_SETTLE_S`` after the last command change (:func:`tracking_errors`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

BAND_MIN_LATERAL_MM = 5.0
"""Smallest half-width [mm] of the lateral position recovery band."""

BAND_MIN_LATERAL_VELOCITY = 0.02
"""Smallest half-width [m/s] of the lateral velocity recovery band."""

BAND_MIN_VERTICAL_MM = 2.0
"""Smallest half-width [mm] of the vertical recovery band."""


TRACKING_SETTLE_S = 2.0
"""Time [s] after a command change before its tracking error counts."""


def heading_velocity(series: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The body's velocity in the heading frame from ``t``, ``x``, ``y``, ``yaw``.

    Returns:
        (vx [m/s] forward, vy [m/s] to the left, yaw rate [rad/s]), each of t's shape:
        the CoM's world velocity (central differences) turned by -yaw, and the
        unwrapped yaw's rate.
    """
    t = np.asarray(series["t"], dtype=float)
    if t.size < 2:
        return np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)
    yaw = np.unwrap(np.asarray(series["yaw"], dtype=float))
    vx_w = np.gradient(np.asarray(series["x"], dtype=float), t)
    vy_w = np.gradient(np.asarray(series["y"], dtype=float), t)
    c, s = np.cos(yaw), np.sin(yaw)
    return c * vx_w + s * vy_w, -s * vx_w + c * vy_w, np.gradient(yaw, t)


def tracking_rms(
    t: np.ndarray,
    value: np.ndarray,
    command: np.ndarray,
    change_times: tuple[float, ...],
    cycle_time: float,
    settle: float = TRACKING_SETTLE_S,
) -> float | None:
    """RMS of the one-cycle moving mean of ``value`` against ``command`` over the
    samples at least ``settle`` [s] after the last of ``change_times`` [s] before
    them; samples before the first change do not count (None without samples).
    Uniformly sampled t [s]."""
    t = np.asarray(t, dtype=float)
    changes = np.sort(np.asarray(change_times, dtype=float))
    last = np.full(t.shape, np.inf)
    if changes.size:
        idx = np.searchsorted(changes, t, side="right") - 1
        last = np.where(idx >= 0, changes[np.maximum(idx, 0)], np.inf)
    window = t - last >= settle
    if not window.any():
        return None
    err = moving_mean(t, np.asarray(value, dtype=float), cycle_time) - np.asarray(command)
    return float(np.sqrt(np.mean(err[window] ** 2)))


def tracking_errors(
    series: dict[str, np.ndarray],
    change_times: tuple[float, ...],
    cycle_time: float,
    settle: float = TRACKING_SETTLE_S,
) -> dict[str, float | None]:
    """``tracking_vx_rms``, ``tracking_vy_rms`` [m/s] and ``tracking_yaw_rate_rms``
    [rad/s] (module docstring).

    Args:
        series: ``t``, ``x``, ``y``, ``yaw`` and the command ``cmd_vx``, ``cmd_vy``,
            ``cmd_yaw_rate`` (:func:`quadvmc.gait.command_columns`) at every tick.
        change_times: When the command changed [s]: the end of the stand (where it
            takes effect) and the schedule's step times.
        cycle_time: The gait cycle [s], the moving mean's window.
        settle: Time [s] after each change before the error counts.
    """
    vx, vy, wz = heading_velocity(series)
    t = series["t"]
    return {
        "tracking_vx_rms": tracking_rms(t, vx, series["cmd_vx"], change_times, cycle_time, settle),
        "tracking_vy_rms": tracking_rms(t, vy, series["cmd_vy"], change_times, cycle_time, settle),
        "tracking_yaw_rate_rms": tracking_rms(
            t, wz, series["cmd_yaw_rate"], change_times, cycle_time, settle
        ),
    }


def tracking_vx_rms(
    series: dict[str, np.ndarray], change_times: tuple[float, ...], cycle_time: float
) -> float | None:
    """Forward-speed tracking error [m/s] (:func:`tracking_errors`)."""
    return tracking_errors(series, change_times, cycle_time)["tracking_vx_rms"]


def tracking_vy_rms(
    series: dict[str, np.ndarray], change_times: tuple[float, ...], cycle_time: float
) -> float | None:
    """Lateral-speed tracking error [m/s] (:func:`tracking_errors`)."""
    return tracking_errors(series, change_times, cycle_time)["tracking_vy_rms"]


def tracking_yaw_rate_rms(
    series: dict[str, np.ndarray], change_times: tuple[float, ...], cycle_time: float
) -> float | None:
    """Yaw-rate tracking error [rad/s] (:func:`tracking_errors`)."""
    return tracking_errors(series, change_times, cycle_time)["tracking_yaw_rate_rms"]


def _range(x: np.ndarray, scale: float) -> list[float] | None:
    if x.size == 0:
        return None
    return [float(np.min(x) * scale), float(np.max(x) * scale)]


def moving_mean(t: np.ndarray, x: np.ndarray, window: float) -> np.ndarray:
    """Centred moving average of x over ``window`` seconds (uniform sampling).

    Near the ends the window shrinks to the samples available.
    """
    if len(t) < 2:
        return x.copy()
    dt = float(t[1] - t[0])
    half = max(0, int(round(window / dt / 2.0)))
    c = np.concatenate([[0.0], np.cumsum(x)])
    idx = np.arange(len(x))
    lo = np.maximum(0, idx - half)
    hi = np.minimum(len(x), idx + half + 1)
    return (c[hi] - c[lo]) / (hi - lo)


def recovery_time(
    t: np.ndarray, dev: np.ndarray, t_push: float, cycle: float, band_min: float
) -> tuple[float | None, dict[str, float]]:
    """Recovery time [s] of a deviation signal after a push (see the module docstring)."""
    avg = moving_mean(t, dev, cycle)
    # pre-push window, ending half a cycle early so the centred mean has not seen the push
    pre = (t >= t_push - 2.5 * cycle) & (t < t_push - 0.5 * cycle)
    if not pre.any() or t[-1] <= t_push:
        return None, {}
    mu = float(np.mean(avg[pre]))
    half = max(band_min, 3.0 * float(np.std(avg[pre])))
    after = t >= t_push
    outside = after & (np.abs(avg - mu) > half)
    info = {"band_center": mu, "band_half_width": half, "final_offset": float(avg[-1] - mu)}
    if not outside.any():
        return 0.0, info
    last_out = int(np.nonzero(outside)[0][-1])
    if last_out >= len(t) - 1:
        return None, info
    return float(t[last_out + 1] - t_push), info


def compute_metrics(
    series: dict[str, np.ndarray],
    *,
    metrics_start: float,
    cycle_time: float,
    steady_start: float | None = None,
    push: dict[str, Any] | None,
    fell: bool,
    fall_time: float | None,
    fall_reason: str | None,
) -> dict[str, Any]:
    """Metrics from full-rate series ``t, x, y, z, roll, pitch, y_plan, z_plan``
    (and, if given, ``x_plan`` and ``yaw``)."""
    t = series["t"]
    w = t >= metrics_start
    dy = series["y"] - series["y_plan"]
    dz = series["z"] - series["z_plan"]
    out: dict[str, Any] = {
        "roll_range_deg": _range(series["roll"][w], 180.0 / math.pi),
        "pitch_range_deg": _range(series["pitch"][w], 180.0 / math.pi),
        "lateral_range_mm": _range(dy[w], 1000.0),
        "vertical_range_mm": _range(dz[w], 1000.0),
        "distance_m": float(series["x"][-1] - series["x"][0]) if len(t) else 0.0,
        "planned_distance_m": (
            float(series["x_plan"][-1] - series["x_plan"][0])
            if "x_plan" in series and len(t)
            else None
        ),
        "steady_start_s": steady_start,
        "yaw_final_deg": float(math.degrees(series["yaw"][-1]))
        if "yaw" in series and len(t)
        else None,
        "lateral_offset_end_mm": float(1000.0 * dy[-1]) if len(t) else None,
        "lateral_drift_mm": (
            float(1000.0 * np.mean(dy[t >= t[-1] - cycle_time])) if len(t) else None
        ),
        "duration_s": float(t[-1]) if len(t) else 0.0,
        "metrics_start_s": metrics_start,
        "fell": bool(fell),
        "fall_time_s": fall_time,
        "fall_reason": fall_reason,
        "push": push,
        "recovery_lateral_s": None,
        "recovery_vertical_s": None,
    }
    if steady_start is not None:
        ws = t >= steady_start
        out["steady_roll_range_deg"] = _range(series["roll"][ws], 180.0 / math.pi)
        out["steady_pitch_range_deg"] = _range(series["pitch"][ws], 180.0 / math.pi)
        out["steady_lateral_range_mm"] = _range(dy[ws], 1000.0)
        out["steady_vertical_range_mm"] = _range(dz[ws], 1000.0)
    if push is not None:
        after = t >= float(push["start_s"])
        out["push_roll_range_deg"] = _range(series["roll"][after], 180.0 / math.pi)
        out["push_pitch_range_deg"] = _range(series["pitch"][after], 180.0 / math.pi)
        out["push_lateral_range_mm"] = _range(dy[after], 1000.0)
        out["push_vertical_range_mm"] = _range(dz[after], 1000.0)
    if push is not None and not fell:
        t0 = float(push["start_s"])
        vy = np.gradient(series["y"], t) if len(t) > 2 else np.zeros_like(t)
        rl, il = recovery_time(t, vy, t0, cycle_time, BAND_MIN_LATERAL_VELOCITY)
        rp, ip = recovery_time(t, dy * 1000.0, t0, cycle_time, BAND_MIN_LATERAL_MM)
        rv, iv = recovery_time(t, dz * 1000.0, t0, cycle_time, BAND_MIN_VERTICAL_MM)
        out["recovery_lateral_s"] = rl
        out["recovery_lateral_position_s"] = rp
        out["recovery_vertical_s"] = rv
        out["recovery_lateral_band_m_s"] = il
        out["recovery_vertical_band_mm"] = iv
        out["lateral_offset_mm"] = ip.get("final_offset")
    return out


WILSON_Z_95 = 1.959963984540054
"""The standard normal quantile of a two-sided 95 % interval."""


def wilson_interval(successes: int, trials: int, z: float = WILSON_Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default).

    ``(p + z^2/2n -+ z sqrt(p (1 - p)/n + z^2/4n^2)) / (1 + z^2/n)`` with p = k/n;
    unlike the normal approximation it stays inside [0, 1] and is sensible at 0 of n
    and n of n. Example: 8 of 10 gives (0.4902, 0.9433).

    Args:
        successes: k, 0 <= k <= n.
        trials: n >= 1.
        z: Standard normal quantile of the confidence level.

    Returns:
        (low, high), fractions in [0, 1].
    """
    from quadvmc.errors import ParameterError

    if trials < 1 or not 0 <= successes <= trials:
        raise ParameterError("successes", (successes, trials), "expected 0 <= k <= n, n >= 1")
    n, p = float(trials), successes / trials
    z2 = z * z
    centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n)
    half = z * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / (1.0 + z2 / n)
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return low, high
