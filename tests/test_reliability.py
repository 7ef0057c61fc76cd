"""The reliability of bench, render, viewer and the run directories, driven as a user
would: real ``python -m quadvmc.cli`` processes on real files (docs/reliability.md)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from quadvmc.errors import LogError, ParameterError
from quadvmc.outputs.logs import read_csv
from quadvmc.outputs.rundir import MANIFEST_NAME, open_run_dir, read_status

SRC = str(Path(__file__).resolve().parents[1] / "src")


def cli(*args: str, cwd: Path, env: dict[str, str] | None = None, timeout: float = 120):
    """Run ``quadvmc`` in a child process; (exit status, stdout, stderr)."""
    e = dict(os.environ, PYTHONPATH=SRC)
    e.update(env or {})
    res = subprocess.run(
        [sys.executable, "-m", "quadvmc.cli", *args],
        cwd=cwd,
        env=e,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )
    return res.returncode, res.stdout, res.stderr


def refused(res: tuple[int, str, str], *words: str) -> None:
    code, _out, err = res
    assert code == 2, err
    assert "quadvmc: error:" in err and "Traceback" not in err, err
    for w in words:
        assert w in err, err


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short simulate run (0.3 s), shared: tests copy it before damaging it."""
    root = tmp_path_factory.mktemp("rel")
    code, _o, err = cli("simulate", "--duration", "0.3", "--out", "run", cwd=root)
    assert code == 0, err
    return root / "run"


