"""Smoke test of benchmarks/closed_loop.py: it runs, checks that its instrumented loop
logs what run() logs, and emits its figures as JSON on the last line.

No timing assertions: the figures only have to be positive finite numbers.
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "closed_loop.py"


def test_closed_loop_benchmark_json(capsys: pytest.CaptureFixture[str]) -> None:
    spec = importlib.util.spec_from_file_location("_bench_closed_loop", BENCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.main(["--duration", "0.4", "--controllers", "none", "--episodes", "2", "--json"])
    out = capsys.readouterr().out
    data = json.loads(out.strip().splitlines()[-1])
    m = data["controllers"]["none"]
    for key in ("run_step_us", "bare_mj_step_median_us", "bare_mj_step_mean_us", "ratio"):
        assert math.isfinite(m[key]) and m[key] > 0, key
    for part in module.PARTS:
        assert part in m["parts_median_us"]
    assert m["ratio"] == pytest.approx(m["run_step_us"] / m["bare_mj_step_mean_us"])
    assert m["ratio_to_bare_median"] == pytest.approx(
        m["run_step_us"] / m["bare_mj_step_median_us"]
    )
    assert ("PASS" in out) or ("MISS" in out)
    assert data["simulate_20s"]["run_s"] > 0
    assert data["worker"]["episodes"] == 2
