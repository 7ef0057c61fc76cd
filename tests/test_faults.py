"""Fault injection: signals sent to real ``quadvmc`` processes, two runs racing for one
directory, ``--force`` beside a user's files, and the bad inputs of issue 7.

Every case is listed, with what quadvmc does, in docs/reliability.md.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import default_signals

from quadvmc import cli
from quadvmc.config import ExperimentConfig, PushParams
from quadvmc.errors import (
    FootUnreachable,
    JointLimitError,
    ParameterError,
    RunInterrupted,
    ShapeError,
    SimulationError,
)
from quadvmc.experiments import run
from quadvmc.model.params import LinkInertia
from quadvmc.model.quadruped import Quadruped
from quadvmc.outputs.logs import CsvLogWriter, read_csv, write_csv
from quadvmc.outputs.rundir import MANIFEST_NAME, read_status

QUADVMC = [sys.executable, "-m", "quadvmc.cli"]


def start(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    """A real ``quadvmc`` process in its own process group (as a shell job)."""
    return subprocess.Popen(
        [*QUADVMC, *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=default_signals,
    )


def wait_for_log(path: Path, t_min: float = 1.0, timeout: float = 30.0) -> None:
    """Poll until the streamed log at ``path`` holds a row at t >= t_min."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            lines = path.read_text().splitlines()
        except FileNotFoundError:
            lines = []
        if len(lines) > 1 and float(lines[-1].split(",", 1)[0]) >= t_min:
            return
        time.sleep(0.05)
    raise AssertionError(f"{path}: no row at t >= {t_min} s within {timeout} s")


def wait_for_status(out: Path, t_min: float, timeout: float = 30.0) -> None:
    """Poll until the run's status.json says it reached t >= t_min."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status = read_status(out)
        if status is not None and (status.get("time_s") or 0.0) >= t_min:
            return
        time.sleep(0.05)
    raise AssertionError(f"{out}: no status at t >= {t_min} s within {timeout} s")


def finish(proc: subprocess.Popen[str], timeout: float = 10.0) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def group_gone(pgid: int, timeout: float) -> bool:
    """Whether every process of a process group has exited within ``timeout``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


# ------------------------------------------------------------ item 2: signals
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.slow
def test_a_signal_stops_a_run_cleanly_with_its_results(
    tmp_path: Path, sig: signal.Signals, code: int
) -> None:
    out = tmp_path / "run"
    proc = start(["simulate", "--duration", "300", "--out", str(out)], tmp_path)
    wait_for_log(out / "log.csv")
    proc.send_signal(sig)
    rc, stdout, err = finish(proc)
    assert rc == code, err
    assert "Traceback" not in err + stdout
    assert "interrupted" in err and sig.name in err
    status = read_status(out)
    assert status is not None and status["state"] == "interrupted"
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["interrupted"] is True and metrics["fell"] is False
    log = read_csv(out / "log.csv")
    assert log["time"][-1] >= 1.0
    assert status["time_s"] == pytest.approx(log["time"][-1], abs=0.011)
    # a rerun says what is there and how to go on
    rc, _, err = finish(start(["simulate", "--duration", "0.1", "--out", str(out)], tmp_path))
    assert rc == 2 and "interrupted" in err and "--force" in err


