"""The bench: suites, deterministic episode ids, the table, resume after kill -9, the
summary's statistics, the CLI, and the Ray engine (skipped without Ray)."""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import default_signals
from scipy.stats import fisher_exact

from quadvmc import cli
from quadvmc.errors import ParameterError
from quadvmc.experiments.bench import (
    PARTS_DIR,
    SUITES,
    Suite,
    SuiteEntry,
    builtin_suite,
    load_suite,
    read_table,
    run_bench,
    suite_episodes,
    write_summary,
)
from quadvmc.outputs.bench_report import ALPHA, holm
from quadvmc.outputs.metrics import wilson_interval

SRC = Path(__file__).resolve().parents[1] / "src"

TINY = """
name = "tiny"
seed = 1
controllers = ["none", "paper-vmc"]
[base.gait]
stand_time = 0.2
ramp_time = 0.5
[[entry]]
kind = "push"
[entry.grid]
direction_deg = [0.0, 90.0]
phase = [0.0, 0.5]
[entry.fixed]
force = 250.0
cycles = 0.0
after = 0.3
[[entry]]
kind = "envelope"
[entry.grid]
direction_deg = [90.0]
[entry.fixed]
cycles = 0.0
after = 0.3
[entry.search]
field = "force"
low = 0.0
high = 1500.0
iterations = 1
[[entry]]
kind = "payload"
draws = 1
[entry.fixed]
cycles = 0.0
after = 0.3
"""
"""A tiny suite of short episodes (about 0.3 s of wall time each): 14 episodes."""


def without_wall(rows: dict[str, dict]) -> dict[str, dict]:
    return {k: {c: v for c, v in r.items() if c != "wall_s"} for k, r in rows.items()}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> tuple[Suite, Path, dict[str, dict]]:
    """The tiny suite run once, uninterrupted, in-process."""
    root = tmp_path_factory.mktemp("bench")
    path = root / "tiny.toml"
    path.write_text(TINY)
    suite = load_suite(path)
    rows = run_bench(suite, root / "ref", workers=1)
    return suite, root, rows


def test_the_tiny_suite_writes_one_row_per_episode(tiny: tuple) -> None:
    suite, root, rows = tiny
    pushes = [r for r in rows.values() if r["entry"] == "push"]
    assert len(pushes) == 2 * 2 * 2  # directions x phases x controllers
    assert len(rows) == len(suite_episodes(suite, rows)) == len(set(rows))
    assert read_table(root / "ref").keys() == rows.keys()
    assert not list((root / "ref" / PARTS_DIR).glob("*.parquet"))  # compacted
    assert load_suite(root / "ref" / "suite.toml").to_toml() == suite.to_toml()
    # the envelope bisects: 1500 N first; a fall there is followed by 750 N
    env = sorted(
        (r for r in rows.values() if r["entry"] == "envelope" and r["controller"] == "none"),
        key=lambda r: r["round"],
    )
    assert env[0]["round"] == 0 and not env[0]["survived"]
    assert len(env) == 2 and '"force":750.0' in env[1]["params"]


def test_episode_ids_are_derived_from_the_episode(tiny: tuple) -> None:
    suite = tiny[0]
    a = [e.id for e in suite_episodes(suite)]
    assert a == [e.id for e in suite_episodes(suite)]  # the same suite, the same ids
    assert len(set(a)) == len(a)
    other = dataclasses.replace(suite, seed=2)
    payload = {e.id for e in suite_episodes(suite) if e.kind == "payload"}
    assert payload.isdisjoint(e.id for e in suite_episodes(other))  # new draws, new ids


