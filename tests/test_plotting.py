"""Figures of the paper's experiments: data, units, labels, files, early-ending runs."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quadvmc.errors import ParameterError, ShapeError
from quadvmc.outputs import logs as qlogs
from quadvmc.outputs import plotting

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
DT = 0.01  # [s] sample period of the synthetic logs
PUSH = (4.0, 4.1)  # [s] push interval of the synthetic logs


def synthetic_log(t_end: float = 8.0, amp: float = 1.0, phase: float = 0.0) -> dict:
    """A log with every column of quadvmc.outputs.logs.COLUMNS: a walk at 0.5 m/s with sways."""
    t = np.arange(0.0, t_end + DT / 2, DT)
    n = t.size
    log = {name: np.zeros(n) for name in qlogs.COLUMNS}
    w = 2.0 * np.pi  # [rad/s], one sway per gait cycle of 1 s
    log["time"] = t
    log["roll"] = amp * 0.05 * np.sin(w * t + phase)  # [rad]
    log["pitch"] = amp * 0.1 * np.cos(w * t + phase) - 0.02  # [rad]
    log["x"] = 0.45 * t
    log["x_plan"] = 0.5 * t
    log["y"] = amp * 0.008 * np.sin(w * t) + 0.001
    log["y_plan"] = np.full(n, 0.001)
    log["z"] = 0.6 + amp * 0.002 * np.sin(2 * w * t)
    log["z_plan"] = np.full(n, 0.6)
    log["qw"] = np.ones(n)
    push = (t >= PUSH[0]) & (t <= PUSH[1] + 1e-9)
    log["push_fy"] = np.where(push, 100.0, 0.0)
    return log


def truncated(log: dict, t_end: float) -> dict:
    """The log up to t_end [s], as if the run had stopped (fallen) there."""
    keep = log["time"] <= t_end + 1e-9
    return {k: v[keep] for k, v in log.items()}


@pytest.fixture
def two_logs() -> dict[str, dict]:
    return {"none": synthetic_log(amp=1.0), "paper-vmc": synthetic_log(amp=0.5, phase=0.3)}


def legend_texts(ax) -> list[str]:
    legend = ax.get_legend()
    assert legend is not None
    return [t.get_text() for t in legend.get_texts()]


# --------------------------------------------------------------------------------------
# plot_attitude


def test_attitude_lines_are_the_inputs_in_degrees(two_logs):
    axes = plotting.plot_attitude(two_logs)
    assert len(axes) == 2
    for ax, name in zip(axes, ("roll", "pitch"), strict=True):
        assert ax.get_ylabel() == f"{name} [deg]"
        assert ax.get_xlabel() == "time [s]"
        assert len(ax.lines) == 2  # no fall markers: both runs end together
        for line, log in zip(ax.lines, two_logs.values(), strict=True):
            np.testing.assert_allclose(line.get_xdata(), log["time"])
            np.testing.assert_allclose(line.get_ydata(), np.degrees(log[name]))
        assert ax.xaxis.get_gridlines()[0].get_visible()
    texts = legend_texts(axes[0])  # one legend per figure, on the first axes
    assert any("none" in s for s in texts)
    assert any("paper-vmc" in s for s in texts)
    assert axes[1].get_legend() is None


def test_attitude_t_min_drops_earlier_samples(two_logs):
    axes = plotting.plot_attitude(two_logs, t_min=2.3)
    t = two_logs["none"]["time"]
    keep = t >= 2.3
    line = axes[0].lines[0]
    assert np.min(line.get_xdata()) >= 2.3
    np.testing.assert_allclose(line.get_ydata(), np.degrees(two_logs["none"]["roll"][keep]))


def test_attitude_shades_the_push_window(two_logs):
    axes = plotting.plot_attitude(two_logs, push_window=PUSH)
    for ax in axes:
        assert len(ax.patches) == 1
        (x0, _), (x1, _) = ax.patches[0].get_bbox().get_points()
        assert (x0, x1) == pytest.approx(PUSH)
        assert len(ax.lines) == 2  # the shade is a patch, not a line
    assert "push" in legend_texts(axes[0])


def test_attitude_draws_into_given_axes(two_logs):
    from matplotlib.figure import Figure

    fig = Figure(layout="constrained")
    given = list(fig.subplots(2, 1))
    axes = plotting.plot_attitude(two_logs, axes=given)
    assert axes == given
    with pytest.raises(ParameterError):
        plotting.plot_attitude(two_logs, axes=given[:1])


# --------------------------------------------------------------------------------------
# plot_com


def test_com_lines_are_the_inputs_in_m_and_mm(two_logs):
    ax_x, ax_y, ax_z = plotting.plot_com(two_logs)
    assert ax_x.get_ylabel().endswith("[m]") and "forward" in ax_x.get_ylabel()
    assert ax_y.get_ylabel().endswith("[mm]") and "lateral" in ax_y.get_ylabel()
    assert ax_z.get_ylabel().endswith("[mm]") and "vertical" in ax_z.get_ylabel()
    logs = list(two_logs.values())
    # Forward: the two runs, then the plan they share (dashed, drawn once).
    assert len(ax_x.lines) == 3
    for i, log in enumerate(logs):
        np.testing.assert_allclose(ax_x.lines[i].get_ydata(), log["x"])
    plan = ax_x.lines[2]
    np.testing.assert_allclose(plan.get_ydata(), logs[0]["x_plan"])
    assert plan.get_linestyle() == "--"
    assert "planned x_plan" in legend_texts(ax_x)
    for i, log in enumerate(logs):
        np.testing.assert_allclose(ax_y.lines[i].get_ydata(), 1000.0 * (log["y"] - log["y_plan"]))
        np.testing.assert_allclose(ax_z.lines[i].get_ydata(), 1000.0 * (log["z"] - log["z_plan"]))
    # Sanity of the units: an 8 mm sway, a 2 mm bounce.
    assert np.max(np.abs(ax_y.lines[0].get_ydata())) == pytest.approx(8.0, rel=1e-2)
    assert np.max(np.abs(ax_z.lines[0].get_ydata())) == pytest.approx(2.0, rel=1e-2)
    for ax in (ax_x, ax_y, ax_z):
        assert ax.get_xlabel() == "time [s]"


def test_com_draws_each_distinct_plan(two_logs):
    slow = dict(two_logs["paper-vmc"], x_plan=0.4 * two_logs["paper-vmc"]["time"])
    ax_x = plotting.plot_com({"none": two_logs["none"], "paper-vmc": slow})[0]
    plans = ax_x.lines[2:]
    assert [ln.get_linestyle() for ln in plans] == ["--", "--"]
    np.testing.assert_allclose(plans[0].get_ydata(), two_logs["none"]["x_plan"])
    np.testing.assert_allclose(plans[1].get_ydata(), slow["x_plan"])
    # A run that fell early shares the prefix of the plan: still one plan line.
    short = truncated(two_logs["none"], 3.0)
    ax_x = plotting.plot_com({"none": short, "paper-vmc": two_logs["paper-vmc"]})[0]
    assert [ln.get_linestyle() for ln in ax_x.lines].count("--") == 1


# --------------------------------------------------------------------------------------
# Runs that ended early


def test_a_run_that_fell_ends_with_an_x_marker(two_logs):
    logs = {"none": truncated(two_logs["none"], 5.2), "paper-vmc": two_logs["paper-vmc"]}
    att = plotting.plot_attitude(logs)
    com = plotting.plot_com(logs)
    t_fall = logs["none"]["time"][-1]
    for ax, y_last in (
        (att[0], np.degrees(logs["none"]["roll"][-1])),
        (att[1], np.degrees(logs["none"]["pitch"][-1])),
        (com[0], logs["none"]["x"][-1]),
        (com[1], 1000.0 * (logs["none"]["y"][-1] - logs["none"]["y_plan"][-1])),
    ):
        markers = [ln for ln in ax.lines if ln.get_marker() == "x"]
        assert len(markers) == 1  # only the run that ended early
        assert markers[0].get_xdata()[0] == pytest.approx(t_fall)
        assert markers[0].get_ydata()[0] == pytest.approx(y_last)
    assert any("none fell (t = 5.20 s)" in s for s in legend_texts(att[0]))
    # The data lines just end.
    assert att[0].lines[0].get_xdata()[-1] == pytest.approx(t_fall)
    assert att[0].lines[1].get_xdata()[-1] == pytest.approx(8.0)


def test_fell_mapping_overrides_the_end_time_rule(two_logs):
    single = {"run": two_logs["none"]}
    assert not any(ln.get_marker() == "x" for ln in plotting.plot_attitude(single)[0].lines)
    axes = plotting.plot_attitude(single, fell={"run": True})
    assert [ln.get_marker() for ln in axes[0].lines].count("x") == 1
    logs = {"none": truncated(two_logs["none"], 5.0), "paper-vmc": two_logs["paper-vmc"]}
    axes = plotting.plot_com(logs, fell={"none": False})
    assert not any(ln.get_marker() == "x" for ln in axes[1].lines)


def test_an_empty_log_draws_an_empty_line(two_logs):
    empty = {k: v[:0] for k, v in two_logs["none"].items()}
    axes = plotting.plot_attitude({"none": empty, "paper-vmc": two_logs["paper-vmc"]})
    assert len(axes[0].lines[0].get_xdata()) == 0
    assert len(axes[0].lines) == 2


# --------------------------------------------------------------------------------------
# Input checks


def test_a_bare_log_must_be_wrapped(two_logs):
    with pytest.raises(ParameterError, match="single log"):
        plotting.plot_attitude(two_logs["none"])


def test_missing_columns_and_bad_shapes_are_rejected(two_logs):
    log = dict(two_logs["none"])
    del log["pitch"]
    with pytest.raises(ParameterError, match="missing log columns") as err:
        plotting.plot_attitude({"none": log})
    assert err.value.value == ["pitch"]
    log = dict(two_logs["none"])
    log["y"] = log["y"][:-1]
    with pytest.raises(ShapeError):
        plotting.plot_com({"none": log})
    with pytest.raises(ParameterError):
        plotting.plot_com(two_logs, push_window=(5.0, 4.0))


def test_push_window_from_log(two_logs):
    assert plotting.push_window_from_log(two_logs["none"]) == pytest.approx(PUSH)
    quiet = dict(two_logs["none"], push_fy=np.zeros_like(two_logs["none"]["time"]))
    assert plotting.push_window_from_log(quiet) is None


# --------------------------------------------------------------------------------------
# Saved figures


def assert_png(path: Path, min_bytes: int = 20_000) -> None:
    assert path.is_file()
    assert path.stat().st_size > min_bytes
    assert path.read_bytes()[:8] == PNG_SIGNATURE


@pytest.mark.slow
def test_save_figures_5_to_8_write_pngs(two_logs, tmp_path):
    logs = {"none": truncated(two_logs["none"], 6.0), "paper-vmc": two_logs["paper-vmc"]}
    paths = [
        plotting.save_figure_5(logs, tmp_path / "fig5.png"),
        plotting.save_figure_6(logs, tmp_path / "fig6.png"),
        plotting.save_figure_7(logs, tmp_path / "fig7.png", PUSH),
        plotting.save_figure_8(logs, tmp_path / "fig8.png"),  # push window from the logs
    ]
    for i, path in enumerate(paths, start=5):
        assert path == tmp_path / f"fig{i}.png"
        assert_png(path)


def test_save_run_figures_writes_attitude_and_com(two_logs, tmp_path):
    out = tmp_path / "runs" / "push-none"
    paths = plotting.save_run_figures(two_logs["none"], out, "none")
    assert paths == {"attitude": out / "attitude.png", "com": out / "com.png"}
    for path in paths.values():
        assert_png(path)


@pytest.mark.slow
def test_plotting_is_headless_and_pyplot_free(tmp_path):
    """Importing the module loads no matplotlib; saving never touches pyplot."""
    code = f"""
import sys
import numpy as np
from quadvmc.outputs import plotting
assert "matplotlib" not in sys.modules
t = np.linspace(0.0, 2.0, 201)
log = {{c: np.zeros_like(t) for c in plotting.COM_COLUMNS + plotting.ATTITUDE_COLUMNS}}
log["time"] = t
plotting.save_figure_5({{"none": log}}, {str(tmp_path / "a.png")!r})
plotting.save_figure_8({{"none": log}}, {str(tmp_path / "b.png")!r})
assert "matplotlib.pyplot" not in sys.modules, "pyplot was imported"
"""
    src = str(Path(plotting.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run(
        [sys.executable, "-W", "error", "-c", code],
        capture_output=True,
        text=True,
        check=False,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "a.png").is_file() and (tmp_path / "b.png").is_file()


def test_every_compared_controller_gets_its_own_colour() -> None:
    from quadvmc.experiments import VARIANTS
    from quadvmc.outputs.plotting import _colors

    keys = [*VARIANTS, "mine", "yours"]
    colours = _colors(keys)
    assert len(set(colours.values())) == len(keys)