@pytest.mark.slow
def test_a_killed_run_leaves_its_log_and_says_so(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = start(["simulate", "--duration", "300", "--out", str(out)], tmp_path)
    wait_for_log(out / "log.csv", t_min=2.0)
    wait_for_status(out, t_min=1.0)  # rewritten at most every STATUS_PERIOD_S of wall time
    proc.kill()
    proc.communicate(timeout=10)
    log = read_csv(out / "log.csv")  # whole rows only, readable
    assert log["time"][-1] >= 1.99
    status = read_status(out)
    assert status is not None and status["state"] == "running"  # nobody finished it
    assert status["time_s"] >= 1.0 and status["pid"] == proc.pid
    rc, _, err = finish(start(["simulate", "--duration", "0.1", "--out", str(out)], tmp_path))
    assert rc == 2 and "without finishing" in err and "--force" in err


# --------------------------------------------------------------- item 3: race
@pytest.mark.slow
def test_two_runs_into_one_directory_do_not_mix(tmp_path: Path) -> None:
    out = tmp_path / "run"
    procs = [
        start(["simulate", "--duration", "2", "--seed", str(seed), "--out", str(out)], tmp_path)
        for seed in (1, 2)
    ]
    results = [finish(p, timeout=60) for p in procs]
    codes = sorted(rc for rc, _, _ in results)
    assert codes == [0, 2], results
    refused = next(err for rc, _, err in results if rc == 2)
    assert "another quadvmc run" in refused or "--force" in refused
    assert "Traceback" not in refused
    seed = ExperimentConfig.from_toml(out / "config.toml").seed
    assert json.loads((out / "metrics.json").read_text())["seed"] == seed
    assert read_status(out)["state"] == "complete"  # type: ignore[index]


def test_a_locked_directory_is_refused_while_a_run_holds_it(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = start(["simulate", "--duration", "300", "--out", str(out)], tmp_path)
    try:
        wait_for_log(out / "log.csv")
        with pytest.raises(ParameterError, match=f"another quadvmc run \\(pid {proc.pid}\\)"):
            run(ExperimentConfig(), out, force=True, figures=False)
    finally:
        proc.terminate()
        finish(proc)
    assert read_status(out)["state"] == "interrupted"  # type: ignore[index]


# ------------------------------------------------------------- item 5: reproduce
@pytest.mark.slow
def test_ctrl_c_stops_reproduce_and_its_workers(tmp_path: Path) -> None:
    out = tmp_path / "res"
    proc = start(["reproduce", "--out", str(out), "--workers", "2"], tmp_path)
    wait_for_log(out / "trot" / "none" / "log.csv", t_min=0.5)
    t0 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the whole foreground group
    rc, stdout, err = finish(proc, timeout=10)
    assert rc == 130, err
    assert "Traceback" not in err + stdout
    assert group_gone(proc.pid, timeout=3.0)  # workers too
    assert time.monotonic() - t0 < 4.0
    assert read_status(out)["state"] == "interrupted"  # type: ignore[index]
    assert read_status(out / "trot" / "none")["state"] == "interrupted"  # type: ignore[index]
    rc, _, err = finish(start(["reproduce", "--out", str(out), "--workers", "1"], tmp_path))
    assert rc == 2 and "--resume" in err


@pytest.mark.slow
def test_workers_of_a_killed_reproduce_stop(tmp_path: Path) -> None:
    out = tmp_path / "res"
    proc = start(["reproduce", "--out", str(out), "--workers", "2"], tmp_path)
    wait_for_log(out / "trot" / "none" / "log.csv", t_min=0.5)
    proc.kill()
    proc.communicate(timeout=10)
    assert group_gone(proc.pid, timeout=4.0)
    assert read_status(out / "trot" / "none")["state"] == "interrupted"  # type: ignore[index]


# ------------------------------------------------------------- item 1: --force
@pytest.mark.slow
def test_force_keeps_a_users_files(tmp_path: Path) -> None:
    out = tmp_path / "x"
    (out / "sub").mkdir(parents=True)
    (out / "thesis.tex").write_text("draft")
    args = ["simulate", "--duration", "0.05", "--out", str(out)]
    assert cli.main([*args, "--force"]) == 2  # not a quadvmc run: refused, even with --force
    assert (out / "thesis.tex").read_text() == "draft" and (out / "sub").is_dir()
    assert sorted(p.name for p in out.iterdir()) == ["sub", "thesis.tex"]
    # a quadvmc run with the user's files beside it: --force replaces only its own
    run_dir = tmp_path / "r"
    assert cli.main(["simulate", "--duration", "0.05", "--out", str(run_dir)]) == 0
    (run_dir / "sub").mkdir()
    (run_dir / "thesis.tex").write_text("draft")
    assert cli.main(["simulate", "--duration", "0.05", "--out", str(run_dir), "--force"]) == 0
    assert (run_dir / "thesis.tex").read_text() == "draft" and (run_dir / "sub").is_dir()
    assert json.loads((run_dir / MANIFEST_NAME).read_text())["files"][0] == "config.toml"


def test_force_on_the_current_directory_removes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    (tmp_path / "notes.txt").write_text("mine")
    monkeypatch.chdir(tmp_path)
    assert cli.main(["simulate", "--duration", "0.05", "--out", ".", "--force"]) == 2
    assert "not a quadvmc run" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_reproduce_force_keeps_a_users_files(tmp_path: Path) -> None:
    out = tmp_path / "res"
    (out / "mine").mkdir(parents=True)
    with pytest.raises(ParameterError, match="not a quadvmc run"):
        from quadvmc.experiments import reproduce

        reproduce(out, force=True, workers=1)
    assert [p.name for p in out.iterdir()] == ["mine"]


@pytest.mark.slow
def test_force_through_a_symlink_replaces_the_target_run(tmp_path: Path) -> None:
    target = tmp_path / "target"
    link = tmp_path / "link"
    link.symlink_to(target)  # dangling: the target is created
    assert cli.main(["simulate", "--duration", "0.05", "--out", str(link)]) == 0
    assert (target / "log.csv").is_file()
    (target / "keep.txt").write_text("x")
    assert cli.main(["simulate", "--duration", "0.05", "--out", str(link), "--force"]) == 0
    assert link.is_symlink() and (target / "keep.txt").read_text() == "x"


def test_force_refuses_before_removing_anything_it_cannot_remove(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "run"
    assert cli.main(["simulate", "--duration", "0.05", "--out", str(out)]) == 0
    sub = out / "sub"
    sub.mkdir()
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    manifest["files"].append("sub/x.txt")  # a file quadvmc wrote in a read-only subdirectory
    (sub / "x.txt").write_text("x")
    before = sorted(str(p) for p in out.rglob("*"))
    from quadvmc.outputs import rundir

    real = os.access
    # read-only (chmod does not stop root, so the check is told so)
    monkeypatch.setattr(rundir.os, "access", lambda p, m: False if Path(p) == sub else real(p, m))
    with pytest.raises(ParameterError, match="nothing removed"):
        rundir._clear(out, manifest, str(out))
    assert sorted(str(p) for p in out.rglob("*")) == before


# ------------------------------------------------- item 4: the config decides
@pytest.mark.slow
def test_a_saved_config_reproduces_its_run_bit_for_bit(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    args = ["simulate", "--duration", "0.5", "--controller", "none", "--seed", "3"]
    assert cli.main([*args, "--out", str(a)]) == 0
    assert cli.main(["simulate", "--config", str(a / "config.toml"), "--out", str(b)]) == 0
    assert ExperimentConfig.from_toml(b / "config.toml").controller.name == "none"
    assert (a / "log.csv").read_bytes() == (b / "log.csv").read_bytes()
    # a flag given on the command line still wins
    c = tmp_path / "c"
    cfg = a / "config.toml"
    assert (
        cli.main(["simulate", "--config", str(cfg), "--controller", "paper-vmc", "--out", str(c)])
        == 0
    )
    assert ExperimentConfig.from_toml(c / "config.toml").controller.name == "paper-vmc"


def test_the_streamed_log_is_the_log_write_csv_writes(tmp_path: Path) -> None:
    rows = np.random.default_rng(0).normal(size=(250, 8))
    rows[1, 2] = math.nan
    cols = [f"c{i}" for i in range(8)]
    with CsvLogWriter(tmp_path / "s.csv", cols) as w:
        for k, r in enumerate(rows):
            w.write(r.tolist())
            if k % 100 == 99:
                w.flush()  # as the run loop does every simulated second
    write_csv(tmp_path / "w.csv", rows, tuple(cols))
    assert (tmp_path / "s.csv").read_bytes() == (tmp_path / "w.csv").read_bytes()


def test_an_error_of_the_log_writer_thread_is_raised_not_lost(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The rows are formatted and written by a thread: its failure (here a full disk)
    comes out of the next flush or of close, and the file is closed all the same."""
    import quadvmc.outputs.logs as logs

    def full_disk(rows: np.ndarray) -> str:
        raise OSError(28, "No space left on device")

    w = CsvLogWriter(tmp_path / "s.csv", ["a", "b"])
    w.write([1.0, 2.0])
    monkeypatch.setattr(logs, "csv_lines", full_disk)
    raised = []
    for call in (w.flush, w.close):  # the flush if the thread was quick, else close
        try:
            call()
        except OSError as exc:
            raised.append(exc)
    assert len(raised) == 1 and "No space" in str(raised[0])  # raised once
    assert w._fh is None  # closed
    monkeypatch.undo()
    with CsvLogWriter(tmp_path / "t.csv", ["a", "b"]) as w2:  # nothing shared
        w2.write([1.0, 2.0])
    assert (tmp_path / "t.csv").read_text() == "a,b\n1,2\n"


def test_the_log_reads_back_every_number_bit_for_bit(tmp_path: Path) -> None:
    """csv_lines writes each float so that it reads back the same (numpy's reader and
    Python's float() alike), the awkward ones included."""
    from quadvmc.outputs.logs import csv_lines

    rng = np.random.default_rng(1)
    rows = rng.normal(size=(40, 6)) * 10.0 ** rng.integers(-300, 300, size=(40, 6))
    rows[0] = (math.nan, math.inf, -math.inf, -0.0, 5e-324, 0.1)
    rows[1] = (1.0, 3.0, 1e16, 2.0**-1074, 1.7976931348623157e308, -1e-7)
    text = csv_lines(rows)
    back = np.array([[float(v) for v in line.split(",")] for line in text.splitlines()])
    assert np.array_equal(back.view(np.int64), rows.view(np.int64))  # bits: -0.0, nan too
    cols = tuple(f"c{i}" for i in range(6))
    write_csv(tmp_path / "x.csv", rows, cols)
    with open(tmp_path / "x.csv") as fh:
        assert fh.readline().strip() == ",".join(cols)
    loaded = np.loadtxt(tmp_path / "x.csv", delimiter=",", skiprows=1)
    assert np.array_equal(loaded, rows, equal_nan=True)


# --------------------------------------------------- item 7: divergence time
def test_divergence_is_reported_when_it_happened(tmp_path: Path) -> None:
    # --push 1e9@1: MuJoCo warns of a bad acceleration at t = 1.002 s and resets its data
    cfg = ExperimentConfig.from_dict({"controller": {"name": "paper-vmc"}})
    cfg = cfg.replace(push=PushParams(force=1e9, start=1.0, duration=0.2))
    cfg = cfg.replace(sim=cfg.sim.__class__(duration=3.0))
    m = run(cfg, None, figures=False).metrics
    assert m["fell"] is True and "divergence" in m["fall_reason"]
    assert 1.0 <= m["fall_time_s"] < 1.01, m["fall_reason"]
    assert "t = 1.00" in m["fall_reason"]


# --------------------------------------------------- items 6 and 8: bad inputs
def test_out_that_is_a_file_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    f = tmp_path / "f"
    f.write_text("x")
    assert cli.main(["simulate", "--duration", "0.05", "--out", str(f)]) == 2
    assert "not a directory" in capsys.readouterr().err and f.read_text() == "x"
    assert cli.main(["simulate", "--duration", "0.05", "--out", str(f / "sub")]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_out_that_cannot_be_created_is_an_error(capsys: pytest.CaptureFixture) -> None:
    # /proc refuses new directories even to root
    assert cli.main(["simulate", "--duration", "0.05", "--out", "/proc/quadvmc-test"]) == 2
    assert "cannot create" in capsys.readouterr().err


def test_a_read_only_out_is_an_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "ro"
    out.mkdir()
    from quadvmc.outputs import rundir

    real = os.access
    monkeypatch.setattr(rundir.os, "access", lambda p, m: False if Path(p) == out else real(p, m))
    assert cli.main(["simulate", "--duration", "0.05", "--out", str(out)]) == 2
    assert "not writable" in capsys.readouterr().err
    assert list(out.iterdir()) == []


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: d, "is a directory"),
        (
            lambda d: (d / "b.toml").write_bytes(b"\xff\xfe\x00\x81binary") and d / "b.toml",
            "not a text",
        ),
    ],
)
def test_a_config_that_is_not_a_toml_file_is_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture, make: object, message: str
) -> None:
    path = make(tmp_path)  # type: ignore[operator]
    assert cli.main(["simulate", "--config", str(path), "--out", str(tmp_path / "o")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("workers", ["0", "-1"])
def test_reproduce_needs_at_least_one_worker(
    tmp_path: Path, capsys: pytest.CaptureFixture, workers: str
) -> None:
    assert cli.main(["reproduce", "--out", str(tmp_path / "o"), f"--workers={workers}"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("quadvmc: error: workers") and "positive integer" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("duration", ["1e308", "1e6", "inf", "nan", "-1"])
def test_an_absurd_duration_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture, duration: str
) -> None:
    out = tmp_path / "o"
    assert cli.main(["simulate", f"--duration={duration}", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "sim.duration" in err and "Traceback" not in err
    assert not out.exists()


def test_a_negative_push_is_read_and_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert cli.main(["simulate", "--push", "-100@2", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "push.force" in err and "expected one argument" not in err


def test_a_push_after_the_run_ends_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    assert (
        cli.main(["simulate", "--duration", "1", "--push", "50@5", "--out", str(tmp_path / "o")])
        == 2
    )
    assert "after the run ends" in capsys.readouterr().err
    # from Python: run, and the metrics say it was not applied
    cfg = ExperimentConfig(push=PushParams(force=50.0, start=5.0, duration=0.2))
    cfg = cfg.replace(sim=cfg.sim.__class__(duration=0.05))
    push = run(cfg, None, figures=False).metrics["push"]
    assert push["applied"] is False and push["applied_impulse_Ns"] == 0.0


def test_no_figures_are_claimed_when_none_were_written(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "o"
    assert cli.main(["simulate", "--duration", "0.001", "--out", str(out)]) == 0
    wrote = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("wrote")][0]
    files = wrote.rsplit(": ", 1)[1].split(", ")
    assert files == ["config.toml", "log.csv", "metrics.json", "status.json"]
    assert not (out / "attitude.png").exists()


def test_ik_on_the_hip_axis_is_solved() -> None:
    leg = Quadruped().leg("RF")
    for eps in (0.0, 1e-10, 1e-9):
        p = leg.p_hip + np.array([0.3, eps, 0.0])
        theta = leg.ik(p, check_limits=False)
        assert np.allclose(leg.fk(theta)[:3, 3], p, atol=1e-9)
        assert np.allclose(leg.ik_batch(p[None], check_limits=False)[0], theta)


def test_ik_batch_at_the_hip_origin_reports_a_consistent_distance() -> None:
    leg = Quadruped().leg("RF")
    with pytest.raises((FootUnreachable, JointLimitError)) as exc:
        leg.ik_batch(leg.p_hip[None])
    if isinstance(exc.value, FootUnreachable):
        lo, hi = exc.value.reach
        assert not lo <= exc.value.distance <= hi, str(exc.value)
    else:  # reachable (l1 from the thigh joint), but the knee would pass its limit
        assert exc.value.joint == "calf"
    # the batch and the single-target IK agree
    with pytest.raises(type(exc.value)):
        leg.ik(leg.p_hip)


@pytest.mark.parametrize(
    "bad",
    [
        np.array(["a", "b", "c"]),
        np.array([1j, 2.0, 3.0]),
        np.array([object(), object(), object()], dtype=object),
    ],
    ids=["str", "complex", "object"],
)
def test_non_real_arrays_name_their_dtype(bad: np.ndarray) -> None:
    leg = Quadruped().leg("RF")
    for call in (lambda: leg.ik(bad), lambda: leg.ik_batch(bad[None]), lambda: leg.fk(bad)):
        with pytest.raises(ShapeError) as exc:
            call()
        msg = str(exc.value)
        assert "received shape (3,)" not in msg
        assert str(bad.dtype) in msg or "real numbers" in msg


def test_link_inertia_and_nominal_feet_check_their_types() -> None:
    with pytest.raises(ParameterError, match="com"):
        LinkInertia(1.0, "abc", (1.0, 1.0, 1.0))  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="inertia"):
        LinkInertia(1.0, (0.0, 0.0, 0.0), (1.0, "b", 1.0))  # type: ignore[arg-type]
    quad = Quadruped()
    for bad in ("x", math.nan, -0.5):
        with pytest.raises(ParameterError, match="stance_height"):
            quad.nominal_feet(bad)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "exc",
    [
        ParameterError("controller.state_source", "truth", "expected estimator or ground-truth"),
        ShapeError("q", "shape (4, 3)", "shape (3,)"),
        FootUnreachable("RF", 0.9, (0.1, 0.6)),
        JointLimitError("LH", "knee", 0.2, (-2.7, -0.5)),
        SimulationError("NaN in qacc", time=1.25),
        RunInterrupted(15, 2.0, "runs/x"),
    ],
    ids=lambda e: type(e).__name__,
)
def test_errors_cross_process_boundaries(exc: Exception) -> None:
    """A worker's error reaches the parent whole (a pool unpickles it): same type,
    same message, same fields; before, ParameterError broke the process pool."""
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is type(exc)
    assert str(back) == str(exc)
    assert vars(back) == vars(exc)
