"""The reproduction report: our metrics beside the paper's numbers, as Markdown.

:func:`build_report` takes the collected results of the experiments (the
``metrics.json`` of each run, grouped by experiment and controller) and returns a
Markdown document: the set-up, one table per experiment with the paper's reported
numbers (:data:`PAPER_NUMBERS`, section 5 of the paper) next to ours, the range
reductions computed the paper's way, the push-phase survival table, and a closing
section "What differs and why" whose paragraphs the caller writes.

The range reduction is the paper's: for an interval ``[lo, hi]``, its range is
``hi - lo``, and the reduction from the run without the controller to the run with it
is ``(range_without - range_with) / range_without`` (e.g. the push's roll:
``[-10, 9]`` -> ``[-6.4, 6.2]`` gives (19 - 12.6) / 19 = 33.7 %, printed as 33 %).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeGuard

PAPER_NUMBERS: dict[str, Any] = {
    "title": ("Suppression of Quadruped Robot Body Disturbance by Virtual Spring-Damping Model"),
    "setup": {
        "swing_s": 0.5,
        "stance_s": 0.5,
        "step_length_mm": 250.0,
        "foot_lift_mm": 100.0,
        "static_friction": 0.6,
        "dynamic_friction": 0.1,
        "push_force_N": 100.0,
        "push_start": "after about 4 gait cycles, random direction",
    },
    # Section 5.1, figs. 5-6: trot with ("with") and without ("without") the controller.
    "trot": {
        "without": {},
        "with": {
            "roll_range_deg": (-1.4, 1.3),
            "pitch_range_deg": (-10.5, 3.5),
            "lateral_range_mm": (7.0, 10.2),
            "vertical_range_mm": (-1.6, 1.2),
        },
        "roll_after_s": 2.3,
        "distance_gain_mm": 500.0,
        "range_reduction_pct": {},
    },
    # Section 5.2, figs. 7-8: 100 N push after about 4 cycles.
    "push": {
        "without": {
            "roll_range_deg": (-10.0, 9.0),
            "pitch_range_deg": (-15.1, 3.4),
        },
        "with": {
            "roll_range_deg": (-6.4, 6.2),
            "pitch_range_deg": (-13.0, 2.9),
            "lateral_range_mm": (0.2, 14.0),
            "vertical_range_mm": (-5.0, -0.2),
            "recovery_lateral_s": 6.0,
            "recovery_vertical_s": 5.6,
        },
        "range_reduction_pct": {"roll_range_deg": 33.0, "pitch_range_deg": 14.0},
        "force_N": 100.0,
    },
}
"""The numbers the paper reports (section 5), keyed like our ``metrics.json``.

