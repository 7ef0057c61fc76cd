"""Interactive viewer: the controller running in real time, pushed by hand.

``quadvmc view`` opens MuJoCo's viewer in passive mode (``mujoco.viewer.launch_passive``);
quadvmc steps the simulation and its controller in real time and reads keys
through the viewer's key callback. The keys are on the numeric keypad, which
MuJoCo's viewer leaves free (its own letter, arrow and function keys keep working):

==========================  ===============================================
key                         action
==========================  ===============================================
keypad 8 / 2                push forward / backward (+x / -x of the world)
keypad 4 / 6                push left / right (+y / -y)
keypad 7 / 9 / 1 / 3        push diagonally (forward-left, forward-right,
                            backward-left, backward-right)
keypad + / -                push force up / down by ``FORCE_STEP`` [N]
keypad 0                    pause / resume
keypad .                    one control tick while paused
keypad Enter                reset the robot (same scenario)
keypad * / /                next / previous scenario (reset)
==========================  ===============================================

A push lasts ``push_duration`` [s] at the current force, as the bench's pushes.
Scenarios: the plain trot, then the bench's push runs (pushes at their times).

The logic (:class:`KeyMap`, :class:`InteractiveSim`) needs no display and is
tested without one; only :func:`run_viewer` opens a window.
"""

from __future__ import annotations

import math
import os
import queue
import subprocess
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadvmc.config import ExperimentConfig
from quadvmc.controllers import control_tick, controller_estimator
from quadvmc.errors import (
    ParameterError,
    QuadvmcError,
    SetupError,
    SimulationError,
    check_positive,
)
from quadvmc.experiments.reproduce import PushScenario, bench_push_scenarios
from quadvmc.experiments.scenarios import (
    build_controller,
    start_pose,
)
from quadvmc.sim.env import MujocoSim

__all__ = [
    "Action",
    "InteractiveSim",
    "KEY_HELP",
    "KeyMap",
    "NoDisplayError",
    "has_display",
    "run_viewer",
]

# GLFW key codes (what MuJoCo's viewer passes to key_callback)
KEY_KP_0, KEY_KP_1, KEY_KP_2, KEY_KP_3, KEY_KP_4 = 320, 321, 322, 323, 324
KEY_KP_6, KEY_KP_7, KEY_KP_8, KEY_KP_9 = 326, 327, 328, 329
KEY_KP_DECIMAL, KEY_KP_DIVIDE, KEY_KP_MULTIPLY = 330, 331, 332
KEY_KP_SUBTRACT, KEY_KP_ADD, KEY_KP_ENTER = 333, 334, 335

FORCE_STEP = 25.0  # [N] change of the push force per key press
FORCE_MAX = 1000.0  # [N]
REAL_TIME_CATCH_UP = 0.1  # [s] the most simulated time one frame may catch up


@dataclass(frozen=True)
class Action:
    """What a key asks for.

    Attributes:
        kind: "push", "force", "pause", "step", "reset" or "scenario".
        value: Push direction [deg] in {w} (push), force change [N] (force),
            +1 / -1 (scenario), else 0.
    """

    kind: str
    value: float = 0.0


KEYS: dict[int, tuple[str, Action]] = {
    KEY_KP_8: ("keypad 8", Action("push", 0.0)),
    KEY_KP_7: ("keypad 7", Action("push", 45.0)),
    KEY_KP_4: ("keypad 4", Action("push", 90.0)),
    KEY_KP_1: ("keypad 1", Action("push", 135.0)),
    KEY_KP_2: ("keypad 2", Action("push", 180.0)),
    KEY_KP_3: ("keypad 3", Action("push", 225.0)),
    KEY_KP_6: ("keypad 6", Action("push", 270.0)),
    KEY_KP_9: ("keypad 9", Action("push", 315.0)),
    KEY_KP_ADD: ("keypad +", Action("force", FORCE_STEP)),
    KEY_KP_SUBTRACT: ("keypad -", Action("force", -FORCE_STEP)),
    KEY_KP_0: ("keypad 0", Action("pause")),
    KEY_KP_DECIMAL: ("keypad .", Action("step")),
    KEY_KP_ENTER: ("keypad Enter", Action("reset")),
    KEY_KP_MULTIPLY: ("keypad *", Action("scenario", 1.0)),
    KEY_KP_DIVIDE: ("keypad /", Action("scenario", -1.0)),
}
"""GLFW key code -> (label, action)."""

KEY_HELP: tuple[tuple[str, str], ...] = (
    ("keypad 8 2 4 6", "push +x -x +y -y"),
    ("keypad 7 9 1 3", "push diagonally"),
    ("keypad + -", f"push force +-{FORCE_STEP:g} N"),
    ("keypad 0", "pause / resume"),
    ("keypad .", "one tick (paused)"),
    ("keypad Enter", "reset"),
    ("keypad * /", "next / previous scenario"),
)
"""The key list shown on screen and in the docs."""


