"""Figures of the paper's experiments (figs. 5-8), drawn from run logs.

A run log is a dict of numpy columns (see :mod:`quadvmc.outputs.logs`; SI units, angles in
[rad]). The plot functions take a mapping ``label -> log`` (labels such as ``"none"``
and ``"paper-vmc"``), draw one line per label, convert to the paper's units (degrees,
millimetres) and return the axes; they never show a window. The ``save_*`` functions
build a :class:`matplotlib.figure.Figure` with an Agg canvas directly, without pyplot's
global state, so they are safe on a headless machine and in threads.

Which figure is which (paper section 5):

* fig. 5 / fig. 7: body roll and pitch during the trot / after the push
  (:func:`plot_attitude`);
* fig. 6 / fig. 8: CoM forward, lateral and vertical displacement during the trot /
  after the push (:func:`plot_com`).

Runs that ended early (the robot fell) simply stop; the last sample is marked with an
``x`` when a log ends before the others (or when ``fell`` says so).

Matplotlib is imported inside the functions that need it, so importing this module is
cheap and does not need matplotlib.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from quadvmc.errors import ParameterError, ShapeError

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

Log = Mapping[str, np.ndarray]
"""One run log: column name -> 1-D array (see :data:`quadvmc.outputs.logs.COLUMNS`)."""

CONTROLLER_LABELS: dict[str, str] = {
    "none": "position control",
    "paper-vmc": "virtual spring-damper",
    "paper-vmc-planned": "virtual spring-damper, planned speed",
    "balance": "wrench + force QP + foot placement",
}
"""Legend text for the keys ``reproduce`` compares; other keys are shown as they are."""

DPI = 120
"""Resolution [dots per inch] of the saved PNG files."""

ATTITUDE_COLUMNS: tuple[str, ...] = ("time", "roll", "pitch")
COM_COLUMNS: tuple[str, ...] = ("time", "x", "y", "z", "x_plan", "y_plan", "z_plan")
PUSH_COLUMNS: tuple[str, ...] = ("push_fx", "push_fy", "push_fz")

_M_TO_MM = 1000.0
_ATTITUDE_SIZE = (10.0, 6.0)  # figure size [in]
_COM_SIZE = (10.0, 8.0)  # figure size [in]
_PUSH_COLOR = "tab:orange"
_PUSH_ALPHA = 0.15
# A log counts as ended early when its last sample is this many of its own sample
# periods before the latest end among the logs.
_EARLY_END_PERIODS = 1.5


def controller_label(key: str) -> str:
    """Legend text of a controller key: ``"none"`` -> ``"none (position control)"``."""
    return f"{key} ({CONTROLLER_LABELS[key]})" if key in CONTROLLER_LABELS else key


def _check_logs(
    logs: Mapping[str, Log], columns: Sequence[str]
) -> dict[str, dict[str, np.ndarray]]:
    """Validate ``label -> log`` and return float copies of the needed columns."""
    if not isinstance(logs, Mapping) or not logs:
        raise ParameterError("logs", type(logs).__name__, "expected a non-empty {label: log}")
    if all(isinstance(v, np.ndarray) for v in logs.values()):
        raise ParameterError(
            "logs",
            sorted(logs)[:5],
            "looks like a single log (columns), expected {label: log}; wrap it: {'run': log}",
        )
    checked: dict[str, dict[str, np.ndarray]] = {}
    for label, log in logs.items():
        if not isinstance(log, Mapping):
            raise ParameterError(f"logs[{label!r}]", type(log).__name__, "expected a log dict")
        missing = [c for c in columns if c not in log]
        if missing:
            raise ParameterError(f"logs[{label!r}]", missing, "missing log columns")
        cols = {c: np.asarray(log[c], dtype=float) for c in columns}
        n = cols["time"].shape
        for c, arr in cols.items():
            if arr.ndim != 1 or arr.shape != n:
                raise ShapeError(f"logs[{label!r}][{c!r}]", f"shape {n} like 'time'", arr.shape)
        checked[str(label)] = cols
    return checked


def _check_axes(axes: Sequence[Axes] | None, n: int, figsize: tuple[float, float]) -> list[Axes]:
    if axes is None:
        return _figure_with_axes(n, figsize)[1]
    axes = list(axes)
    if len(axes) != n:
        raise ParameterError("axes", len(axes), f"expected {n} axes")
    return axes


def _check_window(push_window: tuple[float, float] | None) -> tuple[float, float] | None:
    if push_window is None:
        return None
    try:
        t0, t1 = (float(v) for v in push_window)
    except (TypeError, ValueError) as exc:
        raise ParameterError("push_window", push_window, "expected (t0, t1) [s]") from exc
    if not (np.isfinite(t0) and np.isfinite(t1) and t1 >= t0):
        raise ParameterError("push_window", push_window, "expected finite t0 <= t1 [s]")
    return t0, t1


def _new_figure(figsize: tuple[float, float]) -> Figure:
    """A pyplot-free figure with an Agg canvas and constrained layout."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


