"""benchmarks/closed_loop.py: its instrumented loop logs what run() logs (the benchmark
checks that itself), and its JSON holds every figure the README's speed table is made
of, each finite and plausible, with the printed PASS or MISS agreeing with the numbers.

No speed targets are asserted: a 0.4 s run on a loaded machine is no measurement.
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path
from types import ModuleType

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "closed_loop.py"
DURATION = 0.4  # [s] simulated per run
EPISODES = 2


def load_benchmark() -> ModuleType:
    spec = importlib.util.spec_from_file_location("_bench_closed_loop", BENCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def positive(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0


@pytest.mark.slow
def test_closed_loop_benchmark_json(capsys: pytest.CaptureFixture[str]) -> None:
    module = load_benchmark()
    argv = ["--duration", str(DURATION), "--controllers", "none", "--episodes", str(EPISODES)]
    module.main([*argv, "--json"])
    out = capsys.readouterr().out
    data = json.loads(out.strip().splitlines()[-1])
    assert data["duration_s"] == DURATION and list(data["controllers"]) == ["none"]
    assert isinstance(data["machine"]["jit"], bool)

    m = data["controllers"]["none"]
    for key in (
        "run_step_us",
        "bare_mj_step_median_us",
        "bare_mj_step_mean_us",
        "step_median_us",
        "tick_median_us",
        "real_time_factor",
        "bare_real_time_factor",
    ):
        assert positive(m[key]), (key, m[key])
    # run() does the bare step and more (per physics step [us])
    assert m["ratio"] > 1.0 and m["ratio_to_bare_median"] > 1.0, m
    assert m["ratio"] == pytest.approx(m["run_step_us"] / m["bare_mj_step_mean_us"])
    assert m["ratio_to_bare_median"] == pytest.approx(
        m["run_step_us"] / m["bare_mj_step_median_us"]
    )
    assert m["ratio_median_step"] == pytest.approx(
        m["step_median_us"] / m["bare_mj_step_median_us"]
    )
    assert m["run_step_us"] < 1e4  # not 10 ms a step: a unit slip
    # the real-time factor is simulated time (1 ms a step) over wall time
    assert m["bare_real_time_factor"] == pytest.approx(1e3 / m["bare_mj_step_mean_us"])
    assert set(m["parts_median_us"]) == set(module.PARTS)
    for part, us in m["parts_median_us"].items():
        assert math.isnan(us) or (math.isfinite(us) and us >= 0), (part, us)  # nan: not run
    assert positive(m["parts_median_us"]["simulator"])
    assert m["simulator_over_bare_us"] == pytest.approx(
        m["parts_median_us"]["simulator"] - m["bare_mj_step_median_us"]
    )
    # the simulator's step on the bare step's states does that step and more
    assert m["sim_step_replay_median_us"] > m["bare_mj_step_median_us"]
    assert m["sim_fixed_us"] == pytest.approx(
        m["sim_step_replay_median_us"] - m["bare_mj_step_median_us"]
    )

    # the controller's row: its ratio as printed, and PASS exactly when within the target
    row = next(line.split() for line in out.splitlines() if line.startswith("none "))
    printed_ratio, words = float(row[1 + len(module.PARTS) + 5]), row[-2:]
    assert printed_ratio == pytest.approx(m["ratio"], abs=0.006)
    assert words[0] == "ratio"
    assert words[1] == ("PASS" if m["ratio"] <= module.RATIO_TARGETS["none"] else "MISS")

    st = data["simulate_20s"]
    for key in ("import_s", "model_s", "controller_s", "first_tick_s", "run_s", "startup_s"):
        assert positive(st[key]), (key, st[key])
    assert st["startup_s"] == pytest.approx(
        st["import_s"] + st["model_s"] + st["controller_s"] + st["first_tick_s"]
    )
    assert st["fell"] is False and st["process_wall_s"] > st["startup_s"] + st["run_s"]
    line = next(line for line in out.splitlines() if line.startswith("start-up"))
    assert line.endswith("PASS" if st["run_s"] <= module.SIMULATE_20S_TARGET_S else "MISS")

    w = data["worker"]
    assert w["episodes"] == EPISODES
    assert len(w["episode_s"]) == len(w["loop_s"]) == EPISODES
    assert all(positive(v) for v in w["episode_s"] + w["loop_s"])
    # an episode is its loop plus the set-up before it
    assert all(e > lp for e, lp in zip(w["episode_s"], w["loop_s"], strict=True))
    assert w["episode_over_loop"] == pytest.approx(w["episode_2_to_n_median_s"] / w["loop_only_s"])