@pytest.mark.slow
def test_resume_after_kill_9_gives_the_uninterrupted_table(tiny: tuple) -> None:
    """kill -9 of the bench (2 workers) midway; the workers die with it; --resume ends
    with the same rows and values as the uninterrupted run (wall time aside)."""
    suite, root, ref = tiny
    out = root / "killed"
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    cmd = [sys.executable, "-m", "quadvmc.cli", "bench", str(root / "tiny.toml"), "--out",
           str(out), "--workers", "2"]  # fmt: skip
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    parts = out / PARTS_DIR
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and len(list(parts.glob("part-*.parquet"))) < 3:
        time.sleep(0.05)
    children = _children(proc.pid)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    kept = read_table(out)
    assert 3 <= len(kept) < len(ref), "killed midway"
    assert without_wall(kept).items() <= without_wall(ref).items()
    deadline = time.monotonic() + 5.0  # no worker outlives its parent
    while time.monotonic() < deadline and any(_alive(p) for p in children):
        time.sleep(0.05)
    assert not [_cmdline(p) for p in children if _alive(p)]
    resumed = run_bench(suite, out, workers=1, resume=True)
    assert without_wall(resumed) == without_wall(ref)
    # only the missing ones ran again: the kept rows keep their wall times
    assert all(resumed[k]["wall_s"] == r["wall_s"] for k, r in kept.items())


@pytest.mark.slow
def test_ctrl_c_stops_the_bench_and_its_workers_within_seconds(tiny: tuple) -> None:
    """SIGINT (Ctrl-C) to the bench's process group: exit 130 within a few seconds, no
    worker left, the finished episodes kept and the status saying interrupted."""
    suite, root, ref = tiny
    out = root / "stopped"
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    cmd = [sys.executable, "-m", "quadvmc.cli", "bench", str(root / "tiny.toml"), "--out",
           str(out), "--workers", "2"]  # fmt: skip
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
        preexec_fn=default_signals,
    )  # fmt: skip
    parts = out / PARTS_DIR
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and len(list(parts.glob("part-*.parquet"))) < 2:
        time.sleep(0.05)
    children = _children(proc.pid)
    t0 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole group
    _, err = proc.communicate(timeout=20.0)
    assert proc.returncode == 130, err
    deadline = t0 + 5.0  # everything gone within a few seconds of Ctrl-C
    while time.monotonic() < deadline and any(_alive(p) for p in children):
        time.sleep(0.05)
    assert time.monotonic() - t0 < 5.0
    assert not [_cmdline(p) for p in children if _alive(p)]
    kept = read_table(out)
    assert 2 <= len(kept) < len(ref)
    assert without_wall(kept).items() <= without_wall(ref).items()
    assert '"interrupted"' in (out / "status.json").read_text()
    assert b"--resume" in err


def _children(pid: int) -> list[int]:
    """The child processes of ``pid`` (of every thread of it)."""
    out: list[int] = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(x) for x in (task / "children").read_text().split()]
        except OSError:
            continue
    return out


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split()[2]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
def test_the_summary_has_intervals_tests_and_figures(tiny: tuple) -> None:
    suite, root, rows = tiny
    path = write_summary(root / "ref", suite, rows)
    text = path.read_text()
    assert "| push |" in text and "Wilson" in text and "Fisher" in text
    # the push entry's verdict: its counts from the rows, Fisher's p-value, and
    # "significant" exactly when p < alpha (one comparison: Holm changes nothing)
    survived = {
        c: [
            bool(r["survived"])
            for r in rows.values()
            if r["entry"] == "push" and r["controller"] == c
        ]
        for c in ("none", "paper-vmc")
    }
    k0, n0 = sum(survived["none"]), len(survived["none"])
    k, n = sum(survived["paper-vmc"]), len(survived["paper-vmc"])
    assert n0 == n == 4
    p = float(fisher_exact([[k, n - k], [k0, n0 - k0]])[1])
    section = text.split("### push", 1)[1].split("###", 1)[0]
    line = next(ln for ln in section.splitlines() if ln.startswith("| `paper-vmc` |"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[1].startswith(f"{k}/{n} (") and float(cells[2]) == pytest.approx(p, rel=1e-3)
    assert cells[3].startswith("significant:") == (p < ALPHA)
    assert (cells[3] == "not significant") == (p >= ALPHA)
    for name in ("survival_push.png", "envelope_envelope.png"):
        assert (root / "ref" / "figures" / name).read_bytes()[:4] == b"\x89PNG"


def test_wilson_interval_against_reference_values() -> None:
    """statsmodels' proportion_confint(8, 10, method="wilson") = (0.4902, 0.9433);
    0 of 10: (0, 0.2775)."""
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.4901624715, abs=1e-9)
    assert hi == pytest.approx(0.9433178485, abs=1e-9)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775327999), abs=1e-9)
    assert wilson_interval(10, 10)[1] == 1.0
    with pytest.raises(ParameterError, match="successes"):
        wilson_interval(3, 2)


