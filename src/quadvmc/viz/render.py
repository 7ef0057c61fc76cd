"""Headless video of a run: replay the logged state through the generated model.

A run directory holds everything needed to film it again: ``config.toml``
rebuilds the model (:func:`quadvmc.sim.mjcf.build_mjcf`) and ``log.csv`` holds
the trunk pose (``x y z qw qx qy qz``) and the joint angles (``q_<leg>_<joint>``)
at full double precision. :func:`render_run` samples the log at the video frame
rate, writes those into ``data.qpos``, calls ``mj_forward`` and renders the
``track`` camera with :class:`mujoco.Renderer`. Nothing is simulated again.

On the frame: the push as a red arrow ending at the trunk's CoM while it acts
(length proportional to the force), a green disc under each foot in contact,
and a line of text with the time, the gait phase, the controller and the push.

OpenGL: MuJoCo picks its GL backend from the environment variable ``MUJOCO_GL``
when it creates a context. If ``MUJOCO_GL`` is unset, :func:`select_gl_backend`
tries EGL, then OSMesa (each probed once in a child process) and uses the first
that works; if it is set, that backend alone is used. When none works,
:class:`RenderBackendError` names ``MUJOCO_GL`` and the system packages to install.

MuJoCo, imageio-ffmpeg and Pillow are imported inside the functions that use them.
"""

from __future__ import annotations

import errno
import importlib
import itertools
import math
import os
import shutil
import subprocess
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from quadvmc.errors import ParameterError, QuadvmcError, SetupError, check_positive
from quadvmc.model.params import JOINT_NAMES, LEG_NAMES

if TYPE_CHECKING:
    import mujoco

    from quadvmc.config import ExperimentConfig
    from quadvmc.sim.env import MujocoSim

__all__ = [
    "GL_BACKENDS",
    "RenderBackendError",
    "SceneMarks",
    "VideoOptions",
    "FrameRenderer",
    "LogReplay",
    "SimFrames",
    "frame_times",
    "render_log",
    "film_reproduction",
    "render_run",
    "render_side_by_side",
    "overlay_text",
    "replay_qpos",
    "sample_log",
    "select_gl_backend",
    "write_mp4",
]

GL_BACKENDS: tuple[str, ...] = ("egl", "osmesa")
"""Headless backends tried, in order, when ``MUJOCO_GL`` is unset."""

VIDEO_NAME = "video.mp4"
"""File name of a run's video inside its run directory."""

POSE_COLUMNS: tuple[str, ...] = ("x", "y", "z", "qw", "qx", "qy", "qz")
"""Log columns of the trunk's free joint, in MuJoCo qpos order."""

JOINT_COLUMNS: tuple[str, ...] = tuple(f"q_{leg}_{j}" for leg in LEG_NAMES for j in JOINT_NAMES)
"""Log columns of the joint angles, in the generated model's qpos order."""

TRACK_LIGHT = "track_light"
"""The generated model's spot light that follows the trunk (rendered without shadow)."""

ARROW_WIDTH = 0.04  # [m] shaft width of the push arrow
CONTACT_DISC = (0.06, 0.002)  # [m] radius and half height of a contact marker

X264_PRESET = "veryfast"  # half the encoder's CPU of "medium", files as small here
FRAME_TIME_TOLERANCE = 1e-6  # [frames]

_PROBE_TIMEOUT = 60.0  # [s] a backend probe that takes longer counts as failed

MAX_FPS = 240.0
"""Largest video frame rate [1/s] (beyond it a frame shows nothing the last did not)."""

MAX_SIZE = 4096
"""Largest video width or height [px] (MuJoCo's offscreen buffers, encoder memory)."""

KNOWN_GL: tuple[str, ...] = ("egl", "osmesa", "glfw")
"""The values of ``MUJOCO_GL`` that MuJoCo accepts."""


class RenderBackendError(QuadvmcError, RuntimeError):
    """No headless OpenGL backend works.

    Attributes:
        attempts: (backend, error message) for each backend tried.
    """

    def __init__(self, attempts: list[tuple[str, str]]) -> None:
        self.attempts = attempts
        tried = "; ".join(f"MUJOCO_GL={name}: {msg}" for name, msg in attempts)
        super().__init__(
            f"no headless OpenGL backend works ({tried}). Install EGL "
            "(Debian: apt-get install libegl1 libgl1-mesa-dri) or OSMesa "
            "(apt-get install libosmesa6), or set MUJOCO_GL to a backend that works here "
            "(egl, osmesa, glfw with a display)"
        )


