"""Smoke test of benchmarks/kinematics.py: it runs, checks its pairs, and emits its JSON.

No timing assertions: the figures only have to be positive finite numbers.
"""

from __future__ import annotations

import importlib.util
import json
import math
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
    assert data["n"] == 50
    figures = [k for k in data if k.endswith("_us") or "ratio" in k]
    assert set(REQUIRED_US + REQUIRED_BATCH + REQUIRED_RATIOS) <= set(figures)
    for key in figures:
        assert is_positive_number(data[key]), (key, data[key])
    for key in (k for k in data if k.startswith("batch")):
        assert key.endswith("us"), key
    machine = data["machine"]
    for key in ("platform", "python", "numpy", "cpu_count"):
        assert key in machine, key
    for target in data["targets"].values():
        assert isinstance(target["pass"], bool)
        assert is_positive_number(target["value"])


def test_benchmark_json_last_line(capsys: pytest.CaptureFixture[str]) -> None:
    module = load_benchmark()
    out, data = run_quick(module, capsys)
    check_figures(data)
    assert "Targets:" in out
    assert ("PASS" in out) or ("MISS" in out)
    if module.import_pinocchio() is not None:
        for key in PINOCCHIO_KEYS:
            assert is_positive_number(data[key]), key
        assert data["pinocchio_model"]


def test_benchmark_without_pinocchio(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    module = load_benchmark()
    monkeypatch.setattr(module, "import_pinocchio", lambda: None)
    out, data = run_quick(module, capsys)
    check_figures(data)
    assert "pinocchio not installed" in out
    assert not any(k.startswith("pinocchio_") and k != "pinocchio_model" for k in data)
    assert data["pinocchio_model"] is None
