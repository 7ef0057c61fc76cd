"""Robot parameters: dimensions (Table 1), mass model, joint limits, leg signs.

The paper (Table 1) gives only dimensions. The mass model is ours, chosen for a
hydraulic robot of this size; HyQ (IIT; about 1 m long, 0.35 m leg segments,
80-90 kg) is the closest public robot. Default numbers:

* trunk: 60 kg uniform box 2a x 2b x 2h = 1.1 x 0.4 x 0.2 m,
  inertia m/12 (y^2 + z^2, ...) = diag(1.0, 6.25, 6.85) kg m^2;
* per leg: hip link 2.0 kg, thigh 4.0 kg, calf 1.5 kg (HyQ's thigh and calf with
  hydraulic actuators are of this order), each a solid cylinder along its link;
* total about 90 kg.

Every later module (kinematics, dynamics, the MuJoCo model, Pinocchio checks)
derives from one :class:`RobotParams`; the MuJoCo model is generated from it.

Leg sign conventions (paper eq. 2, 6, 12, with the misprints of Table 3 fixed):

* ``m``: +1 for left legs (LF, LH), -1 for right legs (RF, RH); the hip is at
  y = m b (y points left).
* ``iota`` (the paper's iota, equal to its beta): +1 for front legs (RF, LF),
  -1 for hind legs (LH, RH); the hip is at x = iota a.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from quadvmc.errors import ParameterError, check_positive

LEG_NAMES: tuple[str, ...] = ("RF", "LF", "LH", "RH")
"""The paper's leg order, i = 1..4."""

JOINT_NAMES: tuple[str, ...] = ("hip", "thigh", "calf")
"""Joint order within a leg: hip abduction (about the body x axis), thigh, calf."""


@dataclass(frozen=True)
class LegSigns:
    """Sign constants of one leg.

    Attributes:
        name: Leg name (RF, LF, LH, RH).
        index: The paper's leg number i (1..4).
        m: +1 left, -1 right (eq. 2).
        iota: +1 front, -1 hind (eq. 6 beta and eq. 12 iota, identical).
    """

    name: str
    index: int
    m: int
    iota: int


LEGS: dict[str, LegSigns] = {
    "RF": LegSigns("RF", 1, -1, 1),
    "LF": LegSigns("LF", 2, 1, 1),
    "LH": LegSigns("LH", 3, 1, -1),
    "RH": LegSigns("RH", 4, -1, -1),
}


def leg_signs(leg: str) -> LegSigns:
    """Return the sign constants of a leg by name.

    Raises:
        ParameterError: For a name not in :data:`LEG_NAMES`.
    """
    try:
        return LEGS[leg]
    except (KeyError, TypeError):
        raise ParameterError("leg", leg, f"expected one of {LEG_NAMES}") from None


def _three_numbers(v: object) -> bool:
    """Whether ``v`` is a sequence of three real numbers (not strings, not booleans)."""
    if isinstance(v, (str, bytes)):
        return False
    try:
        items = list(v)  # type: ignore[call-overload]
    except TypeError:
        return False
    return len(items) == 3 and all(
        isinstance(c, (int, float, np.integer, np.floating)) and not isinstance(c, bool)
        for c in items
    )


MIN_MASS = 1e-3
"""Smallest body mass [kg] (lighter bodies make MuJoCo's dynamics ill-conditioned)."""

MAX_MASS = 1e4
"""Largest body mass [kg] (beyond it the actuators' torques cannot move the robot)."""

MAX_INERTIA = 1e4
"""Largest principal moment [kg m^2] of a body."""

MIN_LENGTH = 1e-3
"""Shortest dimension [m] of the robot."""

MAX_LENGTH = 10.0
"""Longest dimension [m] of the robot (or a centre-of-mass offset)."""


def _bounded(name: str, value: object, low: float, high: float, unit: str) -> float:
    """``value`` as a float within [low, high]; the error prints it readably."""
    v = check_positive(name, value)
    if not low <= v <= high:
        raise ParameterError(name, float(v), f"expected {low:g} ... {high:g} [{unit}]")
    return v