@dataclass(frozen=True)
class VideoOptions:
    """Settings of a rendered video (validated on construction).

    Attributes:
        width: Frame width [px] (even, for H.264 with 4:2:0 chroma).
        height: Frame height [px] (even).
        fps: Frames per second [1/s].
        camera: Name of the model camera (the generated ``track`` camera follows
            the trunk's CoM).
        shadows: Render the sun's shadow (about 1.7x the rendering time with software GL).
        reflection: Render the floor's reflection (about 1.3x the rendering time).
        overlay: Write time, gait phase, controller and push on the frame.
        arrow_scale: Push arrow length per newton [m/N].
        quality: imageio-ffmpeg quality, 0 (worst) to 10 (best).
    """

    width: int = 640
    height: int = 360
    fps: float = 30.0
    camera: str = "track"
    shadows: bool = True
    reflection: bool = False
    overlay: bool = True
    arrow_scale: float = 0.01
    quality: float = 7.0

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 16 or v % 2 or v > MAX_SIZE:
                raise ParameterError(
                    f"video.{name}", v, f"expected an even integer, 16 ... {MAX_SIZE} [px]"
                )
        check_positive("video.fps", self.fps)
        if self.fps > MAX_FPS:
            raise ParameterError("video.fps", self.fps, f"expected at most {MAX_FPS:g} [1/s]")
        check_positive("video.arrow_scale", self.arrow_scale)
        if not 0.0 <= self.quality <= 10.0:
            raise ParameterError("video.quality", self.quality, "expected 0 ... 10")


@dataclass(frozen=True)
class SceneMarks:
    """What is drawn on one frame besides the robot.

    Attributes:
        t: Time [s].
        push: Force on the trunk (3,) [N] in {w} (zeros: no arrow).
        contact: (4,) bool, feet in contact in LEG_NAMES order.
        text: The overlay line ("" for none).
    """

    t: float
    push: np.ndarray
    contact: np.ndarray
    text: str = ""


# --------------------------------------------------------------------------- GL backend

_selected: str | None = None


