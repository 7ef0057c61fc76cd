"""Run metrics on synthetic series: ranges, deviations, distance, recovery times."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadvmc.outputs.metrics import compute_metrics, moving_mean, recovery_time

DT = 0.001  # [s] sample period (the control period)
CYCLE = 1.0  # [s] gait cycle
Z_PLAN = 0.745  # [m]
BAND_MM = 5.0  # [mm] band floor used with recovery_time below


def series(t_end: float = 8.0) -> dict[str, np.ndarray]:
    t = np.arange(0.0, t_end + DT / 2, DT)
    n = t.size
    return {
        "t": t,
        "x": 0.4 * t,
        "y": np.zeros(n),
        "z": np.full(n, Z_PLAN),
        "roll": np.zeros(n),
        "pitch": np.zeros(n),
        "y_plan": np.zeros(n),
        "z_plan": np.full(n, Z_PLAN),
    }


def metrics(s: dict[str, np.ndarray], push: dict | None = None, **kw: object) -> dict:
    args: dict = {
        "metrics_start": 2.3,
        "cycle_time": CYCLE,
        "push": push,
        "fell": False,
        "fall_time": None,
        "fall_reason": None,
    }
    args.update(kw)
    return compute_metrics(s, **args)


def test_ranges_are_taken_after_metrics_start() -> None:
    s = series()
    t = s["t"]
    s["roll"] = np.radians(2.0) * np.sin(2 * math.pi * t)
    s["roll"][t < 2.3] = np.radians(30.0)  # a start-up transient that must not count
    s["pitch"] = np.radians(-1.0) + np.radians(0.5) * np.cos(2 * math.pi * t)
    s["y"] = 0.012 * np.sin(2 * math.pi * t) + 0.003
    s["y_plan"] = np.full(t.size, 0.003)  # deviation, not position
    s["z"] = Z_PLAN - 0.004 + 0.002 * np.sin(4 * math.pi * t)
    s["z"][t < 1.0] = 0.3
    m = metrics(s)
    assert m["roll_range_deg"] == pytest.approx([-2.0, 2.0], abs=1e-3)
    assert m["pitch_range_deg"] == pytest.approx([-1.5, -0.5], abs=1e-3)
    assert m["lateral_range_mm"] == pytest.approx([-12.0, 12.0], abs=1e-3)
    assert m["vertical_range_mm"] == pytest.approx([-6.0, -2.0], abs=1e-3)
    assert m["distance_m"] == pytest.approx(0.4 * 8.0)
    assert m["duration_s"] == pytest.approx(8.0)
    assert m["fell"] is False and m["fall_time_s"] is None
    assert m["recovery_lateral_s"] is None and m["recovery_vertical_s"] is None


def test_a_run_ending_before_metrics_start_has_no_ranges() -> None:
    s = series(t_end=1.0)
    m = metrics(s, fell=True, fall_time=1.0, fall_reason="tilt")
    assert m["roll_range_deg"] is None and m["lateral_range_mm"] is None
    assert m["fell"] is True and m["fall_time_s"] == 1.0 and m["fall_reason"] == "tilt"


def test_distance_is_from_the_first_to_the_last_sample() -> None:
    s = series()
    s["x"] = s["x"] + 2.0  # start anywhere
    s["x"][4000] = 100.0  # a spike in the middle is no distance
    assert metrics(s)["distance_m"] == pytest.approx(3.2)


def test_moving_mean_is_the_centred_window_average(rng: np.random.Generator) -> None:
    t = np.arange(0.0, 1.0, 0.01)
    x = rng.normal(size=t.size)
    out = moving_mean(t, x, 0.1)  # 0.1 s: 5 samples either side
    n = t.size
    expected = np.array([x[max(0, i - 5) : min(n, i + 6)].mean() for i in range(n)])
    assert out == pytest.approx(expected, abs=1e-12)
    # a full-cycle window removes a once-per-cycle oscillation
    t = np.arange(0.0, 5.0, DT)
    avg = moving_mean(t, 0.01 + np.sin(2 * math.pi * t), CYCLE)
    inner = (t >= CYCLE) & (t <= 4.0)
    assert avg[inner] == pytest.approx(np.full(inner.sum(), 0.01), abs=2e-3)


def decaying(t: np.ndarray, A: float, tau: float, t_start: float) -> np.ndarray:
    return np.where(t >= t_start, A * np.exp(-(t - t_start) / tau), 0.0)


def analytic_recovery(A: float, tau: float, W: float, band: float) -> float:
    """Time after its start at which the centred W-window mean of A exp(-t/tau)
    falls to ``band`` (valid when that time exceeds W/2): the mean is
    (2 A tau / W) sinh(W / (2 tau)) exp(-t / tau)."""
    return tau * math.log(2.0 * A * tau * math.sinh(W / (2.0 * tau)) / (W * band))


def test_recovery_time_of_a_decaying_deviation_matches_the_analytic_one() -> None:
    """The deviation starts half a window after the push, so the pre-push band is
    clean whatever the window; the recovery time is then analytic."""
    t = np.arange(0.0, 10.0 + DT / 2, DT)
    t0, delay, A, tau = 4.0, 0.5, 100.0, 0.5  # [s], [s], [mm], [s]
    offset = 20.0  # [mm] a steady offset before the push: the band centre
    dev = offset + decaying(t, A, tau, t0 + delay)
    rec, info = recovery_time(t, dev, t0, CYCLE, BAND_MM)
    T = analytic_recovery(A, tau, CYCLE, BAND_MM)
    assert T > CYCLE / 2
    assert rec == pytest.approx(delay + T, abs=0.005)
    assert info["band_center"] == pytest.approx(offset)
    assert info["band_half_width"] == pytest.approx(BAND_MM)
    # a slower decay takes longer
    rec2, _ = recovery_time(t, offset + decaying(t, A, 2 * tau, t0 + delay), t0, CYCLE, BAND_MM)
    assert rec2 == pytest.approx(delay + analytic_recovery(A, 2 * tau, CYCLE, BAND_MM), abs=0.005)


def test_recovery_band_comes_from_the_signal_before_the_push_only() -> None:
    t = np.arange(0.0, 10.0 + DT / 2, DT)
    t0, A, tau = 4.0, 100.0, 0.2
    rec, info = recovery_time(t, decaying(t, A, tau, t0), t0, CYCLE, BAND_MM)
    assert info["band_center"] == pytest.approx(0.0, abs=1e-9)
    assert info["band_half_width"] == pytest.approx(BAND_MM)
    assert rec == pytest.approx(analytic_recovery(A, tau, CYCLE, BAND_MM), abs=0.005)


def test_a_deviation_that_never_returns_has_no_recovery_time() -> None:
    t = np.arange(0.0, 10.0 + DT / 2, DT)
    t0 = 4.0
    dev = np.where(t >= t0, 50.0 * (1.0 - np.exp(-(t - t0) / 0.3)), 0.0)  # [mm]
    rec, info = recovery_time(t, dev, t0, CYCLE, BAND_MM)
    assert rec is None
    assert info["final_offset"] == pytest.approx(50.0, abs=3.0)


def test_a_deviation_that_never_leaves_the_band_recovers_at_once() -> None:
    t = np.arange(0.0, 10.0 + DT / 2, DT)
    dev = 2.0 * np.sin(2 * math.pi * t)  # the gait's own sway, within the 5 mm floor
    rec, _ = recovery_time(t, dev, 4.0, CYCLE, BAND_MM)
    assert rec == 0.0


def test_a_lateral_offset_after_a_push_recovers_in_velocity_not_in_position() -> None:
    """x and y are velocity controlled: after a push the body keeps a lateral offset;
    the lateral recovery is in velocity, the position figure never recovers."""
    s = series(t_end=10.0)
    t0 = 4.0
    s["y"] = np.where(s["t"] >= t0, 0.05 * (1.0 - np.exp(-(s["t"] - t0) / 0.3)), 0.0)
    push = {"start_s": t0, "force_N": 100.0, "duration_s": 0.2}
    m = metrics(s, push=push)
    assert m["push"] == push
    assert m["recovery_lateral_s"] is not None and 0.0 < m["recovery_lateral_s"] < 3.0
    assert m["recovery_lateral_position_s"] is None
    assert m["lateral_offset_mm"] == pytest.approx(50.0, abs=3.0)
    assert m["recovery_vertical_s"] == 0.0  # the height was never disturbed
    assert m["push_lateral_range_mm"] == pytest.approx([0.0, 50.0], abs=0.1)


def test_recovery_needs_samples_before_and_after_the_push() -> None:
    t = np.arange(0.0, 3.0, DT)
    assert recovery_time(t, np.zeros(t.size), 0.0, CYCLE, BAND_MM) == (None, {})
    assert recovery_time(t, np.zeros(t.size), 5.0, CYCLE, BAND_MM) == (None, {})


def test_no_recovery_times_for_a_run_that_fell() -> None:
    s = series(t_end=6.0)
    s["y"] = decaying(s["t"], 0.1, 0.3, 4.0)
    m = metrics(s, push={"start_s": 4.0}, fell=True, fall_time=6.0, fall_reason="height")
    assert m["recovery_lateral_s"] is None and m["recovery_vertical_s"] is None
    assert m["push"] == {"start_s": 4.0}


# -------------------------------------------------------------- command tracking
def _circle_series(vx: float, vy: float, w: float, t_end: float = 12.0) -> dict:
    """A body moving at (vx, vy) in its heading frame while turning at w, exactly."""
    from quadvmc.gait import CommandSchedule, command_columns

    t = np.arange(0.0, t_end, 1e-3)
    yaw = w * t
    # the closed-form arc of a constant heading-frame velocity
    x = (vx * np.sin(yaw) + vy * (np.cos(yaw) - 1.0)) / w
    y = (-vx * (np.cos(yaw) - 1.0) + vy * np.sin(yaw)) / w
    cols = command_columns(CommandSchedule(vx, vy, w), t, 0.0, 0.0)
    return {"t": t, "x": x, "y": y, "yaw": yaw, **cols}


def test_tracking_of_a_perfect_follower_is_zero() -> None:
    from quadvmc.outputs.metrics import tracking_errors

    errs = tracking_errors(_circle_series(0.8, 0.2, 0.5), (0.0,), 0.5)
    assert errs["tracking_vx_rms"] == pytest.approx(0.0, abs=1e-5)
    assert errs["tracking_vy_rms"] == pytest.approx(0.0, abs=1e-5)
    assert errs["tracking_yaw_rate_rms"] == pytest.approx(0.0, abs=1e-9)


def test_tracking_gives_a_known_offset_and_skips_settling() -> None:
    from quadvmc.outputs.metrics import (
        tracking_vx_rms,
        tracking_vy_rms,
        tracking_yaw_rate_rms,
    )

    s = _circle_series(0.8, 0.2, 0.5)
    s["cmd_vx"] = s["cmd_vx"] + 0.1
    s["cmd_yaw_rate"] = s["cmd_yaw_rate"] - 0.05
    # a wild start that the 2 s after the change at 3 s leaves out
    s["x"] = np.where(s["t"] < 3.0, 0.0, s["x"])
    assert tracking_vx_rms(s, (3.0,), 0.5) == pytest.approx(0.1, abs=1e-4)
    assert tracking_vy_rms(s, (3.0,), 0.5) == pytest.approx(0.0, abs=1e-4)
    assert tracking_yaw_rate_rms(s, (3.0,), 0.5) == pytest.approx(0.05, abs=1e-9)
    assert tracking_vx_rms(s, (11.0,), 0.5) is None
