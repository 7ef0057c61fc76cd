"""Video: log replay equals the simulation, the video plays, the GL error is clear.

Rendering needs a headless OpenGL backend (EGL or OSMesa). Where neither exists
the rendering tests are skipped with the reason printed (pytest runs with -rs);
the replay and backend-error tests need no GL.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from quadvmc import cli
from quadvmc.config import ExperimentConfig, PushParams, SimParams
from quadvmc.experiments import run
from quadvmc.model.params import LEG_NAMES
from quadvmc.outputs.logs import read_csv
from quadvmc.sim.env import MujocoSim
from quadvmc.sim.mjcf import foot_name
from quadvmc.viz import render


@pytest.fixture(scope="module")
def push_run(tmp_path_factory: pytest.TempPathFactory, gl_backend: str) -> Path:
    """The issue's command: paper-vmc, 4 s, 100 N at 2 s, with --video."""
    out = tmp_path_factory.mktemp("video") / "run"
    argv = ["simulate", "--controller", "paper-vmc", "--duration", "4", "--push", "100@2"]
    assert cli.main([*argv, "--video", "--out", str(out)]) == 0
    return out


def test_frame_times_cover_the_log_at_the_frame_rate() -> None:
    t = render.frame_times(0.0, 4.0 - 1e-12, 30.0)  # logged end times carry rounding
    assert len(t) == 121 and t[0] == 0.0 and t[-1] == pytest.approx(4.0)
    assert np.allclose(np.diff(t), 1.0 / 30.0)


def test_replay_interpolates_and_returns_logged_rows_exactly(rng: np.random.Generator) -> None:
    n = 5
    log = {c: rng.normal(size=n) for c in (*render.POSE_COLUMNS, *render.JOINT_COLUMNS)}
    log["time"] = np.arange(n) * 0.01
    q = rng.normal(size=(n, 4))
    q[3] = -q[2]  # the same rotation in the other hemisphere
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    for k, c in enumerate(("qw", "qx", "qy", "qz")):
        log[c] = q[:, k]
    rows = render.replay_qpos(log, log["time"])
    cols = [*render.POSE_COLUMNS, *render.JOINT_COLUMNS]
    assert np.array_equal(rows, np.column_stack([log[c] for c in cols]))
    mid = render.replay_qpos(log, np.array([0.005, 0.025]))
    assert mid[0, 0] == pytest.approx(0.5 * (log["x"][0] + log["x"][1]))
    assert np.linalg.norm(mid[:, 3:7], axis=1) == pytest.approx(1.0)
    # between q and -q the blend stays at that rotation instead of passing through 0
    assert abs(mid[1, 3:7] @ q[2]) == pytest.approx(1.0)