class KeyMap:
    """Key codes to actions (pure: no viewer, no simulation)."""

    def __init__(self, keys: dict[int, tuple[str, Action]] | None = None) -> None:
        self.keys = dict(KEYS if keys is None else keys)

    def action(self, keycode: int) -> Action | None:
        """The action of a key, None for keys quadvmc leaves to MuJoCo's viewer."""
        entry = self.keys.get(int(keycode))
        return entry[1] if entry is not None else None


class NoDisplayError(QuadvmcError, RuntimeError):
    """The interactive viewer needs a display and there is none."""

    def __init__(self) -> None:
        super().__init__(
            "the viewer needs a display (DISPLAY or WAYLAND_DISPLAY is not set); "
            "without one, film a run instead: quadvmc simulate ... --video"
        )


def has_display() -> bool:
    """Whether a window can be opened (Linux: DISPLAY or WAYLAND_DISPLAY set, and GLFW
    starts on it).

    Raises:
        SetupError: A display is named but GLFW cannot start on it.
    """
    if sys.platform.startswith("linux"):
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            return False
        _check_window()
    return True


_WINDOW_PROBE_S = 30.0  # [s] a display that does not answer in this time counts as unusable


def _check_window() -> None:
    """Open GLFW once in a child process, since MuJoCo's viewer ends the process with
    exit status 1 (no error to catch) when it cannot.

    Raises:
        SetupError: GLFW cannot start on this display.
    """
    code = (
        "import sys, warnings\n"
        "warnings.simplefilter('ignore')\n"
        "import glfw\n"
        "msgs = []\n"
        "glfw.set_error_callback(lambda c, d: msgs.append(d.decode(errors='replace')))\n"
        "ok = glfw.init()\n"
        "print(msgs[0] if msgs else '')\n"
        "sys.exit(0 if ok else 1)\n"
    )
    where = os.environ.get("WAYLAND_DISPLAY") or os.environ.get("DISPLAY", "")
    try:
        res = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            timeout=_WINDOW_PROBE_S,
            check=False,
        )
    except subprocess.TimeoutExpired:
        why = f"no answer within {_WINDOW_PROBE_S:.0f} s"
    else:
        if res.returncode == 0:
            return
        why = res.stdout.strip() or (res.stderr.strip().splitlines() or ["GLFW failed"])[-1]
    raise SetupError(
        f"cannot open a window on display {where!r} (GLFW: {why})",
        "check that the display server runs and lets this user in (DISPLAY, xhost), "
        "or film a run instead: quadvmc simulate ... --video",
    )


