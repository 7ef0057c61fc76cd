"""Run directories: manifest, lock, atomic status, signal stop."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from quadvmc.errors import ParameterError, RunInterrupted, SimulationError
from quadvmc.outputs.logs import RowBuffer
from quadvmc.outputs.rundir import MANIFEST_NAME, STATUS_NAME, SignalStop, open_run_dir, read_status


def test_files_are_recorded_before_they_are_written(tmp_path: Path) -> None:
    with open_run_dir(tmp_path / "r") as rd:
        p = rd.file("log.csv")
        assert not p.exists()  # recorded, not yet written
        manifest = json.loads((rd.path / MANIFEST_NAME).read_text())
        assert manifest["files"] == ["log.csv"] and manifest["kind"] == "run"
        rd.subdir("a/b")
        rd.write_text("a/b/x.txt", "x")
        assert json.loads((rd.path / MANIFEST_NAME).read_text())["dirs"] == ["a", "a/b"]
    with pytest.raises(ParameterError, match="relative path"):
        with open_run_dir(tmp_path / "s") as rd:
            rd.file("../escape.txt")


def test_force_removes_the_recorded_files_and_empty_directories(tmp_path: Path) -> None:
    out = tmp_path / "r"
    with open_run_dir(out) as rd:
        rd.subdir("a/b")
        rd.write_text("a/b/x.txt", "x")
        rd.write_text("y.txt", "y")
        rd.set_status("complete", 1.0)
    (out / "a" / "mine.txt").write_text("mine")
    with open_run_dir(out, force=True):
        pass
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == [
        MANIFEST_NAME,
        "a",
        "a/mine.txt",
    ]


def test_the_lock_refuses_a_second_opener(tmp_path: Path) -> None:
    with open_run_dir(tmp_path / "r") as rd:
        rd.set_status("running", 0.5)
        with pytest.raises(ParameterError, match=f"another quadvmc run \\(pid {os.getpid()}\\)"):
            open_run_dir(tmp_path / "r", force=True)
        assert (tmp_path / "r").is_dir()  # the refused opener removed nothing
    with open_run_dir(tmp_path / "r", force=True):  # released on close
        pass


def test_status_is_replaced_whole(tmp_path: Path) -> None:
    with open_run_dir(tmp_path / "r") as rd:
        for k in range(5):
            rd.set_status("running", float(k))
        status = read_status(rd.path)
        assert status is not None and status["time_s"] == 4.0 and status["pid"] == os.getpid()
        assert sorted(os.listdir(rd.path)) == [MANIFEST_NAME, STATUS_NAME]  # no temporary left
        with pytest.raises(ParameterError, match="state"):
            rd.set_status("halfway")


def test_a_refused_new_directory_is_not_left_behind(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("x")
    with pytest.raises(ParameterError, match="not a directory"):
        open_run_dir(tmp_path / "f")
    assert sorted(os.listdir(tmp_path)) == ["f"]


def test_signal_stop_records_the_signal_and_restores_the_handler() -> None:
    before = signal.getsignal(signal.SIGTERM)
    with SignalStop() as stop:
        os.kill(os.getpid(), signal.SIGTERM)
        assert stop.signum == signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) is before


def test_errors_survive_pickling_across_processes() -> None:
    import pickle

    e = pickle.loads(pickle.dumps(RunInterrupted(15, 2.5, "runs/a")))
    assert (e.signum, e.time, e.out_dir, e.exit_code) == (15, 2.5, "runs/a", 143)
    s = pickle.loads(pickle.dumps(SimulationError("diverged", 1.002)))
    assert s.time == 1.002 and str(s) == "diverged"


def test_row_buffer_grows_in_chunks() -> None:
    buf = RowBuffer(3, chunk=4)
    rows = np.arange(30.0).reshape(10, 3)
    for r in rows:
        buf.append(r)
    assert len(buf) == 10 and np.array_equal(buf.array(), rows)
    assert RowBuffer(3).array().shape == (0, 3)