def _probe(backend: str) -> str | None:
    """Try a tiny offscreen render with a backend in a child process; None if it works."""
    code = (
        "import mujoco\n"
        'm = mujoco.MjModel.from_xml_string(\'<mujoco><worldbody><geom size="1"/>'
        "</worldbody></mujoco>')\n"
        "r = mujoco.Renderer(m, 16, 16)\n"
        "r.update_scene(mujoco.MjData(m))\n"
        "r.render()\n"
    )
    env = dict(os.environ, MUJOCO_GL=backend)
    env.pop("PYOPENGL_PLATFORM", None)
    try:
        res = subprocess.run(
            [sys.executable, "-c", code],
            env=env,
            capture_output=True,
            text=True,
            timeout=_PROBE_TIMEOUT,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return f"no answer within {_PROBE_TIMEOUT:.0f} s"
    if res.returncode == 0:
        return None
    lines = [ln for ln in res.stderr.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit status {res.returncode}"


def select_gl_backend() -> str:
    """The headless GL backend to render with; sets ``MUJOCO_GL`` accordingly.

    ``MUJOCO_GL`` set: that backend, unprobed. Unset, on Linux: the first of
    :data:`GL_BACKENDS` whose probe succeeds; elsewhere MuJoCo's default. The
    choice is made once per process. If MuJoCo was imported before the choice,
    its context factory is re-read so that :class:`mujoco.Renderer` uses the
    chosen backend.

    Raises:
        RenderBackendError: No backend works.
    """
    global _selected
    requested = os.environ.get("MUJOCO_GL", "").strip().lower()
    if _selected is not None and requested == _selected:
        return _selected
    if requested and requested not in KNOWN_GL:
        raise SetupError(
            f"MUJOCO_GL = {os.environ['MUJOCO_GL']!r} is not a GL backend MuJoCo knows "
            f"({', '.join(KNOWN_GL)})",
            "unset MUJOCO_GL (quadvmc then picks a headless backend that works) or set it "
            "to one of those",
        )
    if requested:
        choice = requested
    elif not sys.platform.startswith("linux"):
        choice = ""  # macOS, Windows: MuJoCo's own default (CGL, WGL/GLFW)
    else:
        attempts: list[tuple[str, str]] = []
        for name in GL_BACKENDS:
            err = _probe(name)
            if err is None:
                break
            attempts.append((name, err))
        else:
            raise RenderBackendError(attempts)
        choice = name
        os.environ["MUJOCO_GL"] = choice
    _reload_gl_context()
    _selected = choice
    return choice


def _reload_gl_context() -> None:
    """Make an already imported MuJoCo pick its GL context class from MUJOCO_GL again."""
    if "mujoco" not in sys.modules:
        return
    for mod in ("mujoco.rendering.classic.gl_context", "mujoco.gl_context"):
        if mod in sys.modules:
            module = sys.modules[mod]
            chosen = getattr(module, "_MUJOCO_GL", None)
            if chosen != os.environ.get("MUJOCO_GL", "").strip().lower():
                importlib.reload(module)


# --------------------------------------------------------------------------- log replay


def frame_times(t_start: float, t_end: float, fps: float) -> np.ndarray:
    """Frame times [s] from t_start to t_end at fps; t_end is included if a frame
    falls within ``FRAME_TIME_TOLERANCE`` frames of it (logged times carry rounding)."""
    check_positive("fps", fps)
    n = int(math.floor((t_end - t_start) * fps + FRAME_TIME_TOLERANCE)) + 1
    return t_start + np.arange(max(n, 1)) / fps


def replay_qpos(log: dict[str, np.ndarray], times: np.ndarray) -> np.ndarray:
    """qpos rows (len(times), 7 + 12) of the free trunk and the joints at given times.

    Positions and joint angles are linearly interpolated between log rows; the
    quaternion is interpolated linearly and normalised (rows 10 ms apart turn
    little). At a logged time the logged values come back exactly.
    """
    t_log = np.asarray(log["time"], dtype=float)
    times = np.asarray(times, dtype=float)
    cols = [*POSE_COLUMNS, *JOINT_COLUMNS]
    missing = [c for c in cols if c not in log]
    if missing:
        raise ParameterError("log", missing, "log lacks the pose columns")
    data = np.column_stack([np.asarray(log[c], dtype=float) for c in cols])
    i = np.clip(np.searchsorted(t_log, times, side="right") - 1, 0, len(t_log) - 1)
    j = np.minimum(i + 1, len(t_log) - 1)
    dt = t_log[j] - t_log[i]
    w = np.zeros(len(times))
    inside = dt > 0
    w[inside] = np.clip((times[inside] - t_log[i][inside]) / dt[inside], 0.0, 1.0)
    a, b = data[i], data[j].copy()
    # q and -q are one rotation: blend towards the one in the earlier row's hemisphere
    flip = np.sum(a[:, 3:7] * b[:, 3:7], axis=1) < 0
    b[flip, 3:7] *= -1.0
    out = a + w[:, None] * (b - a)
    out[:, 3:7] /= np.linalg.norm(out[:, 3:7], axis=1, keepdims=True)
    exact = w == 0.0
    out[exact] = a[exact]  # a logged time gives the logged row, bit for bit
    return out


def sample_log(log: dict[str, np.ndarray], times: np.ndarray, name: str) -> np.ndarray:
    """A column held from the last row at or before each time (push, contact)."""
    t_log = np.asarray(log["time"], dtype=float)
    i = np.clip(np.searchsorted(t_log, times, side="right") - 1, 0, len(t_log) - 1)
    return np.asarray(log[name], dtype=float)[i]


# --------------------------------------------------------------------------- renderer


class FrameRenderer:
    """Renders frames of the generated model with marks and an overlay.

    For speed with software GL it sets the model's visual options: no
    multisampling, a 1024 shadow map, no shadow from the trunk's spot light
    (visual settings only: the dynamics do not change).

    Args:
        model: The MuJoCo model (from :func:`~quadvmc.sim.mjcf.build_mjcf`).
        options: Video settings.
    """

    def __init__(self, model: mujoco.MjModel, options: VideoOptions | None = None) -> None:
        select_gl_backend()
        import mujoco

        from quadvmc.sim.mjcf import foot_names

        self._mj = mujoco
        self.options = opt = options if options is not None else VideoOptions()
        self.model = model
        # Software GL: no multisampling and a smaller shadow map keep a frame near 50 ms.
        model.vis.quality.offsamples = 0
        model.vis.quality.shadowsize = min(int(model.vis.quality.shadowsize), 1024)
        # one shadow pass (the sun's) instead of two: the trunk's spot light lights only
        track_light = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_LIGHT, TRACK_LIGHT)
        if track_light >= 0:
            model.light_castshadow[track_light] = 0
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), opt.width)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), opt.height)
        with warnings.catch_warnings(record=True) as said:  # GLFW warns, then fails
            warnings.simplefilter("always")
            try:
                self.renderer = mujoco.Renderer(model, opt.height, opt.width)
            except Exception as exc:  # the backend failed at context creation
                why = "; ".join(str(w.message) for w in said[:1])
                raise RenderBackendError(
                    [
                        (
                            os.environ.get("MUJOCO_GL", ""),
                            f"{type(exc).__name__}: {exc}" + (f" ({why})" if why else ""),
                        )
                    ]
                ) from None
        cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, opt.camera)
        if cam < 0:
            raise ParameterError("video.camera", opt.camera, "no such camera in the model")
        self.camera = cam
        self._feet = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, n) for n in foot_names()]
        self._trunk = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "trunk")
        self._font: Any = None

    def close(self) -> None:
        """Free the GL context."""
        self.renderer.close()

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def render(self, data: mujoco.MjData, marks: SceneMarks | None = None) -> np.ndarray:
        """One frame (height, width, 3) uint8 of ``data`` (after mj_forward)."""
        mj = self._mj
        r = self.renderer
        r.update_scene(data, self.camera)
        scn = r.scene
        if not self.options.shadows:
            scn.flags[mj.mjtRndFlag.mjRND_SHADOW] = 0
        if not self.options.reflection:
            scn.flags[mj.mjtRndFlag.mjRND_REFLECTION] = 0
        if marks is not None:
            self._add_marks(data, marks)
        img = r.render()
        if marks is not None and marks.text and self.options.overlay:
            img = self._overlay(img, marks.text)
        return img

    def _add_geom(self) -> Any:
        scn = self.renderer.scene
        if scn.ngeom >= scn.maxgeom:
            return None
        g = scn.geoms[scn.ngeom]
        scn.ngeom += 1
        return g

    def _add_marks(self, data: mujoco.MjData, marks: SceneMarks) -> None:
        mj = self._mj
        eye = np.eye(3).reshape(-1)
        f = np.asarray(marks.push, dtype=float)
        fn = float(np.linalg.norm(f))
        if fn > 0:
            tip = np.array(data.xipos[self._trunk], dtype=float)
            tail = tip - self.options.arrow_scale * f
            g = self._add_geom()
            if g is not None:
                mj.mjv_initGeom(
                    g,
                    mj.mjtGeom.mjGEOM_ARROW,
                    np.zeros(3),
                    np.zeros(3),
                    eye,
                    np.array((0.9, 0.1, 0.1, 1.0), dtype=np.float32),
                )
                mj.mjv_connector(g, mj.mjtGeom.mjGEOM_ARROW, ARROW_WIDTH, tail, tip)
        for k, site in enumerate(self._feet):
            if not marks.contact[k]:
                continue
            p = np.array(data.site_xpos[site], dtype=float)
            p[2] = CONTACT_DISC[1]
            g = self._add_geom()
            if g is not None:
                mj.mjv_initGeom(
                    g,
                    mj.mjtGeom.mjGEOM_CYLINDER,
                    np.array((CONTACT_DISC[0], CONTACT_DISC[0], CONTACT_DISC[1])),
                    p,
                    eye,
                    np.array((0.1, 0.9, 0.2, 0.9), dtype=np.float32),
                )

    def _overlay(self, img: np.ndarray, text: str) -> np.ndarray:
        from PIL import Image, ImageDraw, ImageFont

        if self._font is None:
            size = max(10, self.options.height // 24)
            try:
                self._font = ImageFont.load_default(size=size)
            except TypeError:  # Pillow < 10.1: fixed-size bitmap font
                self._font = ImageFont.load_default()
        im = Image.fromarray(img)
        draw = ImageDraw.Draw(im)
        x0, y0, x1, y1 = draw.textbbox((8, 6), text, font=self._font)
        draw.rectangle((x0 - 4, y0 - 3, x1 + 4, y1 + 3), fill=(0, 0, 0))
        draw.text((8, 6), text, fill=(255, 255, 255), font=self._font)
        return np.asarray(im)


# --------------------------------------------------------------------------- video


def overlay_text(t: float, phase: float, controller: str, contact: np.ndarray, f: float) -> str:
    """The text line of a frame: time [s], gait phase, controller, feet in contact, push [N]."""
    feet = " ".join(leg if c else "-" * len(leg) for leg, c in zip(LEG_NAMES, contact, strict=True))
    push = f"   push {f:.0f} N" if f > 0 else ""
    return f"t = {t:5.2f} s   phase {phase:.2f}   {controller}   contact {feet}{push}"


class SimFrames:
    """Frames of a running simulator, posed on a copy of its data (``mj_forward`` on
    the simulation's own data would change its sensors).

    Args:
        sim: The simulator.
        options: Video settings.
    """

    def __init__(self, sim: MujocoSim, options: VideoOptions | None = None) -> None:
        import mujoco

        self._mj = mujoco
        self.sim = sim
        self.renderer = FrameRenderer(sim.model, options)
        self._data = mujoco.MjData(sim.model)

    def render(self, marks: SceneMarks | None = None) -> np.ndarray:
        """The simulator's frame now (height, width, 3) uint8."""
        sim, d = self.sim, self._data
        d.qpos[:] = sim.data.qpos
        d.time = sim.data.time
        self._mj.mj_forward(sim.model, d)
        return self.renderer.render(d, marks)

    def close(self) -> None:
        """Free the GL context."""
        self.renderer.close()


class LogReplay:
    """A run's logged state posed on its generated model, at any time of the log.

    Args:
        config: The run's configuration (robot and model options).
        log: The run's log columns (:func:`quadvmc.outputs.logs.read_csv`).
        label: Name written on the frame (default: the controller's name).
    """

    def __init__(
        self, config: ExperimentConfig, log: dict[str, np.ndarray], label: str | None = None
    ) -> None:
        import mujoco

        from quadvmc.sim.mjcf import ModelIndex, build_mjcf

        if len(log.get("time", ())) == 0:
            raise ParameterError("log", "empty", "nothing to replay")
        self._mj = mujoco
        self.config = config
        self.log = log
        self.label = label if label is not None else config.controller.name
        self.model = mujoco.MjModel.from_xml_string(build_mjcf(config.robot, config.sim.mjcf))
        self.data = mujoco.MjData(self.model)
        ix = ModelIndex.from_model(self.model)
        if ix.root_qpos_adr is None:
            raise ParameterError("sim.mjcf.fixed_base", True, "a replay needs the free trunk")
        self._root = slice(ix.root_qpos_adr, ix.root_qpos_adr + 7)
        self._joints = ix.qpos_adr.reshape(-1)
        t = np.asarray(log["time"], dtype=float)
        self.t_start, self.t_end = float(t[0]), float(t[-1])
        self._gait = config.make_gait()

    def pose(self, qpos: np.ndarray) -> mujoco.MjData:
        """Write one row of :func:`replay_qpos` into the data and run ``mj_forward``."""
        d = self.data
        d.qpos[self._root] = qpos[:7]
        d.qpos[self._joints] = qpos[7:]
        self._mj.mj_forward(self.model, d)
        return d

    def at(self, t: float) -> mujoco.MjData:
        """The model posed as logged at time t [s] (interpolated between rows)."""
        return self.pose(replay_qpos(self.log, np.array([t]))[0])

    def marks(self, t: float, note: str = "") -> SceneMarks:
        """Push, contacts and the overlay line at time t [s] (held from the last row)."""
        tt = np.array([t])
        push = np.array([sample_log(self.log, tt, f"push_f{a}")[0] for a in "xyz"])
        contact = np.array([sample_log(self.log, tt, f"contact_{g}")[0] for g in LEG_NAMES]) > 0.5
        f = float(np.linalg.norm(push))
        text = overlay_text(t, self._gait.phase(t), self.label, contact, f)
        return SceneMarks(t, push, contact, text + note)


def _frames(
    replays: list[LogReplay],
    times: np.ndarray,
    options: VideoOptions,
    progress: Callable[[int, int], None] | None,
) -> Iterator[np.ndarray]:
    """Frames at the given times, one panel per replay side by side.

    A replay that ends before a frame time (a run that fell) holds its last pose.
    """
    renderers = [FrameRenderer(r.model, options) for r in replays]
    try:
        for k, t in enumerate(times.tolist()):
            panels = []
            for r, fr in zip(replays, renderers, strict=True):
                tk = min(max(t, r.t_start), r.t_end)
                note = "   (run ended)" if t > r.t_end + 0.5 / options.fps else ""
                panels.append(fr.render(r.at(tk), r.marks(tk, note)))
            yield _tile(panels)
            if progress is not None:
                progress(k + 1, len(times))
    finally:
        for fr in renderers:
            fr.close()


PANEL_COLUMNS = 2
"""Panels per row of a side-by-side video (3 or 4 runs make a 2 x 2 grid)."""


def grid_shape(n: int) -> tuple[int, int]:
    """(rows, columns) of the panel grid for n runs."""
    cols = min(n, PANEL_COLUMNS)
    return -(-n // cols), cols


def _tile(panels: list[np.ndarray]) -> np.ndarray:
    if len(panels) == 1:
        return panels[0]
    rows, cols = grid_shape(len(panels))
    blank = np.zeros_like(panels[0])
    cells = panels + [blank] * (rows * cols - len(panels))
    return np.vstack([np.hstack(cells[r * cols : (r + 1) * cols]) for r in range(rows)])


def write_mp4(
    path: str | Path,
    frames: Iterator[np.ndarray],
    options: VideoOptions,
    size: tuple[int, int] | None = None,
) -> int:
    """Encode frames (height, width, 3) uint8 as H.264 MP4; returns the frame count.

    Args:
        path: Video file.
        frames: The frames.
        options: Frame rate and quality (and the size, unless given).
        size: (width, height) [px] of the frames, default the options' size.
    """
    from quadvmc.outputs.rundir import atomic_output

    with atomic_output(path) as tmp:
        return _encode(tmp, Path(path), frames, options, size)


def _encode(
    tmp: Path,
    path: Path,
    frames: Iterator[np.ndarray],
    options: VideoOptions,
    size: tuple[int, int] | None,
) -> int:
    """Encode into ``tmp`` (renamed onto ``path`` by the caller); ffmpeg's failures as
    :class:`SetupError` naming the cause."""
    try:
        return _ffmpeg(tmp, frames, options, size)
    except OSError as exc:
        raise SetupError(_ffmpeg_cause(path, exc), _FFMPEG_FIX) from None
    except RuntimeError as exc:  # imageio-ffmpeg: no ffmpeg binary, or ffmpeg exited
        if isinstance(exc, QuadvmcError):
            raise
        raise SetupError(_ffmpeg_cause(path, exc), _FFMPEG_FIX) from None


_FULL_DISK = 1 << 20  # [bytes] less free space than this after a failed encode: a full disk

_FFMPEG_FIX = (
    "choose a writable --video-out on a disk with free space; if ffmpeg itself is "
    "missing, reinstall imageio-ffmpeg (pip install --force-reinstall imageio-ffmpeg)"
)


def _ffmpeg_cause(path: Path, exc: BaseException) -> str:
    """The cause of an encoding failure in one line: ffmpeg's own last message when
    it printed one (imageio-ffmpeg appends its stderr to the error)."""
    text = str(exc)
    try:
        full = shutil.disk_usage(path.parent).free < _FULL_DISK
    except OSError:
        full = False
    if full or "No space left" in text or getattr(exc, "errno", None) == errno.ENOSPC:
        return f"cannot write {path}: the disk is full"
    tail = text.split("FFMPEG STDERR OUTPUT:", 1)
    lines = [ln.strip() for ln in tail[-1].splitlines() if ln.strip()]
    msg = lines[-1] if len(tail) > 1 and lines else text.splitlines()[0] if text else repr(exc)
    return f"ffmpeg could not write {path}: {msg}"


def _ffmpeg(
    path: Path, frames: Iterator[np.ndarray], options: VideoOptions, size: tuple[int, int] | None
) -> int:
    width, height = size if size is not None else (options.width, options.height)
    import imageio_ffmpeg

    first = next(frames, None)  # the GL context made before ffmpeg starts: no empty file
    if first is None:
        raise ParameterError("video", str(path), "no frames to write")
    writer = imageio_ffmpeg.write_frames(
        str(path),
        (width, height),
        fps=options.fps,
        codec="libx264",
        pix_fmt_out="yuv420p",
        quality=options.quality,
        macro_block_size=2,
        ffmpeg_log_level="error",
        output_params=["-preset", X264_PRESET],
    )
    writer.send(None)
    n = 0
    try:
        for frame in itertools.chain([first], frames):
            writer.send(np.ascontiguousarray(frame))
            n += 1
    finally:
        writer.close()
    return n


def render_log(
    config: ExperimentConfig,
    log: dict[str, np.ndarray],
    out: str | Path,
    options: VideoOptions | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Render a logged run (columns as read by :func:`quadvmc.outputs.logs.read_csv`) to ``out``.

    Returns:
        The path written.
    """
    opt = options if options is not None else VideoOptions()
    replay = LogReplay(config, log)
    times = frame_times(replay.t_start, replay.t_end, opt.fps)
    path = Path(out)
    write_mp4(path, _frames([replay], times, opt, progress), opt)
    return path


def render_run(
    run_dir: str | Path,
    out: str | Path | None = None,
    options: VideoOptions | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Film a run directory again from its ``config.toml`` and ``log.csv``.

    Args:
        run_dir: A directory written by :func:`quadvmc.experiments.run`.
        out: Video file (default ``run_dir/video.mp4``).
        options: Video settings.
        progress: Called with (frames done, frames in all).

    Returns:
        The path of the video.
    """
    from quadvmc.outputs.rundir import MANIFEST_NAME, open_run_dir

    d = Path(run_dir)
    select_gl_backend()  # a bad MUJOCO_GL named before the log is read
    replay = _load(d)
    if out is not None:
        return render_log(replay.config, replay.log, out, options, progress=progress)
    if not (d / MANIFEST_NAME).is_file():  # a run from before run manifests
        return render_log(replay.config, replay.log, d / VIDEO_NAME, options, progress=progress)
    # recorded in the run's manifest, so a later --force replaces it with the run
    with open_run_dir(d, resume=True) as rd:
        target = rd.file(VIDEO_NAME)
        return render_log(replay.config, replay.log, target, options, progress=progress)


def _load(run_dir: Path, label_by_dir: bool = False) -> LogReplay:
    """A run directory's replay; ``label_by_dir``: named after the directory when its
    name is not the controller's (a variant of a controller, in ``reproduce``)."""
    from quadvmc.config import ExperimentConfig
    from quadvmc.outputs.logs import read_csv

    for name in ("config.toml", "log.csv"):
        if not (run_dir / name).is_file():
            raise ParameterError(
                "run_dir", str(run_dir), f"no {name} (not a quadvmc run directory)"
            )
    from quadvmc.outputs.rundir import changed_since_written

    if changed_since_written(run_dir, "config.toml"):
        raise ParameterError(
            "run_dir",
            str(run_dir),
            "config.toml was changed after the run wrote log.csv (it differs from the "
            "digest in the run's manifest), so its robot may not be the log's; restore "
            "config.toml or rerun the simulation with the new one",
        )
    config = ExperimentConfig.from_toml(run_dir / "config.toml")
    ctrl = config.controller.name
    label = f"{run_dir.name} ({ctrl})" if label_by_dir and run_dir.name != ctrl else None
    return LogReplay(config, read_csv(run_dir / "log.csv"), label)


def render_side_by_side(
    run_dirs: Sequence[str | Path],
    out: str | Path,
    options: VideoOptions | None = None,
    *,
    t_from: float | None = None,
    t_to: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """One video of several runs side by side (one panel of options' size each,
    :data:`PANEL_COLUMNS` to a row).

    Args:
        run_dirs: Run directories, left to right.
        out: Video file.
        options: Size and rate of one panel.
        t_from: First frame time [s] (default: the earliest log start).
        t_to: Last frame time [s] (default: the latest log end).
        progress: Called with (frames done, frames in all).
    """
    opt = options if options is not None else VideoOptions()
    replays = [_load(Path(d), label_by_dir=True) for d in run_dirs]
    if not replays:
        raise ParameterError("run_dirs", run_dirs, "expected at least one run directory")
    t0 = min(r.t_start for r in replays) if t_from is None else t_from
    t1 = max(r.t_end for r in replays) if t_to is None else t_to
    times = frame_times(t0, t1, opt.fps)
    path = Path(out)
    rows, cols = grid_shape(len(replays))
    size = (opt.width * cols, opt.height * rows)
    write_mp4(path, _frames(replays, times, opt, progress), opt, size)
    return path


REPRODUCE_VIDEOS: tuple[str, ...] = ("push", "push_lateral")
"""The experiments of ``quadvmc reproduce`` filmed by ``reproduce --video``."""

VIDEO_SECTION = "\n## Videos\n"
"""The heading under which ``film_reproduction`` links its videos in report.md."""

PUSH_LEAD = 1.0  # [s] the videos of the push runs start this long before the push


def _run_names(exp_dir: Path) -> tuple[str, ...]:
    names = sorted(p.name for p in exp_dir.iterdir() if (p / "log.csv").is_file())
    if not names:
        raise ParameterError("reproduction", str(exp_dir), "no run directories to film")
    return tuple(sorted(names, key=lambda n: (n != "none", n)))


def _film_job(job: tuple[list[Path], Path, VideoOptions | None, float | None]) -> Path:
    dirs, path, options, t_from = job
    return render_side_by_side(dirs, path, options, t_from=t_from)


def film_reproduction(
    root: str | Path,
    options: VideoOptions | None = None,
    *,
    experiments: tuple[str, ...] = REPRODUCE_VIDEOS,
    controllers: tuple[str, ...] | None = None,
    lead: float = PUSH_LEAD,
    progress: Callable[[str], None] | None = None,
) -> list[Path]:
    """Side-by-side videos of a reproduction's push runs, linked from its report.md.

    Writes ``root/videos/<experiment>.mp4`` (one panel per controller, from
    ``lead`` [s] before the push to the end) and appends a "Videos" section to
    ``root/report.md``. ``controllers`` None: every run directory under
    ``root/<experiment>/``, ``none`` (the baseline) first, then by name.
    """
    from quadvmc.config import ExperimentConfig
    from quadvmc.outputs.rundir import MANIFEST_NAME, open_run_dir

    base = Path(root)
    if (base / MANIFEST_NAME).is_file():  # recorded, so that --force replaces them
        with open_run_dir(base, resume=True, kind="reproduce") as rd:
            rd.subdir("videos")
            for exp in experiments:
                rd.file(f"videos/{exp}.mp4")
    else:
        (base / "videos").mkdir(exist_ok=True)
    jobs = []
    lines = ["", VIDEO_SECTION.strip(), ""]
    for exp in experiments:
        names = controllers if controllers is not None else _run_names(base / exp)
        dirs = [base / exp / c for c in names]
        cfg = ExperimentConfig.from_toml(dirs[0] / "config.toml")
        t_from = max(0.0, cfg.push.start - lead) if cfg.push is not None else None
        jobs.append((dirs, base / "videos" / f"{exp}.mp4", options, t_from))
        what = f"push {cfg.push.force:g} N at {cfg.push.start:g} s" if cfg.push else "run"
        lines.append(
            f"* [{exp}](videos/{exp}.mp4): {what}, side by side (left to right"
            + (", top to bottom" if len(names) > PANEL_COLUMNS else "")
            + "): "
            + ", ".join(f"`{c}`" for c in names)
            + "."
        )
    if progress is not None:
        progress(f"filming {', '.join(experiments)} side by side")
    # One process: software GL already spreads a frame over all cores (measured: two
    # processes filming the two videos took as long as one after the other).
    paths = [_film_job(job) for job in jobs]
    report = base / "report.md"
    if report.is_file():
        text = report.read_text()
        cut = text.find(VIDEO_SECTION)  # filmed before: replace the section
        text = (text[:cut] if cut >= 0 else text).rstrip("\n") + "\n"
        report.write_text(text + "\n".join(lines) + "\n")
    return paths