class InteractiveSim:
    """The closed loop of :func:`quadvmc.experiments.run`, driven by keys and the clock.

    Args:
        config: Robot, gait, controller, simulation (its ``push`` is ignored).
        controller: Controller name.
        force: Initial push force [N].
        push_duration: How long a key push acts [s].
    """

    def __init__(
        self,
        config: ExperimentConfig | None = None,
        controller: str | None = None,
        *,
        force: float = 100.0,
        push_duration: float = 0.2,
    ) -> None:
        base = config if config is not None else ExperimentConfig()
        check_positive("push_duration", push_duration)
        self.controller_name = controller if controller is not None else base.controller.name
        self.config = base.replace(push=None)
        self.keymap = KeyMap()
        self.force = float(force)
        self.push_duration = float(push_duration)
        self.scenarios: tuple[PushScenario | None, ...] = (
            None,
            *bench_push_scenarios(self.config),
        )
        self.scenario_index = 0
        self.paused = False
        c = self.config
        self.sim = MujocoSim(c.robot, c.sim.mjcf, c.sim.noise, c.seed, c.sim.control_period)
        self.control_period = c.sim.control_period
        self._q0, self._z0 = start_pose(c)
        self._fall_tilt = math.radians(c.sim.fall_tilt_deg)
        self.fell: str | None = None
        self.last_push: tuple[float, float] | None = None  # (force [N], direction [deg])
        self.reset()

    @property
    def scenario(self) -> PushScenario | None:
        """The current scenario (None: the plain trot)."""
        return self.scenarios[self.scenario_index]

    @property
    def scenario_name(self) -> str:
        s = self.scenario
        return "trot" if s is None else s.name

    def reset(self) -> None:
        """The robot standing at rest, time 0, as at the start of a run."""
        self.ctrl = build_controller(self.config, self.controller_name)
        self.estimator = controller_estimator(self.ctrl, self.config.robot, self.config.controller)
        self._obs = self.sim.reset(self._q0, self._z0)
        p0 = np.array([0.0, 0.0, self._z0])
        if self.estimator is not None:
            self.estimator.reset(p0)
        self.ctrl.reset(p0)
        self._manual: tuple[np.ndarray, float] | None = None  # (force, until [s])
        self.fell = None

    def handle_key(self, keycode: int) -> Action | None:
        """Apply a key; returns its action (None: not one of quadvmc's keys)."""
        a = self.keymap.action(keycode)
        if a is None:
            return None
        if a.kind == "push":
            ang = math.radians(a.value)
            f = self.force * np.array((math.cos(ang), math.sin(ang), 0.0))
            self._manual = (f, self.sim.time + self.push_duration)
            self.last_push = (self.force, a.value)
        elif a.kind == "force":
            self.force = float(np.clip(self.force + a.value, 0.0, FORCE_MAX))
        elif a.kind == "pause":
            self.paused = not self.paused
        elif a.kind == "step":
            if self.paused:
                self.tick()
        elif a.kind == "reset":
            self.reset()
        elif a.kind == "scenario":
            self.scenario_index = int(self.scenario_index + a.value) % len(self.scenarios)
            self.reset()
        else:  # pragma: no cover - KEYS holds only the kinds above
            raise ParameterError("action.kind", a.kind, "unknown action")
        return a

    def push_force(self, t: float) -> np.ndarray:
        """The force on the trunk [N] in {w} at time t: a key push, else the scenario's."""
        if self._manual is not None and t < self._manual[1]:
            return self._manual[0]
        s = self.scenario
        if s is not None and s.push.start <= t < s.push.start + s.push.duration:
            ang = math.radians(float(s.push.direction_deg or 0.0))
            return s.push.force * np.array((math.cos(ang), math.sin(ang), 0.0))
        return np.zeros(3)

    def tick(self) -> None:
        """One control period, in run()'s order: observe, control, push, step."""
        if self.fell is not None:
            return
        sim = self.sim
        t = sim.time
        sim.set_external_wrench(self.push_force(t))
        cmd = control_tick(self.estimator, self.ctrl, self._obs)
        truth = sim.truth()
        roll, pitch, _ = truth.rpy
        if truth.p[2] < self.config.sim.fall_height:
            self.fell = f"fell: trunk at {truth.p[2]:.2f} m (keypad Enter resets)"
            return
        if abs(roll) > self._fall_tilt or abs(pitch) > self._fall_tilt:
            self.fell = "fell: tilted over (keypad Enter resets)"
            return
        try:
            self._obs = sim.step(cmd)
        except SimulationError as exc:
            self.fell = f"diverged: {exc}"

    def advance(self, wall_dt: float) -> int:
        """Run the control ticks that ``wall_dt`` [s] of real time hold; returns how many."""
        if self.paused or self.fell is not None:
            return 0
        n = int(min(wall_dt, REAL_TIME_CATCH_UP) / self.control_period)
        for _ in range(n):
            self.tick()
        return n

    def status(self) -> str:
        """One line: time, controller, scenario, force, state."""
        state = self.fell or ("paused" if self.paused else "running")
        return (
            f"t = {self.sim.time:.2f} s  {self.controller_name}  scenario {self.scenario_name}  "
            f"push force {self.force:.0f} N  {state}"
        )


def run_viewer(
    config: ExperimentConfig | None = None,
    controller: str | None = None,
    *,
    force: float = 100.0,
) -> None:
    """Open MuJoCo's passive viewer with the controller running in real time.

    Raises:
        NoDisplayError: There is no display to open a window on.
    """
    if not has_display():
        raise NoDisplayError()
    import mujoco.viewer

    isim = InteractiveSim(config, controller, force=force)
    keys: queue.SimpleQueue[int] = queue.SimpleQueue()
    sim = isim.sim
    help_left = "\n".join(k for k, _ in KEY_HELP)
    help_right = "\n".join(v for _, v in KEY_HELP)
    with mujoco.viewer.launch_passive(sim.model, sim.data, key_callback=keys.put) as handle:
        last = time.perf_counter()
        while handle.is_running():
            now = time.perf_counter()
            with handle.lock():
                while not keys.empty():
                    isim.handle_key(keys.get())
                isim.advance(now - last)
                _set_texts(handle, isim.status(), help_left, help_right)
            last = now
            handle.sync()
            time.sleep(max(0.0, 1.0 / 60.0 - (time.perf_counter() - now)))


def _set_texts(handle: Any, status: str, keys: str, actions: str) -> None:
    if not hasattr(handle, "set_texts"):  # MuJoCo < 3.3: no text overlay
        return
    import mujoco

    handle.set_texts(
        [
            (None, mujoco.mjtGridPos.mjGRID_BOTTOMLEFT, status, None),
            (None, mujoco.mjtGridPos.mjGRID_TOPRIGHT, keys, actions),
        ]
    )
