"""Interpreted against compiled: every registered controller's closed loop, run by
``quadvmc simulate`` in two fresh processes, one with ``QUADVMC_NO_JIT=1`` (every
kernel in the interpreter) and one compiled, logs the same numbers.

The runs reach ``AGREE_INTO_TROT`` s into the trot (after the gait's stand), so stance,
lift-off, swing and touchdown of both leg pairs are all compared. Tolerance: every log
column within ``RTOL`` of its scale (max |column| over the compiled run, at least 1),
so that only rounding may differ (numba may reorder and fuse floating-point operations).
Each process prints ``quadvmc.jit.ENABLED`` after its run, so the test cannot compare
compiled with compiled (or interpreted with interpreted).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quadvmc import jit
from quadvmc.config import ExperimentConfig
from quadvmc.controllers import controller_names
from quadvmc.outputs.logs import read_csv

pytest.importorskip("numba", reason="the compiled run needs numba (a dependency)")

AGREE_INTO_TROT = 2.5
"""How far into the trot the runs go [s]: past the first steps of both leg pairs."""

RTOL = 1e-6
"""Largest difference of a log column, relative to its scale (max |column|, at least 1)."""

SRC = Path(__file__).resolve().parents[1] / "src"

# `python -m quadvmc.cli simulate ...`, then the process's own word on whether its
# kernels were compiled
SIMULATE = """
import sys
from quadvmc import jit
from quadvmc.cli import main
status = main(sys.argv[1:])
print(f"quadvmc.jit.ENABLED={jit.ENABLED}")
sys.exit(status)
"""


def _duration() -> float:
    """The gait's stand time plus ``AGREE_INTO_TROT`` [s]."""
    return ExperimentConfig().gait.stand_time + AGREE_INTO_TROT


def _start(controller: str, out: Path, *, interpreted: bool) -> subprocess.Popen[str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(SRC), env.get("PYTHONPATH", "")) if p)
    env.pop(jit.JIT_ENV, None)
    if interpreted:
        env[jit.JIT_ENV] = "1"
    argv = ["simulate", "--controller", controller, "--duration", f"{_duration():g}"]
    return subprocess.Popen(
        [sys.executable, "-c", SIMULATE, *argv, "--seed", "1", "--out", str(out)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def _finish(proc: subprocess.Popen[str], *, interpreted: bool) -> None:
    out, _ = proc.communicate(timeout=600)
    what = "interpreted" if interpreted else "compiled"
    assert proc.returncode == 0, f"the {what} run exited with {proc.returncode}:\n{out}"
    assert f"quadvmc.jit.ENABLED={not interpreted}" in out.splitlines(), (
        f"the {what} run's kernels were {'compiled' if interpreted else 'interpreted'}:\n{out}"
    )


def worst_column(
    compiled: dict[str, np.ndarray], interpreted: dict[str, np.ndarray]
) -> tuple[str, float, float]:
    """The column farthest from agreement: (name, max |difference|, scale)."""
    worst = ("", -1.0, 1.0)
    for name, a in compiled.items():
        scale = max(float(np.max(np.abs(a), initial=0.0)), 1.0)
        diff = float(np.max(np.abs(a - interpreted[name]), initial=0.0))
        if diff / scale > worst[1] / worst[2]:
            worst = (name, diff, scale)
    return worst


def test_worst_column_names_the_column_that_differs() -> None:
    a = {"time": np.array([0.0, 1.0]), "x": np.array([10.0, 20.0]), "y": np.array([0.1, 0.2])}
    b = {"time": a["time"].copy(), "x": np.array([10.0, 20.002]), "y": np.array([0.1, 0.2005])}
    # x differs by 1e-4 of its scale 20, y by 5e-4 of its scale 1 (|y| < 1)
    assert worst_column(a, b) == ("y", pytest.approx(5e-4), 1.0)


# slow: two fresh processes, one interpreted (3.5 s simulated: 5 s of wall time for none
# and paper-vmc, 7 s for stand, 20 s for balance with its force QP in Python)
@pytest.mark.slow
@pytest.mark.parametrize("controller", controller_names())
def test_interpreted_and_compiled_runs_log_the_same(controller: str, tmp_path: Path) -> None:
    assert {"none", "paper-vmc", "balance"} <= set(controller_names())
    runs = {
        interpreted: _start(
            controller, tmp_path / ("py" if interpreted else "jit"), interpreted=interpreted
        )
        for interpreted in (True, False)
    }  # both at once: the interpreted run is the long one
    for interpreted, proc in runs.items():
        _finish(proc, interpreted=interpreted)
    compiled = read_csv(tmp_path / "jit" / "log.csv")
    interpreted = read_csv(tmp_path / "py" / "log.csv")
    assert list(interpreted) == list(compiled)
    assert len(compiled["time"]) == len(interpreted["time"])
    assert compiled["time"][-1] == pytest.approx(_duration())
    name, diff, scale = worst_column(compiled, interpreted)
    assert diff <= RTOL * scale, (
        f"{controller}: column {name!r} differs by {diff:.3g} (scale {scale:.3g}, "
        f"tolerance {RTOL:g} of it) between the interpreted and the compiled run"
    )