# --------------------------------------------------------------------------------------
# Helpers


def push_window_from_log(log: Log, threshold: float = 1e-9) -> tuple[float, float] | None:
    """The interval [s] during which an external force acts, from the push columns.

    Args:
        log: One run log with ``time`` and ``push_fx``, ``push_fy``, ``push_fz`` [N].
        threshold: Force magnitude [N] above which the push counts as active.

    Returns:
        ``(t_first, t_last)`` of the samples with a force, or ``None`` when there is none
        (or the log has no push columns).
    """
    if "time" not in log or any(c not in log for c in PUSH_COLUMNS):
        return None
    t = np.asarray(log["time"], dtype=float)
    f = np.stack([np.asarray(log[c], dtype=float) for c in PUSH_COLUMNS])
    active = np.linalg.norm(f, axis=0) > threshold
    if not np.any(active):
        return None
    idx = np.flatnonzero(active)
    return float(t[idx[0]]), float(t[idx[-1]])


def _push_window_from_logs(logs: Mapping[str, Log]) -> tuple[float, float] | None:
    windows = [w for w in (push_window_from_log(log) for log in logs.values()) if w is not None]
    if not windows:
        return None
    return min(w[0] for w in windows), max(w[1] for w in windows)


def _ended_early(
    cols: Mapping[str, dict[str, np.ndarray]], fell: Mapping[str, bool] | None
) -> dict[str, bool]:
    """Which logs to mark with a fall marker: ``fell`` if given, else the early enders."""
    ends = {k: c["time"][-1] for k, c in cols.items() if c["time"].size}
    t_end = max(ends.values(), default=0.0)
    out: dict[str, bool] = {}
    for key, c in cols.items():
        t = c["time"]
        if fell is not None and key in fell:
            out[key] = bool(fell[key]) and t.size > 0
            continue
        if t.size == 0 or len(cols) < 2:
            out[key] = False
            continue
        dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
        out[key] = bool(t[-1] < t_end - _EARLY_END_PERIODS * max(dt, 1e-12))
    return out


def _colors(keys: Sequence[str]) -> dict[str, str]:
    fixed = {
        "none": "tab:blue",
        "paper-vmc": "tab:red",
        "paper-vmc-planned": "tab:orange",
        "balance": "tab:green",
    }
    # the other keys take colours no fixed key uses, so no two lines share one
    cycle = ["tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray"]
    out: dict[str, str] = {}
    i = 0
    for k in keys:
        if k in fixed:
            out[k] = fixed[k]
        else:
            out[k] = cycle[i % len(cycle)]
            i += 1
    return out


def _shade(ax: Axes, push_window: tuple[float, float] | None) -> None:
    if push_window is not None:
        ax.axvspan(
            push_window[0], push_window[1], color=_PUSH_COLOR, alpha=_PUSH_ALPHA, lw=0, label="push"
        )


def _mark_falls(
    ax: Axes,
    series: Mapping[str, tuple[np.ndarray, np.ndarray]],
    marked: Mapping[str, bool],
    colors: Mapping[str, str],
) -> None:
    for key, (t, y) in series.items():
        if marked.get(key) and t.size:
            ax.plot(
                [t[-1]],
                [y[-1]],
                marker="x",
                markersize=10,
                markeredgewidth=2,
                linestyle="none",
                color=colors[key],
                label=f"{key} fell (t = {t[-1]:.2f} s)",
            )