@dataclass(frozen=True)
class LinkInertia:
    """Mass properties of one rigid link.

    Attributes:
        mass: Mass [kg].
        com: Centre of mass [m], relative to the link's joint (or the trunk
            origin for the trunk), in axes parallel to {s} at the zero configuration.
        inertia: Principal moments [kg m^2] about the centre of mass, along
            the {s}-parallel axes at the zero configuration (diagonal inertia).
    """

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float]

    def __post_init__(self) -> None:
        _bounded("mass", self.mass, MIN_MASS, MAX_MASS, "kg")
        if not _three_numbers(self.com) or not all(math.isfinite(c) for c in self.com):
            raise ParameterError("com", self.com, "expected three finite numbers [m]")
        if not _three_numbers(self.inertia) or not all(
            math.isfinite(i) and i > 0 for i in self.inertia
        ):
            raise ParameterError("inertia", self.inertia, "expected three positive numbers")
        if max(self.inertia) > MAX_INERTIA or max(abs(c) for c in self.com) > MAX_LENGTH:
            raise ParameterError(
                "inertia" if max(self.inertia) > MAX_INERTIA else "com",
                tuple(
                    float(v)
                    for v in (self.inertia if max(self.inertia) > MAX_INERTIA else self.com)
                ),
                f"expected moments up to {MAX_INERTIA:g} kg m^2 and offsets up to {MAX_LENGTH:g} m",
            )
        ixx, iyy, izz = self.inertia
        if ixx + iyy < izz - 1e-12 or iyy + izz < ixx - 1e-12 or izz + ixx < iyy - 1e-12:
            raise ParameterError(
                "inertia", self.inertia, "violates the triangle inequality of principal moments"
            )

    @property
    def G(self) -> np.ndarray:
        """Spatial inertia matrix (6, 6) at the centre of mass, twist order [w; v] (eq. 29)."""
        G = np.zeros((6, 6))
        G[:3, :3] = np.diag(self.inertia)
        G[3:, 3:] = self.mass * np.eye(3)
        return G


def cylinder_link(mass: float, length: float, radius: float) -> LinkInertia:
    """A solid cylinder hanging from its joint along -z (the leg straight down).

    Args:
        mass: Mass [kg].
        length: Length [m]; the centre of mass is at (0, 0, -length/2).
        radius: Radius [m].
    """
    i_perp = mass * (3.0 * radius**2 + length**2) / 12.0
    i_axial = mass * radius**2 / 2.0
    return LinkInertia(mass, (0.0, 0.0, -length / 2.0), (i_perp, i_perp, i_axial))


def box_link(mass: float, size: tuple[float, float, float]) -> LinkInertia:
    """A uniform box centred at its frame origin; size is the full edge lengths [m]."""
    x, y, z = size
    return LinkInertia(
        mass,
        (0.0, 0.0, 0.0),
        (
            mass * (y * y + z * z) / 12.0,
            mass * (x * x + z * z) / 12.0,
            mass * (x * x + y * y) / 12.0,
        ),
    )


def _interval(name: str, value: tuple[float, float]) -> None:
    if (
        len(value) != 2
        or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in value)
        or value[0] >= value[1]
    ):
        raise ParameterError(name, value, "expected an interval (low, high) with low < high")