@pytest.mark.slow
def test_replayed_poses_equal_the_simulated_ones(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Foot and trunk positions from the logged qpos equal those of the simulation."""
    seen: dict[float, np.ndarray] = {}

    class RecordingSim(MujocoSim):
        """Records, at every tick, the feet and trunk of the simulation's own state.

        After mj_step, data.site_xpos still describe the state before the step, so
        the positions are computed from the current qpos on a scratch MjData.
        """

        def _record(self) -> None:
            import mujoco

            m, d = self.model, self.data
            scratch = mujoco.MjData(m)
            scratch.qpos[:] = d.qpos
            mujoco.mj_kinematics(m, scratch)
            ids = [m.site(foot_name(leg)).id for leg in LEG_NAMES]
            pos = np.vstack([scratch.site_xpos[ids], scratch.xpos[self._trunk]])
            seen[float(d.time)] = pos

        def reset(self, q, trunk_height):  # type: ignore[no-untyped-def]
            obs = super().reset(q, trunk_height)
            self._record()
            return obs

        def step(self, command):  # type: ignore[no-untyped-def]
            obs = super().step(command)
            self._record()
            return obs

    monkeypatch.setattr("quadvmc.experiments.runner.MujocoSim", RecordingSim)
    cfg = ExperimentConfig.from_dict({"controller": {"name": "paper-vmc"}}).replace(
        sim=SimParams(duration=2.0),
        push=PushParams(force=100.0, start=1.5, duration=0.2, direction_deg=60.0),
    )
    run(cfg, tmp_path / "run", figures=False)
    cfg_back = ExperimentConfig.from_toml(tmp_path / "run" / "config.toml")
    log = read_csv(tmp_path / "run" / "log.csv")
    replay = render.LogReplay(cfg_back, log)
    ids = [replay.model.site(foot_name(leg)).id for leg in LEG_NAMES]
    trunk = replay.model.body("trunk").id
    assert len(log["time"]) == 201
    moved = 0.0
    for t in log["time"]:
        d = replay.at(float(t))
        got = np.vstack([d.site_xpos[ids], d.xpos[trunk]])
        want = seen[float(t)]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
        moved = max(moved, float(np.abs(got - seen[0.0]).max()))
    assert moved > 0.02  # it moved by centimetres: the comparison is not of a robot at rest


@pytest.mark.slow
def test_simulate_video_writes_a_playable_mp4(push_run: Path) -> None:
    import imageio.v2 as iio

    path = push_run / "video.mp4"
    reader = iio.get_reader(str(path))
    try:
        assert reader.count_frames() == 4 * 30 + 1
        assert tuple(reader.get_meta_data()["size"]) == (640, 360)
        assert reader.get_meta_data()["fps"] == pytest.approx(30.0)
        before, during = reader.get_data(30), reader.get_data(63)  # t = 1.0 s, 2.1 s
    finally:
        reader.close()
    assert before.shape == (360, 640, 3)

    def red(f: np.ndarray) -> int:
        return int(((f[..., 0] > 180) & (f[..., 1] < 60) & (f[..., 2] < 60)).sum())

    assert red(during) > 100 > red(before)  # the push arrow shows while the push acts


@pytest.mark.slow
def test_render_films_an_existing_run_at_the_requested_size(push_run: Path, tmp_path: Path) -> None:
    import imageio.v2 as iio

    out = tmp_path / "small.mp4"
    argv = ["render", str(push_run), "--video-out", str(out), "--fps", "10"]
    assert cli.main([*argv, "--width", "320", "--height", "180"]) == 0
    reader = iio.get_reader(str(out))
    try:
        assert reader.count_frames() == 41
        assert tuple(reader.get_meta_data()["size"]) == (320, 180)
    finally:
        reader.close()


def test_a_bad_run_dir_and_a_bad_size_stop_with_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    assert cli.main(["render", str(tmp_path)]) == 2
    assert "no config.toml" in capsys.readouterr().err
    with pytest.raises(ValueError, match="even integer"):
        render.VideoOptions(width=321)
    # simulate --video checks the video settings before it simulates
    out = tmp_path / "not_written"
    assert (
        cli.main(["simulate", "--duration", "0.1", "--video", "--height", "7", "--out", str(out)])
        == 2
    )
    assert "video.height = 7" in capsys.readouterr().err and not out.exists()


def test_no_backend_names_mujoco_gl(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture, tmp_path: Path
) -> None:
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.setattr(render, "_selected", None)
    monkeypatch.setattr(render, "_probe", lambda name: f"{name} library not found")
    with pytest.raises(render.RenderBackendError) as info:
        render.select_gl_backend()
    msg = str(info.value)
    assert "MUJOCO_GL=egl: egl library not found" in msg and "MUJOCO_GL=osmesa" in msg
    assert [a[0] for a in info.value.attempts] == ["egl", "osmesa"]
    cfg = dataclasses.replace(ExperimentConfig(), sim=SimParams(duration=0.05))
    run(cfg, tmp_path / "run", figures=False)
    assert cli.main(["render", str(tmp_path / "run")]) == 2
    assert "MUJOCO_GL" in capsys.readouterr().err


@pytest.mark.slow
def test_reproduce_video_films_the_push_runs_side_by_side_and_links_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, gl_backend: str
) -> None:
    """`reproduce --video` on a stand-in reproduction (two short push runs, a report)."""
    import imageio.v2 as iio

    import quadvmc.experiments as experiments

    def fake_reproduce(out: Path, base: ExperimentConfig, **_: object) -> dict:
        for label, ctrl in (("paper-vmc", "paper-vmc"), ("none", "none"), ("a-variant", "none")):
            cfg = ExperimentConfig.from_dict({"controller": {"name": ctrl}}).replace(
                sim=SimParams(duration=1.5),
                push=PushParams(force=100.0, start=1.2, duration=0.2, direction_deg=90.0),
            )
            for exp in ("push", "push_lateral"):
                run(cfg, Path(out) / exp / label, force=True, figures=False)
        (Path(out) / "report.md").write_text("# Report\n\ntext\n")
        return {"timing": {"wall_s": 0.0}}

    monkeypatch.setattr(experiments, "reproduce", fake_reproduce)
    out = tmp_path / "results"
    argv = ["reproduce", "--out", str(out), "--video", "--fps", "10"]
    for _ in range(2):  # filming again replaces the report's section
        assert cli.main([*argv, "--width", "160", "--height", "90"]) == 0
    report = (out / "report.md").read_text()
    assert report.count("## Videos") == 1 and "(videos/push_lateral.mp4)" in report
    assert "top to bottom): `none`, `a-variant`, `paper-vmc`." in report  # baseline first
    # a panel is named after its run directory where that is not the controller's name
    assert "a-variant (none)" in render._load(out / "push" / "a-variant", True).marks(1.3).text
    assert "   paper-vmc   " in render._load(out / "push" / "paper-vmc", True).marks(1.3).text
    reader = iio.get_reader(str(out / "videos" / "push.mp4"))
    try:
        assert tuple(reader.get_meta_data()["size"]) == (320, 180)  # 3 panels in a 2 x 2 grid
        assert reader.count_frames() == 14  # from 1 s before the push (1.2 s) to 1.5 s, 10 fps
    finally:
        reader.close()


@pytest.mark.slow
def test_render_benchmark_emits_its_figures(capsys: pytest.CaptureFixture, gl_backend: str) -> None:
    import importlib.util
    import json

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "render.py"
    spec = importlib.util.spec_from_file_location("_bench_render", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.main(["--duration", "0.5", "--json"])
    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert data["frames"] == 16 and data["gl_backend"] == gl_backend
    assert data["render_wall_s"] > 0 and isinstance(
        data["targets"]["render_12s_run_s"]["pass"], bool
    )