def _plot_plans(
    ax: Axes, cols: Mapping[str, dict[str, np.ndarray]], t_min: float, colors: Mapping[str, str]
) -> None:
    """Dashed planned ``x_plan``: one line per distinct plan (runs usually share one).

    A plan that is a prefix of a longer one (a run that fell early) is not drawn again.
    """
    cands = []
    for key, c in cols.items():
        keep = c["time"] >= t_min
        cands.append((key, c["time"][keep], c["x_plan"][keep]))
    kept: list[tuple[str, np.ndarray, np.ndarray]] = []
    for key, t, x in sorted(cands, key=lambda kc: -kc[1].size):
        n = t.size
        if not any(
            np.allclose(t, t0[:n]) and np.allclose(x, x0[:n], equal_nan=True) for _, t0, x0 in kept
        ):
            kept.append((key, t, x))
    order = list(cols)
    plans = sorted(kept, key=lambda kc: order.index(kc[0]))
    for key, t, x in plans:
        shared = len(plans) == 1
        ax.plot(
            t,
            x,
            color="0.3" if shared else colors[key],
            lw=1.0,
            ls="--",
            label="planned x_plan" if shared else f"{key}: planned x_plan",
        )


def _finish(ax: Axes, ylabel: str, title: str, legend: bool) -> None:
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize="medium")
    ax.grid(True, alpha=0.4)
    if legend:  # once per figure, outside the data, right of the first axes
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize="small")


# --------------------------------------------------------------------------------------
# Plot functions


def plot_attitude(
    logs: Mapping[str, Log],
    axes: Sequence[Axes] | None = None,
    t_min: float = 0.0,
    push_window: tuple[float, float] | None = None,
    fell: Mapping[str, bool] | None = None,
) -> list[Axes]:
    """Body roll and pitch [deg] against time [s], one line per controller (figs. 5, 7).

    Args:
        logs: ``label -> log``; each log needs ``time`` [s], ``roll`` and ``pitch`` [rad].
        axes: Two axes (roll, pitch) to draw into; ``None`` creates a new figure.
        t_min: Only samples with ``time >= t_min`` [s] are drawn (the paper quotes the
            trot's roll after 2.3 s).
        push_window: ``(t0, t1)`` [s] of the push, shaded; ``None`` draws no shade.
        fell: Optional ``label -> bool`` that forces (or suppresses) the fall marker;
            by default a log that ends before the others is marked.

    Returns:
        ``[ax_roll, ax_pitch]``. In each, ``ax.lines[i]`` is the i-th log in the
        order of ``logs``; fall markers come after all data lines. The legend is on
        ``ax_roll``.
    """
    cols = _check_logs(logs, ATTITUDE_COLUMNS)
    window = _check_window(push_window)
    ax_list = _check_axes(axes, 2, _ATTITUDE_SIZE)
    colors = _colors(list(cols))
    marked = _ended_early(cols, fell)
    for i, (ax, name, title) in enumerate(
        zip(ax_list, ("roll", "pitch"), ("(a) roll angle", "(b) pitch angle"), strict=True)
    ):
        _shade(ax, window)
        series: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for key, c in cols.items():
            keep = c["time"] >= t_min
            t, y = c["time"][keep], np.degrees(c[name][keep])
            ax.plot(t, y, color=colors[key], lw=1.2, label=controller_label(key))
            series[key] = (t, y)
        _mark_falls(ax, series, marked, colors)
        _finish(ax, f"{name} [deg]", title, legend=i == 0)
    return ax_list


def plot_com(
    logs: Mapping[str, Log],
    axes: Sequence[Axes] | None = None,
    push_window: tuple[float, float] | None = None,
    t_min: float = 0.0,
    fell: Mapping[str, bool] | None = None,
) -> list[Axes]:
    """CoM displacement against time [s], one line per controller (figs. 6, 8).

    Three axes: (a) forward ``x`` [m] with the planned ``x_plan`` dashed, (b) lateral
    deviation ``y - y_plan`` [mm], (c) vertical deviation ``z - z_plan`` [mm], all of
    the CoM in the world frame {w}.

    Args:
        logs: ``label -> log``; each log needs ``time`` [s], ``x y z`` and
            ``x_plan y_plan z_plan`` [m].
        axes: Three axes to draw into; ``None`` creates a new figure.
        push_window: ``(t0, t1)`` [s] of the push, shaded; ``None`` draws no shade.
        t_min: Only samples with ``time >= t_min`` [s] are drawn.
        fell: Optional ``label -> bool`` that forces (or suppresses) the fall marker.

    Returns:
        ``[ax_x, ax_y, ax_z]``. In each, ``ax.lines[i]`` is the i-th log in the order
        of ``logs``; in ``ax_x`` the dashed plan lines follow (one per distinct plan,
        usually one), then, in every axes, the fall markers. The legend is on
        ``ax_x``.
    """
    cols = _check_logs(logs, COM_COLUMNS)
    window = _check_window(push_window)
    ax_list = _check_axes(axes, 3, _COM_SIZE)
    colors = _colors(list(cols))
    marked = _ended_early(cols, fell)
    panels = (
        (lambda c: c["x"], "forward x [m]", "(a) forward"),
        (lambda c: _M_TO_MM * (c["y"] - c["y_plan"]), "lateral y - y_plan [mm]", "(b) lateral"),
        (lambda c: _M_TO_MM * (c["z"] - c["z_plan"]), "vertical z - z_plan [mm]", "(c) vertical"),
    )
    for i, (ax, (value, ylabel, title)) in enumerate(zip(ax_list, panels, strict=True)):
        _shade(ax, window)
        series: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for key, c in cols.items():
            keep = c["time"] >= t_min
            t, y = c["time"][keep], value(c)[keep]
            ax.plot(t, y, color=colors[key], lw=1.2, label=controller_label(key))
            series[key] = (t, y)
        if i == 0:
            _plot_plans(ax, cols, t_min, colors)
        _mark_falls(ax, series, marked, colors)
        _finish(ax, ylabel, title, legend=i == 0)
    return ax_list


