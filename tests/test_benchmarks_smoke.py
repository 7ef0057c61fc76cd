"""benchmarks/kinematics.py: its JSON holds every figure a reader relies on, each
finite and plausible, and the printed targets agree with the numbers.

No speed targets are asserted (a quick run on a loaded machine is no measurement), but
the figures must be what they say: a ratio is the quotient of the two times it names,
the best of the loops is at most their median, quadvmc's compiled kernels beat
modern_robotics' numpy (ratio > 1), the batch size is what was asked, and each target's
PASS or MISS is its value against its stated limit.
"""

from __future__ import annotations

import importlib.util
import json
import math
import operator
import re
from pathlib import Path
from types import ModuleType

import pytest

pytest.importorskip("modern_robotics")

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "kinematics.py"
QUICK = ["--json", "--n", "50", "--repeat", "2", "--min-time", "0.0005"]

REQUIRED_US = [
    "quadvmc_fk_jacobian_us",
    "mr_fk_jacobian_us",
    "quadvmc_fk_us",
    "quadvmc_fk_poe_us",
    "mr_fk_us",
    "quadvmc_jacobian_us",
    "mr_jacobian_us",
    "quadvmc_ik_us",
    "mr_ik_us",
    "quadvmc_id_us",
    "mr_id_us",
]
REQUIRED_BATCH = ["batch_fk_us", "batch_fk_jacobian_us", "batch_ik_us"]
REQUIRED_RATIOS = ["fk_jacobian_ratio", "fk_ratio", "jacobian_ratio", "ik_ratio", "id_ratio"]
PINOCCHIO_KEYS = ["pinocchio_fk_us", "pinocchio_fk_jacobian_us", "pinocchio_fk_jacobian_ratio"]
RATIO_OF = {  # ratio: (numerator, denominator), both per-call times [us]
    "fk_jacobian_ratio": ("mr_fk_jacobian_us", "quadvmc_fk_jacobian_us"),
    "fk_ratio": ("mr_fk_us", "quadvmc_fk_us"),
    "fk_poe_ratio": ("mr_fk_us", "quadvmc_fk_poe_us"),
    "jacobian_ratio": ("mr_jacobian_us", "quadvmc_jacobian_us"),
    "ik_ratio": ("mr_ik_us", "quadvmc_ik_us"),
    "id_ratio": ("mr_id_us", "quadvmc_id_us"),
    "pinocchio_fk_jacobian_ratio": ("pinocchio_fk_jacobian_us", "quadvmc_jacobian_us"),
    "pinocchio_fk_ratio": ("pinocchio_fk_us", "quadvmc_fk_us"),
}
TARGET_OF = {  # target: the figure it is stated for
    "fk_jacobian_us": "quadvmc_fk_jacobian_us",
    "fk_jacobian_ratio": "fk_jacobian_ratio",
    "batch_fk_jacobian_us": "batch_fk_jacobian_us",
    "fk_poe_ratio": "fk_poe_ratio",
    "id_ratio": "id_ratio",
    "pinocchio_fk_jacobian_ratio": "pinocchio_fk_jacobian_ratio",
}
SLOWEST_US = 1e5
"""No call of a single configuration may take 0.1 s [us]: a larger figure is a unit slip."""
OPS = {"<=": operator.le, ">=": operator.ge}