@dataclass(frozen=True)
class RobotParams:
    """Geometry, mass model and limits of a quadruped of the paper's structure.

    Geometry follows Table 1 of the paper (the body is 2a x 2b x 2h; hips at
    (iota a, m b, -h) in {s}). All lengths in [m], angles in [rad], torques in [N m].

    Attributes:
        a: Half body length [m] (hip x offset).
        b: Half body width [m] (hip y offset).
        h: Half body height [m] (hip below the CoM).
        l1: Hip link length [m] (hip joint to thigh joint, straight down at zero).
        l2: Thigh length [m].
        l3: Calf length [m] (knee to foot centre).
        foot_radius: Radius of the foot sphere [m]; the kinematic foot point is its centre.
        trunk: Trunk mass properties.
        hip_link: Hip link mass properties (relative to the hip joint).
        thigh: Thigh mass properties (relative to the thigh joint).
        calf: Calf mass properties (relative to the knee joint; includes the foot).
        knee_sign: Knee branch per leg in LEG_NAMES order: +1 puts theta_3 > 0,
            which with Table 3's axes is the front-elbow / hind-knee configuration
            (front knees point backward, hind knees forward). -1 mirrors the knee.
        hip_limits, thigh_limits: Joint position limits [rad] for every leg.
        calf_limits: Calf limits [rad] for knee_sign = +1; mirrored (-hi, -lo) for -1.
        torque_limits: Symmetric torque limits [N m] for hip, thigh, calf.
        velocity_limits: Symmetric velocity limits [rad/s] for hip, thigh, calf
            (used by the simulation's sanity checks).
    """

    a: float = 0.55
    b: float = 0.20
    h: float = 0.10
    l1: float = 0.06
    l2: float = 0.34
    l3: float = 0.37
    foot_radius: float = 0.025
    trunk: LinkInertia = field(default_factory=lambda: box_link(60.0, (1.1, 0.4, 0.2)))
    hip_link: LinkInertia = field(default_factory=lambda: cylinder_link(2.0, 0.06, 0.06))
    thigh: LinkInertia = field(default_factory=lambda: cylinder_link(4.0, 0.34, 0.04))
    calf: LinkInertia = field(default_factory=lambda: cylinder_link(1.5, 0.37, 0.025))
    knee_sign: tuple[int, int, int, int] = (1, 1, 1, 1)
    hip_limits: tuple[float, float] = (-0.8, 0.8)
    thigh_limits: tuple[float, float] = (-1.8, 1.8)
    calf_limits: tuple[float, float] = (0.02, 2.8)
    torque_limits: tuple[float, float, float] = (200.0, 200.0, 200.0)
    velocity_limits: tuple[float, float, float] = (20.0, 20.0, 20.0)

    def __post_init__(self) -> None:
        for name in ("a", "b", "h", "l1", "l2", "l3", "foot_radius"):
            _bounded(name, getattr(self, name), MIN_LENGTH, MAX_LENGTH, "m")
        for name in ("trunk", "hip_link", "thigh", "calf"):
            if not isinstance(getattr(self, name), LinkInertia):
                raise ParameterError(name, getattr(self, name), "expected a LinkInertia")
        if len(self.knee_sign) != 4 or any(s not in (1, -1) for s in self.knee_sign):
            raise ParameterError("knee_sign", self.knee_sign, "expected four values of +1 or -1")
        _interval("hip_limits", self.hip_limits)
        _interval("thigh_limits", self.thigh_limits)
        _interval("calf_limits", self.calf_limits)
        for name in ("torque_limits", "velocity_limits"):
            value = getattr(self, name)
            if len(value) != 3:
                raise ParameterError(name, value, "expected three positive numbers")
            for v in value:
                check_positive(name, v)

    # ------------------------------------------------------------------ helpers
    @property
    def total_mass(self) -> float:
        """Total mass [kg] of trunk and four legs."""
        leg = self.hip_link.mass + self.thigh.mass + self.calf.mass
        return self.trunk.mass + 4.0 * leg

    def joint_limits(self, leg: str) -> np.ndarray:
        """Joint position limits (3, 2) [rad] of a leg, rows hip, thigh, calf."""
        k = self.knee_sign[leg_signs(leg).index - 1]
        lo, hi = self.calf_limits
        calf = (lo, hi) if k > 0 else (-hi, -lo)
        return np.array([self.hip_limits, self.thigh_limits, calf], dtype=float)

    def hip_position(self, leg: str) -> np.ndarray:
        """Hip joint origin p_hip_in_body (3,) [m] of a leg in {s}."""
        s = leg_signs(leg)
        return np.array([s.iota * self.a, s.m * self.b, -self.h])

    def replace(self, **changes: object) -> RobotParams:
        """Return a copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, object]:
        """Plain-data form, for saving beside results."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, object]) -> RobotParams:
        """Inverse of :meth:`to_dict`; unknown fields raise :class:`ParameterError`."""
        names = {f.name for f in dataclasses.fields(cls)}
        kwargs: dict[str, object] = {}
        for key, value in data.items():
            if key not in names:
                raise ParameterError(f"robot.{key}", value, "unknown field")
            if key in ("trunk", "hip_link", "thigh", "calf"):
                if not isinstance(value, dict):
                    raise ParameterError(f"robot.{key}", value, "expected a table")
                unknown = set(value) - {"mass", "com", "inertia"}
                if unknown:
                    raise ParameterError(
                        f"robot.{key}.{sorted(unknown)[0]}", value, "unknown field"
                    )
                link: LinkInertia = getattr(cls(), key)  # fields not given keep the defaults
                try:
                    value = LinkInertia(
                        float(value.get("mass", link.mass)),
                        tuple(float(v) for v in value.get("com", link.com)),  # type: ignore[arg-type]
                        tuple(float(v) for v in value.get("inertia", link.inertia)),  # type: ignore[arg-type]
                    )
                except ParameterError as exc:
                    raise ParameterError(
                        f"robot.{key}.{exc.field}", exc.value, exc.reason
                    ) from None
                except (TypeError, ValueError) as exc:
                    raise ParameterError(f"robot.{key}", value, f"bad value: {exc}") from None
            elif isinstance(value, list):
                value = tuple(value)
            kwargs[key] = value
        try:
            return cls(**kwargs)  # type: ignore[arg-type]
        except ParameterError as exc:
            raise ParameterError(f"robot.{exc.field}", exc.value, exc.reason) from None


def paper_robot() -> RobotParams:
    """The paper's robot: Table 1 dimensions with our HyQ-like mass model (about 90 kg)."""
    return RobotParams()


def small_robot() -> RobotParams:
    """A Unitree-A1-sized robot (about 12 kg), defined by parameters alone.

    Dimensions are of the order of Unitree A1's public description (hips at
    0.18 m x 0.05 m, 0.2 m thigh and calf); a demonstration that another robot
    needs no code change.
    """
    return RobotParams(
        a=0.183,
        b=0.047,
        h=0.03,
        l1=0.04,
        l2=0.20,
        l3=0.20,
        foot_radius=0.02,
        trunk=box_link(6.0, (0.366, 0.094, 0.114)),
        hip_link=cylinder_link(0.7, 0.04, 0.04),
        thigh=cylinder_link(1.0, 0.20, 0.02),
        calf=cylinder_link(0.2, 0.20, 0.01),
        torque_limits=(33.5, 33.5, 33.5),
    )