def copy_run(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


# ------------------------------------------------------------- 1: deletion outside
def test_force_never_deletes_through_a_symlinked_subdirectory(tmp_path: Path) -> None:
    user = tmp_path / "user"
    user.mkdir()
    (user / "fig.png").write_text("the user's")
    out = tmp_path / "R"
    with open_run_dir(out, kind="reproduce") as rd:
        rd.subdir("figures")
        rd.write_text("figures/fig.png", "ours")
    (out / "figures" / "fig.png").unlink()
    (out / "figures").rmdir()
    (out / "figures").symlink_to(user)
    with open_run_dir(out, force=True, kind="reproduce") as rd, pytest.raises(ParameterError):
        rd.subdir("figures")  # refused: it leads out of the run
    assert (user / "fig.png").read_text() == "the user's"


# --------------------------------------------------- 2, 3, 6, 7: render's failures
@pytest.mark.slow
def test_render_bad_gl_keeps_the_good_video(run_dir: Path, tmp_path: Path) -> None:
    d = copy_run(run_dir, tmp_path / "run")
    (d / "video.mp4").write_bytes(b"a good video")
    refused(cli("render", str(d), cwd=tmp_path, env={"MUJOCO_GL": "bogus"}), "MUJOCO_GL")
    assert (d / "video.mp4").read_bytes() == b"a good video"
    refused(cli("render", str(d), "--fps", "1e9", cwd=tmp_path), "video.fps")
    refused(cli("render", str(d), "--width", "100000", cwd=tmp_path), "video.width")


@pytest.mark.slow
@pytest.mark.parametrize(
    ("target", "word"),
    [("missing/v.mp4", "is not a directory"), (".", "is a directory"), ("/proc/v.mp4", "")],
)
def test_render_unwritable_output_named(run_dir: Path, tmp_path: Path, target: str, word: str):
    refused(cli("render", str(run_dir), "--video-out", target, cwd=tmp_path), "cannot write", word)


# ------------------------------------------------------------ 4, 5: damaged logs
def _damage(text: str) -> dict[str, str]:
    lines = text.splitlines()
    first = lines[1].split(",")
    nan_row = ",".join([first[0], "nan", *first[2:]])
    return {
        "cut": text[: len(text) // 2],
        "header only": lines[0] + "\n",
        "empty": "",
        "not a number": "\n".join([lines[0], ",".join([first[0], "abc", *first[2:]]), *lines[2:]]),
        "missing columns": "\n".join(",".join(ln.split(",")[:-4]) for ln in lines),
        "changed header": "\n".join([lines[0].replace("pitch", "pitchy"), *lines[1:]]),
        "short extra row": text + "1,2,3\n",
        "nan": "\n".join([lines[0], nan_row, *lines[2:]]),
        "out of order": "\n".join([lines[0], lines[3], lines[1], lines[2], *lines[4:]]),
    }


def test_read_csv_names_line_and_column(run_dir: Path, tmp_path: Path) -> None:
    text = (run_dir / "log.csv").read_text()
    for name, bad in _damage(text).items():
        p = tmp_path / "log.csv"
        p.write_text(bad)
        with pytest.raises(LogError) as info:
            read_csv(p)
        assert str(p) in str(info.value), name
    (tmp_path / "log.csv").write_bytes(os.urandom(4096) + b"\xff")
    with pytest.raises(LogError, match="not a text file"):
        read_csv(tmp_path / "log.csv")
    p.write_text(_damage(text)["not a number"])
    with pytest.raises(LogError, match="line 2, column x"):
        read_csv(p)


@pytest.mark.slow
def test_render_refuses_a_damaged_log_and_an_edited_config(run_dir: Path, tmp_path: Path):
    d = copy_run(run_dir, tmp_path / "run")
    good = (d / "log.csv").read_text()
    (d / "log.csv").write_text(_damage(good)["cut"])
    refused(cli("render", str(d), cwd=tmp_path), "log.csv, line")
    (d / "log.csv").write_text(good)
    cfg = (d / "config.toml").read_text()
    (d / "config.toml").write_text(cfg.replace("l2 = 0.34", "l2 = 0.5"))
    refused(cli("render", str(d), cwd=tmp_path), "config.toml was changed")


# ------------------------------------------------------------- 8: the status last
def test_signal_after_the_final_status_is_noted_not_acted_on(tmp_path: Path) -> None:
    code = (
        "import os, signal, sys\n"
        "from quadvmc.outputs.rundir import open_run_dir, SignalStop\n"
        "with SignalStop() as stop:\n"
        "    rd = open_run_dir(sys.argv[1])\n"
        "    rd.set_status('complete')\n"
        "    os.kill(os.getpid(), signal.SIGTERM)\n"
        "    assert stop.signum is None\n"
        "rd.close()\n"
        "print('closed')\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "r")],
        env=dict(os.environ, PYTHONPATH=SRC),
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode == 0 and "closed" in res.stdout, res.stderr
    assert read_status(tmp_path / "r")["state"] == "complete"


# ---------------------------------------------- 9, 10, 11, 12, 14: bench and suites
_BIG_GRID = (
    '[[entry]]\nkind = "push"\ngrid = { force = ['
    + ",".join(["1.0"] * 1000)
    + "], phase = ["
    + ",".join(["0.1"] * 1000)
    + "] }\n"
)  # 10**6 points


def _suite(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "s.toml"
    p.write_text('name = "s"\ncontrollers = ["none"]\n' + body)
    return p


@pytest.mark.parametrize(
    ("body", "word"),
    [
        ('[[entry]]\nkind = "payload"\ndraws = 1000000000\n', "draws"),
        (
            _BIG_GRID,
            "grid",
        ),
        (
            '[[entry]]\nkind = "envelope"\nsearch = { field = "force", low = 0.0, high = 800.0, '
            "iterations = 100000 }\n",
            "iterations",
        ),
        ('[[entry]]\nkind = "push"\nfixed = { duration = 1e6 }\n', "duration"),
        ('[[entry]]\nkind = "slope"\nfixed = { slope_deg = 89.0 }\n', "slope"),
        ('[[entry]]\nkind = "step"\nfixed = { height = 5.0 }\n', "height"),
    ],
)
def test_bad_suites_refused_before_a_directory(tmp_path: Path, body: str, word: str) -> None:
    refused(cli("bench", str(_suite(tmp_path, body)), "--out", "b", cwd=tmp_path), word)
    assert not (tmp_path / "b").exists()


def test_empty_controllers_refused(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text('name = "s"\ncontrollers = []\n[[entry]]\nkind = "payload"\ndraws = 1\n')
    refused(cli("bench", str(p), "--out", "b", cwd=tmp_path), "controllers")
    assert not (tmp_path / "b").exists()


@pytest.mark.slow
def test_bench_summary_in_manifest_before_status_and_workers_capped(tmp_path: Path) -> None:
    p = _suite(tmp_path, '[[entry]]\nkind = "payload"\ndraws = 1\nfixed = { after = 0.3 }\n')
    code, out, err = cli("bench", str(p), "--out", "b", "--workers", "1000", cwd=tmp_path)
    assert code == 0, err
    assert "warning: --workers 1000" in err
    manifest = json.loads((tmp_path / "b" / MANIFEST_NAME).read_text())
    assert "summary.md" in manifest["files"] and "figures" in manifest["dirs"]
    assert read_status(tmp_path / "b")["state"] == "complete"
    (tmp_path / "b" / "figures" / "stale.png").write_text("a user's file")
    code, _o, err = cli("bench", str(p), "--out", "b", "--force", cwd=tmp_path)
    assert code == 0, err
    assert (tmp_path / "b" / "figures" / "stale.png").read_text() == "a user's file"


# ---------------------------------------------------------------- 13: Ray start-up
def test_ray_start_up_failure_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    from quadvmc.errors import SetupError
    from quadvmc.experiments.engines import RayEngine

    pytest.importorskip("ray")
    eng = RayEngine(workers=1)

    class FakeRay:
        @staticmethod
        def is_initialized() -> bool:
            return False

        @staticmethod
        def init(**kwargs: object) -> None:
            raise Exception("The current node timed out during startup")

    eng._ray = FakeRay()
    with pytest.raises(SetupError, match="Ray could not start locally: .*timed out"):
        eng._init()


# ------------------------------------------------------------------ 15: the viewer
def test_view_without_a_usable_display(tmp_path: Path) -> None:
    env = {"DISPLAY": ":987", "WAYLAND_DISPLAY": ""}
    refused(cli("view", cwd=tmp_path, env=env), "cannot open a window", ":987")


# -------------------------------------------------------------- 18: robot params
def test_absurd_robot_parameters_refused_readably(tmp_path: Path) -> None:
    for table, line in [
        ("robot", "l1 = 1e300"),
        ("robot.trunk", "mass = 1e300"),
        ("robot.calf", "mass = 1e300"),
    ]:
        (tmp_path / "c.toml").write_text(f"[{table}]\n{line}\n")
        code, _o, err = cli("info", "--config", "c.toml", cwd=tmp_path)
        refused((code, _o, err), "1e+300")
        assert len(err) < 300, err
    from quadvmc.model.quadruped import Quadruped

    with pytest.raises(ParameterError, match="RobotParams"):
        Quadruped("x")  # type: ignore[arg-type]


# -------------------------------------------------------------------- 19: --out ''
@pytest.mark.parametrize("command", [["simulate"], ["bench"], ["reproduce"]])
def test_empty_out_refused(tmp_path: Path, command: list[str]) -> None:
    refused(cli(*command, "--out", "", cwd=tmp_path), "--out")
    assert list(tmp_path.iterdir()) == []


def test_a_log_from_before_the_command_columns_still_reads(tmp_path: Path) -> None:
    """Logs written before cmd_vx, cmd_vy, cmd_yaw_rate existed read as written."""
    import numpy as np

    from quadvmc.outputs.logs import COLUMNS, COMMAND_COLUMNS, read_csv, write_csv

    before = COLUMNS[: -len(COMMAND_COLUMNS)]
    rows = np.zeros((3, len(before) + 1))
    rows[:, 0] = (0.0, 0.01, 0.02)
    write_csv(tmp_path / "log.csv", rows, (*before, "ctrl_body_fx"))
    log = read_csv(tmp_path / "log.csv")
    assert list(log["time"]) == [0.0, 0.01, 0.02] and "cmd_vx" not in log
    assert "ctrl_body_fx" in log


@pytest.mark.parametrize("timestep", [1e-9, 0.5])
def test_an_absurd_physics_time_step_is_refused_before_anything_runs(
    timestep: float, tmp_path: Path
) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text(f"[sim.mjcf]\ntimestep = {timestep}\n")
    out = tmp_path / "run"
    r = subprocess.run(
        [sys.executable, "-m", "quadvmc.cli", "simulate", "--config", str(cfg), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "sim.mjcf.timestep" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


def test_a_command_field_given_twice_is_refused(tmp_path: Path) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "quadvmc.cli", "simulate", "--command", "vx=0.3,vx=0.4",
         "--out", str(tmp_path / "run")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 2 and "vx is given twice" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "run").exists()