def load_benchmark() -> ModuleType:
    spec = importlib.util.spec_from_file_location("_bench_kinematics", BENCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run_quick(module: ModuleType, capsys: pytest.CaptureFixture[str]) -> tuple[str, dict]:
    module.main(QUICK)
    out = capsys.readouterr().out
    lines = out.strip().splitlines()
    return out, json.loads(lines[-1])


def is_positive_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0


def check_figures(data: dict) -> None:
    for key in REQUIRED_US + REQUIRED_BATCH + REQUIRED_RATIOS + ["n"]:
        assert key in data, key
    assert (data["n"], data["repeat"], data["min_time_s"]) == (50, 2, 0.0005)  # as asked
    figures = [k for k in data if k.endswith("_us") or "ratio" in k]
    assert set(REQUIRED_US + REQUIRED_BATCH + REQUIRED_RATIOS) <= set(figures)
    for key in figures:
        assert is_positive_number(data[key]), (key, data[key])
    for key in (k for k in data if k.endswith("_us")):
        assert data[key] < SLOWEST_US, (key, data[key])
        assert 0 < data["best_of"][key] <= data[key], (key, data["best_of"][key], data[key])
    for key in (k for k in data if k.startswith("batch")):
        assert key.endswith("us"), key
    for key, (num, den) in RATIO_OF.items():
        if key in data:
            assert data[key] == pytest.approx(data[num] / data[den], rel=1e-12), key
    for key in REQUIRED_RATIOS:  # compiled closed forms against numpy loops
        assert data[key] > 1.0, (key, data[key])
    assert isinstance(data["mr_ik_iterations"], int) and data["mr_ik_iterations"] >= 1
    assert data["leg"] == "RF" and len(data["theta"]) == 3
    machine = data["machine"]
    for key in ("platform", "python", "numpy", "cpu_count"):
        assert key in machine, key
    for key, target in data["targets"].items():
        assert target["value"] == data[TARGET_OF[key]], key
        assert is_positive_number(target["limit"]), key
        assert target["pass"] is OPS[target["op"]](target["value"], target["limit"]), (key, target)


def printed_targets(out: str) -> list[tuple[str, float, str]]:
    """The table's target lines: (label, value, PASS or MISS)."""
    lines = out.splitlines()
    start = lines.index("Targets:") + 1
    end = lines.index("", start)
    rows = []
    for line in lines[start:end]:
        m = re.fullmatch(r"\s+(.+?)\s+(\d+\.\d{3})(?:x| us)\s+(PASS|MISS)", line)
        assert m is not None, line
        rows.append((m[1], float(m[2]), m[3]))
    return rows


def check_printed_targets(out: str, data: dict) -> None:
    """Each printed PASS or MISS is its printed value against the limit its label states
    (pinocchio's label states none: its JSON limit), and the JSON's targets are printed."""
    rows = printed_targets(out)
    assert sorted((f"{v:.3f}", w) for _, v, w in rows) == sorted(
        (f"{t['value']:.3f}", "PASS" if t["pass"] else "MISS") for t in data["targets"].values()
    )
    for label, value, word in rows:
        stated = re.search(r"(<=|>=) (\d+(?:\.\d+)?)", label)
        if stated is None:
            assert "Pinocchio" in label, label
            op, limit = ">=", data["targets"]["pinocchio_fk_jacobian_ratio"]["limit"]
        else:
            op, limit = stated[1], float(stated[2])
        # the printed value is rounded: a value at the limit may round either way
        if abs(value - limit) > 1e-3:
            assert word == ("PASS" if OPS[op](value, limit) else "MISS"), (label, value, word)


def test_benchmark_json_last_line(capsys: pytest.CaptureFixture[str]) -> None:
    module = load_benchmark()
    out, data = run_quick(module, capsys)
    check_figures(data)
    check_printed_targets(out, data)
    if module.import_pinocchio() is not None:
        for key in PINOCCHIO_KEYS:
            assert is_positive_number(data[key]), key
        assert data["pinocchio_model"]
        assert "pinocchio_fk_jacobian_ratio" in data["targets"]


def test_benchmark_without_pinocchio(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    module = load_benchmark()
    monkeypatch.setattr(module, "import_pinocchio", lambda: None)
    out, data = run_quick(module, capsys)
    check_figures(data)
    check_printed_targets(out, data)
    assert "pinocchio_fk_jacobian_ratio" not in data["targets"]
    assert "pinocchio not installed" in out
    assert not any(k.startswith("pinocchio_") and k != "pinocchio_model" for k in data)
    assert data["pinocchio_model"] is None