Ranges are ``(min, max)`` in [deg] or [mm]; recovery times in [s]; the stated range
reductions in [%]. ``"without"`` / ``"with"`` are the runs without and with the
virtual spring-damping controller. The paper gives no trot numbers without the
controller, and its lateral and vertical push numbers only with it.
"""

DASH = "—"
"""Printed for a missing or undefined value."""

BASELINE = "none"
CONTROLLER = "paper-vmc"


@dataclass(frozen=True)
class _Row:
    key: str  # metrics key
    label: str  # row text
    kind: str  # "range", "time", "distance", "outcome"
    digits: int = 1


_RANGE_ROWS = (
    _Row("roll_range_deg", "roll range [deg]", "range"),
    _Row("pitch_range_deg", "pitch range [deg]", "range"),
    _Row("lateral_range_mm", "lateral CoM range [mm]", "range"),
    _Row("vertical_range_mm", "vertical CoM range [mm]", "range"),
)
_STEADY_ROWS = (
    _Row("steady_roll_range_deg", "roll range, steady trot [deg]", "range"),
    _Row("steady_pitch_range_deg", "pitch range, steady trot [deg]", "range"),
    _Row("steady_lateral_range_mm", "lateral CoM range, steady trot [mm]", "range"),
    _Row("steady_vertical_range_mm", "vertical CoM range, steady trot [mm]", "range"),
)
_TROT_ROWS = (
    *_RANGE_ROWS,
    *_STEADY_ROWS,
    _Row("distance_m", "forward distance [m]", "distance", 3),
    _Row("fell", "outcome", "outcome"),
)
_PUSH_WINDOW_ROWS = (
    _Row("push_roll_range_deg", "roll range from the push on [deg]", "range"),
    _Row("push_pitch_range_deg", "pitch range from the push on [deg]", "range"),
    _Row("push_lateral_range_mm", "lateral CoM range from the push on [mm]", "range"),
    _Row("push_vertical_range_mm", "vertical CoM range from the push on [mm]", "range"),
)
_PUSH_ROWS = (
    *_RANGE_ROWS,
    *_PUSH_WINDOW_ROWS,
    _Row("recovery_lateral_s", "lateral recovery time [s]", "time"),
    _Row("recovery_vertical_s", "vertical recovery time [s]", "time"),
    _Row("distance_m", "forward distance [m]", "distance", 3),
    _Row("fell", "outcome", "outcome"),
)

_EXPERIMENTS: dict[str, tuple[str, str | None, tuple[_Row, ...]]] = {
    # results key: (heading, PAPER_NUMBERS key, rows)
    "trot": ("Experiment 1: trot (paper section 5.1, figs. 5-6)", "trot", _TROT_ROWS),
    "push": (
        "Experiment 2: push during the trot (paper section 5.2, figs. 7-8)",
        "push",
        _PUSH_ROWS,
    ),
    "push_lateral": (
        "Experiment 2, lateral push (ours; the paper's push has a random direction)",
        "push",
        _PUSH_ROWS,
    ),
}
_NOT_EXPERIMENTS = ("config", "timing", "push_phases", "trot_noise", "push_noise", "variants")


# --------------------------------------------------------------------------------------
# Formatting


def _is_number(x: object) -> TypeGuard[float]:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def fmt_number(x: object, digits: int = 1, unit: str = "") -> str:
    """``x`` with ``digits`` decimals (and `` unit``), or "—" when missing or not finite."""
    if not _is_number(x):
        return DASH
    s = f"{float(x):.{digits}f}"
    if s.startswith("-") and float(s) == 0.0:
        s = s[1:]
    return f"{s} {unit}" if unit else s


def _as_range(x: object) -> tuple[float, float] | None:
    if isinstance(x, str | bytes) or not isinstance(x, Sequence) or len(x) != 2:
        return None
    lo, hi = x
    if not (_is_number(lo) and _is_number(hi)):
        return None
    return float(lo), float(hi)


def fmt_range(x: object, digits: int = 1) -> str:
    """An interval ``[lo, hi]`` as ``"lo … hi"``, or "—"."""
    r = _as_range(x)
    if r is None:
        return DASH
    return f"{fmt_number(r[0], digits)} … {fmt_number(r[1], digits)}"


def range_reduction_pct(without: object, with_: object) -> float | None:
    """The paper's range reduction [%]: ``100 (range_without - range_with) / range_without``.

    Args:
        without: ``[lo, hi]`` without the controller.
        with_: ``[lo, hi]`` with the controller.

    Returns:
        The reduction in [%] (negative when the range grew), or ``None`` when an
        interval is missing or the range without the controller is zero.

    >>> round(range_reduction_pct([-10, 9], [-6.4, 6.2]), 1)
    33.7
    """
    a, b = _as_range(without), _as_range(with_)
    if a is None or b is None:
        return None
    w_without, w_with = a[1] - a[0], b[1] - b[0]
    if w_without <= 0.0:
        return None
    return 100.0 * (w_without - w_with) / w_without


def _fmt_pct(p: float | None, digits: int = 1) -> str:
    return DASH if p is None else f"{p:.{digits}f} %"


def _cell(text: str) -> str:
    """Escape a Markdown table cell."""
    return text.replace("|", "\\|").replace("\n", " ")


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |"]
    lines.append("| " + " | ".join("---" for _ in header) + " |")
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return lines


def _fmt_value(x: object) -> str:
    if isinstance(x, bool) or x is None:
        return DASH if x is None else str(x)
    if isinstance(x, int | float):
        return f"{x:g}" if math.isfinite(x) else DASH
    if isinstance(x, str):
        return x
    if isinstance(x, Sequence):
        return "[" + ", ".join(_fmt_value(v) for v in x) + "]"
    return str(x)


def _flatten(d: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out += _flatten(v, f"{name}.")
        else:
            out.append((name, v))
    return out


def fmt_outcome(metrics: Mapping[str, Any] | None) -> str:
    """``"walked"``, ``"fell at t = 5.23 s (reason)"``, or "—" without metrics."""
    if not metrics or "fell" not in metrics or metrics["fell"] is None:
        return DASH
    if not metrics["fell"]:
        return "walked"
    t = metrics.get("fall_time_s")
    text = f"fell at t = {fmt_number(t, 2)} s" if _is_number(t) else "fell"
    reason = metrics.get("fall_reason")
    return f"{text} ({reason})" if reason else text


def fmt_push(push: Mapping[str, Any] | None) -> str:
    """One line describing a push (force, duration, impulse, direction, start)."""
    if not push:
        return DASH
    parts = [
        f"{fmt_number(push.get('force_N'), 0)} N",
        f"for {fmt_number(push.get('duration_s'), 2)} s",
        f"(impulse {fmt_number(push.get('impulse_Ns'), 1)} N s)",
        f"at {fmt_number(push.get('direction_deg'), 0)} deg from +x",
        f"starting at t = {fmt_number(push.get('start_s'), 2)} s",
    ]
    return " ".join(parts)


# --------------------------------------------------------------------------------------
# Sections


def _paper_cell(row: _Row, side: Mapping[str, Any], paper_exp: Mapping[str, Any]) -> str:
    if row.kind == "range":
        text = fmt_range(side.get(row.key), row.digits)
        if text != DASH and row.key == "roll_range_deg" and "roll_after_s" in paper_exp:
            text += f" (t > {fmt_number(paper_exp['roll_after_s'], 1)} s)"
        return text
    if row.kind == "time":
        v = side.get(row.key)
        return f"≈ {fmt_number(v, row.digits)}" if _is_number(v) else DASH
    return DASH


def _experiment_section(
    key: str,
    exp: Mapping[str, Any],
    paper: Mapping[str, Any],
    baseline: str,
    controller: str,
) -> list[str]:
    heading, paper_key, rows = _EXPERIMENTS.get(key, (f"Experiment {key}", None, _PUSH_ROWS))
    paper_exp: Mapping[str, Any] = paper.get(paper_key, {}) if paper_key else {}
    p_without: Mapping[str, Any] = paper_exp.get("without", {}) or {}
    p_with: Mapping[str, Any] = paper_exp.get("with", {}) or {}
    p_red: Mapping[str, Any] = paper_exp.get("range_reduction_pct", {}) or {}
    m_base: Mapping[str, Any] = exp.get(baseline) or {}
    m_ctrl: Mapping[str, Any] = exp.get(controller) or {}

    header = [
        "quantity",
        "paper (without)",
        "paper (with)",
        f"ours {baseline}",
        f"ours {controller}",
        "range reduction (paper)",
        "range reduction (ours)",
    ]
    table: list[list[str]] = []
    for row in rows:
        if row.kind == "range":
            stated = p_red.get(row.key)
            computed = range_reduction_pct(p_without.get(row.key), p_with.get(row.key))
            if _is_number(stated):
                paper_red = f"{float(stated):.0f} % (stated)"
                if computed is not None:
                    paper_red += f"; {_fmt_pct(computed)} from the ranges"
            else:
                paper_red = _fmt_pct(computed)
            ours_red = _fmt_pct(range_reduction_pct(m_base.get(row.key), m_ctrl.get(row.key)))
            cells = [
                fmt_range(m_base.get(row.key), row.digits),
                fmt_range(m_ctrl.get(row.key), row.digits),
            ]
        elif row.kind == "time":
            paper_red = ours_red = DASH
            cells = [
                fmt_number(m_base.get(row.key), row.digits),
                fmt_number(m_ctrl.get(row.key), row.digits),
            ]
        elif row.kind == "distance":
            paper_red = ours_red = DASH
            d_base, d_ctrl = m_base.get(row.key), m_ctrl.get(row.key)
            ctrl_text = fmt_number(d_ctrl, row.digits)
            if _is_number(d_base) and _is_number(d_ctrl):
                gain_mm = 1000.0 * (float(d_ctrl) - float(d_base))
                ctrl_text += f" ({gain_mm:+.0f} mm vs {baseline})"
            cells = [fmt_number(d_base, row.digits), ctrl_text]
        else:  # outcome
            paper_red = ours_red = DASH
            cells = [fmt_outcome(m_base or None), fmt_outcome(m_ctrl or None)]
        if row.kind == "distance":
            gain = paper_exp.get("distance_gain_mm")
            paper_cells = [DASH, f"{float(gain):+.0f} mm vs without" if _is_number(gain) else DASH]
        elif row.kind == "outcome":
            paper_cells = [DASH, DASH]
        else:
            paper_cells = [
                _paper_cell(row, p_without, paper_exp),
                _paper_cell(row, p_with, paper_exp),
            ]
        table.append([row.label, *paper_cells, *cells, paper_red, ours_red])

    lines = [f"## {heading}", ""]
    pushes = {c: m.get("push") for c, m in ((baseline, m_base), (controller, m_ctrl)) if m}
    described = {c: fmt_push(p) for c, p in pushes.items() if p}
    if described:
        if len(set(described.values())) == 1:
            lines += [f"Push: {next(iter(described.values()))}.", ""]
        else:
            lines += [f"- push ({c}): {text}" for c, text in described.items()] + [""]
    if not m_base and not m_ctrl:
        lines += [f"No results for {baseline} or {controller}.", ""]
    lines += _table(header, table)
    fell = [c for c, m in ((baseline, m_base), (controller, m_ctrl)) if m.get("fell")]
    if fell:
        lines += [
            "",
            "Ranges of a run that fell cover the run up to the fall: "
            + "; ".join(
                f"{c} {fmt_outcome(m)}"
                for c, m in ((baseline, m_base), (controller, m_ctrl))
                if c in fell
            )
            + ".",
        ]
    lines.append("")
    return lines


def _phase_section(phases: Mapping[str, Any], baseline: str, controller: str) -> list[str]:
    phases = {c: p for c, p in phases.items() if isinstance(p, Mapping)}
    order = [c for c in (baseline, controller) if c in phases] + [
        c for c in phases if c not in (baseline, controller)
    ]
    lines = [
        "## Push timing across the gait cycle (ours)",
        "",
        "The same push, started at different phases of the gait cycle.",
        "",
    ]
    n_rows = max((len(phases[c].get("fell") or []) for c in order), default=0)
    phase_values: Sequence[Any] = next(
        (phases[c]["phases"] for c in order if phases[c].get("phases")), []
    )
    rows: list[list[str]] = []
    for i in range(n_rows):
        phase = phase_values[i] if i < len(phase_values) else None
        row = [_fmt_value(phase) if not _is_number(phase) else f"{float(phase):.3g}"]
        for c in order:
            fell = phases[c].get("fell") or []
            row.append(
                DASH if i >= len(fell) or fell[i] is None else ("fell" if fell[i] else "survived")
            )
        rows.append(row)
    summary = ["survived"]
    for c in order:
        k, total = phases[c].get("survived"), phases[c].get("total")
        summary.append(f"{_fmt_value(k)} of {_fmt_value(total)}" if k is not None else DASH)
    rows.append(summary)
    lines += _table(["push phase", *order], rows)
    lines.append("")
    return lines


_NOISE_ROWS = (
    ("steady_roll_range_deg", "roll range width, steady trot [deg]", "span", 1),
    ("steady_pitch_range_deg", "pitch range width, steady trot [deg]", "span", 1),
    ("steady_lateral_range_mm", "lateral CoM range width, steady trot [mm]", "span", 0),
    ("steady_vertical_range_mm", "vertical CoM range width, steady trot [mm]", "span", 1),
    ("distance_m", "forward distance [m]", "value", 2),
    ("yaw_final_deg", "final heading [deg]", "value", 1),
)


def _spread(values: Sequence[float], digits: int) -> str:
    if not values:
        return DASH
    mean = sum(values) / len(values)
    return f"{mean:.{digits}f} ({min(values):.{digits}f} … {max(values):.{digits}f})"


def _noise_section(noise: Mapping[str, Any], baseline: str, controller: str) -> list[str]:
    """The trot repeated with sensor noise: mean (min … max) over the seeds."""
    order = [c for c in (baseline, controller) if isinstance(noise.get(c), Mapping)]
    order += [c for c in noise if c not in order and isinstance(noise.get(c), Mapping)]
    if not order:
        return []
    first = noise[order[0]]
    seeds = first.get("seeds") or []
    lines = [
        "## The trot with sensor noise, several seeds (ours)",
        "",
        "The trot repeated with IMU and encoder noise "
        f"({_fmt_value(first.get('noise'))}) and the floor friction drawn per seed "
        f"({', '.join(f'{f:.3f}' for f in first.get('friction') or [])}), "
        f"seeds {', '.join(str(s) for s in seeds)}: mean (min … max) over the runs. "
        "A run that fell counts up to its fall. (`none` reads no sensors, so for it "
        "only the friction differs.)",
        "",
    ]
    rows: list[list[str]] = []
    for key, label, kind, digits in _NOISE_ROWS:
        row = [label]
        for c in order:
            vals = [v for v in _seed_values(noise, c, key, kind, skip_fell=False) if v is not None]
            row.append(_spread(vals, digits))
        rows.append(row)
    fell_row = ["fell"]
    for c in order:
        runs = noise[c].get("runs") or []
        fell_row.append(f"{sum(1 for m in runs if m.get('fell'))} of {len(runs)}")
    rows.append(fell_row)
    lines += _table(["quantity", *order], rows)
    lines.append("")
    return lines


_CLAIMS = (
    ("trot_noise", "steady_roll_range_deg", "span", "narrower roll in the trot", "lower"),
    ("trot_noise", "steady_pitch_range_deg", "span", "narrower pitch in the trot", "lower"),
    ("trot_noise", "steady_vertical_range_mm", "span", "narrower height in the trot", "lower"),
    ("trot_noise", "distance_m", "value", "a longer walk", "higher"),
    ("push_noise", "push_roll_range_deg", "span", "smaller roll range after the push", "lower"),
    ("push_noise", "push_pitch_range_deg", "span", "smaller pitch range after the push", "lower"),
)


def _falls(exp: Mapping[str, Any], ctrl: str) -> int:
    return sum(1 for m in (exp.get(ctrl) or {}).get("runs") or [] if m.get("fell"))


def _seed_values(
    exp: Mapping[str, Any], ctrl: str, key: str, kind: str, skip_fell: bool = True
) -> list[float | None]:
    """One value per seed run of ``ctrl``: the width of a range (``kind`` "span") or
    the number; None where missing (or, with ``skip_fell``, where the run fell)."""
    runs = (exp.get(ctrl) or {}).get("runs") or []
    out: list[float | None] = []
    for m in runs:
        usable = isinstance(m, Mapping) and not (skip_fell and m.get("fell"))
        v = m.get(key) if usable else None
        if kind == "span":
            r = _as_range(v)
            out.append(None if r is None else r[1] - r[0])
        else:
            out.append(float(v) if _is_number(v) else None)
    return out


def _claims_section(results: Mapping[str, Any], baseline: str, controller: str) -> list[str]:
    """Each effect the paper reports, over the noise seeds: reproduced in direction?"""
    if not all(isinstance(results.get(e), Mapping) for e in ("trot_noise", "push_noise")):
        return []
    others = [c for c in results["trot_noise"] if c != baseline]
    if controller in others:
        others.remove(controller)
        others.insert(0, controller)
    seeds = (results["trot_noise"].get(baseline) or {}).get("seeds") or []
    lines = [
        "## The paper's claims, over the noise seeds (ours)",
        "",
        f"Each effect the paper reports for its controller, measured over seeds "
        f"{', '.join(str(s) for s in seeds)} (sensor noise, friction ±10 %, the push's "
        f"direction drawn per seed): mean (min … max) for `{baseline}` and for each "
        f"controller, and in how many seeds the controller beat `{baseline}` in the "
        "paper's direction. *Reproduced* means better in the mean; a run that fell is "
        "left out of its column.",
        "",
    ]
    rows: list[list[str]] = []
    for exp, key, kind, label, better in _CLAIMS:
        base_v = _seed_values(results[exp], baseline, key, kind)
        b_ok = [v for v in base_v if v is not None]
        nf = _falls(results[exp], baseline)
        row = [label, _spread(b_ok, 2) + (f"; {nf} fell" if nf else "")]
        for c in others:
            vals = _seed_values(results[exp], c, key, kind)
            ok = [v for v in vals if v is not None]
            if not ok or not b_ok:
                row.append(DASH)
                continue
            mean_c, mean_b = sum(ok) / len(ok), sum(b_ok) / len(b_ok)
            wins = sum(
                1
                for a, b in zip(vals, base_v, strict=False)
                if a is not None and b is not None and ((a < b) if better == "lower" else (a > b))
            )
            good = mean_c < mean_b if better == "lower" else mean_c > mean_b
            verdict = "reproduced" if good else "not reproduced"
            nf = _falls(results[exp], c)
            fell = f"; {nf} fell" if nf else ""
            row.append(f"{_spread(ok, 2)}; {verdict}, {wins} of {len(ok)} seeds{fell}")
        rows.append(row)
    lines += _table(["paper's effect", baseline, *others], rows)
    lines.append("")
    return lines


_ALL_ROWS = (
    ("trot", "steady_roll_range_deg", "trot: roll width, steady [deg]", "span", 2),
    ("trot", "steady_pitch_range_deg", "trot: pitch width, steady [deg]", "span", 2),
    ("trot", "steady_vertical_range_mm", "trot: height width, steady [mm]", "span", 1),
    ("trot", "lateral_offset_end_mm", "trot: lateral position at the end [mm]", "value", 0),
    ("trot", "yaw_final_deg", "trot: heading at the end [deg]", "value", 2),
    ("trot", "distance_ratio", "trot: distance / plan", "value", 3),
    ("push", "push_roll_range_deg", "seeded push: roll range width [deg]", "span", 2),
    ("push", "push_pitch_range_deg", "seeded push: pitch range width [deg]", "span", 2),
    ("push_lateral", "push_roll_range_deg", "lateral push: roll range width [deg]", "span", 2),
)


def _all_controllers_section(results: Mapping[str, Any], baseline: str) -> list[str]:
    """Every compared controller side by side, with its change against the baseline."""
    trot = results.get("trot")
    if not isinstance(trot, Mapping) or len(trot) < 2:
        return []
    order = [baseline] if baseline in trot else []
    order += [c for c in trot if c not in order]
    lines = [
        "## Every controller (ours)",
        "",
        "One run each (the seeds above give the spread); widths are max − min, "
        "in brackets the change against `" + baseline + "`.",
        "",
    ]
    rows: list[list[str]] = []
    for exp, key, label, kind, digits in _ALL_ROWS:
        by_ctrl = results.get(exp)
        if not isinstance(by_ctrl, Mapping):
            continue
        row = [label]
        base_v: float | None = None
        for c in order:
            m = by_ctrl.get(c) or {}
            v = m.get(key)
            if key == "distance_ratio":
                d, dp = m.get("distance_m"), m.get("planned_distance_m")
                v = d / dp if _is_number(d) and _is_number(dp) and dp else None
            if kind == "span":
                r = _as_range(v)
                v = None if r is None else r[1] - r[0]
            if not _is_number(v):
                row.append(DASH if not m.get("fell") else "fell")
                continue
            text = f"{float(v):.{digits}f}"
            if m.get("fell"):
                text += " (fell)"
            if c == baseline:
                base_v = float(v)
            elif kind == "span" and base_v:
                text += f" ({100.0 * (float(v) - base_v) / base_v:+.0f} %)"
            row.append(text)
        rows.append(row)
    lines += _table(["quantity", *order], rows)
    lines.append("")
    return lines


def _setup_section(results: Mapping[str, Any], paper: Mapping[str, Any]) -> list[str]:
    lines = ["## Set-up", ""]
    setup = paper.get("setup")
    if setup:
        lines += ["The paper's set-up (section 5):", ""]
        lines += [f"- {k}: {_fmt_value(v)}" for k, v in _flatten(setup)]
        lines.append("")
    config = results.get("config")
    lines += ["Ours:", ""]
    if config:
        lines += [f"- {k}: {_fmt_value(v)}" for k, v in _flatten(config)]
    else:
        lines.append(f"- {DASH} (no configuration given)")
    timing = results.get("timing")
    if timing:
        lines.append("")
        wall = timing.get("wall_s")
        if wall is not None:
            lines.append(f"Wall-clock time: {fmt_number(wall, 1)} s.")
        rest = [(k, v) for k, v in _flatten(timing) if k != "wall_s"]
        if rest:
            lines.append("")
            lines += [f"- {k}: {_fmt_value(v)}" for k, v in rest]
    lines.append("")
    return lines


def build_report(
    results: Mapping[str, Any],
    paper: Mapping[str, Any] | None = None,
    notes: Sequence[str] | None = None,
    baseline: str = BASELINE,
    controller: str = CONTROLLER,
    title: str | None = None,
) -> str:
    """The reproduction report as Markdown.

    Args:
        results: ``{"trot": {controller: metrics}, "push": {...}, "push_lateral": {...},
            "push_phases": {controller: {"survived", "total", "phases", "fell"}},
            "config": {...}, "timing": {"wall_s": ..., ...}}``; every entry optional.
            ``metrics`` is a run's ``metrics.json`` (``roll_range_deg``,
            ``pitch_range_deg``, ``lateral_range_mm``, ``vertical_range_mm``,
            ``distance_m``, ``recovery_lateral_s``, ``recovery_vertical_s``, ``fell``,
            ``fall_time_s``, ``fall_reason``, ``push``). Other experiment keys get a
            table without paper numbers.
        paper: The paper's numbers; default :data:`PAPER_NUMBERS`.
        notes: Paragraphs of the section "What differs and why", appended verbatim.
        baseline: Controller key of the runs "without" the controller.
        controller: Controller key of the runs "with" the controller.
        title: Document title; default names the paper.

    Returns:
        The Markdown text, ending with a newline.
    """
    paper = PAPER_NUMBERS if paper is None else paper
    if title is None:
        name = paper.get("title", PAPER_NUMBERS["title"])
        title = f"Reproduction of “{name}”"
    lines = [f"# {title}", ""]
    lines += [
        f"Paper numbers beside ours: *without* = controller `{baseline}`, *with* = "
        f"`{controller}`. Ranges are min … max; range reduction = (range without − range "
        "with) / range without. A dash (—) marks a value that is not given.",
        "",
    ]
    lines += _setup_section(results, paper)
    ordered = [k for k in _EXPERIMENTS if k in results] + [
        k for k in results if k not in _EXPERIMENTS and k not in _NOT_EXPERIMENTS
    ]
    for key in ordered:
        exp = results[key]
        if isinstance(exp, Mapping):
            lines += _experiment_section(key, exp, paper, baseline, controller)
    if isinstance(results.get("push_phases"), Mapping) and results["push_phases"]:
        lines += _phase_section(results["push_phases"], baseline, controller)
    if isinstance(results.get("trot_noise"), Mapping) and results["trot_noise"]:
        lines += _noise_section(results["trot_noise"], baseline, controller)
    lines += _claims_section(results, baseline, controller)
    lines += _all_controllers_section(results, baseline)
    lines += ["## What differs and why", ""]
    if notes:
        for note in notes:
            lines += [note, ""]
    else:
        lines += [DASH, ""]
    return "\n".join(lines).rstrip("\n") + "\n"