def test_holm_correction() -> None:
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])


def test_built_in_suites_cover_every_scenario_kind() -> None:
    from quadvmc.experiments.scenarios import scenario_kinds

    for name in SUITES:
        suite = builtin_suite(name)
        kinds = {e.kind for e in suite.entries}
        assert set(scenario_kinds()) - {"trot"} <= kinds | {"sensors"} and "envelope" in kinds
        assert load_suite_text(suite.to_toml(), name).to_toml() == suite.to_toml()
    assert len(suite_episodes(builtin_suite("full"))) > 1000


def load_suite_text(text: str, name: str) -> Suite:
    import tomllib

    from quadvmc.experiments.bench import suite_from_dict

    return suite_from_dict(tomllib.loads(text), name)


def test_bad_suite_input_names_the_field_and_value(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match=r"scenario.kind = 'shove'"):
        SuiteEntry("shove")
    bad = tmp_path / "bad.toml"
    bad.write_text('[[entry]]\nkind = "push"\n[entry.fixed]\nforce = -5.0\n')
    with pytest.raises(ParameterError, match=r"push.force = -5.0"):
        suite_episodes(load_suite(bad))
    bad.write_text('[[entry]]\nkind = "push"\ngrids = 3\n')
    with pytest.raises(ParameterError, match=r"entry\[0\].grids = 3"):
        load_suite(bad)
    with pytest.raises(ParameterError, match=r"suite = 'nope'"):
        builtin_suite("nope")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--controllers", "none,nope"], "--controllers = 'nope'"),
        (["--engine", "dask"], "--engine = 'dask'"),
        (["--workers", "0"], "workers = 0"),
        (["no-such-suite"], "suite = 'no-such-suite'"),
    ],
)
def test_bench_cli_refuses_bad_input_naming_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    code = cli.main(["bench", *argv, "--out", str(tmp_path / "b")])
    assert code == cli.EXIT_ERROR
    assert message in capsys.readouterr().err


@pytest.mark.slow
def test_a_killed_local_worker_loses_nothing(tiny: tuple) -> None:
    """SIGKILL to one pool worker mid-suite: the unfinished tasks run again on a new
    pool, and the table is the uninterrupted one."""
    suite, root, ref = tiny
    killed: list[int] = []
    before = set(_children(os.getpid()))

    def kill_one_worker() -> None:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and not killed:
            if (root / "pool" / PARTS_DIR).is_dir() and list(
                (root / "pool" / PARTS_DIR).glob("part-*.parquet")
            ):
                for pid in set(_children(os.getpid())) - before:
                    if "spawn_main" in _cmdline(pid):  # a pool worker
                        os.kill(pid, signal.SIGKILL)
                        killed.append(pid)
                        break
            time.sleep(0.02)

    t = threading.Thread(target=kill_one_worker, daemon=True)
    t.start()
    rows = run_bench(suite, root / "pool", workers=2)
    t.join(1.0)
    assert killed, "no pool worker was killed"
    assert without_wall(rows) == without_wall(ref)


@pytest.mark.slow
def test_ray_engine_gives_the_local_table_even_when_a_worker_dies(tiny: tuple) -> None:
    """A local Ray instance; one worker process is killed while it runs a task: Ray
    retries the task and every episode arrives once, with the local engine's values."""
    pytest.importorskip("ray")
    suite, root, ref = tiny
    killed: list[int] = []

    def kill_one_worker() -> None:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and not killed:
            for pid in _ray_task_workers():
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                break
            time.sleep(0.05)

    t = threading.Thread(target=kill_one_worker, daemon=True)
    t.start()
    rows = run_bench(suite, root / "ray", engine="ray", workers=2, batch_size=2)
    t.join(1.0)
    assert killed, "no Ray worker was seen running a task"
    assert without_wall(rows) == without_wall(ref)
    assert len(read_table(root / "ray")) == len(ref)


def _ray_task_workers() -> list[int]:
    """Ray worker processes running the bench's task (their title names it)."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / "cmdline").read_bytes()
        except OSError:
            continue
        if b"ray::run_episodes" in cmd:
            out.append(int(d.name))
    return out
