"""Interactive viewer: keys push, pause, step, reset and switch scenario, with no display."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from quadvmc import cli
from quadvmc.viz import viewer
from quadvmc.viz.viewer import KEYS, Action, InteractiveSim, KeyMap


@pytest.fixture(scope="module")
def isim() -> InteractiveSim:
    return InteractiveSim(controller="paper-vmc", force=100.0)


def test_the_keypad_gives_eight_push_directions_45_degrees_apart() -> None:
    km = KeyMap()
    dirs = sorted(
        a.value for code in KEYS if (a := km.action(code)) is not None and a.kind == "push"
    )
    assert dirs == [45.0 * k for k in range(8)]
    assert km.action(viewer.KEY_KP_8) == Action("push", 0.0)  # forward: +x
    assert km.action(viewer.KEY_KP_4) == Action("push", 90.0)  # left: +y
    assert km.action(ord("A")) is None  # letters stay MuJoCo's
    kinds = {a.kind for a in (km.action(c) for c in KEYS) if a is not None}
    assert kinds == {"push", "force", "pause", "step", "reset", "scenario"}


def test_a_key_push_acts_for_its_duration_in_its_direction(isim: InteractiveSim) -> None:
    isim.reset()
    isim.paused = False
    isim.advance(0.05)
    t0 = isim.sim.time
    isim.handle_key(viewer.KEY_KP_ADD)  # 125 N
    isim.handle_key(viewer.KEY_KP_7)  # forward-left
    isim.tick()
    f = isim.sim.external_force
    assert np.linalg.norm(f) == pytest.approx(125.0)
    assert math.degrees(math.atan2(f[1], f[0])) == pytest.approx(45.0)
    while isim.sim.time < t0 + isim.push_duration + 0.01:
        isim.tick()
    isim.tick()
    assert np.all(isim.sim.external_force == 0.0)
    isim.handle_key(viewer.KEY_KP_SUBTRACT)
    assert isim.force == pytest.approx(100.0)


def test_pause_step_reset(isim: InteractiveSim) -> None:
    isim.reset()
    isim.paused = False
    assert isim.advance(0.02) == 20  # 1 ms control period: real time
    isim.handle_key(viewer.KEY_KP_0)
    assert isim.paused and isim.advance(0.05) == 0
    t = isim.sim.time
    isim.handle_key(viewer.KEY_KP_DECIMAL)
    assert isim.sim.time == pytest.approx(t + isim.control_period)
    isim.handle_key(viewer.KEY_KP_ENTER)
    assert isim.sim.time == 0.0
    isim.handle_key(viewer.KEY_KP_0)
    assert not isim.paused


def test_switching_scenario_cycles_and_resets(isim: InteractiveSim) -> None:
    isim.reset()
    isim.advance(0.01)
    n = len(isim.scenarios)
    from quadvmc.experiments import NOISE_SEEDS

    # trot, push, lateral, 8 phases, the seeded push per noise seed
    assert isim.scenario_name == "trot" and n == 1 + 2 + 8 + len(NOISE_SEEDS)
    isim.handle_key(viewer.KEY_KP_MULTIPLY)
    assert isim.scenario_name == "push" and isim.sim.time == 0.0
    s = isim.scenario
    assert s is not None
    assert np.linalg.norm(isim.push_force(s.push.start + 0.01)) == pytest.approx(s.push.force)
    isim.handle_key(viewer.KEY_KP_DIVIDE)
    isim.handle_key(viewer.KEY_KP_DIVIDE)
    assert isim.scenario_index == n - 1
    assert f"scenario push_noise_{NOISE_SEEDS[-1]}" in isim.status()
    isim.handle_key(viewer.KEY_KP_MULTIPLY)


def test_view_without_a_display_says_so_and_exits_2(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(viewer.sys, "platform", "linux")
    assert cli.main(["view", "--controller", "none"]) == 2
    assert "needs a display" in capsys.readouterr().err


def test_every_key_is_listed_in_the_help() -> None:
    shown = " ".join(k for k, _ in viewer.KEY_HELP)
    for label, _ in KEYS.values():
        key = label.removeprefix("keypad ")
        assert key in shown, label


def test_run_viewer_steps_in_real_time_and_feeds_keys(monkeypatch: pytest.MonkeyPatch) -> None:
    """The viewer loop with a stand-in for mujoco.viewer.launch_passive (no window)."""
    import contextlib
    import types

    calls: dict[str, object] = {"texts": None, "syncs": 0}

    class FakeHandle:
        def __init__(self, key_callback) -> None:  # type: ignore[no-untyped-def]
            self.key_callback = key_callback
            self.frames = 0

        def __enter__(self) -> FakeHandle:
            return self

        def __exit__(self, *exc: object) -> None:
            pass

        def is_running(self) -> bool:
            self.frames += 1
            if self.frames == 3:
                self.key_callback(viewer.KEY_KP_6)  # push right
                self.key_callback(ord("W"))  # one of MuJoCo's own keys: ignored
            return self.frames <= 12

        def lock(self) -> contextlib.AbstractContextManager[None]:
            return contextlib.nullcontext()

        def sync(self) -> None:
            calls["syncs"] = int(calls["syncs"]) + 1  # type: ignore[call-overload]

        def set_texts(self, texts: list) -> None:
            calls["texts"] = texts

    handles: list[FakeHandle] = []

    def launch_passive(model, data, *, key_callback):  # type: ignore[no-untyped-def]
        handles.append(FakeHandle(key_callback))
        calls["data"] = data
        return handles[-1]

    import mujoco

    fake = types.ModuleType("mujoco.viewer")
    fake.launch_passive = launch_passive  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "mujoco.viewer", fake)
    monkeypatch.setattr(mujoco, "viewer", fake, raising=False)
    monkeypatch.setattr(viewer, "has_display", lambda: True)
    viewer.run_viewer(controller="none", force=80.0)
    assert calls["syncs"] == 12
    data = calls["data"]
    # 12 frames at 60 Hz of real time, about 0.2 s; at most 0.1 s caught up a frame
    assert 0.1 < data.time <= 12 * viewer.REAL_TIME_CATCH_UP + 0.01
    status, keys = calls["texts"]  # type: ignore[misc]
    assert "none" in status[2] and "push force 80 N" in status[2]
    assert "keypad Enter" in keys[2]