# --------------------------------------------------------------------------------------
# Saving


def _save(fig: Figure, path: str | Path) -> Path:
    from quadvmc.outputs.rundir import atomic_output

    path = Path(path)
    with atomic_output(path) as tmp:  # a failed save keeps the previous figure
        fig.savefig(tmp, dpi=DPI, format=path.suffix.lstrip(".") or None)
    return path


def _figure_with_axes(n: int, figsize: tuple[float, float]) -> tuple[Figure, list[Axes]]:
    fig = _new_figure(figsize)
    return fig, list(fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0])


def save_figure_5(logs: Mapping[str, Log], path: str | Path, t_min: float = 0.0) -> Path:
    """Write the reproduction of paper fig. 5 (attitude during the trot) as a PNG.

    Args:
        logs: ``label -> log`` of the trot runs (e.g. ``"none"``, ``"paper-vmc"``).
        path: Output file (``.png``).
        t_min: First time [s] drawn.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.
    """
    fig, axes = _figure_with_axes(2, _ATTITUDE_SIZE)
    plot_attitude(logs, axes=axes, t_min=t_min)
    fig.suptitle("Reproduction of paper fig. 5: body attitude during the trot")
    return _save(fig, path)


def save_figure_6(logs: Mapping[str, Log], path: str | Path) -> Path:
    """Write the reproduction of paper fig. 6 (CoM during the trot) as a PNG."""
    fig, axes = _figure_with_axes(3, _COM_SIZE)
    plot_com(logs, axes=axes)
    fig.suptitle("Reproduction of paper fig. 6: body CoM displacement during the trot")
    return _save(fig, path)


def save_figure_7(
    logs: Mapping[str, Log],
    path: str | Path,
    push_window: tuple[float, float] | None = None,
) -> Path:
    """Write the reproduction of paper fig. 7 (attitude under the push) as a PNG.

    Args:
        logs: ``label -> log`` of the push runs.
        path: Output file (``.png``).
        push_window: ``(t0, t1)`` [s] of the push; ``None`` finds it in the logs'
            ``push_f*`` columns.
    """
    window = push_window if push_window is not None else _push_window_from_logs(logs)
    fig, axes = _figure_with_axes(2, _ATTITUDE_SIZE)
    plot_attitude(logs, axes=axes, push_window=window)
    fig.suptitle("Reproduction of paper fig. 7: body attitude under an external push")
    return _save(fig, path)


def save_figure_8(
    logs: Mapping[str, Log],
    path: str | Path,
    push_window: tuple[float, float] | None = None,
) -> Path:
    """Write the reproduction of paper fig. 8 (CoM under the push) as a PNG.

    ``push_window`` as in :func:`save_figure_7`.
    """
    window = push_window if push_window is not None else _push_window_from_logs(logs)
    fig, axes = _figure_with_axes(3, _COM_SIZE)
    plot_com(logs, axes=axes, push_window=window)
    fig.suptitle("Reproduction of paper fig. 8: body CoM displacement under an external push")
    return _save(fig, path)


