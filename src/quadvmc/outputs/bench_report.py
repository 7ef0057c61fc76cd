"""The bench's summary: survival with Wilson intervals, significance, figures.

:func:`write_summary` reads a bench directory's table (:mod:`quadvmc.experiments.bench`)
and writes ``summary.md`` and ``figures/`` beside it:

* survival per entry and controller: k of n, with its 95 % Wilson interval
  (:func:`quadvmc.outputs.metrics.wilson_interval`);
* per entry, each controller against the baseline (``none`` if it ran, else the first
  controller): Fisher's exact test (two-sided, :func:`scipy.stats.fisher_exact`) on
  the 2x2 table survived / fell, with Holm's correction over the controllers of the
  entry, significant at alpha = 0.05 or said not to be;
* per entry and controller: median peak roll, pitch and CoM deviation, median
  recovery time, mean torque saturation, QP fallbacks;
* figures: survival over direction x phase per controller for each push entry with
  such a grid (``figures/survival_<entry>.png``), and the largest survived impulse per
  direction per controller for each envelope (``figures/envelope_<entry>.png``).
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from quadvmc.outputs.metrics import wilson_interval
from quadvmc.outputs.rundir import RunDir

__all__ = ["ALPHA", "BASELINE", "holm", "survival_table", "write_summary"]

ALPHA = 0.05
"""Significance level of the controller comparisons (after Holm's correction)."""

BASELINE = "none"
"""The controller the others are compared with, when it ran."""

Row = Mapping[str, Any]
Suite = Any
"""A bench suite (:class:`quadvmc.experiments.bench.Suite`: ``name``, ``entries`` with
``label``, ``kind`` and ``grid``, ``controller_list()``); passed in, so that outputs do
not import the experiments that use them."""


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values (same order as given)."""
    m = len(p_values)
    order = sorted(range(m), key=lambda i: p_values[i])
    adjusted = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p_values[i]))
        adjusted[i] = running
    return adjusted


def survival_table(
    rows: Sequence[Row], study_kinds: Collection[str]
) -> dict[tuple[str, str], tuple[int, int]]:
    """(entry, controller) -> (survived, episodes), searches (``study_kinds``) excluded."""
    out: dict[tuple[str, str], list[int]] = defaultdict(lambda: [0, 0])
    for r in rows:
        if r["kind"] in study_kinds or r["round"]:
            continue
        cell = out[(r["entry"], r["controller"])]
        cell[0] += int(bool(r["survived"]))
        cell[1] += 1
    return {k: (v[0], v[1]) for k, v in out.items()}


def _pct(k: int, n: int) -> str:
    lo, hi = wilson_interval(k, n)
    return f"{k}/{n} ({100 * k / n:.0f} %, {100 * lo:.0f}-{100 * hi:.0f})"


def _median(values: Sequence[float | None]) -> str:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return f"{float(np.median(v)):.2f}" if v else "-"


def _entries(suite: Suite, rows: Sequence[Row], study_kinds: Collection[str]) -> list[str]:
    seen = {r["entry"] for r in rows}
    return [e.label for e in suite.entries if e.label in seen and e.kind not in study_kinds]


def write_summary(
    out_dir: str | Path,
    suite: Suite,
    rows: Mapping[str, Row],
    *,
    envelope: Sequence[Row],
    study_kinds: Collection[str],
    wall_s: float | None = None,
    run_dir: RunDir | None = None,
) -> Path:
    """Write ``summary.md`` and its figures into a bench directory; returns its path.

    Args:
        out_dir: The bench directory.
        suite: The suite that ran.
        rows: The episodes' rows by key.
        envelope: The envelope searches' bounds
            (:func:`quadvmc.experiments.bench.envelope_results`).
        study_kinds: Entry kinds that are searches, not grids (left out of the tables).
        wall_s: The bench's wall time [s].
        run_dir: The open bench directory, whose manifest then lists the summary and
            figures (so that ``--force`` replaces them, and only them).
    """
    from scipy.stats import fisher_exact

    from quadvmc.outputs.plotting import save_bench_envelope, save_bench_heatmaps
    from quadvmc.outputs.rundir import atomic_output

    root = Path(out_dir)
    if run_dir is not None:
        figs = run_dir.subdir(FIGURES_DIR)
        for name in _figure_names(suite, envelope):
            run_dir.file(f"{FIGURES_DIR}/{name}")
        run_dir.file(SUMMARY_NAME)
    else:
        figs = root / FIGURES_DIR
        figs.mkdir(exist_ok=True)
    all_rows = list(rows.values())
    ctrls = list(suite.controller_list())
    base = BASELINE if BASELINE in ctrls else ctrls[0]
    table = survival_table(all_rows, study_kinds)
    entries = _entries(suite, all_rows, study_kinds)
    lines = [f"# Bench `{suite.name}`", ""]
    n_ep = len(all_rows)
    sim_s = sum(float(r["sim_time_s"] or 0.0) for r in all_rows)
    cpu_s = sum(float(r["wall_s"] or 0.0) for r in all_rows)
    timing = f", {wall_s:.0f} s wall" if wall_s is not None else ""
    lines += [
        f"{n_ep} episodes ({sim_s:.0f} s simulated, {cpu_s:.0f} s of episode time{timing}); "
        f"controllers {', '.join(f'`{c}`' for c in ctrls)}. Table: `episodes.parquet`, "
        "suite: `suite.toml`.",
        "",
        "## Survival",
        "",
        "Survived / episodes (rate, 95 % Wilson interval in %).",
        "",
        "| entry | " + " | ".join(f"`{c}`" for c in ctrls) + " |",
        "| --- |" + " --- |" * len(ctrls),
    ]
    for e in entries:
        cells = [_pct(*table[(e, c)]) if (e, c) in table else "-" for c in ctrls]
        lines.append(f"| {e} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Differences against `" + base + "`",
        "",
        "Fisher's exact test (two-sided) on survived / fell, each controller against "
        f"`{base}` in the same episodes; p-values Holm-corrected over the controllers of "
        f"an entry; significant at alpha = {ALPHA}.",
        "",
    ]
    for e in entries:
        others = [c for c in ctrls if c != base and (e, c) in table and (e, base) in table]
        if not others:
            continue
        k0, n0 = table[(e, base)]
        raw = []
        for c in others:
            k, n = table[(e, c)]
            raw.append(float(fisher_exact([[k, n - k], [k0, n0 - k0]])[1]))
        adj = holm(raw)
        lines += [f"### {e}", "", "| controller | survived | p (Holm) | verdict |",
                  "| --- | --- | --- | --- |"]  # fmt: skip
        for c, p in zip(others, adj, strict=True):
            k, n = table[(e, c)]
            better = "more" if k / n > k0 / n0 else "fewer" if k / n < k0 / n0 else "as many"
            verdict = (
                f"significant: {better} survivals than `{base}`" if p < ALPHA else "not significant"
            )
            lines.append(f"| `{c}` | {_pct(k, n)} | {p:.3g} | {verdict} |")
        lines.append("")
    lines += [
        "## Peaks and recovery",
        "",
        "Medians over the episodes of an entry (peaks from the disturbance's onset on; "
        "recovery: lateral velocity back in its band, episodes that did not fall and "
        "recovered).",
        "",
        "| entry | controller | peak roll [deg] | peak pitch [deg] | CoM dev. [mm] | "
        "recovery [s] | torque sat. [%] | QP fallbacks |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    by_cell: dict[tuple[str, str], list[Row]] = defaultdict(list)
    for r in all_rows:
        by_cell[(r["entry"], r["controller"])].append(r)
    for e in entries:
        for c in ctrls:
            rs = by_cell.get((e, c), [])
            if not rs:
                continue
            sat = [r["torque_saturation"] for r in rs if r["torque_saturation"] is not None]
            qp = [r["qp_fallbacks"] for r in rs if r["qp_fallbacks"] is not None]
            cells = [
                _median([r["peak_roll_deg"] for r in rs]),
                _median([r["peak_pitch_deg"] for r in rs]),
                _median([r["peak_com_deviation_mm"] for r in rs]),
                _median([r["recovery_time_s"] for r in rs]),
                f"{100 * float(np.mean(sat)):.1f}" if sat else "-",
                str(sum(qp)) if qp else "-",
            ]
            lines.append(f"| {e} | `{c}` | " + " | ".join(cells) + " |")
    lines.append("")
    figures = _heatmaps(suite, all_rows, figs, save_bench_heatmaps)
    env = list(envelope)
    if env:
        lines += _envelope_section(env, figs, save_bench_envelope, figures)
    if figures:
        lines += ["## Figures", ""] + [f"![{name}](figures/{name})" for name in figures] + [""]
    path = root / SUMMARY_NAME
    with atomic_output(path) as tmp:
        tmp.write_text("\n".join(lines))
    return path


SUMMARY_NAME = "summary.md"
FIGURES_DIR = "figures"


def _figure_names(suite: Suite, envelope: Sequence[Row]) -> list[str]:
    """The figures :func:`write_summary` writes (as :func:`_heatmaps` and
    :func:`_envelope_section` name them)."""
    names = [
        f"survival_{e.label}.png"
        for e in suite.entries
        if e.kind == "push" and {"direction_deg", "phase"} <= set(e.grid)
    ]
    return names + [
        f"envelope_{entry}.png" for entry in dict.fromkeys(r["entry"] for r in envelope)
    ]


def _heatmaps(suite: Suite, rows: Sequence[Row], figs: Path, save: Any) -> list[str]:
    """Survival heat maps of the push entries with a direction x phase grid."""
    names = []
    for e in suite.entries:
        if e.kind != "push" or not {"direction_deg", "phase"} <= set(e.grid):
            continue
        dirs = sorted(float(d) for d in e.grid["direction_deg"])
        phases = sorted(float(p) for p in e.grid["phase"])
        cells: dict[str, np.ndarray] = {}
        for c in suite.controller_list():
            k = np.zeros((len(dirs), len(phases)))
            n = np.zeros_like(k)
            for r in rows:
                if r["entry"] != e.label or r["controller"] != c:
                    continue
                p = json.loads(r["params"])
                i, j = dirs.index(float(p["direction_deg"])), phases.index(float(p["phase"]))
                k[i, j] += bool(r["survived"])
                n[i, j] += 1
            with np.errstate(invalid="ignore", divide="ignore"):
                cells[c] = np.where(n > 0, k / np.maximum(n, 1), np.nan)
        name = f"survival_{e.label}.png"
        save(cells, dirs, phases, figs / name, f"survival, {e.label}")
        names.append(name)
    return names


def _envelope_section(env: Sequence[Row], figs: Path, save: Any, figures: list[str]) -> list[str]:
    lines = [
        "## Impulse envelope",
        "",
        "Largest survived push per direction (bisection over the force; `>=` where the "
        "largest force tried was survived, `<` where none was), as impulse [N s].",
        "",
    ]
    by_entry: dict[str, list[Row]] = defaultdict(list)
    for r in env:
        by_entry[r["entry"]].append(r)
    for entry, rs in by_entry.items():
        ctrls = list(dict.fromkeys(r["controller"] for r in rs))
        dirs = sorted({float(r.get("direction_deg", 0.0)) for r in rs})
        lines += [f"### {entry}", "", "| direction [deg] | " + " | ".join(f"`{c}`" for c in ctrls)
                  + " |", "| --- |" + " --- |" * len(ctrls)]  # fmt: skip
        cell = {(float(r.get("direction_deg", 0.0)), r["controller"]): r for r in rs}
        for d in dirs:
            vals = []
            for c in ctrls:
                found = cell.get((d, c))
                if found is None or found["impulse_low_Ns"] is None:
                    vals.append("-")
                elif found["high"] is None:  # the largest force tried was survived
                    vals.append(f">= {found['impulse_low_Ns']:.0f}")
                elif found["low"] == found["search_low"]:  # nothing tried was survived
                    vals.append(f"< {found['impulse_high_Ns']:.0f}")
                else:
                    vals.append(f"{found['impulse_low_Ns']:.0f}")
            lines.append(f"| {d:.0f} | " + " | ".join(vals) + " |")
        lines.append("")
        polar = {
            c: (
                [float(r.get("direction_deg", 0.0)) for r in rs if r["controller"] == c],
                [float(r["impulse_low_Ns"] or 0.0) for r in rs if r["controller"] == c],
            )
            for c in ctrls
        }
        name = f"envelope_{entry}.png"
        save(polar, figs / name)
        figures.append(name)
    return lines
