"""The ground the robot walks on, as parameters: terrain profiles and a friction patch.

Both are generated into the MJCF by :func:`quadvmc.sim.mjcf.build_mjcf` (never a
hand-written model):

* :class:`TerrainParams`: a MuJoCo height field that replaces the floor plane (it is
  then the geom named ``floor``). The ground is flat (z = 0) for x < ``start_x`` and
  follows a registered profile (:data:`TERRAIN_PROFILES`) beyond: ``slope`` (a ramp of
  ``slope_deg``, positive uphill), ``step`` (a step of ``step_height``, positive up),
  ``rough`` (seeded smooth random ground, ``rough_height`` peak to peak). The robot
  walks along +x from the origin, so it meets the feature after ``start_x`` metres.
* :class:`FrictionPatch`: a thin box on the floor, ``start_x`` to ``start_x + length``
  across the whole walking lane, with its own friction coefficient; its geom has a
  higher ``priority`` than the feet, so MuJoCo uses the patch's coefficient (not the
  maximum of the pair, MuJoCo's default).

:func:`terrain_height` is the one formula of the ground's height; the MJCF's height
field samples it and the simulator's fall check reads it.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from quadvmc.errors import ParameterError, check_finite, check_nonnegative, check_positive

__all__ = [
    "FRICTION_PATCH_GEOM",
    "PATCH_THICKNESS",
    "TERRAIN_PROFILES",
    "FrictionPatch",
    "TerrainParams",
    "height_grid",
    "terrain_height",
]

FRICTION_PATCH_GEOM = "friction_patch"
"""Name of the friction patch's geom."""

PATCH_THICKNESS = 0.002
"""Height [m] of the friction patch's top above the floor (a 2 mm mat): the feet on it
touch only the patch, not the floor beneath."""

ROUGH_CORRELATION = 0.1
"""Spacing [m] of the random knots of rough ground (bilinearly interpolated between)."""


@dataclass(frozen=True)
class TerrainParams:
    """A height-field terrain ahead of the robot.

    Attributes:
        profile: A key of :data:`TERRAIN_PROFILES` (``slope``, ``step``, ``rough``).
        start_x: Where the feature begins [m] along +x (flat before).
        slope_deg: Ramp angle [deg] of ``slope`` (positive: uphill).
        step_height: Height [m] of ``step`` (positive: up, negative: down).
        rough_height: Peak-to-peak height [m] of ``rough`` ground.
        seed: Seed of ``rough`` ground.
        length: Length [m] of the height field along x from its back edge at x = -1 m.
        width: Width [m] of the height field along y (centred on the path).
        resolution: Grid spacing [m] of the height field along x and y.
    """

    profile: str = "slope"
    start_x: float = 1.0
    slope_deg: float = 0.0
    step_height: float = 0.0
    rough_height: float = 0.0
    seed: int = 0
    length: float = 10.0
    width: float = 2.0
    resolution: float = 0.02

    def __post_init__(self) -> None:
        if self.profile not in TERRAIN_PROFILES:
            raise ParameterError(
                "terrain.profile", self.profile, f"expected one of {tuple(TERRAIN_PROFILES)}"
            )
        if check_finite("terrain.start_x", self.start_x) < X_BACK:
            raise ParameterError("terrain.start_x", self.start_x, f"expected >= {X_BACK} m")
        if abs(check_finite("terrain.slope_deg", self.slope_deg)) >= 45.0:
            raise ParameterError("terrain.slope_deg", self.slope_deg, "expected |slope| < 45 deg")
        if abs(check_finite("terrain.step_height", self.step_height)) > 0.5:
            raise ParameterError("terrain.step_height", self.step_height, "expected |h| <= 0.5 m")
        check_nonnegative("terrain.rough_height", self.rough_height)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError("terrain.seed", self.seed, "expected a non-negative integer")
        check_positive("terrain.length", self.length)
        check_positive("terrain.width", self.width)
        check_positive("terrain.resolution", self.resolution)
        if self.length * self.width / self.resolution**2 > 200_000:
            raise ParameterError(
                "terrain.resolution", self.resolution, "too fine for the field's size"
            )


