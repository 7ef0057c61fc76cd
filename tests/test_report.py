"""The Markdown report: the paper's numbers, ours, the reductions, missing values, notes."""

from __future__ import annotations

import copy

import pytest

from quadvmc.outputs import report
from quadvmc.outputs.report import DASH, PAPER_NUMBERS, build_report, range_reduction_pct

PUSH = {
    "force_N": 100.0,
    "duration_s": 0.1,
    "impulse_Ns": 10.0,
    "direction_deg": 90.0,
    "start_s": 4.0,
}


def metrics(**kw) -> dict:
    """A metrics.json of a run that walked; keyword arguments override entries."""
    m = {
        "roll_range_deg": [-2.04, 1.96],
        "pitch_range_deg": [-11.0, 4.0],
        "lateral_range_mm": [5.0, 12.34],
        "vertical_range_mm": [-2.0, 1.5],
        "distance_m": 4.5,
        "recovery_lateral_s": None,
        "recovery_vertical_s": None,
        "fell": False,
        "fall_time_s": None,
        "fall_reason": None,
        "push": None,
    }
    m.update(kw)
    return m


@pytest.fixture
def results() -> dict:
    push_none = metrics(
        roll_range_deg=[-10.0, 9.0],  # range 19
        pitch_range_deg=[-15.1, 3.4],
        recovery_lateral_s=None,  # missing -> dash
        recovery_vertical_s=7.25,
        fell=True,
        fall_time_s=9.876,
        fall_reason="trunk touched the floor",
        push=PUSH,
    )
    push_vmc = metrics(
        roll_range_deg=[-6.4, 6.2],  # range 12.6: (19 - 12.6) / 19 = 33.7 %
        pitch_range_deg=[-13.0, 2.9],
        recovery_lateral_s=6.1,
        recovery_vertical_s=5.55,
        distance_m=4.9876,
        push=PUSH,
    )
    phases = [i / 8 for i in range(8)]
    return {
        "trot": {"none": metrics(distance_m=4.5), "paper-vmc": metrics(distance_m=5.0)},
        "push": {"none": push_none, "paper-vmc": push_vmc},
        "push_lateral": {"none": metrics(push=PUSH), "paper-vmc": None},
        "push_phases": {
            "none": {"survived": 6, "total": 8, "phases": phases, "fell": [False] * 6 + [True] * 2},
            "paper-vmc": {"survived": 8, "total": 8, "phases": phases, "fell": [False] * 8},
        },
        "config": {"physics_dt_s": 0.0005, "gait": {"swing_s": 0.5, "step_length_m": 0.25}},
        "timing": {"wall_s": 123.45, "runs": 20},
    }


def section(md: str, heading_start: str) -> str:
    """The text of the '## ...' section whose heading starts with heading_start."""
    parts = md.split("\n## ")
    matches = [p for p in parts if p.startswith(heading_start)]
    assert len(matches) == 1, f"no single section {heading_start!r}"
    return matches[0]


def row(md_section: str, quantity: str) -> list[str]:
    """Cells of the table row whose first cell is quantity."""
    for line in md_section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and cells[0] == quantity:
            return cells
    raise AssertionError(f"no row {quantity!r} in\n{md_section}")


# --------------------------------------------------------------------------------------
# The paper's numbers


def test_paper_numbers_are_the_papers():
    trot, push = PAPER_NUMBERS["trot"], PAPER_NUMBERS["push"]
    assert trot["with"]["roll_range_deg"] == (-1.4, 1.3)
    assert trot["roll_after_s"] == 2.3
    assert trot["with"]["pitch_range_deg"] == (-10.5, 3.5)
    assert trot["with"]["lateral_range_mm"] == (7.0, 10.2)
    assert trot["with"]["vertical_range_mm"] == (-1.6, 1.2)
    assert trot["distance_gain_mm"] == 500.0
    assert push["without"]["roll_range_deg"] == (-10.0, 9.0)
    assert push["with"]["roll_range_deg"] == (-6.4, 6.2)
    assert push["without"]["pitch_range_deg"] == (-15.1, 3.4)
    assert push["with"]["pitch_range_deg"] == (-13.0, 2.9)
    assert push["range_reduction_pct"] == {"roll_range_deg": 33.0, "pitch_range_deg": 14.0}
    assert push["with"]["lateral_range_mm"] == (0.2, 14.0)
    assert push["with"]["recovery_lateral_s"] == 6.0
    assert push["with"]["vertical_range_mm"] == (-5.0, -0.2)
    assert push["with"]["recovery_vertical_s"] == 5.6
    assert push["force_N"] == 100.0


