"""Metrics of a run (the quantities the paper reports), from its time series.

Definitions (also in docs/experiments.md):

* ``roll_range_deg``, ``pitch_range_deg``: [min, max] of roll and pitch after
  ``metrics_start`` (the paper: 2.3 s), up to the end or the fall.
* ``lateral_range_mm``, ``vertical_range_mm``: [min, max] of the CoM's deviation
  from its planned path (y - y_plan, z - z_plan) over the same window.
* ``distance_m``: forward CoM displacement x(end) - x(0).
* ``recovery_lateral_s``, ``recovery_vertical_s`` (push runs): the deviation is
  averaged over one gait cycle (a moving mean, which removes the gait's own
  oscillation); the band is the mean of that signal over the two cycles before
  the push +/- max(``band_min``, 3 standard deviations); recovery time is the
  time from the push's start until the averaged signal enters the band for good.
  None if it never does before the end of the run (e.g. the body settled at a
  lateral offset: x and y are velocity controlled, nothing pulls the position back).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

BAND_MIN_MM = 5.0
"""Smallest half-width [mm] of the recovery band."""


def _range(x: np.ndarray, scale: float) -> list[float] | None:
    if x.size == 0:
        return None
    return [float(np.min(x) * scale), float(np.max(x) * scale)]


def moving_mean(t: np.ndarray, x: np.ndarray, window: float) -> np.ndarray:
    """Trailing moving average of x over ``window`` seconds (uniform sampling)."""
    if len(t) < 2:
        return x.copy()
    dt = float(t[1] - t[0])
    n = max(1, int(round(window / dt)))
    c = np.cumsum(np.concatenate([[0.0], x]))
    out = np.empty_like(x)
    idx = np.arange(len(x))
    lo = np.maximum(0, idx + 1 - n)
    out[:] = (c[idx + 1] - c[lo]) / (idx + 1 - lo)
    return out


def recovery_time(
    t: np.ndarray, dev: np.ndarray, t_push: float, cycle: float, band_min: float
) -> tuple[float | None, dict[str, float]]:
    """Recovery time [s] of a deviation signal after a push (see the module docstring)."""
    avg = moving_mean(t, dev, cycle)
    pre = (t >= t_push - 2 * cycle) & (t < t_push)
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
    push: dict[str, Any] | None,
    fell: bool,
    fall_time: float | None,
    fall_reason: str | None,
) -> dict[str, Any]:
    """Metrics from full-rate series ``t, x, y, z, roll, pitch, y_plan, z_plan``."""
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
        "duration_s": float(t[-1]) if len(t) else 0.0,
        "metrics_start_s": metrics_start,
        "fell": bool(fell),
        "fall_time_s": fall_time,
        "fall_reason": fall_reason,
        "push": push,
        "recovery_lateral_s": None,
        "recovery_vertical_s": None,
    }
    if push is not None and not fell:
        t0 = float(push["start_s"])
        rl, il = recovery_time(t, dy * 1000.0, t0, cycle_time, BAND_MIN_MM)
        rv, iv = recovery_time(t, dz * 1000.0, t0, cycle_time, BAND_MIN_MM)
        out["recovery_lateral_s"] = rl
        out["recovery_vertical_s"] = rv
        out["recovery_lateral_band_mm"] = il
        out["recovery_vertical_band_mm"] = iv
        after = t >= t0
        out["push_lateral_range_mm"] = _range(dy[after], 1000.0)
        out["push_vertical_range_mm"] = _range(dz[after], 1000.0)
    return out