@dataclass(frozen=True)
class FrictionPatch:
    """A floor region with its own friction coefficient.

    Attributes:
        friction: Sliding friction coefficient of the patch [-] (the paper's dynamic
            friction is 0.1).
        start_x: Where the patch begins [m] along +x.
        length: Its length [m] along x.
        width: Its width [m] along y (centred on the path).
    """

    friction: float = 0.2
    start_x: float = 1.0
    length: float = 2.0
    width: float = 3.0

    def __post_init__(self) -> None:
        check_positive("friction_patch.friction", self.friction)
        check_finite("friction_patch.start_x", self.start_x)
        check_positive("friction_patch.length", self.length)
        check_positive("friction_patch.width", self.width)


def _slope(p: TerrainParams, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return math.tan(math.radians(p.slope_deg)) * np.maximum(x - p.start_x, 0.0)


def _step(p: TerrainParams, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.where(x >= p.start_x, p.step_height, 0.0)


@functools.lru_cache(maxsize=16)
def _knots(seed: int, ny: int, nx: int) -> np.ndarray:
    """Seeded knot heights (ny, nx) in [-0.5, 0.5] [-] (cached: read at every tick)."""
    return np.random.default_rng([seed, 2718]).uniform(-0.5, 0.5, (ny, nx))


def _rough(p: TerrainParams, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Seeded knots every :data:`ROUGH_CORRELATION` m, uniform in +-height/2, bilinear."""
    s = ROUGH_CORRELATION
    nx = int(math.ceil(p.length / s)) + 2
    ny = int(math.ceil(p.width / s)) + 2
    knots = _knots(p.seed, ny, nx) * p.rough_height
    u = np.clip((x - p.start_x) / s, 0.0, nx - 1.001)
    v = np.clip((y + p.width / 2.0) / s, 0.0, ny - 1.001)
    i, j = np.floor(v).astype(int), np.floor(u).astype(int)
    fu, fv = u - j, v - i
    z = (
        knots[i, j] * (1 - fu) * (1 - fv)
        + knots[i, j + 1] * fu * (1 - fv)
        + knots[i + 1, j] * (1 - fu) * fv
        + knots[i + 1, j + 1] * fu * fv
    )
    return np.where(x >= p.start_x, z, 0.0)


TERRAIN_PROFILES: dict[str, Callable[[TerrainParams, np.ndarray, np.ndarray], np.ndarray]] = {
    "slope": _slope,
    "step": _step,
    "rough": _rough,
}
"""Terrain profiles by name: ``f(params, x, y) -> z`` [m], flat (0) for x < start_x."""

X_BACK = -1.0
"""Back edge [m] of the height field along x (the robot starts at the origin)."""


def terrain_height(p: TerrainParams, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
    """Height [m] of the ground at (x, y) [m] (the field's edge value beyond it)."""
    xa = np.clip(np.asarray(x, dtype=float), X_BACK, X_BACK + p.length)
    ya = np.clip(np.asarray(y, dtype=float), -p.width / 2.0, p.width / 2.0)
    return TERRAIN_PROFILES[p.profile](p, xa, ya)


def height_grid(p: TerrainParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The height field's grid: x (ncol,), y (nrow,) [m] and heights (nrow, ncol) [m]."""
    ncol = int(round(p.length / p.resolution)) + 1
    nrow = int(round(p.width / p.resolution)) + 1
    xs = np.linspace(X_BACK, X_BACK + p.length, ncol)
    ys = np.linspace(-p.width / 2.0, p.width / 2.0, nrow)
    X, Y = np.meshgrid(xs, ys)
    return xs, ys, terrain_height(p, X, Y)