def save_run_figures(log: Log, out_dir: str | Path, label: str) -> dict[str, Path]:
    """Write ``attitude.png`` and ``com.png`` of one run into ``out_dir``.

    Args:
        log: One run log.
        out_dir: Run directory (created if missing).
        label: Controller key or run name, used in the legend and the titles.

    Returns:
        ``{"attitude": path, "com": path}``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    logs = {label: log}
    window = push_window_from_log(log)
    fig, axes = _figure_with_axes(2, _ATTITUDE_SIZE)
    plot_attitude(logs, axes=axes, push_window=window)
    fig.suptitle(f"Run {label}: body attitude")
    attitude = _save(fig, out / "attitude.png")
    fig, axes = _figure_with_axes(3, _COM_SIZE)
    plot_com(logs, axes=axes, push_window=window)
    fig.suptitle(f"Run {label}: body CoM displacement")
    com = _save(fig, out / "com.png")
    return {"attitude": attitude, "com": com}


# --------------------------------------------------------------------------------------
# Bench figures


def plot_survival_heatmap(
    survival: np.ndarray,
    directions_deg: Sequence[float],
    phases: Sequence[float],
    title: str = "",
    ax: Axes | None = None,
) -> Axes:
    """Survival fraction over push direction (rows) x gait phase (columns).

    Args:
        survival: (n_directions, n_phases) fractions in [0, 1] (NaN: no episode).
        directions_deg: Push directions [deg].
        phases: Gait phases [-].
        title: Axes title.
        ax: Axes to draw on (default: a new figure's).
    """
    s = np.asarray(survival, dtype=float)
    if s.shape != (len(directions_deg), len(phases)):
        raise ShapeError("survival", f"({len(directions_deg)}, {len(phases)})", s.shape)
    if ax is None:
        ax = _new_figure((4.0, 4.0)).subplots()
    im = ax.imshow(s, vmin=0.0, vmax=1.0, cmap="RdYlGn", aspect="auto", origin="lower")
    ax.set_xticks(range(len(phases)), [f"{p:.2f}" for p in phases])
    ax.set_yticks(range(len(directions_deg)), [f"{d:.0f}" for d in directions_deg])
    ax.set_xlabel("gait phase at the push [-]")
    ax.set_ylabel("push direction [deg]")
    ax.set_title(title)
    ax.figure.colorbar(im, ax=ax, label="survival")
    return ax


def plot_envelope_polar(
    envelopes: Mapping[str, tuple[Sequence[float], Sequence[float]]],
    ax: Axes | None = None,
) -> Axes:
    """Largest survivable impulse [N s] per push direction, one closed line per controller.

    Args:
        envelopes: ``controller -> (directions [deg], impulses [N s])``.
        ax: A polar axes (default: a new figure's).
    """
    if ax is None:
        ax = _new_figure((5.5, 5.5)).add_subplot(projection="polar")
    colors = _colors(list(envelopes))
    for key, (dirs, imp) in envelopes.items():
        order = np.argsort(np.asarray(dirs, dtype=float))
        th = np.radians(np.asarray(dirs, dtype=float)[order])
        r = np.asarray(imp, dtype=float)[order]
        ax.plot(np.append(th, th[:1]), np.append(r, r[:1]), "o-", color=colors[key],
                label=controller_label(key))  # fmt: skip
    ax.set_title("largest survived impulse [N s] by push direction")
    ax.legend(loc="lower left", bbox_to_anchor=(-0.15, -0.15), fontsize="small")
    return ax


def save_bench_heatmaps(
    cells: Mapping[str, np.ndarray],
    directions_deg: Sequence[float],
    phases: Sequence[float],
    path: str | Path,
    title: str,
) -> Path:
    """One survival heat map per controller (``cells``: controller -> survival), as a PNG."""
    n = max(1, len(cells))
    fig = _new_figure((3.6 * n, 3.8))
    axes = fig.subplots(1, n, squeeze=False)[0]
    for ax, (key, s) in zip(axes, cells.items(), strict=False):
        plot_survival_heatmap(s, directions_deg, phases, key, ax=ax)
    fig.suptitle(title)
    return _save(fig, path)


def save_bench_envelope(
    envelopes: Mapping[str, tuple[Sequence[float], Sequence[float]]], path: str | Path
) -> Path:
    """The polar envelope plot (:func:`plot_envelope_polar`) as a PNG."""
    fig = _new_figure((6.0, 6.0))
    plot_envelope_polar(envelopes, ax=fig.add_subplot(projection="polar"))
    return _save(fig, path)