def test_the_papers_stated_reductions_follow_from_its_ranges():
    push = PAPER_NUMBERS["push"]
    for key in ("roll_range_deg", "pitch_range_deg"):
        computed = range_reduction_pct(push["without"][key], push["with"][key])
        assert computed == pytest.approx(push["range_reduction_pct"][key], abs=1.0)


# --------------------------------------------------------------------------------------
# Range reduction


def test_range_reduction_is_the_papers_formula():
    assert range_reduction_pct([-10, 9], [-6.4, 6.2]) == pytest.approx(100 * 6.4 / 19)
    assert range_reduction_pct((0.0, 10.0), (0.0, 12.0)) == pytest.approx(-20.0)  # grew
    assert range_reduction_pct([1.0, 1.0], [0.0, 1.0]) is None  # zero range without
    assert range_reduction_pct(None, [0.0, 1.0]) is None
    assert range_reduction_pct([0.0, float("nan")], [0.0, 1.0]) is None


# --------------------------------------------------------------------------------------
# The report


def test_report_tables_hold_paper_and_our_numbers(results):
    md = build_report(results)
    assert md.startswith("# Reproduction of ")
    trot = section(md, "Experiment 1: trot")
    assert row(trot, "roll range [deg]") == [
        "roll range [deg]",
        DASH,
        "-1.4 … 1.3 (t > 2.3 s)",
        "-2.0 … 2.0",
        "-2.0 … 2.0",
        DASH,
        "0.0 %",
    ]
    assert row(trot, "pitch range [deg]")[2] == "-10.5 … 3.5"
    assert row(trot, "lateral CoM range [mm]")[2:5] == ["7.0 … 10.2", "5.0 … 12.3", "5.0 … 12.3"]
    assert row(trot, "vertical CoM range [mm]")[2] == "-1.6 … 1.2"
    distance = row(trot, "forward distance [m]")
    assert distance[2] == "+500 mm vs without"
    assert distance[3:5] == ["4.500", "5.000 (+500 mm vs none)"]
    assert row(trot, "outcome")[3:5] == ["walked", "walked"]

    push = section(md, "Experiment 2: push")
    roll = row(push, "roll range [deg]")
    assert roll[1:5] == ["-10.0 … 9.0", "-6.4 … 6.2", "-10.0 … 9.0", "-6.4 … 6.2"]
    assert roll[5].startswith("33 % (stated)")
    assert roll[6] == "33.7 %"  # (19 - 12.6) / 19
    pitch = row(push, "pitch range [deg]")
    assert pitch[1:3] == ["-15.1 … 3.4", "-13.0 … 2.9"]
    assert pitch[5].startswith("14 % (stated)")
    assert pitch[6] == "14.1 %"  # (18.5 - 15.9) / 18.5
    assert row(push, "lateral CoM range [mm]")[2] == "0.2 … 14.0"
    assert row(push, "vertical CoM range [mm]")[2] == "-5.0 … -0.2"
    assert row(push, "lateral recovery time [s]")[2:5] == ["≈ 6.0", DASH, "6.1"]
    assert row(push, "vertical recovery time [s]")[2:5] == ["≈ 5.6", "7.2", "5.5"]
    assert row(push, "forward distance [m]")[4] == "4.988 (+488 mm vs none)"
    assert "Push: 100 N for 0.10 s (impulse 10.0 N s) at 90 deg from +x" in push


def test_a_fall_is_reported_with_time_and_reason(results):
    push = section(build_report(results), "Experiment 2: push")
    outcome = row(push, "outcome")
    assert outcome[3] == "fell at t = 9.88 s (trunk touched the floor)"
    assert outcome[4] == "walked"
    assert "cover the run up to the fall" in push
    no_reason = copy.deepcopy(results)
    no_reason["push"]["none"].update(fall_reason=None, fall_time_s=None)
    assert row(section(build_report(no_reason), "Experiment 2: push"), "outcome")[3] == "fell"


def test_missing_runs_and_values_print_a_dash(results):
    md = build_report(results)
    lateral = section(md, "Experiment 2, lateral push")
    roll = row(lateral, "roll range [deg]")
    assert roll[3] == "-2.0 … 2.0"
    assert roll[4] == DASH  # no paper-vmc run
    assert roll[6] == DASH  # so no reduction
    assert row(lateral, "outcome")[4] == DASH
    # Missing keys and NaN are dashes too.
    partial = {"trot": {"none": {"distance_m": float("nan")}, "paper-vmc": {}}}
    trot = section(build_report(partial), "Experiment 1: trot")
    assert row(trot, "roll range [deg]")[3:] == [DASH, DASH, DASH, DASH]
    assert row(trot, "forward distance [m]")[3:5] == [DASH, DASH]


def test_push_phase_survival_table(results):
    phases = section(build_report(results), "Push timing")
    assert row(phases, "survived") == ["survived", "6 of 8", "8 of 8"]
    assert row(phases, "0.75") == ["0.75", "fell", "survived"]
    assert row(phases, "0") == ["0", "survived", "survived"]


def test_setup_config_and_timing_are_printed(results):
    setup = section(build_report(results), "Set-up")
    assert "- physics_dt_s: 0.0005" in setup
    assert "- gait.step_length_m: 0.25" in setup
    assert "Wall-clock time: 123.5 s." in setup
    assert "- runs: 20" in setup
    assert "- step_length_mm: 250" in setup  # the paper's set-up


def test_notes_are_appended_verbatim_at_the_end(results):
    notes = [
        "Our trunk is **stiffer** | so the roll is smaller.",
        "Second paragraph:\n\n- with a list",
    ]
    md = build_report(results, notes=notes)
    last = section(md, "What differs and why")
    assert last.index(notes[0]) < last.index(notes[1])
    assert md.rstrip("\n").endswith(notes[1])
    assert md.endswith("\n")
    assert section(build_report(results), "What differs and why").strip().endswith(DASH)


def test_empty_results_still_make_a_report():
    md = build_report({})
    assert md.startswith("# ")
    assert "(no configuration given)" in md
    assert "## What differs and why" in md
    assert "Experiment" not in md


def test_a_custom_paper_dict_and_unknown_experiments():
    paper = {"title": "Other", "push": {"with": {"roll_range_deg": (-1.0, 1.0)}}}
    res = {
        "push": {"none": metrics(), "paper-vmc": metrics()},
        "stairs": {"none": metrics(), "paper-vmc": metrics()},
    }
    md = build_report(res, paper=paper)
    assert md.startswith("# Reproduction of “Other”")
    assert row(section(md, "Experiment 2: push"), "roll range [deg]")[2] == "-1.0 … 1.0"
    assert row(section(md, "Experiment stairs"), "roll range [deg]")[2] == DASH


def test_number_formatting():
    assert report.fmt_number(1.25, 1) == "1.2"
    assert report.fmt_number(-0.04, 1) == "0.0"  # no negative zero
    assert report.fmt_number(None) == DASH
    assert report.fmt_number(True) == DASH
    assert report.fmt_number(float("inf")) == DASH
    assert report.fmt_number(0.5, 3, "m") == "0.500 m"
    assert report.fmt_range([1, 2.345]) == "1.0 … 2.3"
    assert report.fmt_range([1.0]) == DASH
    assert report.fmt_outcome(None) == DASH


def test_a_controller_without_phase_results_is_left_out(results):
    results["push_phases"]["paper-vmc"] = None
    phases = section(build_report(results), "Push timing")
    assert row(phases, "survived") == ["survived", "6 of 8"]
